"""The package's type aliases and protocols, defined once: the array aliases every module annotates with, and the
predict protocol that the controllers and the agents implement.

This module imports nothing from the rest of the package (any module may import it without a cycle).

- Array aliases: :data:`FloatArray` (float64, the plant, the controllers, the indices), :data:`Float32Array` (the
  agents' observations), :data:`IntArray` (int64: the kernels' step counts and statuses), :data:`IndexArray`
  (``intp``: numpy's own index type), :data:`BoolArray`, and :data:`ArrayTuple` (a kernel record as a plain
  tuple).
- :class:`PolicyPredictor`: SB3's ``predict`` protocol (``stable_baselines3.common.type_aliases``);
  :class:`TrainedAgent`, a predictor that also rebuilds its own env, and :class:`AgentLoader`, what turns a path
  into one (registered in the entry-point group ``afsmc_gym.agent_loaders``, see :mod:`afsmc_gym.agents`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import gymnasium as gym

__all__ = [
    "AgentLoader",
    "ArrayTuple",
    "BoolArray",
    "Float32Array",
    "FloatArray",
    "IndexArray",
    "IntArray",
    "PolicyPredictor",
    "TrainedAgent",
]

#: A float64 array: the plant state, the observations, the controllers' state, the indices.
FloatArray = NDArray[np.float64]
#: A float32 array: what the agent-facing envs observe (``afsmc_gym.wrappers.training.AGENT_OBS_DTYPE``).
Float32Array = NDArray[np.float32]
#: An int64 array: the kernels' plant step counts, statuses and marks.
IntArray = NDArray[np.int64]
#: An array of numpy's index type (``intp``): what ``np.searchsorted`` and ``np.nonzero`` return.
IndexArray = NDArray[np.intp]
#: A boolean array: masks (active envs, diverged envs, terminations).
BoolArray = NDArray[np.bool_]
#: A kernel record's arrays as a plain tuple, ``tuple(record)``: what the compiled entry points take
#: (:mod:`afsmc_gym.kernels`).
ArrayTuple = tuple[NDArray[Any], ...]


class PolicyPredictor(Protocol):
    """SB3's ``PolicyPredictor`` protocol (``stable_baselines3.common.type_aliases``)."""

    def predict(
        self,
        observation: Any,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]: ...


class TrainedAgent(PolicyPredictor, Protocol):
    """What the harness, the robustness runner and the leaderboard need of a trained agent: SB3's ``predict``
    on the observation of its own env, that env (wrappers included) truncated at ``horizon`` seconds, and the
    ``name`` it is reported under (e.g. ``"SAC-residual-s0"``)."""

    name: str

    def make_env(self, horizon: float) -> gym.Env[Any, Any]: ...


class AgentLoader(Protocol):
    """A callable that loads the trained agent stored at ``path`` (a run folder or a model file), e.g.
    ``baselines.agents.load_agent``; a missing path raises ``FileNotFoundError``, an unreadable one
    ``ValueError``."""

    def __call__(self, path: str, /) -> TrainedAgent: ...
