"""The training set-up of the plain RL agents: a bounded reward, early termination outside an error band, and
randomised starts, kept apart from the scoring.

The env's own reward is the paper's indices per step, ``r = -(w_e dIAE + w_u dISV) / dt``: unbounded, so an
exploratory policy that lets the arm run away (the plant has no gravity or friction; errors of tens of radians)
dominates every return, and episodes only end at ``|q| > 100 rad``. That is a scoring reward, not a training one.
:class:`TrackingTraining` is what an RL practitioner puts in its place (the shape of DeepMind Control Suite's
tolerance rewards and of Gymnasium's MuJoCo "healthy" terminations):

- **bounded reward** per agent step, in ``[-w_u, 1]``::

      r = 1 - mean_i min(|e_i| / error_scale, 1) - w_u mean_i (u_i / u_max)^2

  (``e = y_d - y`` at the end of the step, ``u`` the applied torque). A step on the reference earns 1, a step
  ``error_scale`` off or more earns 0; the torque cost keeps the energy (ISV) in check.
- **early termination** when ``max_i |e_i| > error_band`` rad (``terminated=True``, ``info["left_band"]``): the
  runaway states that dominated the index reward are never visited for long, and leaving the band forfeits the
  rest of the episode's positive rewards.
- **randomised starts**: at each reset the reference phase ``phi_i ~ U(phase_range)`` (``y_d,i = sin(t + phi_i)``)
  and the initial state ``q_i = y_d,i(0) + U(+-start_error)``, ``dq_i = dy_d,i(0) + U(+-start_rate)``, drawn from the
  env's own seeded generator (``np_random``), so the same seed gives the same starts. The paper's start (error
  -1 rad, rate +1 rad/s) is inside the default ranges.

Scoring never uses this wrapper: agents are scored by the harness on the unmodified ``TwoLinkTracking-v0``
(``afsmc_gym.sim``). ``TwoLinkTrackingTrain-v0`` is the registered training env of the plain agents
(10 ms agent period, +-30 N*m, actions in [-1, 1], this wrapper, a fixed observation scaling), so rl-zoo3 and
other tools train the same set-up by its id.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from afsmc_gym.signals import Sinusoid
from afsmc_gym.typing import FloatArray

__all__ = [
    "AGENT_OBS_DTYPE",
    "TRAIN_ENV_ID",
    "TRAIN_OBS_SCALE",
    "ScaleObservation",
    "TrackingTraining",
    "make_training_env",
]


#: The registered training env of the plain agents.
TRAIN_ENV_ID = "TwoLinkTrackingTrain-v0"
#: The dtype of every agent-facing observation (the scaled observation of the training and the scoring envs, and
#: the observation space saved with every committed agent): float32, the ecosystem's convention. The plant envs
#: themselves observe float64 (the controllers' input, from which the scored numbers are computed), so the scaled
#: observation is computed in float64 and rounded once: an agent's actions are those of its float32 network input.
AGENT_OBS_DTYPE = np.float32
#: The plain agents' fixed observation scaling (observation / scale): q1 dq1 q2 dq2 | e1 e2 | de1 de2 | yd1 yd2 |
#: dyd1 dyd2 | ddyd1 ddyd2.
TRAIN_OBS_SCALE: tuple[float, ...] = (1.0, 2.0, 1.0, 2.0, 0.2, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)


def _positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    if isinstance(value, bool):
        raise TypeError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name} must be finite and {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v


class TrackingTraining(gym.Wrapper[Any, Any, Any, Any]):
    """Bounded reward, termination outside an error band and randomised starts (see the module docstring).

    Wraps ``TwoLinkTracking-v0`` (or any wrapper of it whose ``info`` carries ``e`` and ``u``, e.g. with
    ``RescaleAction``). Arguments:

    - ``error_scale`` (rad, 0.5): the error at which a step's tracking reward reaches 0.
    - ``error_band`` (rad, 1.5): terminate when ``max_i |e_i|`` exceeds it (``None``: never).
    - ``torque_weight`` (0.05) and ``torque_scale`` (N*m, the env's ``max_torque`` if None): the torque cost.
    - ``phase_range`` ((0, 2 pi)): the reference phase ``phi_i`` is drawn uniformly in it, per joint; ``None``
      keeps the env's reference.
    - ``start_error`` (rad, 1.2), ``start_rate`` (rad/s, 1.5): half-widths of the uniform start around the
      reference; ``None`` keeps the env's initial state.

    Reset options given by the caller win over the randomisation (an explicit ``state`` or ``reference`` is used
    as given). ``info["index_reward"]`` keeps the env's own index reward of the step.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        *,
        error_scale: float = 0.5,
        error_band: float | None = 1.5,
        torque_weight: float = 0.05,
        torque_scale: float | None = None,
        phase_range: Sequence[float] | None = (0.0, 2.0 * math.pi),
        start_error: float | None = 1.2,
        start_rate: float | None = 1.5,
    ) -> None:
        super().__init__(env)
        self.error_scale = _positive("error_scale", error_scale)
        self.error_band = None if error_band is None else _positive("error_band", error_band)
        self.torque_weight = _positive("torque_weight", torque_weight, allow_zero=True)
        task = getattr(env.unwrapped, "spec_task", None)
        scale = getattr(task, "max_torque", None) if torque_scale is None else torque_scale
        if scale is None:
            raise ValueError("torque_scale is needed: the wrapped env has no max_torque")
        self.torque_scale = _positive("torque_scale", scale)
        if phase_range is None:
            self.phase_range: tuple[float, float] | None = None
        else:
            if isinstance(phase_range, (str, bytes)) or len(phase_range) != 2:
                raise ValueError(f"phase_range must be two numbers (lo, hi), got {phase_range!r}")
            lo, hi = (float(v) for v in phase_range)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"phase_range must be finite with lo <= hi, got {phase_range!r}")
            self.phase_range = (lo, hi)
        self.start_error = None if start_error is None else _positive("start_error", start_error, allow_zero=True)
        self.start_rate = None if start_rate is None else _positive("start_rate", start_rate, allow_zero=True)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        opts = dict(options or {})
        if seed is not None:  # seed the env's generator first, so that the draws below follow the seed
            self.env.reset(seed=seed)
        rng = self.env.unwrapped.np_random
        phase = np.zeros(2)
        if self.phase_range is not None and "reference" not in opts:
            phase = rng.uniform(self.phase_range[0], self.phase_range[1], size=2)
            opts["reference"] = Sinusoid(amplitude=1.0, frequency=1.0, phase=phase)
        if self.start_error is not None and self.start_rate is not None and "state" not in opts:
            yd0, dyd0 = np.sin(phase), np.cos(phase)
            q = yd0 + rng.uniform(-self.start_error, self.start_error, size=2)
            dq = dyd0 + rng.uniform(-self.start_rate, self.start_rate, size=2)
            opts["state"] = np.array([q[0], dq[0], q[1], dq[1]])
        obs, info = self.env.reset(options=opts or None)
        info["reference_phase"] = phase
        return obs, info

    def reward(self, e: FloatArray, u: FloatArray) -> float:
        """The bounded reward of a step ending with errors ``e`` under torque ``u`` (both ``(2,)``)."""
        track = float(np.mean(np.minimum(np.abs(e) / self.error_scale, 1.0)))
        effort = float(np.mean((u / self.torque_scale) ** 2))
        return 1.0 - track - self.torque_weight * effort

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, index_reward, terminated, truncated, info = self.env.step(action)
        e = np.asarray(info["e"], dtype=np.float64)
        u = np.asarray(info["u"], dtype=np.float64)
        finite = bool(np.isfinite(e).all() and np.isfinite(u).all())
        reward = self.reward(e, u) if finite else -self.torque_weight
        left = (not finite) or (self.error_band is not None and float(np.max(np.abs(e))) > self.error_band)
        info["index_reward"] = index_reward
        info["left_band"] = left
        return obs, reward, bool(terminated or left), truncated, info


