"""Deprecated: moved to :mod:`afsmc_gym.robustness.leaderboard.protocol`."""

from afsmc_gym._moved import alias

alias(__name__, "afsmc_gym.robustness.leaderboard.protocol")
