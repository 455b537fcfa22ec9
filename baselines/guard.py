"""The training guard: a diverged training (non-finite losses, parameters, actions, buffers or evaluation indices)
stops with :class:`NonFiniteTrainingError` instead of saving, collecting and publishing a broken model.

Three pieces, hooked up by :mod:`baselines.train`:

- :class:`FiniteGuard`, an SB3 callback: every ``check_freq`` agent steps (and at every rollout's end, after every
  gradient phase and at the end of training) it checks the policy's parameters (actor, critics and their target
  copies), the filled part of the replay buffer (SAC, TD3) or the whole rollout buffer (PPO: observations, actions,
  rewards, values, log-probabilities, advantages, returns) and the losses the algorithm logged (``train/*``);
- :class:`FiniteActionsVecEnv`, a ``VecEnvWrapper`` around the training envs: a non-finite action is refused
  before it reaches the plant, and a non-finite observation or reward as it leaves it;
- :func:`check_model`, used by the periodic evaluation before it scores and saves a model (whose indices
  :func:`baselines.scoring.rollout_indices` refuses when non-finite at a horizon the episode reached).

What fails is named: the step, the quantity (e.g. ``parameter actor.mu.weight``, ``loss train/critic_loss``,
``replay buffer rewards``) and how many of its values are NaN or infinite.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import ReplayBuffer, RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

__all__ = [
    "FiniteActionsVecEnv",
    "FiniteGuard",
    "NonFiniteTrainingError",
    "check_array",
    "check_buffer",
    "check_losses",
    "check_model",
]

#: Default interval of the guard's parameter and replay-buffer checks, in agent steps.
GUARD_FREQ = 1_000


class NonFiniteTrainingError(RuntimeError):
    """A training produced a NaN or infinite value (loss, parameter, action, buffer entry or evaluation index)."""


def _where(step: int | None) -> str:
    return f" at step {step}" if step is not None else ""


def check_array(what: str, values: Any, step: int | None = None) -> None:
    """Raise :class:`NonFiniteTrainingError` naming ``what`` if ``values`` (an array or a tensor) holds a NaN or
    an infinity."""
    if isinstance(values, torch.Tensor):
        bad = ~torch.isfinite(values.detach())
        n_bad, n = int(bad.sum().item()), values.numel()
        n_nan = int(torch.isnan(values.detach()).sum().item()) if n_bad else 0
    else:
        arr = np.asarray(values)
        if not np.issubdtype(arr.dtype, np.floating):
            return
        bad_np = ~np.isfinite(arr)
        n_bad, n = int(bad_np.sum()), arr.size
        n_nan = int(np.isnan(arr).sum()) if n_bad else 0
    if n_bad:
        raise NonFiniteTrainingError(
            f"non-finite {what}{_where(step)}: {n_nan} NaN and {n_bad - n_nan} infinite of {n} values; "
            "the training diverged"
        )


def check_model(model: BaseAlgorithm, step: int | None = None) -> None:
    """Every parameter of ``model.policy`` (actor, critics, target networks, log-std) must be finite."""
    policy: Any = model.policy
    for name, param in policy.named_parameters():
        check_array(f"parameter {name}", param, step)
    ent = getattr(model, "log_ent_coef", None)  # SAC's entropy coefficient lives outside the policy
    if isinstance(ent, torch.Tensor):
        check_array("parameter log_ent_coef", ent, step)


def check_losses(values: Mapping[str, Any], step: int | None = None) -> None:
    """Every number the algorithm logged under ``train/`` (losses, entropy coefficient, std, ...) must be
    finite."""
    for key, value in values.items():
        if not key.startswith("train/"):
            continue
        try:
            v = float(value)
        except (TypeError, ValueError):
            continue
        if not math.isfinite(v):
            kind = "loss" if "loss" in key else "training statistic"
            raise NonFiniteTrainingError(f"non-finite {kind} {key} = {v}{_where(step)}; the training diverged")


_REPLAY_FIELDS = ("observations", "next_observations", "actions", "rewards")
_ROLLOUT_FIELDS = ("observations", "actions", "rewards", "values", "log_probs", "advantages", "returns")


def check_buffer(buffer: Any, step: int | None = None) -> None:
    """The filled part of a replay buffer, or a whole rollout buffer, must be finite (dict observations: each
    key)."""
    if isinstance(buffer, ReplayBuffer):
        n = buffer.buffer_size if buffer.full else buffer.pos
        kind, names = "replay buffer", _REPLAY_FIELDS
    elif isinstance(buffer, RolloutBuffer):
        n = buffer.buffer_size if buffer.full else buffer.pos
        kind, names = "rollout buffer", _ROLLOUT_FIELDS
    else:
        return
    for name in names:
        arr = getattr(buffer, name, None)
        if arr is None:
            continue
        if isinstance(arr, Mapping):
            for key, sub in arr.items():
                check_array(f"{kind} {name}[{key}]", sub[:n], step)
        else:
            check_array(f"{kind} {name}", arr[:n], step)


class FiniteActionsVecEnv(VecEnvWrapper):
    """Refuses a non-finite action before the training envs step, and a non-finite observation or reward after."""

    def __init__(self, venv: VecEnv) -> None:
        super().__init__(venv)
        self.steps = 0

    def step_async(self, actions: np.ndarray) -> None:
        """Check ``actions`` and pass them on."""
        check_array("action", actions, self.steps)
        self.venv.step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step, then check the observations and rewards."""
        obs, rewards, dones, infos = self.venv.step_wait()
        self.steps += self.num_envs
        check_array("observation", obs, self.steps)
        check_array("reward", rewards, self.steps)
        return obs, rewards, dones, infos

    def reset(self) -> Any:
        """Reset, then check the observations."""
        obs = self.venv.reset()
        check_array("observation", obs, self.steps)
        return obs


class FiniteGuard(BaseCallback):
    """Stops a training whose parameters, buffers or losses are no longer finite (see the module docstring).

    ``check_freq``: interval in agent steps of the parameter and replay-buffer checks; the logged losses are
    checked after every gradient phase and a PPO rollout buffer at every rollout's end, whatever ``check_freq``.
    """

    def __init__(self, check_freq: int = GUARD_FREQ) -> None:
        super().__init__(verbose=0)
        if isinstance(check_freq, bool) or not isinstance(check_freq, int) or check_freq < 1:
            raise ValueError(f"check_freq must be a whole number >= 1 (agent steps), got {check_freq!r}")
        self.check_freq = check_freq
        self._last = 0
        self.checks = 0

    def check(self) -> None:
        """Check the parameters, the buffer and the logged losses now."""
        step = self.num_timesteps
        check_model(self.model, step)
        check_buffer(getattr(self.model, "replay_buffer", None), step)
        check_buffer(getattr(self.model, "rollout_buffer", None), step)
        check_losses(self.model.logger.name_to_value, step)
        self.checks += 1
        self._last = step

    def _on_step(self) -> bool:
        if self.num_timesteps - self._last >= self.check_freq:
            self.check()
        return True

    def _on_rollout_start(self) -> None:  # right after the gradient phase (train()): its losses are logged
        check_losses(self.model.logger.name_to_value, self.num_timesteps)

    def _on_rollout_end(self) -> None:
        rollout = getattr(self.model, "rollout_buffer", None)
        if rollout is not None:
            check_buffer(rollout, self.num_timesteps)

    def _on_training_end(self) -> None:
        self.check()
