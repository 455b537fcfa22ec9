"""Gymnasium wrappers for the tracking envs.

- :class:`TrackingTraining`: the plain agents' training set-up (bounded reward, termination outside an error
  band, randomised starts), registered as ``TwoLinkTrackingTrain-v0`` (:func:`make_training_env`).
- :class:`ScaleObservation`: a fixed element-wise observation scaling, saved with a model.
"""

from afsmc_gym.wrappers.training import (
    TRAIN_ENV_ID,
    TRAIN_OBS_SCALE,
    ScaleObservation,
    TrackingTraining,
    make_training_env,
)

__all__ = ["TRAIN_ENV_ID", "TRAIN_OBS_SCALE", "ScaleObservation", "TrackingTraining", "make_training_env"]
