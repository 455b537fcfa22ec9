# Residual PPO on top of VUFSW-fit; env and residual as in sac_residual_fit.yaml (which says why they differ from the
# published base's set-up), with three changes found by searches (baselines/tries/ppo_residual_fit_*.yaml, 1 seed
# each, scored on the paper's scenario, which the 5 s training episodes start from):
# - torque weight 5e-5 instead of 1e-4. It sets where on the IAE/ISV trade-off the agent lands (20 s, rod1 / rod2,
#   against VUFSW-fit, at a 10 ms agent period): 0 gave IAE -19 % / -19 % at ISV +25 % / +35 %, 2e-5 -17 % / -25 %
#   at +24 % / +41 %, 5e-5 -7 % / -19 % at +5 % / +8 %, 1e-4 +8 % / -14 % at -13 % / -10 %;
# - a 5 ms agent period instead of 10 ms (ppo_residual_fit_p5ms.yaml), with the time scales kept (gamma 0.99, GAE
#   lambda 0.975, 512-step rollouts, 2M agent steps = the same simulated time as 1M at 10 ms): seed 0 gave IAE
#   -5 % / -23 %, ITAE -27 % / -53 % at ISV -1 % / -2 %, where 10 ms gave -7 % / -19 %, -26 % / -31 % at +5 % / +8 %;
# - 2M agent steps (the batched residual env trains at about 2,400 steps/s here).
algo: ppo
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 5.0e-5]
residual:
  base_controller: VUFSW-fit
  residual_scale: [20.0, 10.0]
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
