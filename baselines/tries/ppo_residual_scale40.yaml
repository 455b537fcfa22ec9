# Residual PPO on top of the published VUFSW: the set-up of ppo_residual_w2e5.yaml with the residual scale doubled to
# (40, 20) N*m. With (20, 10) the committed PPO-residual agents hold the residual at its bound for 53-68 % (joint 1)
# and 64-75 % (joint 2) of the first 0.5 s, and joint 1's IAE over that transient (0.360-0.367) is above VUFSW-fit's
# (0.326). The try asks whether the bound is what limits the repair of VUFSW's transient (it is not:
# baselines/tries/README.md, "The residual's bound on the published VUFSW").
# Command: python -m baselines.train --algo ppo --residual vufsw --config baselines/tries/ppo_residual_scale40.yaml --seed 0
algo: ppo
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 2.5e-5]
residual:
  base_controller: VUFSW
  residual_scale: [40.0, 20.0]
  agent_period: 0.005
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
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
n_envs: 8
n_timesteps: 2.0e+6
eval_freq: 40000
checkpoint_freq: 250000
train_horizon: 5.0
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.975
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
