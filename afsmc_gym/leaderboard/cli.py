"""Deprecated: moved to :mod:`afsmc_gym.cli.leaderboard`."""

from afsmc_gym._moved import alias

alias(__name__, "afsmc_gym.cli.leaderboard")
