"""Deprecated path of :mod:`afsmc_gym.robustness.leaderboard` (the leaderboard moved into the robustness app),
kept as a thin re-export for one minor version (CHANGELOG.md): ``afsmc_gym.leaderboard.X`` is the module
``afsmc_gym.robustness.leaderboard.X`` itself, and ``python -m afsmc_gym.leaderboard`` the same command as
``afsmc-gym leaderboard``."""

from afsmc_gym.robustness.leaderboard import *  # noqa: F403
from afsmc_gym.robustness.leaderboard import __all__ as __all__
