# Practitioner's try for the residual on VUFSW-fit (issue 10): a faster residual. The agent acts every 5 ms
# instead of 10 ms, so it can shape more of VUFSW-fit's 0.5 s initial transient (where 82 % of its joint-1 IAE
# accrues). The time scales are kept: gamma 0.99 and GAE lambda 0.975 (the same 0.5 s and 0.2 s horizons at twice
# the rate), 512-step rollouts (the same 2.56 s of sim per env), 2M agent steps (the same 10,000 s of sim as 1M at
# 10 ms); else as configs/ppo_residual_fit.yaml (torque weight 5e-5).
# Run: python -m baselines.train --algo ppo --residual vufsw-fit --config baselines/tries/ppo_residual_fit_p5ms.yaml --seed 0 --out runs/tries --name ppo-residual-fit-p5ms-s0
algo: ppo
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 5.0e-5]
residual:
  base_controller: VUFSW-fit
  residual_scale: [20.0, 10.0]
  agent_period: 0.005
  zero_init: true
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
n_envs: 8
n_timesteps: 2.0e+6
eval_freq: 40000
checkpoint_freq: 250000
train_horizon: 5.0
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.975
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
