"""afsmc-gym: the two-link tracking benchmark of the DAFSMC paper as a Gymnasium environment.

Importing the package registers ``TwoLinkTracking-v0`` (single env and native vector env) and
``TwoLinkTrackingResidual-v0`` (VUFSW as the inner loop, an agent's correction added to its torque) and
``TwoLinkTrackingTrain-v0`` (the plain agents' training set-up, :mod:`afsmc_gym.wrappers`).
"""

from gymnasium.envs.registration import register, registry

from afsmc_gym._version import __version__
from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs import TwoLinkTrackingEnv, TwoLinkTrackingVectorEnv

__all__ = [
    "PlantParams",
    "TwoLinkTrackingEnv",
    "TwoLinkTrackingResidualEnv",
    "TwoLinkTrackingVectorEnv",
    "__version__",
]

if "TwoLinkTracking-v0" not in registry:
    # No max_episode_steps: the env truncates itself at `horizon` seconds, which stays right when the control
    # period changes.
    register(
        id="TwoLinkTracking-v0",
        entry_point="afsmc_gym.envs.tracking:TwoLinkTrackingEnv",
        vector_entry_point="afsmc_gym.envs.tracking:TwoLinkTrackingVectorEnv",
    )

# Residual RL on top of VUFSW: TwoLinkTrackingResidual-v0 (imports the controllers, so it comes last).
from afsmc_gym.envs.residual import TwoLinkTrackingResidualEnv, register_residual

register_residual()

if "TwoLinkTrackingTrain-v0" not in registry:
    # The plain agents' training set-up (bounded reward, error band, randomised starts): afsmc_gym.wrappers.
    # Training only; agents are scored on TwoLinkTracking-v0 by the harness.
    register(id="TwoLinkTrackingTrain-v0", entry_point="afsmc_gym.wrappers.training:make_training_env")
