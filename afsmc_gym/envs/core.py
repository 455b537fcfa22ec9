"""The batch plant core of the tracking envs: N plants of one task, advanced by the plant kernel, written once.

:class:`PlantCore` holds what the plant kernel (:func:`afsmc_gym.kernels.plant.plant_step`) advances in place
(states, torques, step counts, errors, indices, observations), the signal table, the plant coefficients, the
per-env random streams, the episode rules (truncation at the horizon, the divergence penalty), the reset of any
subset of envs, the ``info`` of a step and the vector autoreset with its masks (:meth:`PlantCore.autoreset_envs`:
``NEXT_STEP`` and ``DISABLED``, and ``SAME_STEP`` for the residual vector env), which every vector env uses.
:class:`~afsmc_gym.envs.tracking.TwoLinkTrackingEnv` is its ``N = 1`` adapter,
:class:`~afsmc_gym.envs.tracking.TwoLinkTrackingVectorEnv` its ``N`` adapter, and the residual envs
(:mod:`afsmc_gym.envs.residual`) run their plant on it too.

Effects at the plant's interface (actuator and sensor models) enter the single env through one explicit hook,
:class:`PortEffect` (``TwoLinkTrackingEnv.add_effect``), never by replacing methods on an instance.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode

from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs.info import StepInfo
from afsmc_gym.envs.tables import SignalTable, signal_rows
from afsmc_gym.envs.task import TaskSpec, as_params, as_state
from afsmc_gym.kernels.plant import PlantArrays, plant_step
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.typing import BoolArray, FloatArray, IntArray

__all__ = [
    "EnvStreams",
    "PlantCore",
    "PortEffect",
    "SeedRule",
    "autoreset_mode",
    "batch_actions",
    "check_seed",
    "derived_seeds",
    "env_seeds",
    "params_per_env",
]

#: The seed of env ``i`` (``None``: fresh entropy), as a function of ``i``.
SeedRule = Callable[[int], "int | None"]


# ---------------------------------------------------------------------- arguments shared by the adapters
def autoreset_mode(mode: Any, same_step: bool = False) -> AutoresetMode:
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


def params_per_env(params: Any, num_envs: int) -> list[PlantParams]:
    """One :class:`PlantParams` per env from a sequence of ``num_envs`` or one for all (a mapping, None)."""
    if isinstance(params, Sequence) and not isinstance(params, (str, Mapping)):
        if len(params) != num_envs:
            raise ValueError(f"params must hold one entry per env ({num_envs}), got {len(params)}")
        return [as_params(p) for p in params]
    return [as_params(params)] * num_envs


def check_seed(seed: Any, name: str = "seed") -> int | None:
    """``seed`` as a Python int >= 0 (a Python or numpy integer) or ``None``; ``TypeError`` for a bool, a float or
    anything else, ``ValueError`` for a negative integer, each naming the value."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{name} must be an integer >= 0 (a Python or numpy integer) or None, got {seed!r}")
    value = int(seed)
    if value < 0:
        raise ValueError(f"{name} must be an integer >= 0, got {seed!r}")
    return value


def env_seeds(seed: Any, num_envs: int) -> SeedRule | None:
    """The per-env seeds of a vector reset: ``None``; an integer ``s`` (env ``i`` gets ``s + i``); or a sequence of
    ``num_envs`` integers or ``None``. Checked here, at once; nothing is drawn."""
    if seed is None:
        return None
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
        check_seed(seed)
        base = int(seed)
        return lambda i: base + i
    if isinstance(seed, (str, bytes, Mapping)) or not isinstance(seed, (Sequence, np.ndarray)):
        raise TypeError(f"seed must be an integer >= 0 or a sequence of {num_envs} seeds, got {seed!r}")
    seeds = [check_seed(s, f"seed[{i}]") for i, s in enumerate(list(seed))]
    if len(seeds) != num_envs:
        raise ValueError(f"seed must be an integer >= 0 or a sequence of {num_envs} seeds, got {seed!r}")
    return seeds.__getitem__


