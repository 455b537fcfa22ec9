algo: td3
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
  reward_weights:
  - 1.0
  - 0.0001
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
n_timesteps: 25000
eval_freq: 1000
checkpoint_freq: 5000
train_horizon: 20.0
hyperparams:
  learning_rate: 0.001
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
  action_noise:
    sigma: 0.1
  policy_kwargs:
    net_arch:
    - 64
    - 64
run:
  name: TD3-s0
  run_name: TwoLinkTracking-v0__td3__s0__20261213-112532
  seed: 0
  timesteps: 25000
  command: python -m baselines.train --algo td3 --timesteps 25000 --seed 0 --out runs/benchmark
    --no-progress
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
    python: 3.11.7
  started: 2026-12-13T11:25:32+0000
  wall_time_s: 258.9
  finished: 2026-12-13T11:29:55+0000
