# Residual TD3 on top of the published VUFSW with the design of td3_residual_fit_n20.yaml (20-step returns, a
# learning rate of 1e-4, LayerNorm critics warmed up on 2k steps of the base, 5 ms agent period, 5 s training
# episodes), a smaller and more strongly penalised residual for this weaker base: residual scale (10, 5) N*m, action
# penalty 0.2 per joint, energy weight 2.5e-5 as for the residual PPO on this base; 5e4 agent steps. With (20, 10)
# N*m and a penalty of 0.05 two seeds were unstable (evaluations that diverge, errors that grow after 25k steps;
# baselines/tries/README.md), and with this set-up the try's best model came at 25k steps and its joint-1 ITAE grew
# after that, so the budget stops at 5e4.
algo: td3
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 2.5e-5]
residual:
  base_controller: VUFSW
  residual_scale: [10.0, 5.0]
  agent_period: 0.005
  zero_init: true
  actor_init_scale: null
  observation: null
  reward: null
  base_warmup: 2000
  base_warmup_noise: 0.1
  critic_layer_norm: true
  action_penalty: [0.2, 0.2]
actor_warmup: 2000
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
n_timesteps: 5.0e+4
eval_freq: 5000
checkpoint_freq: 25000
train_horizon: 5.0
hyperparams:
  learning_rate: 1.0e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  n_steps: 20
  policy_delay: 2
  target_policy_noise: 0.1
  target_noise_clip: 0.3
  action_noise: {sigma: 0.1}
  policy_kwargs: {net_arch: [64, 64]}
