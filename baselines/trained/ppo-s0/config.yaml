algo: ppo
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
n_timesteps: 200000
eval_freq: 10000
checkpoint_freq: 50000
train_horizon: 20.0
hyperparams:
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 128
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -0.5
run:
  name: PPO-s0
  run_name: TwoLinkTracking-v0__ppo__s0__20261213-112811
  seed: 0
  timesteps: 200000
  command: python -m baselines.train --algo ppo --timesteps 200000 --seed 0 --out
    runs/benchmark --no-progress
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
    python: 3.11.7
  started: 2026-12-13T11:28:11+0000
  wall_time_s: 186.2
  finished: 2026-12-13T11:31:20+0000
