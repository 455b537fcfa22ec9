# Robust residual PPO on top of VUFSW-fit: the residual PPO of ppo_residual_fit.yaml (same residual, reward, agent
# period, hyperparameters and zero-initialised output layer) trained on randomised plants and realistic actuators
# and sensors, the ranges of ppo_robust.yaml, for the robustness leaderboard. Every training episode draws
# (afsmc_gym.wrappers.RandomizedActuator, from the env's seeded generator): each plant parameter x U(0.7, 1.3)
# (param_noise), an action delay and an observation delay of 0-20 ms, torque noise std U(0, 5) N*m held 10 ms, a
# torque time constant U(0, 50 ms), measurement noise std U(0, 0.01) rad on q and U(0, 0.1) rad/s on dq. On the
# residual env these act at the inner plant env's interface (afsmc_gym.wrappers.effects): the base controller's
# torque and measurements go through the same actuator and sensors as the residual, and delays count 1 ms plant
# steps. Training seeds are below the leaderboard protocol's evaluation seeds. Scored, like every agent, on the
# paper's scenario and by the leaderboard, never with this section.
algo: ppo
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
obs_scale: [0.1, 0.1, 1.0, 1.0, 1.0, 1.0, 10.0, 5.0, 1.0, 1.0, 1.0, 1.0]
actuator:
  param_noise: 0.3
  action_delay: [0.0, 0.02]
  observation_delay: [0.0, 0.02]
  torque_noise: [0.0, 5.0]
  torque_noise_interval: 0.01
  torque_tau: [0.0, 0.05]
  q_noise: [0.0, 0.01]
  dq_noise: [0.0, 0.1]
n_envs: 8
n_timesteps: 3.0e+5
eval_freq: 20000
checkpoint_freq: 250000
train_horizon: 5.0
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.975
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
