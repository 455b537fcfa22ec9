# Residual TD3 on top of the published VUFSW with the design of configs/td3_residual_fit_n20.yaml unchanged (residual
# scale (20, 10) N*m, action penalty 0.05, 1e5 steps); the base differs, and the energy weight is 2.5e-5 as in
# ppo_residual_w2e5.yaml, the residual PPO on this base. Two seeds were unstable on this base (evaluations that
# diverge, errors that grow after 25k steps; results/td3-residual-n20-s{0,1}), so configs/td3_residual_n20.yaml
# halves the scale and quadruples the penalty.
# Command: python -m baselines.train --algo td3 --residual vufsw --config baselines/tries/td3_residual_n20_scale20.yaml --seed 0
algo: td3
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 2.5e-5]
residual:
  base_controller: VUFSW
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
