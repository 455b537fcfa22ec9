"""Deprecated: moved to :mod:`afsmc_gym.paper.results`."""

from afsmc_gym._moved import alias

alias(__name__, "afsmc_gym.paper.results")
