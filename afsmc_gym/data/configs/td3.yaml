# Plain TD3: the policy is the whole controller. Training set-up as in ppo.yaml (TrackingTraining: bounded reward,
# +-1.5 rad error band, 10 s episodes from randomised starts; one env), scored on the unmodified paper scenario.
# Hyperparameters: SB3/rl-zoo3 TD3 defaults (64 x 64 nets as for SAC, policy delay 2, target smoothing 0.2/0.5, Gaussian
# exploration noise 0.1) with lr 1e-3 and gamma 0.98, as for SAC.
# Budget 3e5 steps: at 1e5 the validation returns are still rising; seed 0 at 3e5 (baselines/tries, td3-long-s0)
# picks its best model at 220-230k steps and beats CSW's 20 s IAE on both joints, which it does not at 1e5.
algo: td3
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
residual: null
obs_scale: [1.0, 2.0, 1.0, 2.0, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
n_envs: 1
training: {error_scale: 0.5, error_band: 1.5, torque_weight: 0.05, start_error: 1.2, start_rate: 1.5}
n_timesteps: 3.0e+5
eval_freq: 5000
checkpoint_freq: 25000
train_horizon: 10.0
eval_horizon: 20.0
n_val_episodes: 3
hyperparams:
  learning_rate: 1.0e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 2000
  tau: 0.005
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  action_noise: {sigma: 0.1}
  policy_kwargs: {net_arch: [64, 64]}
