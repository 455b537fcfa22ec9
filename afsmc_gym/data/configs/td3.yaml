# TD3 on TwoLinkTracking-v0 (plain agent); env as in sac.yaml.
algo: td3
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
  reward_weights: [1.0, 1.0e-4]
residual: null
obs_scale: [1.0, 2.0, 1.0, 2.0, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
n_timesteps: 2.0e+4
eval_freq: 1000
checkpoint_freq: 5000
train_horizon: 20.0
hyperparams:
  learning_rate: 1.0e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.1
  target_noise_clip: 0.3
  action_noise: {sigma: 0.1}
  policy_kwargs: {net_arch: [64, 64]}
