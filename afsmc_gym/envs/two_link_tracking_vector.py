"""Native batched ``TwoLinkTracking-v0``: N plants stepped in one compiled call (``vector_entry_point``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs.tables import SignalTable, signal_rows
from afsmc_gym.envs.task import TaskSpec, as_params, as_state, check_options
from afsmc_gym.kernels.plant import plant_limits, plant_step
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.signals import Reference, Signal

__all__ = ["TwoLinkTrackingVectorEnv"]

FloatArray = NDArray[np.float64]


def _autoreset_mode(mode: Any, same_step: bool = False) -> AutoresetMode:
    """``AutoresetMode.NEXT_STEP`` or ``DISABLED``, and ``SAME_STEP`` if ``same_step`` (also by value or name:
    "NextStep", "next_step", "disabled", "same_step")."""
    if isinstance(mode, AutoresetMode):
        found: AutoresetMode | None = mode
    elif isinstance(mode, str):
        key = mode.replace("_", "").replace("-", "").lower()
        found = next((m for m in AutoresetMode if m.value.lower() == key), None)
    else:
        found = None
    allowed = (AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED) + ((AutoresetMode.SAME_STEP,) if same_step else ())
    if found not in allowed:
        names = ", ".join(f"AutoresetMode.{m.name}" for m in allowed)
        raise ValueError(
            f"autoreset_mode must be one of {names} (or their values in snake case, e.g. 'next_step'), got {mode!r}"
        )
    return found  # type: ignore[return-value]


def batch_actions(actions: Any, num_envs: int, unit: str, what: str) -> FloatArray:
    """``actions`` as a float64 array of shape ``(num_envs, 2)``, or a ``TypeError`` / ``ValueError`` that names the
    shape expected (``unit`` describes the values, e.g. "in N*m") and the envs whose ``what`` are not finite."""
    try:
        u = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"actions must be an array of shape ({num_envs}, 2) {unit}, got {actions!r}") from None
    if u.shape != (num_envs, 2):
        raise ValueError(f"actions must have shape ({num_envs}, 2) {unit}, got shape {u.shape}")
    if not np.all(np.isfinite(u)):
        bad = np.argwhere(~np.isfinite(u))[:, 0]
        raise ValueError(f"actions must be finite; envs {sorted(set(bad.tolist()))} have non-finite {what}")
    return u


class TwoLinkTrackingVectorEnv(VectorEnv[FloatArray, FloatArray, FloatArray]):
    """``num_envs`` copies of :class:`~afsmc_gym.envs.TwoLinkTrackingEnv` stepped together.

    Same keyword arguments, spaces, rewards and ``info`` keys (batched, one row per env) as the single env, and the
    same trajectories, bit for bit (both run :func:`afsmc_gym.kernels.plant.plant_step`): env ``i`` reset with
    ``seed`` behaves as a single env reset with ``seed + i``. Autoreset
    follows Gymnasium's ``NEXT_STEP`` mode by default: the step after an env ends returns its reset observation with
    reward 0. With ``autoreset_mode=AutoresetMode.DISABLED`` an env that ends stays as it ended (not integrated; its
    state, time, indices, observation and ``terminated``/``truncated`` flags held, reward 0) until
    ``reset(options={"reset_mask": mask})`` resets it, as evaluations that run a batch to a fixed horizon want.

    ``params`` may also be a sequence of ``num_envs`` :class:`~afsmc_gym.dynamics.PlantParams` (one plant per env),
    and the reference and disturbance may carry parameters of shape ``(num_envs, 2)``. ``reset(options=...)``
    takes the single env's keys; ``"state"`` may have shape ``(4,)`` or ``(num_envs, 4)`` and ``"params"`` may be
    a sequence. A diverging env ends alone (``terminated[i]``, ``info["diverged"][i]``); the others go on.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        params: Any = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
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
        self.single_action_space, self.single_observation_space = task.spaces()
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

        n = self.num_envs
        self._rngs = [seeding.np_random(None)[0] for _ in range(n)]
        # Per-env quantities are stored one row per env, as the plant kernel takes them. Arrays that leave the env
        # (observations, info) are never written in place afterwards: each step makes new ones.
        self._xs = np.zeros((n, 4))  # [q1, dq1, q2, dq2]
        self._k = np.zeros(n, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._e = np.zeros((n, 2))
        self._iae = np.zeros((n, 2))
        self._itae = np.zeros((n, 2))
        self._isv = np.zeros((n, 2))
        self._u = np.zeros((n, 2))
        self._d = np.zeros((n, 2))
        self._obs = np.zeros((n, OBS_DIM))
        self._lim = plant_limits(task)
        self._prev_done = np.zeros(n, dtype=bool)
        self._ended = np.zeros((2, n), dtype=bool)  # DISABLED autoreset: how each held env ended (term., trunc.)
        self._fixed_params: list[PlantParams] | None = None
        self._fixed_state: FloatArray | None = None
        self._reset_called = False
        self._episode_params = list(self._base_params)
        self._a = np.stack([p.coefficients() for p in self._episode_params])  # (N, 4)
        self._a_uniform = True
        self.reference: Reference = task.reference
        self.disturbance: Signal = task.disturbance
        self._table: SignalTable
        self._set_signals(task.reference, task.disturbance)

    def _set_signals(self, reference: Reference, disturbance: Signal) -> None:
        table = getattr(self, "_table", None)
        if table is None or table.reference is not reference or table.disturbance is not disturbance:
            rows = signal_rows(reference, disturbance)
            if any(r not in (1, self.num_envs) for r in rows):
                raise ValueError(
                    f"the reference and the disturbance must be shared or have one parameter row per env "
                    f"({self.num_envs}); got {rows[0]} and {rows[1]} rows"
                )
            table = SignalTable(reference, disturbance, self.h)
        self.reference, self.disturbance, self._table = reference, disturbance, table

    def _coefficients(self) -> FloatArray:
        """The plant coefficients as the kernel takes them: ``(1, 4)`` when every env has the same, else ``(N, 4)``."""
        return self._a[:1] if self._a_uniform else self._a

    def _signals(self, active: NDArray[np.bool_]) -> tuple[FloatArray, FloatArray, NDArray[np.int64]]:
        """The signal tables of the next control period for the plant kernel: one view of the table when the
        active envs are in lockstep (the others' columns are not read), else each env's columns gathered."""
        k = self._k
        kk = k[active] if not active.all() else k
        if kk.size and int(kk[0]) == kk.min() == kk.max():
            dist, ref, ofs = self._table.window(int(kk[0]), self.substeps)
            return dist, ref, np.array([ofs], dtype=np.int64)
        dist, ref = self._table.gather_window(k, self.substeps)
        return dist, ref, np.zeros(1, dtype=np.int64)

    def _params_list(self, params: Any) -> list[PlantParams]:
        if isinstance(params, Sequence) and not isinstance(params, (str, Mapping)):
            if len(params) != self.num_envs:
                raise ValueError(f"params must hold one entry per env ({self.num_envs}), got {len(params)}")
            return [as_params(p) for p in params]
        return [as_params(params)] * self.num_envs

    # ------------------------------------------------------------------ reset
    def _reset_envs(
        self,
        idx: NDArray[np.int64],
        params: Sequence[PlantParams] | None = None,
        state: FloatArray | None = None,
    ) -> None:
        """Reset envs ``idx``: initial states (and parameters, if randomised) drawn from their own generators,
        unless fixed by the last full reset's options or given here (one entry per env)."""
        task = self.spec_task
        x0 = np.asarray(task.initial_state)
        xs = self._xs.copy()
        for i in idx.tolist():
            if params is not None:
                self._episode_params[i] = params[i]
            elif self._fixed_params is None:
                self._episode_params[i] = task.draw_params(self._base_params[i], self._rngs[i])
            if state is not None:
                xs[i] = state[i]
            else:
                xs[i] = task.draw_state(x0, self._rngs[i]) if self._fixed_state is None else self._fixed_state[i]
        self._xs = xs
        self._a[idx] = np.stack([self._episode_params[i].coefficients() for i in idx.tolist()])
        self._a_uniform = bool(np.all(self._a == self._a[:1]))
        self._k[idx] = 0
        self._steps[idx] = 0
        for name in ("_iae", "_itae", "_isv", "_u", "_d"):
            arr = np.array(getattr(self, name))
            arr[idx] = 0.0
            setattr(self, name, arr)
        self._prev_done[idx] = False
        self._ended[:, idx] = False
        which = np.zeros(self.num_envs, dtype=bool)
        which[idx] = True
        _, ref, ofs = self._signals(which)
        rows = ref[int(ofs[0])]  # (6, R): the reference at k = 0 of every env reset here
        ref0 = np.broadcast_to(rows, (6, self.num_envs))[:, idx].T
        obs = self._obs.copy()
        obs[idx] = self._observation(xs[idx], ref0)
        self._obs = obs
        e = self._e.copy()
        e[idx] = obs[idx, 4:6]
        self._e = e

    def _seeds(self, seed: int | Sequence[int | None] | None) -> list[int | None] | None:
        if seed is None:
            return None
        seeds: list[int | None] = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed must be an int or a sequence of {self.num_envs} seeds, got {seed!r}")
        return seeds

    def _state_option(self, opts: Mapping[str, Any]) -> FloatArray | None:
        if "state" not in opts:
            return None
        try:
            st = np.asarray(opts["state"], dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(
                f"options['state'] must be real numbers of shape (4,) or ({self.num_envs}, 4), got {opts['state']!r}"
            ) from None
        if st.shape == (4,):
            st = np.broadcast_to(as_state(st, "options['state']"), (self.num_envs, 4))
        elif st.shape != (self.num_envs, 4) or not np.all(np.isfinite(st)):
            raise ValueError(f"options['state'] must be finite with shape (4,) or ({self.num_envs}, 4), got {st.shape}")
        return np.array(st)

    def _reset_mask(self, mask: Any) -> NDArray[np.bool_]:
        """Validate ``options["reset_mask"]`` as Gymnasium's vector envs do."""
        if not isinstance(mask, np.ndarray):
            raise TypeError(f"options['reset_mask'] must be a numpy array, got {type(mask).__name__}")
        if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
            raise ValueError(
                f"options['reset_mask'] must be a bool array of shape ({self.num_envs},), "
                f"got dtype {mask.dtype} and shape {mask.shape}"
            )
        if not mask.any():
            raise ValueError("options['reset_mask'] must select at least one env, got all False")
        if not self._reset_called:
            raise RuntimeError("call reset() without a reset_mask before resetting some envs")
        return mask

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Reset every env, or with ``options["reset_mask"]`` (a bool array, one entry per env) only the selected
        ones: the others go on where they are. ``seed`` (an int: ``seed + i`` for env ``i``, or one per env) reseeds
        the envs it resets; ``"state"`` and ``"params"`` apply to them; the signals (``"reference"``,
        ``"disturbance"``) belong to the whole batch and change only in a full reset."""
        mask = None
        if isinstance(options, Mapping) and "reset_mask" in options:
            mask = self._reset_mask(options["reset_mask"])
            options = {key: v for key, v in options.items() if key != "reset_mask"}
        opts = check_options(options)
        seeds = self._seeds(seed)
        state = self._state_option(opts)
        params = self._params_list(opts["params"]) if "params" in opts else None
        zeros = np.zeros(self.num_envs, dtype=bool)
        if mask is not None:
            shared = sorted({"reference", "disturbance"} & set(opts))
            if shared:
                raise ValueError(
                    f"options {shared} cannot be combined with reset_mask: the signals belong to the whole batch"
                )
            idx = np.flatnonzero(mask)
            if seeds is not None:
                for i in idx.tolist():
                    self._rngs[i] = seeding.np_random(seeds[i])[0]
            self._reset_envs(idx, params=params, state=state)
            return self._obs, self._info(zeros, zeros)
        if seeds is not None:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        self._fixed_params = params
        if params is not None:
            self._episode_params = list(params)
        self._fixed_state = state
        self._set_signals(*self.spec_task.episode_signals(opts))
        self._reset_envs(np.arange(self.num_envs))
        self._reset_called = True
        return self._obs, self._info(zeros, zeros)

    # ------------------------------------------------------------------ step
    @staticmethod
    def _observation(xs: FloatArray, ref: FloatArray) -> FloatArray:
        """Observations ``(n, 14)`` from states ``xs`` (n, 4) and reference rows ``ref`` (n, 6)."""
        out = np.empty((xs.shape[0], OBS_DIM))
        out[:, 0:4] = xs
        np.subtract(ref[:, 0:2], xs[:, 0::2], out=out[:, 4:6])
        np.subtract(ref[:, 2:4], xs[:, 1::2], out=out[:, 6:8])
        out[:, 8:14] = ref
        return out

    def _check_action(self, actions: Any) -> FloatArray:
        return batch_actions(actions, self.num_envs, "in N*m", "torques")

    def step(  # type: ignore[override]
        self, actions: FloatArray
    ) -> tuple[FloatArray, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        if not self._reset_called:
            raise RuntimeError("call reset() before step()")
        u_raw = self._check_action(actions)
        task = self.spec_task
        lim = task.max_torque
        u = np.array(u_raw, dtype=np.float64, order="C")  # a copy: it is handed out as info["u"]
        if np.abs(u).max() > lim:
            np.clip(u, -lim, lim, out=u)
            saturated = np.any(u != u_raw, axis=1)
        else:
            saturated = np.zeros(self.num_envs, dtype=bool)
        done_before = self._prev_done
        any_done_before = bool(done_before.any())
        # Envs that ended on the previous step are not integrated: they are reset below (NEXT_STEP autoreset).
        active = ~done_before
        dist, ref, ofs = self._signals(active)
        n = self.num_envs
        # new arrays for what leaves the env (observations, info); the state is advanced in place
        iae, itae, isv, d_mid, obs = (
            self._iae.copy(),
            self._itae.copy(),
            self._isv.copy(),
            self._d.copy(),
            self._obs.copy(),
        )
        diverged = np.empty(n, dtype=bool)
        reward = np.empty(n)
        plant = (self._xs, u, self._k, self._e, iae, itae, isv, d_mid, obs)
        plant_step(plant, self._coefficients(), dist, ref, ofs, self._lim, active, diverged, reward)
        self._iae, self._itae, self._isv, self._d, self._obs = iae, itae, isv, d_mid, obs
        self._u = u if not any_done_before else np.where(done_before[:, None], self._u, u)
        self._steps += 1
        terminated = diverged.copy()  # info["diverged"] stays as it is when held envs get their flags below
        if self.max_steps is not None:
            truncated = (self._steps >= self.max_steps) & ~terminated
            left = self.max_steps - self._steps + 1
        else:
            truncated = np.zeros(self.num_envs, dtype=bool)
            left = np.ones(self.num_envs, dtype=np.int64)
        if diverged.any():
            reward = np.where(diverged, -task.divergence_penalty * left, reward)
        info = self._info(saturated & ~done_before, diverged)
        if any_done_before:
            idx = np.flatnonzero(done_before)
            reward[idx] = 0.0
            if self.autoreset_mode is AutoresetMode.NEXT_STEP:
                self._reset_envs(idx)
                terminated[idx] = False
                truncated[idx] = False
            else:  # DISABLED: an ended env stays as it ended until reset(options={"reset_mask": ...})
                terminated[idx] = self._ended[0, idx]
                truncated[idx] = self._ended[1, idx]
        self._prev_done = terminated | truncated
        if self.autoreset_mode is AutoresetMode.DISABLED:
            self._ended = np.stack([terminated, truncated])
        return self._obs, reward, terminated, truncated, info

    def _info(self, saturated: NDArray[np.bool_], diverged: NDArray[np.bool_]) -> dict[str, Any]:
        # Views of arrays that are never written again: safe to hand out without copies.
        return {
            "time": self._k * self.h,
            "e": self._obs[:, 4:6],
            "u": self._u,
            "disturbance": self._d,
            "IAE": self._iae,
            "ITAE": self._itae,
            "ISV": self._isv,
            "saturated": saturated,
            "diverged": diverged,
        }

    @property
    def state(self) -> FloatArray:
        """The plant states, shape ``(num_envs, 4)``, rows ``[q1, dq1, q2, dq2]``."""
        return self._xs.copy()

    @property
    def time(self) -> FloatArray:
        """The simulated time of each env in seconds, shape ``(num_envs,)``."""
        return np.asarray(self._k * self.h, dtype=np.float64)
