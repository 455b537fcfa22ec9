# rl-zoo3 hyperparameters (its hyperparams/*.yml format) of the plain PPO benchmark agent: the same set-up as
# configs/ppo.yaml. TwoLinkTrackingTrain-v0 is the registered training env (afsmc_gym.wrappers.make_training_env:
# 10 ms agent period, +-30 N*m as actions in [-1, 1], TrackingTraining's bounded reward, +-1.5 rad error band and
# randomised 10 s starts, the fixed observation scaling), so nothing else is needed:
#   python -m rl_zoo3.train --algo ppo --env TwoLinkTrackingTrain-v0 --gym-packages afsmc_gym \
#       -conf baselines/hyperparams/ppo.yml --seed 0 --log-folder logs/zoo
#   python -m rl_zoo3.enjoy --algo ppo --env TwoLinkTrackingTrain-v0 --gym-packages afsmc_gym \
#       -f logs/zoo --no-render -n 2000
# (tests/test_zoo.py holds these values equal to configs/ppo.yaml's.)
TwoLinkTrackingTrain-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
