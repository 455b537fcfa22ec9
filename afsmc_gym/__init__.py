"""afsmc-gym: the two-link tracking benchmark of the DAFSMC paper as a Gymnasium environment."""

from afsmc_gym.dynamics import PlantParams

__version__ = "0.1.0"
__all__ = ["PlantParams", "__version__"]
