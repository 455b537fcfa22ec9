# Practitioner's try for plain SAC (issue 10): a sharper error term in the bounded reward, error_scale 0.2 rad
# instead of 0.5 (reward 1 - mean min(|e|/0.2, 1) - ...): the per-step reward then separates the errors of a few
# hundredths of a radian that the indices score, which SAC's critic must resolve on a near-constant reward.
# Run: python -m baselines.train --algo sac --config baselines/tries/sac_escale.yaml --timesteps 40000 --seed 0 --out runs/tries --name sac-escale-s0
algo: sac
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
residual: null
obs_scale: [1.0, 2.0, 1.0, 2.0, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
n_envs: 1
training: {error_scale: 0.2, error_band: 1.5, torque_weight: 0.05, start_error: 1.2, start_rate: 1.5}
n_timesteps: 1.0e+5
eval_freq: 5000
checkpoint_freq: 25000
train_horizon: 10.0
eval_horizon: 20.0
n_val_episodes: 3
hyperparams:
  learning_rate: 1.0e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 2000
  tau: 0.005
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: {net_arch: [64, 64]}
