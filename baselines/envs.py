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
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers import RescaleAction
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

import afsmc_gym  # noqa: F401  (registers TwoLinkTracking-v0)
from afsmc_gym.envs.residual import register_residual
from afsmc_gym.wrappers import RandomizedActuator, ScaleObservation, TrackingTraining

from .config import TrainConfig
from .vec_env import VectorEnvAdapter

__all__ = [
    "ScaleObservation",
    "env_kwargs_of",
    "make_agent_env",
    "make_training_vec_env",
    "native_vector_applies",
    "training_env_id",
]

#: The registered id of the plain agents' training set-up (``TwoLinkTracking-v0`` + ``TrackingTraining``).
TRAINING_ENV_ID = "TwoLinkTrackingTrain-v0"

register_residual()


def env_kwargs_of(config: TrainConfig) -> dict[str, Any]:
    """The keyword arguments of ``config``'s env id, residual settings included, horizon excluded."""
    kwargs: dict[str, Any] = dict(config.env_kwargs)
    if config.residual is not None:
        kwargs.update(config.residual.env_kwargs())
    return kwargs


def _env_kwargs(config: TrainConfig, horizon: float | None, *, training: bool = False) -> dict[str, Any]:
    kwargs = env_kwargs_of(config)
    if training:
        kwargs.update(config.train_env_kwargs)  # training envs only: never the evaluation's or the scorer's
    kwargs["horizon"] = float(config.train_horizon if horizon is None else horizon)
    return kwargs


def training_env_id(config: TrainConfig) -> str:
    """The env an agent of ``config`` trains on: ``TwoLinkTrackingResidual-v0`` for a residual agent,
    ``TwoLinkTrackingTrain-v0`` (the paper's env under :class:`afsmc_gym.wrappers.TrackingTraining`) for a plain
    agent with a ``training`` section, else ``config.env_id`` itself; ``+actuator`` when an ``actuator`` section
    randomises the training envs. Scoring is always on ``config.env_id`` (the paper's scenario)."""
    env_id = config.env_id
    if config.residual is None and config.training is not None:
        env_id = TRAINING_ENV_ID
    return env_id + ("+actuator" if config.actuator else "")


def native_vector_applies(config: TrainConfig) -> bool:
    """Whether ``config``'s training envs run as the native vector env (:func:`make_training_vec_env`): a residual
    agent on several envs whose training env is the bare residual env plus the observation scaling (no
    ``training`` set-up, no ``actuator`` section)."""
    return config.residual is not None and config.n_envs > 1 and config.training is None and not config.actuator


def make_training_vec_env(config: TrainConfig, seed: int) -> VecEnv:
    """The SB3 ``VecEnv`` of ``config.n_envs`` training envs, seeded ``seed + i``.

    Where :func:`native_vector_applies`, the batched residual env
    (:class:`afsmc_gym.envs.residual_vector.TwoLinkTrackingResidualVectorEnv`, one compiled call per agent step
    for every env) through :class:`baselines.vec_env.VectorEnvAdapter` and ``VecMonitor``: the same observations,
    rewards, dones and terminal observations as ``make_vec_env`` over :func:`make_agent_env`, bit for bit
    (``tests/envs/test_residual_vector.py``), so the same training. Otherwise ``make_vec_env`` over
    :func:`make_agent_env` (``DummyVecEnv``, ``Monitor``).
    """
    if not native_vector_applies(config):
        return make_vec_env(
            lambda: make_agent_env(config, config.train_horizon, training=True), n_envs=config.n_envs, seed=seed
        )
    venv = gym.make_vec(
        config.env_id,
        num_envs=config.n_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
        **_env_kwargs(config, config.train_horizon, training=True),
    )
    from .residual import wrap_training_vec_env

    env = VecMonitor(wrap_training_vec_env(VectorEnvAdapter(venv, config.obs_scale), config))
    env.seed(seed)
    return env


def make_agent_env(config: TrainConfig, horizon: float | None = None, *, training: bool = False) -> gym.Env[Any, Any]:
    """The env ``config`` describes, wrappers included, on the paper's scenario with the given horizon (s).

    ``horizon=None`` takes the config's ``train_horizon``. ``training=True`` adds the config's training set-up
    (:class:`afsmc_gym.wrappers.TrackingTraining`, between the action rescaling and the observation scaling) when
    it has one: the env the agent is trained on. Scoring always uses ``training=False``: the paper's scenario.
    """
    kwargs = _env_kwargs(config, horizon, training=training)
    actuator = dict(config.actuator or {}) if training else {}
    if "param_noise" in actuator:
        kwargs["param_noise"] = float(actuator.pop("param_noise"))
    from .residual import wrap_agent_env

    env: gym.Env[Any, Any] = gym.make(config.env_id, **kwargs)
    env = wrap_agent_env(env, config, training=training, stage="plant")  # the residual's training reward
    if config.residual is None:
        env = RescaleAction(env, np.float32(-1.0), np.float32(1.0))  # type: ignore[arg-type]
    if training and config.training is not None:
        env = TrackingTraining(env, **config.training)
    if actuator:  # the config's actuator section (training only): at the plant's interface, under the scalings
        env = RandomizedActuator(env, **actuator)
    if config.obs_scale is not None:
        env = ScaleObservation(env, config.obs_scale)
    return wrap_agent_env(env, config, training=training, stage="agent")  # the residual's observation selection
