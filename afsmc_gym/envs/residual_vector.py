"""Deprecated module path (kept for one minor version): :class:`TwoLinkTrackingResidualVectorEnv` lives in
:mod:`afsmc_gym.envs.residual`."""

from afsmc_gym.envs.residual import TwoLinkTrackingResidualVectorEnv

__all__ = ["TwoLinkTrackingResidualVectorEnv"]
