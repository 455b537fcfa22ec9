# Residual TD3 on top of the published VUFSW with the remedies of td3_residual_fit_stable.yaml: td3_residual.yaml
# (kept as the residual design study's baseline) with a critic warmed up on the base's data before the actor moves
# (2k steps of the base plus Gaussian noise 0.1, the actor frozen meanwhile: base_warmup, actor_warmup), LayerNorm
# critics, a ten times lower learning rate (1e-4) and half the exploration noise (0.05).
algo: td3
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 2.0e-4]
residual:
  base_controller: VUFSW
  residual_scale: [10.0, 5.0]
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
train_horizon: 20.0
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
