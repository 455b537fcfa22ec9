# Practitioner's try for plain TD3 (issue 10): rl-zoo3's TD3 hyperparameters for the PyBullet tasks as they are
# (lr 7e-4, 400 x 300 nets, buffer 2e5, 10k learning_starts, Gaussian action noise 0.1, gamma 0.98), on the
# training set-up of configs/td3.yaml.
# Run: python -m baselines.train --algo td3 --config baselines/tries/td3_zoo.yaml --timesteps 40000 --seed 0 --out runs/tries --name td3-zoo-s0
algo: td3
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
residual: null
obs_scale: [1.0, 2.0, 1.0, 2.0, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
n_envs: 1
training: {error_scale: 0.5, error_band: 1.5, torque_weight: 0.05, start_error: 1.2, start_rate: 1.5}
n_timesteps: 1.0e+5
eval_freq: 5000
checkpoint_freq: 25000
train_horizon: 10.0
eval_horizon: 20.0
n_val_episodes: 3
hyperparams:
  learning_rate: 7.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 10000
  tau: 0.005
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  action_noise: {sigma: 0.1}
  policy_kwargs: {net_arch: [400, 300]}
