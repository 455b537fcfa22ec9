algo: sac
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights:
  - 1.0
  - 0.0002
residual:
  base_controller: VUFSW
  residual_scale:
  - 10.0
  - 5.0
  agent_period: 0.01
  zero_init: true
obs_scale:
- 0.1
- 0.1
- 1.0
- 1.0
- 1.0
- 1.0
- 10.0
- 5.0
- 1.0
- 1.0
- 1.0
- 1.0
n_timesteps: 30000
eval_freq: 1000
checkpoint_freq: 5000
train_horizon: 20.0
n_envs: 1
training: null
eval_horizon: 20.0
n_val_episodes: 3
actor_warmup: 0
hyperparams:
  learning_rate: 0.001
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.01
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch:
    - 64
    - 64
actuator: null
run:
  name: SAC-residual-s1
  run_name: sac-residual-s1
  seed: 1
  timesteps: 30000
  command: python -m baselines.train --algo sac --residual vufsw --seed 1 --name sac-residual-s1
    --out runs/benchmark --no-progress
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
    python: 3.11.7
  started: 2026-12-15T08:30:56+0000
  wall_time_s: 260.5
  finished: 2026-12-15T08:35:19+0000
