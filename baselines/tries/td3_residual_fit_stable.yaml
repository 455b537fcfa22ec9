# Practitioner's try for residual TD3 on VUFSW-fit (issue 23): configs/td3_residual_fit.yaml with the remedies for a
# residual actor that drifts away from its base: a critic warmed up on the base's data before the actor moves (2k
# steps of the base plus Gaussian noise 0.1, the actor frozen meanwhile: base_warmup, actor_warmup), LayerNorm
# critics, a ten times lower learning rate (1e-4) and half the exploration noise (0.05).
# Run: python -m baselines.train --algo td3 --residual vufsw-fit --config baselines/tries/td3_residual_fit_stable.yaml --seed 0 --out runs --name td3-residual-fit-stable-s0
# Measured (seed 0, stopped at 8k steps, results/td3-residual-fit-stable-s0/): finite throughout, but the periodic
# 20 s return fell from the base's -101.1 to -107.2 at 3k steps and -154.9 at 8k (rod2 IAE 0.68 against 0.28);
# no evaluation after learning began beat the base, so the best model is the zero residual (degenerate).
algo: td3
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 1.0e-4]
residual:
  base_controller: VUFSW-fit
  residual_scale: [20.0, 10.0]
  agent_period: 0.01
  zero_init: true
  actor_init_scale: null
  observation: null
  reward: null
  base_warmup: 2000
  base_warmup_noise: 0.1
  critic_layer_norm: true
actor_warmup: 2000
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
n_timesteps: 2.0e+4
eval_freq: 1000
checkpoint_freq: 5000
train_horizon: 5.0
hyperparams:
  learning_rate: 1.0e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.1
  target_noise_clip: 0.3
  action_noise: {sigma: 0.05}
  policy_kwargs: {net_arch: [64, 64]}
