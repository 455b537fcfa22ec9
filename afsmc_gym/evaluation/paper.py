"""Deprecated: moved to :mod:`afsmc_gym.sim.paper_tables`."""

from afsmc_gym._moved import alias

alias(__name__, "afsmc_gym.sim.paper_tables")
