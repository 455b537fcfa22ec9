# Practitioner's try for the residual on VUFSW-fit (issue 10): the budget. configs/ppo_residual_fit.yaml (150k agent
# steps on 8 envs) for 1M steps (rl-zoo3's usual PPO budget for continuous control), everything else the same.
# Run: python -m baselines.train --algo ppo --residual vufsw-fit --config baselines/tries/ppo_residual_fit_long.yaml --seed 0 --out runs/tries --name ppo-residual-fit-long-s0
algo: ppo
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 1.0e-4]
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
