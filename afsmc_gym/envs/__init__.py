"""The tracking environments."""

from afsmc_gym.envs.task import TaskSpec
from afsmc_gym.envs.two_link_tracking import TwoLinkTrackingEnv
from afsmc_gym.envs.two_link_tracking_vector import TwoLinkTrackingVectorEnv

__all__ = ["TaskSpec", "TwoLinkTrackingEnv", "TwoLinkTrackingVectorEnv"]
