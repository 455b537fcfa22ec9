"""Deprecated module path (kept for one minor version): :class:`TwoLinkTrackingEnv` lives in
:mod:`afsmc_gym.envs.tracking`."""

from afsmc_gym.envs.tracking import TwoLinkTrackingEnv

__all__ = ["TwoLinkTrackingEnv"]
