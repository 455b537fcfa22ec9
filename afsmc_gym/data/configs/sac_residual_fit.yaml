# Residual SAC on top of VUFSW-fit (the fitted preset): u = u_VUFSW-fit + residual_scale * a, a in [-1, 1] held for
# agent_period (10 ms). Differs from sac_residual.yaml (the published base) where the base differs: VUFSW-fit already
# tracks near the paper, and 82 % of its 20 s IAE on joint 1 accrues in the first 0.5 s (the transient from the 1 rad
# initial error, at up to 61 N*m), so a residual that is to cut the IAE must act on the transient: a larger residual
# (20, 10) N*m, 5 s training episodes from the paper's start (four times as many transients per step as 20 s ones),
# and a lighter torque cost (1e-4, as the plain env's default; with 2e-4 the ISV term outweighed the IAE term in the
# return, and a first run with the sac_residual.yaml set-up lowered ISV by 6 % and left IAE where it was).
# The untrained residual is VUFSW-fit exactly (zero-initialised last actor layer).
algo: sac
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 1.0e-4]
residual:
  base_controller: VUFSW-fit
  residual_scale: [20.0, 10.0]
  agent_period: 0.01
  zero_init: true
  # Residual-RL design options (baselines/config.py ResidualSettings; the study in docs/residual.md). The values
  # below are the defaults, i.e. this file's set-up as before the options existed:
  # - zero_init (above): the actor's output layer starts at zero, so the untrained residual is exactly 0 N*m;
  #   actor_init_scale: with zero_init false, scale that layer's initial weights instead (a "small" init).
  # - observation: the entries of [e1 e2 de1 de2 s1 s2 u_base1 u_base2 yd1 yd2 dyd1 dyd2] the agent sees (null: all;
  #   s = de + lambda e are the base's sliding variables, u_base its torque at the last plant step).
  # - reward: per-joint weights {iae: [a1, a2], itae: [b1, b2], isv: [c1, c2]} of the index reward
  #   (afsmc_gym.wrappers.residual_reward.IndexReward); null: the env's reward with env_kwargs.reward_weights.
  #   baselines.residual_design.aligned_reward(energy) gives weights relative to VUFSW-fit's 20 s indices.
  actor_init_scale: null
  observation: null
  reward: null
  # - base_warmup: the first N agent steps act with the base alone plus Gaussian noise base_warmup_noise (in [-1, 1]
  #   units) instead of SB3's uniform random actions; with learning_starts < N and actor_warmup >= N the critics
  #   learn on the base's data while the actor stays at zero.
  # - critic_layer_norm: a LayerNorm after each hidden layer of the Q networks.
  base_warmup: 0
  base_warmup_noise: 0.1
  critic_layer_norm: false
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
n_timesteps: 4.0e+4
eval_freq: 1000
checkpoint_freq: 5000
train_horizon: 5.0
hyperparams:
  learning_rate: 1.0e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.01
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: {net_arch: [64, 64]}
