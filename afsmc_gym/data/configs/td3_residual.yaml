# Residual TD3 on top of VUFSW; env and residual as in sac_residual.yaml.
algo: td3
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 2.0e-4]
residual:
  base_controller: VUFSW
  residual_scale: [10.0, 5.0]
  agent_period: 0.01
  zero_init: true
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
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
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.1
  target_noise_clip: 0.3
  action_noise: {sigma: 0.1}
  policy_kwargs: {net_arch: [64, 64]}