def derived_seeds(rule: SeedRule) -> SeedRule:
    """The rule of seeds drawn from the generators of ``rule``: env ``i`` gets
    ``np_random(rule(i)).integers(2**31 - 1)`` (``None`` stays ``None``), as a residual env seeds its plant."""

    def seed_of(i: int) -> int | None:
        s = rule(i)
        return None if s is None else int(seeding.np_random(s)[0].integers(2**31 - 1))

    return seed_of


class EnvStreams:
    """One random generator per env, each made from its seed when it is first drawn from.

    A vector env draws only when randomisation is configured (``init_noise``, ``param_noise``); making, seeding and
    resetting ``N`` envs therefore costs no generator at all otherwise, and one per env that draws (the generator of
    env ``i`` reseeded with ``s`` is ``gymnasium.utils.seeding.np_random(s)``, the single env's, so env ``i`` of a
    vector env reset with seed ``s`` draws what a single env reset with ``s + i`` draws)."""

    def __init__(self, num_envs: int) -> None:
        self.num_envs = int(num_envs)
        self._rule: SeedRule = lambda i: None
        self._made: dict[int, np.random.Generator] = {}

    def seed_all(self, rule: SeedRule) -> None:
        """Reseed every env by ``rule`` (their generators are made when first drawn from)."""
        self._rule = rule
        self._made = {}

    def seed_some(self, idx: Sequence[int], rule: SeedRule) -> None:
        """Reseed envs ``idx`` by ``rule`` now; the others keep their generators."""
        for i in idx:
            self._made[i] = seeding.np_random(rule(i))[0]

    def generator(self, i: int) -> np.random.Generator:
        """The generator of env ``i``."""
        gen = self._made.get(i)
        if gen is None:
            gen = self._made[i] = seeding.np_random(self._rule(i))[0]
        return gen


@runtime_checkable
class PortEffect(Protocol):
    """An effect at the plant's physical interface (the torque in N*m, the 14-entry observation), installed with
    ``TwoLinkTrackingEnv.add_effect``: ``on_action`` maps the commanded torque to the one the plant gets,
    ``on_obs`` the plant's observation to the one returned, ``on_reset`` the reset observation (where the effect
    resets its own state). Effects stack in the order they are added: the first is nearest the plant (its
    ``on_action`` runs last, its ``on_obs`` first)."""

    def on_reset(self, obs: FloatArray) -> FloatArray: ...

    def on_action(self, action: Any) -> Any: ...

    def on_obs(self, obs: FloatArray) -> FloatArray: ...


