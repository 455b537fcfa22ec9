"""Deprecated: moved to :mod:`afsmc_gym.robustness.leaderboard.entries`."""

from afsmc_gym._moved import alias

alias(__name__, "afsmc_gym.robustness.leaderboard.entries")
