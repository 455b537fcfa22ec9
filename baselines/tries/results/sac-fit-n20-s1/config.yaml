algo: sac
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights:
  - 1.0
  - 5.0e-05
residual:
  base_controller: VUFSW-fit
  residual_scale:
  - 20.0
  - 10.0
  agent_period: 0.005
  zero_init: true
  actor_init_scale: null
  observation: null
  reward: null
  base_warmup: 2000
  base_warmup_noise: 0.1
  critic_layer_norm: true
  action_penalty:
  - 0.05
  - 0.05
  reward_scale: 1.0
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
n_timesteps: 50000
eval_freq: 5000
checkpoint_freq: 25000
train_horizon: 5.0
n_envs: 1
training: null
eval_horizon: 20.0
n_val_episodes: 3
actor_warmup: 2000
hyperparams:
  learning_rate: 0.0001
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  n_steps: 20
  ent_coef: auto
  policy_kwargs:
    net_arch:
    - 64
    - 64
actuator: null
train_env_kwargs: {}
run:
  name: SAC-residual-fit-s1
  run_name: sac-fit-n20-s1
  seed: 1
  timesteps: 50000
  training_env: TwoLinkTrackingResidual-v0
  command: python -m baselines.train --algo sac --residual vufsw-fit --config baselines/tries/sac_residual_fit_n20.yaml
    --seed 1 --out /tmp/runs --name sac-fit-n20-s1
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
    python: 3.11.7
  started: 2026-12-25T14:50:15+0000
  timesteps_requested: 50000
  status: finished
  wall_time_s: 1229.1
  finished: 2026-12-25T15:10:48+0000
