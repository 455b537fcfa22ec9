# SAC on TwoLinkTracking-v0 (plain agent: the policy is the whole controller).
# The agent acts every 10 ms (control_period 0.01, the torque held over 10 RK4 plant steps of 1 ms, so the
# indices are integrated on the same 1 ms grid as CSW/FSW/VUFSW); its action in [-1, 1] is rescaled to
# +-max_torque (30 N*m: VUFSW peaks at 17 N*m) by gymnasium's RescaleAction.
algo: sac
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
  reward_weights: [1.0, 1.0e-4]
residual: null
# observation / obs_scale: q1 dq1 q2 dq2 | e1 e2 | de1 de2 | yd1 yd2 | dyd1 dyd2 | ddyd1 ddyd2
obs_scale: [1.0, 2.0, 1.0, 2.0, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
n_timesteps: 2.0e+4
eval_freq: 1000
checkpoint_freq: 5000
train_horizon: 20.0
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