# ---------------------------------------------------------------------- the core
class PlantCore:
    """``num_envs`` plants of one :class:`~afsmc_gym.envs.task.TaskSpec`, stepped together by the plant kernel.

    Arrays (one row per env, advanced in place by the kernel; :attr:`arrays` is the kernel's view of them): the
    state ``x`` (N, 4), the held torque ``u``, the errors ``e``, the midpoint disturbance ``d`` and the running
    ``iae``, ``itae``, ``isv`` (N, 2 each, views of one buffer ``buf`` (6, N, 2) in that order), the plant step
    counts ``k`` and the control step counts ``steps`` (N,) of :meth:`step` (the single env counts its own, in a
    Python int: cheaper per step), the observations ``obs`` (N, 14). Arrays handed out (observations, ``info``)
    are always copies.

    ``params`` is one :class:`~afsmc_gym.dynamics.PlantParams` per env (the task's if None). The vector autoreset
    state (``prev_done``, ``ended``) and ``autoreset`` (a mode of :func:`autoreset_mode`) are used by
    :meth:`step`; the single env steps with :meth:`integrate` and keeps its own episode flag.
    """

    def __init__(
        self,
        task: TaskSpec,
        num_envs: int = 1,
        params: Sequence[PlantParams] | None = None,
        autoreset: AutoresetMode = AutoresetMode.NEXT_STEP,
    ) -> None:
        n = self.num_envs = int(num_envs)
        self.task = task
        self.autoreset = autoreset
        self.h = task.plant_step
        self.substeps = task.substeps
        self.max_steps = task.max_steps
        self.lim = task.kernel_limits()
        self.x = np.zeros((n, 4))
        self.x[:] = task.initial_state
        self.k = np.zeros(n, dtype=np.int64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.buf = np.zeros((6, n, 2))
        self.e, self.u, self.d, self.iae, self.itae, self.isv = self.buf
        self.obs = np.zeros((n, OBS_DIM))
        self.reward = np.zeros(n)
        self.diverged = np.zeros(n, dtype=bool)
        self.all_active = np.ones(n, dtype=bool)
        self.ofs = np.zeros(1, dtype=np.int64)
        #: The kernel's view of the plant state (:data:`afsmc_gym.kernels.plant.PlantArrays`).
        self.arrays = PlantArrays(self.x, self.u, self.k, self.e, self.iae, self.itae, self.isv, self.d, self.obs)
        self.base_params: list[PlantParams] = list(params) if params is not None else [task.params] * n
        self.episode_params: list[PlantParams] = list(self.base_params)
        first = self.base_params[0]
        #: The parameter object every env's base is, if they share one (else None).
        self.base_shared = first if params is None or all(p is first for p in self.base_params) else None
        self.a = np.empty((n, 4))
        self._set_coefficients(np.arange(n), self.base_shared)
        self.streams = EnvStreams(n)
        self.fixed_params: list[PlantParams] | None = None
        self.fixed_state: FloatArray | None = None
        self.prev_done = np.zeros(n, dtype=bool)
        self.ended = np.zeros((2, n), dtype=bool)  # DISABLED autoreset: how each held env ended (term., trunc.)
        self._tables: dict[tuple[int, int], SignalTable] = {}
        self.table: SignalTable
        self.set_signals(task.reference, task.disturbance)

    # ------------------------------------------------------------------ plants and signals
    def _set_coefficients(self, idx: IntArray, shared: PlantParams | None = None) -> None:
        """The kernel's coefficients of envs ``idx`` from their episode parameters: ``a`` (N, 4), and ``a_kernel``,
        ``a[:1]`` when every env has the same (the kernel's shared form) else ``a``. ``shared``: the one parameter
        object every env of ``idx`` is known to hold (computed once instead of per env)."""
        plist = self.episode_params
        sel = slice(None) if idx.size == self.num_envs else idx
        if shared is None and idx.size:
            first = plist[int(idx[0])]
            if all(plist[i] is first for i in idx.tolist()):
                shared = first
        if shared is not None:
            self.a[sel] = shared.coefficients()
        elif idx.size:
            self.a[sel] = np.stack([plist[i].coefficients() for i in idx.tolist()])
        self.a_uniform = bool(np.all(self.a == self.a[:1]))
        self.a_kernel = self.a[:1] if self.a_uniform else self.a

    def params_list(self, params: Any) -> list[PlantParams]:
        """One :class:`PlantParams` per env (:func:`params_per_env`)."""
        return params_per_env(params, self.num_envs)

    def set_signals(self, reference: Any, disturbance: Any) -> None:
        """The episode's reference and disturbance (shared, or one parameter row per env) and their table.

        Tables are kept by the signals' identity: four for one env (its resets switch between few signals), one
        for a batch (a table of ``N`` rows is large)."""
        key = (id(reference), id(disturbance))
        table = self._tables.get(key)
        if table is None:
            rows = signal_rows(reference, disturbance)
            n = self.num_envs
            if any(r not in (1, n) for r in rows):
                if n == 1:
                    raise ValueError(
                        f"the single env takes a reference and a disturbance with one parameter row (shape (2,)), "
                        f"got {rows[0]} and {rows[1]} rows; TwoLinkTrackingVectorEnv takes one row per env"
                    )
                raise ValueError(
                    f"the reference and the disturbance must be shared or have one parameter row per env "
                    f"({n}); got {rows[0]} and {rows[1]} rows"
                )
            table = SignalTable(reference, disturbance, self.h)
            if len(self._tables) >= (4 if n == 1 else 1):
                self._tables.clear()
            self._tables[key] = table
        self.reference, self.disturbance, self.table = reference, disturbance, table

    # ------------------------------------------------------------------ reset
    def reset_envs(
        self,
        idx: IntArray,
        params: Sequence[PlantParams] | None = None,
        state: FloatArray | None = None,
        rng: Callable[[int], np.random.Generator] | None = None,
    ) -> None:
        """Reset envs ``idx`` in place: parameters and initial states from ``params`` / ``state`` (one entry per env)
        if given, else from the last full reset's :attr:`fixed_params` / :attr:`fixed_state`, else drawn (when the
        task randomises them) from each env's generator, ``rng(i)`` (default: :attr:`streams`), parameters first;
        step counts, torques and indices to zero; the observation at ``t = 0``."""
        task = self.task
        n = self.num_envs
        full = idx.size == n
        sel = slice(None) if full else idx  # a slice for the whole batch: cheaper than fancy indexing
        gen = self.streams.generator if rng is None else rng
        plist = self.episode_params
        draw_params = params is None and self.fixed_params is None and task.param_noise != 0.0
        draw_state = state is None and self.fixed_state is None and task.init_noise != 0.0
        shared: PlantParams | None = None
        if params is not None:
            if full:
                plist[:] = params
            else:
                for i in idx.tolist():
                    plist[i] = params[i]
        elif self.fixed_params is None and not draw_params:
            shared = self.base_shared
            if full:
                plist[:] = self.base_params
            else:
                base = self.base_params
                for i in idx.tolist():
                    plist[i] = base[i]
        if state is not None:
            self.x[sel] = state[sel]
        elif self.fixed_state is not None:
            self.x[sel] = self.fixed_state[sel]
        elif not draw_state:
            self.x[sel] = task.initial_state
        if draw_params or draw_state:
            x0 = np.asarray(task.initial_state)
            for i in idx.tolist():  # env by env, parameters first: the single env's order of draws
                g = gen(i)
                if draw_params:
                    plist[i] = task.draw_params(self.base_params[i], g)
                if draw_state:
                    self.x[i] = task.draw_state(x0, g)
            if draw_params:
                shared = None
        self._set_coefficients(idx, shared)
        self.k[sel] = 0
        self.steps[sel] = 0
        self.buf[:, sel] = 0.0
        self.prev_done[sel] = False
        self.ended[:, sel] = False
        shared_ref = self.table.rows[0] == 1
        ref0 = self.table.gather_part(np.zeros(1 if shared_ref else n, dtype=np.int64), 0)  # (6, R) at t = 0
        rows = ref0.T if shared_ref else ref0[:, sel].T  # (1 or len(idx), 6)
        xs = self.x[sel]
        obs = self.obs
        obs[sel, 0:4] = xs
        obs[sel, 4:6] = rows[:, 0:2] - xs[:, 0::2]
        obs[sel, 6:8] = rows[:, 2:4] - xs[:, 1::2]
        obs[sel, 8:14] = rows
        self.e[sel] = obs[sel, 4:6]

    def reset_all(
        self,
        params: Sequence[PlantParams] | None,
        state: FloatArray | None,
        signals: tuple[Any, Any],
        rng: Callable[[int], np.random.Generator] | None = None,
    ) -> None:
        """A full reset: ``params`` and ``state`` (one per env, or None: drawn, or the task's) are kept as the
        values of the envs' later (auto)resets; ``signals`` is the episode's ``(reference, disturbance)``."""
        self.fixed_params = list(params) if params is not None else None
        if params is not None:
            self.episode_params = list(params)
        self.fixed_state = state
        self.set_signals(*signals)
        self.reset_envs(np.arange(self.num_envs), rng=rng)

    # ------------------------------------------------------------------ the kernel call
    def signals(self, active: BoolArray | None) -> tuple[FloatArray, FloatArray, IntArray]:
        """The signal tables of the next control period for the plant kernel: one view of the table when the
        active envs are in lockstep (one env always is; the others' columns are not read), else each env's
        columns gathered."""
        k = self.k
        if self.num_envs == 1 or active is None:
            kk = k
        else:
            kk = k[active] if not active.all() else k
        if kk.size and (self.num_envs == 1 or int(kk[0]) == kk.min() == kk.max()):
            dist, ref, ofs = self.table.window(int(kk[0]), self.substeps)
            self.ofs[0] = ofs
            return dist, ref, self.ofs
        dist, ref = self.table.gather_window(k, self.substeps)
        return dist, ref, np.zeros(1, dtype=np.int64)

    def integrate(self, active: BoolArray | None = None) -> int:
        """One control period of the envs ``active`` (all if None) under the held torque ``u``: the plant kernel on
        :attr:`arrays`; ``diverged`` and ``reward`` (N,) are written. Returns the number of envs that diverged."""
        dist, ref, ofs = self.signals(active)
        act = self.all_active if active is None else active
        return int(plant_step(self.arrays, self.a_kernel, dist, ref, ofs, self.lim, act, self.diverged, self.reward))

    def integrate_one(self) -> None:
        """:meth:`integrate` of a core of one env (the single env's step): the same kernel call, without the
        batch's bookkeeping (one env is always in lockstep)."""
        dist, ref, ofs = self.table.window(int(self.k[0]), self.substeps)
        self.ofs[0] = ofs
        plant_step(
            self.arrays, self.a_kernel, dist, ref, self.ofs, self.lim, self.all_active, self.diverged, self.reward
        )

    # ------------------------------------------------------------------ episode rules
    def truncation(self, steps: Any) -> Any:
        """Whether an episode at control step ``steps`` (an int or an array) has reached the horizon."""
        if self.max_steps is None:
            return np.zeros(steps.shape, dtype=bool) if isinstance(steps, np.ndarray) else False
        return steps >= self.max_steps

    def divergence_reward(self, steps: Any) -> Any:
        """The reward of a step that diverged at control step ``steps`` (an int or an array): minus the penalty
        times the steps left in the horizon, counting this one (1 without a horizon)."""
        left = 1 if self.max_steps is None else self.max_steps - steps + 1
        return -self.task.divergence_penalty * left

    # ------------------------------------------------------------------ info
    def info_one(self, saturated: bool, diverged: bool) -> StepInfo:
        """The single env's ``info`` (:class:`~afsmc_gym.envs.info.StepInfo`, copies) of env 0."""
        vals = self.buf.reshape(12).copy() if self.num_envs == 1 else self.buf[:, 0].reshape(12)
        return StepInfo(
            time=int(self.k[0]) * self.h,
            e=vals[0:2],
            u=vals[2:4],
            disturbance=vals[4:6],
            IAE=vals[6:8],
            ITAE=vals[8:10],
            ISV=vals[10:12],
            saturated=saturated,
            diverged=diverged,
        )

    def info_batch(self, saturated: BoolArray, diverged: BoolArray, e: FloatArray | None = None) -> dict[str, Any]:
        """The vector env's ``info`` (copies, one row per env); ``e`` the errors of the observations handed out
        (default: those of :attr:`obs`)."""
        b = self.buf.copy()
        return {
            "time": self.k * self.h,
            "e": self.obs[:, 4:6].copy() if e is None else e,
            "u": b[1],
            "disturbance": b[2],
            "IAE": b[3],
            "ITAE": b[4],
            "ISV": b[5],
            "saturated": saturated,
            "diverged": diverged,
        }

    # ------------------------------------------------------------------ the vector step
    def step(self, u_cmd: FloatArray) -> tuple[FloatArray, FloatArray, BoolArray, BoolArray, dict[str, Any]]:
        """One control period of every env that has not just ended, under the torques ``u_cmd`` (N, 2), checked
        finite: clipped to ``max_torque`` (``info["saturated"]``), the plant kernel, the horizon and the divergence
        penalty, and the autoreset of the envs that ended on the previous step (:attr:`autoreset`: ``NEXT_STEP``
        resets them, reward 0; ``DISABLED`` holds them as they ended). Returns the vector env's step tuple."""
        lim = self.task.max_torque
        n = self.num_envs
        if np.abs(u_cmd).max() > lim:
            u = np.clip(u_cmd, -lim, lim)
            saturated = np.any(u != u_cmd, axis=1)
        else:
            u = u_cmd
            saturated = np.zeros(n, dtype=bool)
        done_before = self.prev_done
        any_done_before = bool(done_before.any())
        # Envs that ended on the previous step are not integrated: they are reset below (NEXT_STEP autoreset) or
        # held; their torque stays the one they ended with.
        active = ~done_before
        if any_done_before:
            np.copyto(self.u, u, where=active[:, None])
        else:
            self.u[...] = u
        self.integrate(active)
        diverged = self.diverged.copy()
        reward = self.reward.copy()
        self.steps += 1
        terminated = diverged.copy()  # info["diverged"] stays as it is when held envs get their flags below
        truncated = self.truncation(self.steps) & ~terminated
        if diverged.any():
            reward = np.where(diverged, self.divergence_reward(self.steps), reward)
        if not any_done_before:
            obs = self.obs.copy()
            info = self.info_batch(saturated, diverged, obs[:, 4:6])
            self.autoreset_envs(done_before, terminated, truncated, reward, any_done=False)
        else:
            info = self.info_batch(saturated & ~done_before, diverged)
            self.autoreset_envs(done_before, terminated, truncated, reward, any_done=True)
            obs = self.obs.copy()
        return obs, reward, terminated, truncated, info

    def autoreset_envs(
        self,
        done_before: BoolArray,
        terminated: BoolArray,
        truncated: BoolArray,
        reward: FloatArray,
        reset: Callable[[IntArray], None] | None = None,
        final: Callable[[BoolArray], dict[str, Any]] | None = None,
        any_done: bool | None = None,
    ) -> dict[str, Any]:
        """The vector autoreset of a step (:attr:`autoreset`) and its masks, in place on ``terminated``,
        ``truncated`` and ``reward`` (N,), after the step's integration: the envs ``done_before`` that ended on the
        previous step (and were not integrated) get reward 0, and with ``NEXT_STEP`` are reset now (``reset(idx)``,
        default :meth:`reset_envs`; flags False) or with ``DISABLED`` keep the flags they ended with; with
        ``SAME_STEP`` (the residual vector env's), the envs that end in this step get ``final(ended)`` (the caller's
        ``final_obs`` / ``final_info`` entries, taken before the reset) and are reset now. Updates
        :attr:`prev_done` (and :attr:`ended`); returns ``final``'s entries (empty when nothing ended or for the
        other modes). ``any_done``: ``done_before.any()``, if the caller knows it."""
        mode = self.autoreset
        do_reset = self.reset_envs if reset is None else reset
        if done_before.any() if any_done is None else any_done:
            idx = np.flatnonzero(done_before)
            reward[idx] = 0.0
            if mode is AutoresetMode.NEXT_STEP:
                do_reset(idx)
                terminated[idx] = False
                truncated[idx] = False
            elif mode is AutoresetMode.DISABLED:  # an ended env stays as it ended until a reset with reset_mask
                terminated[idx] = self.ended[0, idx]
                truncated[idx] = self.ended[1, idx]
        ended = terminated | truncated
        entries: dict[str, Any] = {}
        if mode is AutoresetMode.SAME_STEP:
            if ended.any():
                if final is not None:
                    entries = final(ended)
                do_reset(np.flatnonzero(ended))
            self.prev_done = np.zeros(self.num_envs, dtype=bool)
            return entries
        self.prev_done = ended
        if mode is AutoresetMode.DISABLED:
            self.ended = np.stack([terminated, truncated])
        return entries

    # ------------------------------------------------------------------ reset options of a vector env
    def state_option(self, opts: Mapping[str, Any]) -> FloatArray | None:
        """``options["state"]`` as ``(N, 4)``: one state for every env, or one per env."""
        if "state" not in opts:
            return None
        n = self.num_envs
        try:
            st = np.asarray(opts["state"], dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(
                f"options['state'] must be real numbers of shape (4,) or ({n}, 4), got {opts['state']!r}"
            ) from None
        if st.shape == (4,):
            st = np.broadcast_to(as_state(st, "options['state']"), (n, 4))
        elif st.shape != (n, 4) or not np.all(np.isfinite(st)):
            raise ValueError(f"options['state'] must be finite with shape (4,) or ({n}, 4), got {st.shape}")
        return np.array(st)

    def reset_mask(self, mask: Any, reset_called: bool) -> BoolArray:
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
        if not reset_called:
            raise RuntimeError("call reset() without a reset_mask before resetting some envs")
        return mask
