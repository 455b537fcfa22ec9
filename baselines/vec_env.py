"""A Gymnasium ``VectorEnv`` as a Stable-Baselines3 ``VecEnv`` (SB3 has no adapter of its own: DLR-RM/
stable-baselines3#1745), so that SB3 trains on a native vector env such as the batched residual env.

:class:`VectorEnvAdapter` takes a vector env in ``SAME_STEP`` autoreset mode and gives what ``DummyVecEnv`` over
the same single envs gives: observations (optionally ``observation / obs_scale`` as float32, what
:class:`~afsmc_gym.wrappers.ScaleObservation` computes), float32 rewards, ``dones = terminated | truncated``, one
info dict per env with ``"TimeLimit.truncated"`` and, where an env ended, ``"terminal_observation"`` (the last
observation, scaled), the env being reset in the same step. Seeds and reset options follow SB3's ``VecEnv.seed``
and ``set_options``: an int seed gives env ``i`` the seed ``seed + i``, used at the next reset only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

__all__ = ["VectorEnvAdapter"]


class VectorEnvAdapter(VecEnv):
    """SB3 ``VecEnv`` over a Gymnasium ``VectorEnv`` with ``metadata["autoreset_mode"]`` ``SAME_STEP`` and a
    ``Box`` observation space. ``obs_scale``: divide observations element-wise (float32 out), or None.

    ``get_attr``, ``set_attr`` and ``env_method`` act on the vector env itself (one object for every index):
    ``get_attr`` returns its attribute once per index, ``env_method`` calls the method once and returns the result
    once per index. ``env_is_wrapped`` is False: the sub-envs are not Gymnasium envs with wrappers.
    """

    def __init__(self, venv: VectorEnv[Any, Any, Any], obs_scale: Sequence[float] | None = None) -> None:
        mode = venv.metadata.get("autoreset_mode")
        if mode is not AutoresetMode.SAME_STEP:
            raise ValueError(
                f"VectorEnvAdapter needs a vector env in AutoresetMode.SAME_STEP (SB3 resets an env in the step that "
                f"ends it), got autoreset_mode {mode!r}"
            )
        space = venv.single_observation_space
        if not isinstance(space, spaces.Box):
            raise TypeError(f"VectorEnvAdapter supports Box observation spaces, got {space!r}")
        self.scale: NDArray[np.float64] | None = None
        if obs_scale is not None:
            arr = np.asarray(obs_scale, dtype=np.float64)
            if arr.shape != space.shape:
                raise ValueError(
                    f"obs_scale must have one value per observation entry, shape {space.shape}, got {arr.shape}"
                )
            if not np.all(np.isfinite(arr) & (arr > 0)):
                raise ValueError(f"obs_scale must be finite and > 0, got {arr.tolist()}")
            self.scale = arr
            space = spaces.Box(-np.inf, np.inf, shape=space.shape, dtype=np.float32)
        self.venv = venv
        super().__init__(venv.num_envs, space, venv.single_action_space)
        self.render_mode = None
        self._actions: np.ndarray | None = None

    def _obs(self, obs: np.ndarray) -> np.ndarray:
        if self.scale is None:
            return np.array(obs)
        return (np.asarray(obs, dtype=np.float64) / self.scale).astype(np.float32)

    def reset(self) -> VecEnvObs:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        if any(o != self._options[0] for o in self._options):
            raise ValueError("VectorEnvAdapter takes one set of reset options for every env (set_options(dict))")
        obs, info = self.venv.reset(seed=seeds, options=options)  # type: ignore[arg-type]  # one seed per env
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return self._obs(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_async(actions) must come before step_wait()")
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = np.asarray(terminated | truncated, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        final = info.get("final_info", {})
        for i in range(self.num_envs):
            src = final if dones[i] else info
            for key, value in src.items():
                if not key.startswith("_") and key not in ("final_obs", "final_info"):
                    infos[i][key] = value[i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            if dones[i]:
                infos[i]["terminal_observation"] = self._obs(info["final_obs"][i])
        return self._obs(obs), np.asarray(rewards, dtype=np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def _count(self, indices: VecEnvIndices) -> int:
        return len(list(self._get_indices(indices)))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.venv, attr_name)] * self._count(indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result] * self._count(indices)

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False] * self._count(indices)
