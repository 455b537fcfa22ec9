# Residual SAC on top of VUFSW-fit with the design of td3_residual_fit_n20.yaml: 20-step returns, a learning rate of
# 1e-4, LayerNorm critics warmed up on 2,000 steps of the base with the actor frozen, a 5 ms agent period, an action
# penalty of 0.05 per joint, energy weight 5e-5; SAC keeps its entropy tuning (SB3's default target) and tau 0.005 as
# TD3's. 1e5 agent steps: both seeds of the try (baselines/tries/sac_residual_fit_n20.yaml, 5e4 steps) were best at
# its last evaluation. The benchmark's residual SAC on VUFSW-fit (baselines/benchmark_jobs.txt) in place of
# sac_residual_fit.yaml (one-step returns, lr 1e-3, 10 ms, 4e4 steps), whose three seeds raised VUFSW-fit's 20 s ITAE
# by 22 % / 38 %; that file stays the default of `--algo sac --residual vufsw-fit` and the design study's baseline.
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
  ent_coef: auto
  policy_kwargs: {net_arch: [64, 64]}
