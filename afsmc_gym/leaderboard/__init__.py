"""The robustness leaderboard (see :mod:`afsmc_gym.leaderboard.protocol`)."""
