"""Deprecated: moved to :mod:`afsmc_gym.sim.rollout`."""

from afsmc_gym._moved import alias

alias(__name__, "afsmc_gym.sim.rollout")
