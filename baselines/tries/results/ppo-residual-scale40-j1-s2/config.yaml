algo: ppo
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights:
  - 1.0
  - 2.5e-05
residual:
  base_controller: VUFSW
  residual_scale:
  - 40.0
  - 20.0
  agent_period: 0.005
  zero_init: true
  actor_init_scale: null
  observation: null
  reward:
    iae:
    - 2.0
    - 1.0
    itae:
    - 0.0
    - 0.0
    isv:
    - 2.5e-05
    - 2.5e-05
  base_warmup: 0
  base_warmup_noise: 0.1
  critic_layer_norm: false
  action_penalty:
  - 0.0
  - 0.0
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
n_timesteps: 2000000
eval_freq: 40000
checkpoint_freq: 250000
train_horizon: 5.0
n_envs: 8
training: null
eval_horizon: 20.0
n_val_episodes: 3
actor_warmup: 0
hyperparams:
  learning_rate: 0.0003
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.975
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.0
actuator: null
train_env_kwargs: {}
run:
  name: PPO-residual-s2
  run_name: ppo-residual-scale40-j1-s2
  seed: 2
  timesteps: 2000000
  training_env: TwoLinkTrackingResidual-v0
  command: python -m baselines.train --algo ppo --residual vufsw --config baselines/tries/ppo_residual_scale40_j1.yaml
    --seed 2 --out /tmp/runs --name ppo-residual-scale40-j1-s2 --no-progress
  versions:
    stable_baselines3: 2.9.2
    torch: 2.13.0+cpu
    gymnasium: 1.4.0
    numpy: 2.4.6
    python: 3.11.7
  started: 2026-12-25T12:34:32+0000
