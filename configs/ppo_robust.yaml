# Robust PPO: the plain PPO of configs/ppo.yaml (same set-up, hyperparameters and budget) trained on randomised
# plants and realistic actuators and sensors, for the robustness leaderboard (docs/protocol.md, version 1.0,
# fixed before this config was written). Every training episode draws (afsmc_gym.wrappers.RandomizedActuator,
# from the env's seeded generator): each plant parameter x U(0.7, 1.3) (param_noise), an action delay and an
# observation delay of 0-20 ms (whole 10 ms agent periods), torque noise std U(0, 5) N*m held 10 ms, a torque
# time constant U(0, 50 ms), measurement noise std U(0, 0.01) rad on q and U(0, 0.1) rad/s on dq. Training
# seeds are below the protocol's evaluation seeds (1000000 and up). Scored, like every agent, on the paper's
# scenario and by the leaderboard, never with this section.
algo: ppo
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
residual: null
obs_scale: [1.0, 2.0, 1.0, 2.0, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
n_envs: 8
training: {error_scale: 0.5, error_band: 1.5, torque_weight: 0.05, start_error: 1.2, start_rate: 1.5}
actuator:
  param_noise: 0.3
  action_delay: [0.0, 0.02]
  observation_delay: [0.0, 0.02]
  torque_noise: [0.0, 5.0]
  torque_noise_interval: 0.01
  torque_tau: [0.0, 0.05]
  q_noise: [0.0, 0.01]
  dq_noise: [0.0, 0.1]
n_timesteps: 1.0e+6
eval_freq: 20000
checkpoint_freq: 200000
train_horizon: 10.0
eval_horizon: 20.0
n_val_episodes: 3
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
