"""Deprecated: moved to :mod:`afsmc_gym.envs.tracking`."""

from afsmc_gym._moved import alias

alias(__name__, "afsmc_gym.envs.tracking")
