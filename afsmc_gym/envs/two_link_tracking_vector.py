"""Native batched ``TwoLinkTracking-v0``: N plants stepped in one numpy call (``vector_entry_point``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from afsmc_gym.dynamics import PlantParams, rk4_step
from afsmc_gym.envs.tables import disturbance_stages
from afsmc_gym.envs.task import TaskSpec, as_params, as_state, check_options
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.signals import Reference, Signal, reference_from_config, signal_from_config

__all__ = ["TwoLinkTrackingVectorEnv"]

FloatArray = NDArray[np.float64]


class TwoLinkTrackingVectorEnv(VectorEnv[FloatArray, FloatArray, FloatArray]):
    """``num_envs`` copies of :class:`~afsmc_gym.envs.TwoLinkTrackingEnv` stepped together.

    Same keyword arguments, spaces, rewards and ``info`` keys (batched, one row per env) as the single env, and the
    same trajectories: env ``i`` reset with ``seed`` behaves as a single env reset with ``seed + i``. Autoreset
    follows Gymnasium's ``NEXT_STEP`` mode: the step after an env ends returns its reset observation with reward 0.

    ``params`` may also be a sequence of ``num_envs`` :class:`~afsmc_gym.dynamics.PlantParams` (one plant per env),
    and the reference and disturbance may carry parameters of shape ``(num_envs, 2)``. ``reset(options=...)``
    takes the single env's keys; ``"state"`` may have shape ``(4,)`` or ``(num_envs, 4)`` and ``"params"`` may be
    a sequence. A diverging env ends alone (``terminated[i]``, ``info["diverged"][i]``); the others go on.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, params: Any = None, render_mode: str | None = None, **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(f"the native vector env does not render; got render_mode={render_mode!r}")
        self.num_envs = int(num_envs)
        per_env = isinstance(params, Sequence) and not isinstance(params, (str, Mapping))
        self.spec_task = TaskSpec.build(params=None if per_env else params, **kwargs)
        self._base_params: list[PlantParams] = self._params_list(params if per_env else self.spec_task.params)
        task = self.spec_task
        self.render_mode = None
        self.control_period = task.control_period
        self.substeps = task.substeps
        self.h = task.plant_step
        self.max_steps = task.max_steps
        high = np.full(2, task.max_torque)
        self.single_action_space = spaces.Box(-high, high, dtype=np.float64)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float64)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

        n = self.num_envs
        self._rngs = [seeding.np_random(None)[0] for _ in range(n)]
        self._x = np.zeros((n, 4))
        self._k = np.zeros(n, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._iae = np.zeros((n, 2))
        self._itae = np.zeros((n, 2))
        self._isv = np.zeros((n, 2))
        self._u = np.zeros((n, 2))
        self._d = np.zeros((n, 2))
        self._e = np.zeros((n, 2))
        self._obs = np.zeros((n, OBS_DIM))
        self._prev_done = np.zeros(n, dtype=bool)
        self._diverged_now = np.zeros(n, dtype=bool)
        self._fixed_params: list[PlantParams] | None = None
        self._fixed_state: FloatArray | None = None
        self._reset_called = False
        self._episode_params = list(self._base_params)
        self._a = np.stack([p.coefficients() for p in self._episode_params])
        self.reference: Reference = task.reference
        self.disturbance: Signal = task.disturbance

    def _params_list(self, params: Any) -> list[PlantParams]:
        if isinstance(params, Sequence) and not isinstance(params, (str, Mapping)):
            if len(params) != self.num_envs:
                raise ValueError(f"params must hold one entry per env ({self.num_envs}), got {len(params)}")
            return [as_params(p) for p in params]
        return [as_params(params)] * self.num_envs

    # ------------------------------------------------------------------ reset
    def _reset_envs(self, idx: NDArray[np.int64]) -> None:
        """Draw initial states (and parameters, if randomised) for envs ``idx`` from their own generators."""
        task = self.spec_task
        x0 = np.asarray(task.initial_state)
        for i in idx.tolist():
            if self._fixed_params is None:
                self._episode_params[i] = task.draw_params(self._base_params[i], self._rngs[i])
            if self._fixed_state is None:
                self._x[i] = task.draw_state(x0, self._rngs[i])
            else:
                self._x[i] = self._fixed_state[i]
        self._a[idx] = np.stack([self._episode_params[i].coefficients() for i in idx.tolist()])
        self._k[idx] = 0
        self._steps[idx] = 0
        self._iae[idx] = 0.0
        self._itae[idx] = 0.0
        self._isv[idx] = 0.0
        self._u[idx] = 0.0
        self._d[idx] = 0.0
        yd, dyd, ddyd = self._reference_at(self._k)
        self._write_obs(idx, yd[idx], dyd[idx], ddyd[idx])

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int or a sequence of {self.num_envs} seeds, got {seed!r}")
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        opts = check_options(options)
        task = self.spec_task
        self._fixed_params = None
        if "params" in opts:
            self._fixed_params = self._params_list(opts["params"])
            self._episode_params = list(self._fixed_params)
        self._fixed_state = None
        if "state" in opts:
            st = np.asarray(opts["state"], dtype=np.float64)
            if st.shape == (4,):
                st = np.broadcast_to(as_state(st, "options['state']"), (self.num_envs, 4))
            elif st.shape != (self.num_envs, 4) or not np.all(np.isfinite(st)):
                raise ValueError(f"options['state'] must be finite with shape (4,) or ({self.num_envs}, 4), got {st.shape}")
            self._fixed_state = np.array(st)
        self.reference = reference_from_config(opts["reference"]) if "reference" in opts else task.reference
        if "disturbance" in opts:
            self.disturbance = signal_from_config(opts["disturbance"])
            task.check_disturbance(self.disturbance)
        else:
            self.disturbance = task.disturbance
        self._reset_envs(np.arange(self.num_envs))
        self._prev_done[:] = False
        self._reset_called = True
        zeros = np.zeros(self.num_envs, dtype=bool)
        return self._obs.copy(), self._info(zeros, zeros)

    # ------------------------------------------------------------------ step
    def _reference_at(self, k: NDArray[np.int64]) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self.reference.evaluate(k.astype(np.float64) * self.h)

    def _write_obs(self, idx: Any, yd: FloatArray, dyd: FloatArray, ddyd: FloatArray) -> None:
        x = self._x[idx]
        obs = self._obs
        obs[idx, 0:4] = x
        e = yd - x[:, 0::2]
        obs[idx, 4:6] = e
        obs[idx, 6:8] = dyd - x[:, 1::2]
        obs[idx, 8:10] = yd
        obs[idx, 10:12] = dyd
        obs[idx, 12:14] = ddyd
        self._e[idx] = e

    def _check_action(self, actions: Any) -> FloatArray:
        try:
            u = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"actions must be an array of shape ({self.num_envs}, 2), got {actions!r}") from None
        if u.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2) in N*m, got shape {u.shape}")
        if not np.all(np.isfinite(u)):
            bad = np.argwhere(~np.isfinite(u))[:, 0]
            raise ValueError(f"actions must be finite; envs {sorted(set(bad.tolist()))} have non-finite torques")
        return u

    def step(
        self, actions: FloatArray
    ) -> tuple[FloatArray, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        if not self._reset_called:
            raise RuntimeError("call reset() before step()")
        u_raw = self._check_action(actions)
        task = self.spec_task
        lim = task.max_torque
        u = np.clip(u_raw, -lim, lim)
        saturated = np.any(u != u_raw, axis=1)
        h = self.h
        x = self._x
        k = k_start = self._k
        e = self._e
        iae0 = self._iae.sum(axis=1)
        done_before = self._prev_done
        # Envs that ended on the previous step are not integrated: they are reset below (NEXT_STEP autoreset).
        active = ~done_before
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(self.substeps):
                d0, dm, d1 = disturbance_stages(self.disturbance, k, h)
                x_new = rk4_step(x, u, (d0, dm, d1), h, self._a)
                # NaN fails every comparison, so a non-finite state counts as out of bounds.
                ok = np.all(np.abs(x_new[:, 0::2]) <= task.max_angle, axis=1) & np.all(
                    np.abs(x_new[:, 1::2]) <= task.max_velocity, axis=1
                )
                newly_diverged = active & ~ok
                if newly_diverged.any():
                    self._diverged_now |= newly_diverged
                active = active & ok
                if not active.all():
                    x_new[~active] = x[~active]
                t0 = (k * h)[:, None]
                k = k + active
                t1 = (k * h)[:, None]
                yd, dyd, ddyd = self._reference_at(k)
                e_new = np.where(active[:, None], yd - x_new[:, 0::2], e)
                a0, a1 = np.abs(e), np.abs(e_new)
                w = (0.5 * h) * active[:, None]
                self._iae += w * (a0 + a1)
                self._itae += w * (t0 * a0 + t1 * a1)
                self._d = np.where(active[:, None], dm, self._d)
                e, x = e_new, x_new
        held = ((k - k_start) * h)[:, None]
        self._x, self._k = x, k
        self._isv += u * u * held
        self._u = np.where(done_before[:, None], self._u, u)
        self._steps += 1
        diverged = self._diverged_now
        self._diverged_now = np.zeros(self.num_envs, dtype=bool)
        d_iae = self._iae.sum(axis=1) - iae0
        d_isv = ((u * u) * held).sum(axis=1)
        reward = -(task.error_weight * d_iae + task.torque_weight * d_isv) / self.control_period
        terminated = diverged.copy()
        if self.max_steps is not None:
            truncated = (self._steps >= self.max_steps) & ~terminated
            left = self.max_steps - self._steps + 1
        else:
            truncated = np.zeros(self.num_envs, dtype=bool)
            left = np.ones(self.num_envs, dtype=np.int64)
        reward = np.where(diverged, -task.divergence_penalty * left, reward)
        live = np.flatnonzero(~diverged & ~done_before)
        self._write_obs(live, yd[live], dyd[live], ddyd[live])
        info = self._info(saturated & ~done_before, diverged)
        if done_before.any():
            idx = np.flatnonzero(done_before)
            self._reset_envs(idx)
            reward[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
        self._prev_done = terminated | truncated
        return self._obs.copy(), reward, terminated, truncated, info

    def _info(self, saturated: NDArray[np.bool_], diverged: NDArray[np.bool_]) -> dict[str, Any]:
        return {
            "time": self._k * self.h,
            "e": self._e.copy(),
            "u": self._u.copy(),
            "disturbance": self._d.copy(),
            "IAE": self._iae.copy(),
            "ITAE": self._itae.copy(),
            "ISV": self._isv.copy(),
            "saturated": saturated.copy(),
            "diverged": diverged.copy(),
        }

    @property
    def state(self) -> FloatArray:
        """The plant states, shape ``(num_envs, 4)``, rows ``[q1, dq1, q2, dq2]``."""
        return self._x.copy()

    @property
    def time(self) -> FloatArray:
        """The simulated time of each env in seconds, shape ``(num_envs,)``."""
        return self._k * self.h
