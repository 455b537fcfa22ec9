"""Deprecated module path (kept for one minor version): :class:`TwoLinkTrackingVectorEnv` lives in
:mod:`afsmc_gym.envs.tracking`, :func:`batch_actions` in :mod:`afsmc_gym.envs.core`."""

from afsmc_gym.envs.core import autoreset_mode as _autoreset_mode
from afsmc_gym.envs.core import batch_actions
from afsmc_gym.envs.tracking import TwoLinkTrackingVectorEnv

__all__ = ["TwoLinkTrackingVectorEnv", "batch_actions"]
__all__ += ["_autoreset_mode"]  # the private name the residual vector env used to import
