algo: td3
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
residual: null
obs_scale:
- 1.0
- 2.0
- 1.0
- 2.0
- 0.2
- 0.2
- 1.0
- 1.0
- 1.0
- 1.0
- 1.0
- 1.0
- 1.0
- 1.0
n_timesteps: 300000
eval_freq: 5000
checkpoint_freq: 25000
train_horizon: 10.0
n_envs: 1
training:
  error_scale: 0.5
  error_band: 1.5
  torque_weight: 0.05
  start_error: 1.2
  start_rate: 1.5
eval_horizon: 20.0
n_val_episodes: 3
actor_warmup: 0
hyperparams:
  learning_rate: 0.001
  buffer_size: 100000
  batch_size: 256
  learning_starts: 2000
  tau: 0.005
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  action_noise:
    sigma: 0.1
  policy_kwargs:
    net_arch:
    - 64
    - 64
actuator: null
run:
  name: TD3-s0
  run_name: td3-long-s0
  seed: 0
  timesteps: 300000
  command: python -m baselines.train --algo td3 --timesteps 300000 --seed 0 --out
    runs/tries --name td3-long-s0 --no-progress
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
    python: 3.11.7
  started: 2026-12-15T08:59:02+0000
  wall_time_s: 1687.4
  finished: 2026-12-15T09:27:12+0000