class ScaleObservation(gym.ObservationWrapper[NDArray[np.float32], Any, NDArray[np.float64]]):
    """``observation / scale`` element-wise, as :data:`AGENT_OBS_DTYPE` (float32; a fixed, documented normalisation
    saved with a model): the agent-facing observation of the training env and of the scoring env alike."""

    def __init__(self, env: gym.Env[Any, Any], scale: Sequence[float]) -> None:
        super().__init__(env)
        shape = env.observation_space.shape
        arr = np.asarray(scale, dtype=np.float64)
        if shape is None or arr.shape != shape:
            raise ValueError(f"obs_scale must have one value per observation entry, shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr) & (arr > 0)):
            raise ValueError(f"obs_scale must be finite and > 0, got {arr.tolist()}")
        self.scale = arr
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=shape, dtype=AGENT_OBS_DTYPE)

    def observation(self, observation: NDArray[np.float64]) -> NDArray[np.float32]:
        return (np.asarray(observation, dtype=np.float64) / self.scale).astype(AGENT_OBS_DTYPE)


def make_training_env(
    *,
    control_period: float = 0.01,
    substeps: int = 10,
    max_torque: float = 30.0,
    horizon: float | None = 10.0,
    obs_scale: Sequence[float] | None = TRAIN_OBS_SCALE,
    training: dict[str, Any] | None = None,
    **env_kwargs: Any,
) -> gym.Env[Any, Any]:
    """The plain agents' training env (the entry point of ``TwoLinkTrackingTrain-v0``): ``TwoLinkTracking-v0``
    at a 10 ms agent period (the plant and the indices stay on the 1 ms grid) with +-30 N*m, actions in [-1, 1]
    (``RescaleAction``), :class:`TrackingTraining` (keyword arguments ``training``), and the fixed observation
    scaling ``obs_scale`` (None: none). Training episodes last ``horizon`` s (10 s)."""
    from gymnasium.wrappers import RescaleAction

    from afsmc_gym.envs.tracking import TwoLinkTrackingEnv

    env: gym.Env[Any, Any] = TwoLinkTrackingEnv(
        control_period=control_period, substeps=substeps, max_torque=max_torque, horizon=horizon, **env_kwargs
    )
    env = RescaleAction(env, np.float32(-1.0), np.float32(1.0))  # type: ignore[arg-type]
    env = TrackingTraining(env, **dict(training or {}))
    if obs_scale is not None:
        env = ScaleObservation(env, obs_scale)
    return env
