"""Deprecated: moved to :mod:`afsmc_gym.robustness.leaderboard.board`."""

from afsmc_gym._moved import alias

alias(__name__, "afsmc_gym.robustness.leaderboard.board")
