"""The agents' envs: the registered env plus the wrappers a config names, built the same way everywhere.

Plain agents act on ``TwoLinkTracking-v0`` at a 10 ms control period (``control_period=0.01, substeps=10``: the
plant still steps by RK4 at 1 ms and the indices stay on the 1 ms grid), their action rescaled from [-1, 1] to
the torque bound with :class:`gymnasium.wrappers.RescaleAction`. Residual agents act on
``TwoLinkTrackingResidual-v0``, whose action space is already [-1, 1]. Both see ``observation / obs_scale``
(:class:`ScaleObservation`, a fixed element-wise scaling saved in the config, so a trained agent is rebuilt
exactly; running statistics such as ``VecNormalize`` would have to be saved and frozen separately).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import RescaleAction

import afsmc_gym  # noqa: F401  (registers TwoLinkTracking-v0)
from afsmc_gym.envs.residual import register_residual
from afsmc_gym.wrappers import RandomizedActuator, ScaleObservation, TrackingTraining
from baselines.config import TrainConfig

__all__ = ["ScaleObservation", "make_agent_env"]

register_residual()


def make_agent_env(config: TrainConfig, horizon: float | None = None, *, training: bool = False) -> gym.Env[Any, Any]:
    """The env ``config`` describes, wrappers included, on the paper's scenario with the given horizon (s).

    ``horizon=None`` takes the config's ``train_horizon``. ``training=True`` adds the config's training set-up
    (:class:`afsmc_gym.wrappers.TrackingTraining`, between the action rescaling and the observation scaling) when
    it has one: the env the agent is trained on. Scoring always uses ``training=False``: the paper's scenario.
    """
    kwargs: dict[str, Any] = dict(config.env_kwargs)
    if config.residual is not None:
        kwargs.update(config.residual.env_kwargs())
    kwargs["horizon"] = float(config.train_horizon if horizon is None else horizon)
    actuator = dict(config.actuator or {}) if training else {}
    if "param_noise" in actuator:
        kwargs["param_noise"] = float(actuator.pop("param_noise"))
    env: gym.Env[Any, Any] = gym.make(config.env_id, **kwargs)
    if config.residual is None:
        env = RescaleAction(env, np.float32(-1.0), np.float32(1.0))  # type: ignore[arg-type]
    if training and config.training is not None:
        env = TrackingTraining(env, **config.training)
    if actuator:  # the config's actuator section (training only): at the plant's interface, under the scalings
        env = RandomizedActuator(env, **actuator)
    if config.obs_scale is not None:
        env = ScaleObservation(env, config.obs_scale)
    return env
