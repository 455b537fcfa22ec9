# Residual TD3 on top of VUFSW-fit with the remedies for a deterministic residual actor on a 5 ms grid
# (baselines/tries/README.md, "Residual TD3 and SAC at a practitioner's budget"): 20-step returns (SB3's n_steps: 20,
# 100 ms of look-ahead, half the closed loop's time constant), a penalty of 0.05 per joint on the residual action
# (-0.05 a_i^2 per agent step, a in [-1, 1]), a learning rate of 1e-4, LayerNorm critics warmed up on 2k steps of
# the base plus Gaussian noise 0.1 while the actor stays at zero, and the residual PPO's set-up: 5 ms agent period
# (gamma 0.99), residual scale (20, 10) N*m, energy weight 5e-5, 5 s training episodes; 1e5 agent steps.
# td3_residual_fit.yaml (10 ms, one-step returns, no penalty) is the set-up whose trainings kept only the zero
# residual.
algo: td3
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
  base_warmup: 2000
  base_warmup_noise: 0.1
  critic_layer_norm: true
  action_penalty: [0.05, 0.05]
actor_warmup: 2000
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
n_timesteps: 1.0e+5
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
