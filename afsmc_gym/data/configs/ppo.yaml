# PPO on TwoLinkTracking-v0 (plain agent); env as in sac.yaml. PPO is cheap per step (~1,700 steps/s here),
# so it gets ten times SAC's budget.
algo: ppo
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
  reward_weights: [1.0, 1.0e-4]
residual: null
obs_scale: [1.0, 2.0, 1.0, 2.0, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
n_timesteps: 2.0e+5
eval_freq: 10000
checkpoint_freq: 50000
train_horizon: 20.0
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 2048
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -0.5}
