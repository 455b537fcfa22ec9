# Practitioner's try for residual SAC on VUFSW-fit (issue 23): configs/sac_residual_fit.yaml with the set-up that made the
# residual PPO work: a 5 ms agent period (gamma 0.99 for the same 1 s time scale), energy weight 5e-5, and a 1e5-step
# budget (eval every 5k steps).
# Run: python -m baselines.train --algo sac --residual vufsw-fit --config baselines/tries/sac_residual_fit_p5ms.yaml --seed 0 --out runs --name sac-fit-p5ms-s0
algo: sac
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 5.0e-5]
residual:
  base_controller: VUFSW-fit
  residual_scale: [20.0, 10.0]
  agent_period: 0.005
  zero_init: true
  actor_init_scale: null
  observation: null
  reward: null
  base_warmup: 0
  base_warmup_noise: 0.1
  critic_layer_norm: false
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
n_timesteps: 1.0e+5
eval_freq: 5000
checkpoint_freq: 25000
train_horizon: 5.0
hyperparams:
  learning_rate: 1.0e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.01
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: {net_arch: [64, 64]}
