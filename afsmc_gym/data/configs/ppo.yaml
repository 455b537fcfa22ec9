# Plain PPO: the policy is the whole controller. Trained with the practitioner's set-up of
# afsmc_gym.wrappers.TrackingTraining (bounded reward, termination when an error leaves +-1.5 rad, 10 s episodes
# from randomised starts and reference phases) on 8 envs at once; scored by the harness on the unmodified paper
# scenario (TwoLinkTracking-v0, 100 s). The agent acts every 10 ms (control_period 0.01, the torque held over 10
# RK4 plant steps of 1 ms, so the indices are integrated on the same 1 ms grid as CSW/FSW/VUFSW); its action in
# [-1, 1] is rescaled to +-30 N*m. The same set-up is the registered id TwoLinkTrackingTrain-v0 (rl-zoo3:
# baselines/hyperparams/ppo.yml). Hyperparameters: rl-zoo3's continuous-control PPO defaults (gae 0.95,
# clip 0.2, 10 epochs, lr 3e-4) with 8 x 512 steps per update; a first try's curves flattened after ~600k steps.
algo: ppo
env_id: TwoLinkTracking-v0
env_kwargs:
  control_period: 0.01
  substeps: 10
  max_torque: 30.0
residual: null
# observation / obs_scale: q1 dq1 q2 dq2 | e1 e2 | de1 de2 | yd1 yd2 | dyd1 dyd2 | ddyd1 ddyd2
obs_scale: [1.0, 2.0, 1.0, 2.0, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
n_envs: 8
training: {error_scale: 0.5, error_band: 1.5, torque_weight: 0.05, start_error: 1.2, start_rate: 1.5}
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
