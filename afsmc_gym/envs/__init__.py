"""The tracking environments: one batch plant core (:mod:`~afsmc_gym.envs.core`), its single and vector adapters
(:mod:`~afsmc_gym.envs.tracking`) and the residual envs composed on it (:mod:`~afsmc_gym.envs.residual`)."""

from afsmc_gym.envs.core import PlantCore, PortEffect
from afsmc_gym.envs.task import TaskSpec
from afsmc_gym.envs.tracking import TwoLinkTrackingEnv, TwoLinkTrackingVectorEnv

__all__ = ["PlantCore", "PortEffect", "TaskSpec", "TwoLinkTrackingEnv", "TwoLinkTrackingVectorEnv"]
