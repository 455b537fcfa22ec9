# Practitioner's try for the residual on VUFSW-fit (issue 10): the reward's torque weight between the error-only
# reward (ppo_residual_fit_iae.yaml: IAE -19 % at +25 % ISV) and configs/ppo_residual_fit.yaml's 1e-4 (ISV down,
# IAE about the same): reward_weights (1, 2.0e-5), 1M agent steps on 8 envs; else as configs/ppo_residual_fit.yaml.
# Run: python -m baselines.train --algo ppo --residual vufsw-fit --config baselines/tries/ppo_residual_fit_w2e5.yaml --seed 0 --out runs/tries --name ppo-residual-fit-w2e5-s0
algo: ppo
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 2.0e-5]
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
