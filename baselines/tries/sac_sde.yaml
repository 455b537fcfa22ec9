# Practitioner's try for plain SAC (issue 10): rl-zoo3's SAC set-up for the PyBullet locomotion tasks: gSDE exploration (use_sde, log_std_init -3), lr 7.3e-4, tau 0.02, 8 env steps then 8 gradient steps, gamma 0.98, use_expln; its 400 x 300 nets and 10k learning_starts kept at 64 x 64 and 2k as in configs/sac.yaml.
# Run: python -m baselines.train --algo sac --config baselines/tries/sac_sde.yaml --timesteps 40000 --seed 0 --out runs/tries --name sac-sde-s0
algo: sac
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
  learning_rate: 7.3e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 2000
  tau: 0.02
  gamma: 0.98
  train_freq: 8
  gradient_steps: 8
  ent_coef: auto
  use_sde: true
  policy_kwargs: {net_arch: [64, 64], log_std_init: -3.0, use_expln: true}
