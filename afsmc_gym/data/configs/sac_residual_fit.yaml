# Residual SAC on top of VUFSW-fit (the fitted preset): u = u_VUFSW-fit + residual_scale * a, a in [-1, 1] held for
# agent_period (10 ms). Differs from sac_residual.yaml (the published base) where the base differs: VUFSW-fit already
# tracks near the paper, and 82 % of its 20 s IAE on joint 1 accrues in the first 0.5 s (the transient from the 1 rad
# initial error, at up to 61 N*m), so a residual that is to cut the IAE must act on the transient: a larger residual
# (20, 10) N*m, 5 s training episodes from the paper's start (four times as many transients per step as 20 s ones),
# and a lighter torque cost (1e-4, as the plain env's default; with 2e-4 the ISV term outweighed the IAE term in the
# return, and a first run with the sac_residual.yaml set-up lowered ISV by 6 % and left IAE where it was).
# The untrained residual is VUFSW-fit exactly (zero-initialised last actor layer).
algo: sac
env_id: TwoLinkTrackingResidual-v0
env_kwargs:
  reward_weights: [1.0, 1.0e-4]
residual:
  base_controller: VUFSW-fit
  residual_scale: [20.0, 10.0]
  agent_period: 0.01
  zero_init: true
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
n_timesteps: 4.0e+4
eval_freq: 1000
checkpoint_freq: 5000
train_horizon: 5.0
hyperparams:
  learning_rate: 1.0e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  tau: 0.01
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: {net_arch: [64, 64]}
