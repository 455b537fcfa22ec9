"""Gymnasium wrappers for the tracking envs.

- :class:`TrackingTraining`: the plain agents' training set-up (bounded reward, termination outside an error
  band, randomised starts), registered as ``TwoLinkTrackingTrain-v0`` (:func:`make_training_env`).
- :class:`ScaleObservation`: a fixed element-wise observation scaling, saved with a model.
- :mod:`~afsmc_gym.wrappers.effects`: realistic actuators and sensors at the plant's interface,
  :class:`ActionDelay`, :class:`ObservationDelay`, :class:`TorqueNoise`, :class:`TorqueResponse`,
  :class:`SensorNoise` (:func:`apply_actuator` applies a set), over the batched effects :class:`Delay`,
  :class:`FirstOrderLag`, :class:`GaussianNoise` and :class:`MeasurementNoise` that the leaderboard's and the
  robustness benchmark's batched runs use too (``afsmc_gym.wrappers.actuator``: its old name, a re-export).
"""

from afsmc_gym.wrappers.effects import (
    ActionDelay,
    Delay,
    FirstOrderLag,
    GaussianNoise,
    MeasurementNoise,
    ObservationDelay,
    RandomizedActuator,
    SensorNoise,
    TorqueNoise,
    TorqueResponse,
    apply_actuator,
    effect_period,
    physical_env,
)
from afsmc_gym.wrappers.training import (
    TRAIN_ENV_ID,
    TRAIN_OBS_SCALE,
    ScaleObservation,
    TrackingTraining,
    make_training_env,
)

__all__ = [
    "TRAIN_ENV_ID",
    "TRAIN_OBS_SCALE",
    "ActionDelay",
    "Delay",
    "FirstOrderLag",
    "GaussianNoise",
    "MeasurementNoise",
    "ObservationDelay",
    "RandomizedActuator",
    "ScaleObservation",
    "SensorNoise",
    "TorqueNoise",
    "TorqueResponse",
    "TrackingTraining",
    "apply_actuator",
    "effect_period",
    "make_training_env",
    "physical_env",
]
