# Residual PPO on top of VUFSW-fit; env and residual as in sac_residual_fit.yaml (which says why they differ from the
# published base's set-up), with two changes found by a search (baselines/tries/ppo_residual_fit_*.yaml, 1 seed each,
# scored on the paper's scenario, which the 5 s training episodes start from): torque weight 5e-5 instead of 1e-4,
# and 1M agent steps instead of 150k (the compiled residual env trains at ~2,800 steps/s here). The torque weight
# sets where on the IAE/ISV trade-off the agent lands: 0 gave 20 s IAE -19 % / -19 % at ISV +25 % / +35 %, 2e-5
# -17 % / -25 % at +24 % / +41 %, 5e-5 -7 % / -19 % at +5 % / +8 %, 1e-4 +8 % / -14 % at -13 % / -10 % (rod1 / rod2,
# against VUFSW-fit); 5e-5 is the one that lowers IAE and ITAE on both joints at both horizons for the least ISV.
algo: ppo
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 5.0e-5]
residual:
  base_controller: VUFSW-fit
  residual_scale: [20.0, 10.0]
  agent_period: 0.01
  zero_init: true
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
n_envs: 8
n_timesteps: 1.0e+6
eval_freq: 20000
checkpoint_freq: 250000
train_horizon: 5.0
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
