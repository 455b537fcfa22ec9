algo: ppo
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
n_timesteps: 1000000
eval_freq: 20000
checkpoint_freq: 200000
train_horizon: 10.0
n_envs: 8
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
  learning_rate: 0.0003
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.0
run:
  name: PPO-s2
  run_name: ppo-s2
  seed: 2
  timesteps: 1000000
  command: python -m baselines.train --algo ppo --seed 2 --name ppo-s2 --out /work/bench/runs/benchmark
    --no-progress
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
    python: 3.11.7
  started: 2026-12-15T06:38:21+0000
  wall_time_s: 728.8
  finished: 2026-12-15T06:50:32+0000
