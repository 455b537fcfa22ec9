"""Deprecated name of :mod:`afsmc_gym.wrappers.effects` (the one module of the actuator and sensor effects),
kept as a re-export for one minor version."""

from afsmc_gym.wrappers.effects import *  # noqa: F403
from afsmc_gym.wrappers.effects import __all__ as __all__
