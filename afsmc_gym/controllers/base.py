"""Machinery shared by the three direct adaptive fuzzy sliding-mode controllers (DAFSMC) of the paper.

Every controller here is a fixed policy over the ``TwoLinkTracking`` observation
(:mod:`afsmc_gym.observation`): it sees only
``obs = [q1, dq1, q2, dq2, e1, e2, de1, de2, yd1, yd2, dyd1, dyd2, ddyd1, ddyd2]`` and keeps its adaptive
state itself, one copy per environment index, in arrays of shape ``(N, ...)``.

Shared parts:

- the sliding surfaces ``s_i = de_i + lambda_i e_i`` (2.5) with r_i = 2;
- the equivalent control ``u_eq,i = theta_ei' xi(x)`` (4.9), with ``xi`` the 81-rule product basis of
  :func:`afsmc_gym.fuzzy.equivalent_control_basis` over ``x = [q1, dq1, q2, dq2]``;
- its adaptation law with the projection of (4.18)/(4.29) (:func:`project_vector`)::

      g = gamma1 s_i xi(x)
      d theta_ei/dt = g - theta_ei theta_ei' g / ||theta_ei||^2   if ||theta_ei|| >= M_ei and theta_ei' g > 0
                    = g                                           otherwise

  ("on or outside the bound", never ``== M``: an exact equality never happens in floating point; never a
  clip);
- the compensation ``omega_hat_i`` with ``d omega_hat_i / dt = gamma s_i`` (4.18), (4.29).

Timing: a call with the observation at ``t_k`` computes ``u_k`` from the current estimates, then integrates
the adaptation laws over the control period ``dt`` (config field) by explicit Euler, the derivatives evaluated
at ``t_k`` (:func:`projected_euler_step`). On or outside its bound the continuous projected law never increases
``||theta||``, but a plain Euler step would: the tangential step adds ``dt^2 ||d theta/dt||^2`` to
``||theta||^2`` every step, which at large ``s`` carried ``||theta_e||`` to several times its bound. So a step
that starts on or outside the bound and would end with a larger norm is scaled back to the norm it started with;
every other step is plain Euler, bit for bit. A step from inside may still cross the bound by at most one Euler
step (as ``beta``'s bound in VUFSW).

Batch size: fixed by :meth:`FuzzySMCController.reset` (``num_envs=``) or, if not given, by the first call
after the reset. A later call with another batch size raises ``ValueError``, except in
:meth:`~FuzzySMCController.predict` when ``episode_start`` is true for every environment: all states are then
re-initialised at the new size.

For a single environment (N = 1) a pure-Python fast path replaces the numpy batch path (numpy's per-call
overhead dominates on arrays of a few numbers); ``tests/test_controllers.py`` holds the two equal.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, NoReturn

import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.config import ControllerConfig
from afsmc_gym.fuzzy import ProductBasis, equivalent_control_basis
from afsmc_gym.observation import OBS_DIM

__all__ = [
    "GUARD_OBSERVATION",
    "ControllerHistory",
    "FuzzySMCController",
    "project_row",
    "project_rows",
    "project_vector",
    "projected_euler_step",
    "sliding_surface",
]

#: Observations larger than this in magnitude (1000x the env's divergence band) make a controller step a
#: transaction: its state is saved first and restored if a torque or an estimate comes out non-finite.
GUARD_OBSERVATION = 1e6

FloatArray = NDArray[np.float64]


def sliding_surface(e: ArrayLike, de: ArrayLike, lam: ArrayLike) -> FloatArray:
    """``s_i = de_i + lambda_i e_i`` (2.5) with r_i = 2; shapes broadcast (``(..., 2)``)."""
    return np.asarray(de, dtype=np.float64) + np.asarray(lam, dtype=np.float64) * np.asarray(e, dtype=np.float64)


def project_vector(theta: ArrayLike, g: ArrayLike, bound: ArrayLike) -> FloatArray:
    """Projected update of (4.18)/(4.29) for a vector estimate: dense reference implementation.

    ``theta`` and the raw update ``g`` have shape ``(..., n)``, ``bound`` broadcasts against ``(...)``.
    Returns ``g - theta theta' g / ||theta||^2`` where ``||theta|| >= bound`` and ``theta' g > 0``, else
    ``g``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    g = np.asarray(g, dtype=np.float64)
    tg = np.einsum("...j,...j->...", theta, g)
    nrm2 = np.einsum("...j,...j->...", theta, theta)
    active = (np.sqrt(nrm2) >= bound) & (tg > 0) & (nrm2 > 0)
    c = np.where(active, tg / np.where(nrm2 > 0, nrm2, 1.0), 0.0)
    return g - c[..., None] * theta


def projected_euler_step(theta: ArrayLike, g: ArrayLike, bound: ArrayLike, dt: float) -> FloatArray:
    """One explicit-Euler step of the projected law (4.18)/(4.29): dense reference implementation.

    ``theta + dt * project_vector(theta, g, bound)``, except that a row starting on or outside its bound
    (``||theta|| >= bound``) never ends with a larger norm: it is then scaled back to ``||theta||``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    new = theta + dt * project_vector(theta, g, bound)
    nrm2 = np.einsum("...j,...j->...", theta, theta)
    new2 = np.einsum("...j,...j->...", new, new)
    at = (np.sqrt(nrm2) >= bound) & (nrm2 > 0) & (new2 > nrm2)
    scale = np.sqrt(np.where(at, nrm2, 1.0) / np.where(at, new2, 1.0))
    return np.where(at[..., None], new * scale[..., None], new)


def project_rows(
    th: FloatArray, active: FloatArray, step: FloatArray, tg: FloatArray, bound: FloatArray, dt: float
) -> None:
    """The projection of one Euler step for the rows of ``th`` (R, m), in place (see :func:`projected_euler_step`).

    Only ``a`` entries of each row move by plain Euler: ``active`` (R, a) holds their current values (a copy),
    ``step`` (R, a) their raw Euler step ``dt g``; ``tg`` (R,) is ``theta' g`` and ``bound`` (R,) the bound. On
    return ``th``'s rows are scaled as the projection wants, and ``active + step`` is the new value of the active
    entries (``active`` and ``step`` are scaled accordingly): a row on or outside its bound with ``theta' g > 0``
    has ``theta`` scaled by ``1 - dt theta' g / ||theta||^2`` before the step; such a row never ends with a larger
    norm than it started with.
    """
    nrm2 = np.einsum("ij,ij->i", th, th)
    at = (np.sqrt(nrm2) >= bound) & (nrm2 > 0)
    rows = np.flatnonzero(at)
    if not rows.size:
        return
    if 2 * rows.size >= th.shape[0]:
        # Most rows: the same arithmetic on every row, the other rows with factors of exactly 1.0 (x * 1.0 == x).
        safe = np.where(at, nrm2, 1.0)
        fac = np.where(at & (tg > 0), 1.0 - dt * (tg / safe), 1.0)
        new = fac[:, None] * active + step
        new2 = fac * fac * (safe - np.einsum("ij,ij->i", active, active)) + np.einsum("ij,ij->i", new, new)
        grow = at & (new2 > safe)
        c = np.ones_like(nrm2)
        c[grow] = np.sqrt(safe[grow] / new2[grow])
        full = fac * c
        th *= full[:, None]
        active *= full[:, None]
        if grow.any():
            step *= c[:, None]
        return
    n2 = nrm2[rows]
    a = active[rows]
    t = tg[rows]
    fac = np.where(t > 0, 1.0 - dt * (t / n2), 1.0)
    new = fac[:, None] * a + step[rows]
    new2 = fac * fac * (n2 - np.einsum("ij,ij->i", a, a)) + np.einsum("ij,ij->i", new, new)
    c = np.ones_like(n2)
    grow = new2 > n2
    c[grow] = np.sqrt(n2[grow] / new2[grow])
    full = fac * c
    th[rows] *= full[:, None]
    active[rows] = a * full[:, None]
    if grow.any():
        step[rows[grow]] *= c[grow, None]


def project_row(n2: float, active: Any, step: Any, tg: float, bound: float, dt: float) -> tuple[float, float]:
    """:func:`project_rows` for one row of squared norm ``n2`` (``active`` and ``step``: sequences of floats):
    the factors ``(F, c)`` by which the row and the step of its active entries are to be scaled (1.0 when
    nothing changes)."""
    if not (n2 > 0 and math.sqrt(n2) >= bound):
        return 1.0, 1.0
    fac = 1.0 - dt * (tg / n2) if tg > 0 else 1.0
    a2 = sum(v * v for v in active)
    new2 = fac * fac * (n2 - a2) + sum((fac * v + w) ** 2 for v, w in zip(active, step, strict=True))
    c = math.sqrt(n2 / new2) if new2 > n2 else 1.0
    return fac * c, c


class ControllerHistory:
    """Per-step internals of a controller, for plots; recording is off unless a history is attached.

    Each recorded step stores, per environment, the values used to compute ``u_k`` at ``t_k`` (estimates
    before that step's adaptation update):

    ========== ============= ===============================================================
    key        shape / step  meaning
    ========== ============= ===============================================================
    s          (N, 2)        sliding surfaces (2.5)
    theta_e_norm (N, 2)      ``||theta_ei||``
    omega_hat  (N, 2)        compensation estimates
    theta_s    (N, 2, 7)     FSW only: switching consequents
    beta       (N, 2)        VUFSW only: output scaling factors
    u_eq       (N, 2)        equivalent control ``theta_ei' xi(x)``
    u_sw       (N, 2)        switching part (CSW: ``eta sign(s) + k0 s``)
    u_c        (N, 2)        compensation part ``omega_hat`` (0 when a controller has none)
    u          (N, 2)        torque, ``u_eq + u_sw + u_c``
    ========== ============= ===============================================================

    :meth:`as_arrays` stacks them to ``(T, N, ...)``; ``squeeze=True`` drops N when it is 1.
    """

    def __init__(self) -> None:
        self._rows: dict[str, list[FloatArray]] = {}
        self._len = 0

    def append(self, values: Mapping[str, ArrayLike]) -> None:
        """Add one step (a mapping key -> array of shape ``(N, ...)``)."""
        for key, v in values.items():
            self._rows.setdefault(key, []).append(np.array(v, dtype=np.float64))
        self._len += 1

    def clear(self) -> None:
        """Forget every recorded step."""
        self._rows.clear()
        self._len = 0

    def truncate(self, n: int) -> None:
        """Keep the first ``n`` recorded steps only (a failed step's record is dropped)."""
        for rows in self._rows.values():
            del rows[n:]
        self._len = min(self._len, n)

    def __len__(self) -> int:
        return self._len

    def keys(self) -> list[str]:
        """Recorded keys."""
        return list(self._rows)

    def as_arrays(self, squeeze: bool = True) -> dict[str, FloatArray]:
        """Every key stacked to shape ``(T, N, ...)`` (``(T, ...)`` when N is 1 and ``squeeze``)."""
        out = {}
        for key, rows in self._rows.items():
            arr = np.stack(rows)
            if squeeze and arr.shape[1] == 1:
                arr = arr[:, 0]
            out[key] = arr
        return out

    def __getitem__(self, key: str) -> FloatArray:
        if key not in self._rows:
            raise KeyError(f"no recorded key {key!r}; recorded keys are {self.keys()}")
        return self.as_arrays()[key]


class FuzzySMCController(ABC):
    """Base class: sliding surface, equivalent-control fuzzy system and its law, state, SB3 predict protocol.

    Public API (the same for CSW, FSW and VUFSW):

    - ``predict(observation, state=None, episode_start=None, deterministic=True) -> (actions, None)``: SB3's
      ``PolicyPredictor`` protocol. ``observation`` of shape ``(14,)`` gives actions of shape ``(2,)``,
      ``(N, 14)`` gives ``(N, 2)``. Where ``episode_start[i]`` is true, env i's adaptive state is reset first.
      Each call advances the adaptive state by one control period.
    - ``act(obs)``: the same without ``episode_start``; returns the actions.
    - ``reset(num_envs=None)``: every estimate back to its initial value; the batch size is ``num_envs`` or,
    if
      None, the size of the next call. Also clears the attached history.
    - ``reset_envs(mask_or_indices)``: reset some environments only.
    - ``history``: a :class:`ControllerHistory` or None (no recording, no cost).
    - ``theta_e`` ``(N, 2, 81)``, ``omega_hat`` ``(N, 2)`` (and ``theta_s`` / ``beta`` in subclasses): the
    current
      estimates (read-only views); :meth:`internals` returns copies of all of them.
    """

    config_class: ClassVar[type[ControllerConfig]] = ControllerConfig
    name: ClassVar[str] = "base"
    #: Whether the compensation term omega_hat is part of the control law.
    uses_omega_hat: bool = True

    def __init__(
        self,
        config: ControllerConfig | None = None,
        *,
        record: bool = False,
        history: ControllerHistory | None = None,
        num_envs: int | None = None,
    ) -> None:
        if config is None:
            config = self.config_class()
        if not isinstance(config, self.config_class):
            raise ValueError(f"{type(self).__name__} needs a {self.config_class.__name__}, got {type(config).__name__}")
        self.config = config
        self.history: ControllerHistory | None = (
            history if history is not None else (ControllerHistory() if record else None)
        )
        c = config
        self.dt = float(c.dt)
        self._lam = np.array(c.lam)
        self._lam1, self._lam2 = c.lam
        self._gamma1 = float(c.gamma1)
        self._gamma = float(c.gamma)
        self._me = np.array(c.Me)
        self._me1, self._me2 = c.Me
        self._projection = bool(c.projection)
        self.basis: ProductBasis = equivalent_control_basis(c.eq_universe, c.eq_sets)
        self._n_rules = self.basis.n_rules
        part = self.basis.partitions[0]
        self._eq_lo = part.lo
        self._eq_hi = part.hi
        self._eq_width = part.width
        self._eq_kmax = part.n - 2
        self._strides = [int(v) for v in self.basis.strides]
        self._strides_f = np.array(self._strides, dtype=np.float64)
        offsets = self.basis._corner_offsets
        self._offsets2 = np.concatenate((offsets, offsets + self._n_rules))
        self._num_envs: int | None = None
        self._theta_e = np.zeros((0, 2, self._n_rules))
        self._omega_hat = np.zeros((0, 2))
        self.reset(num_envs)

    # ------------------------------------------------------------------ state
    @property
    def num_envs(self) -> int | None:
        """Batch size the state is allocated for (None until the first call after a reset without
        num_envs)."""
        return self._num_envs

    @property
    def theta_e(self) -> FloatArray:
        """Equivalent-control consequents ``theta_ei``, shape ``(N, 2, 81)`` (read-only view)."""
        v = self._theta_e.view()
        v.flags.writeable = False
        return v

    @property
    def omega_hat(self) -> FloatArray:
        """Compensation estimates ``omega_hat_i``, shape ``(N, 2)`` (read-only view)."""
        v = self._omega_hat.view()
        v.flags.writeable = False
        return v

    def internals(self) -> dict[str, FloatArray]:
        """Copies of all current estimates."""
        return {"theta_e": self._theta_e.copy(), "omega_hat": self._omega_hat.copy()}

    def reset(self, num_envs: int | None = None) -> None:
        """Reset every estimate to its initial value and clear the history.

        ``num_envs`` fixes the batch size; None defers it to the next call (which then fixes it).
        """
        if num_envs is not None and (
            isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1
        ):
            raise ValueError(f"num_envs must be a positive integer or None, got {num_envs!r}")
        if self.history is not None:
            self.history.clear()
        self._num_envs = None if num_envs is None else int(num_envs)
        if self._num_envs is not None:
            self._allocate(self._num_envs)

    def _allocate(self, n: int) -> None:
        self._num_envs = n
        c = self.config
        self._theta_e = np.full((n, 2, self._n_rules), float(c.theta_e0))
        self._make_views()
        self._env_base = np.arange(n, dtype=np.intp) * (2 * self._n_rules)
        self._me_rows = np.tile(self._me, n)  # the bound of each (env, joint) row
        self._me1, self._me2 = c.Me
        self._omega_hat = np.tile(np.array(c.omega_hat0), (n, 1))
        self._allocate_switching(n)

    #: The bound fields of the config that :meth:`set_env_bounds` can set env by env.
    env_bound_fields: ClassVar[tuple[str, ...]] = ("Me",)

    def set_env_bounds(self, field: str, values: ArrayLike) -> None:
        """Give every env its own value of the per-joint bound ``field`` (``"Me"``; FSW also ``"Ms"``, VUFSW
        ``"M"``), for batched parameter studies such as the bound fit of :mod:`afsmc_gym.evaluation.fit`.

        ``values`` has shape ``(N, 2)`` (or ``(2,)``, the same for every env), finite and >= 0. The batch size
        must be fixed first (``num_envs=`` or a first call); the bounds hold until the state is re-allocated
        (:meth:`reset` or a call with another batch size), which returns to the config's values. The config
        itself is not changed: its value no longer describes this controller, so use this for studies only.
        """
        if field not in self.env_bound_fields:
            raise ValueError(
                f"{self.name} has no per-env bound {field!r}; valid ones are {list(self.env_bound_fields)}"
            )
        if self._num_envs is None:
            raise ValueError("set_env_bounds needs the batch size first: reset(num_envs=N) or build with num_envs")
        n = self._num_envs
        try:
            arr = np.array(np.broadcast_to(np.asarray(values, dtype=np.float64), (n, 2)))
        except (TypeError, ValueError):
            raise ValueError(f"{field} bounds must broadcast to shape ({n}, 2), got {np.shape(values)}") from None
        if not np.isfinite(arr).all() or (arr < 0).any():
            raise ValueError(f"{field} bounds must be finite and >= 0, got {arr.tolist()}")
        self._set_env_bounds(field, arr)

    def _set_env_bounds(self, field: str, arr: FloatArray) -> None:
        if field == "Me":
            self._me_rows = arr.reshape(-1)
            if arr.shape[0] == 1:  # the single-env path reads the two bounds as floats
                self._me1, self._me2 = (float(v) for v in arr[0])

    _VIEWS: ClassVar[tuple[str, ...]] = ("_flat_all", "_flat", "_row0", "_row1")

    def _make_views(self) -> None:
        """Views of theta_e: flat for the batched path, and flat and per-joint rows for the single-env path."""
        self._flat_all = self._theta_e.reshape(-1)
        if self._theta_e.shape[0] == 1:
            self._flat = self._theta_e.reshape(-1)
            self._row0 = self._theta_e[0, 0]
            self._row1 = self._theta_e[0, 1]

    def __getstate__(self) -> dict[str, Any]:
        # Pickling would copy the views apart from theta_e; they are rebuilt on unpickling instead.
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if "_theta_e" in state:
            self._make_views()

    def reset_envs(self, envs: ArrayLike) -> None:
        """Reset the estimates of some environments: a boolean mask of shape ``(N,)`` or integer indices."""
        if self._num_envs is None:
            return
        sel = np.asarray(envs)
        if sel.dtype == bool:
            if sel.shape != (self._num_envs,):
                raise ValueError(f"an env mask must have shape ({self._num_envs},), got {sel.shape}")
            idx = np.flatnonzero(sel)
        else:
            idx = np.atleast_1d(sel).astype(np.intp)
            if idx.size and (idx.min() < 0 or idx.max() >= self._num_envs):
                raise ValueError(f"env indices must be in [0, {self._num_envs}), got {idx.tolist()}")
        if idx.size == 0:
            return
        c = self.config
        self._theta_e[idx] = float(c.theta_e0)
        self._omega_hat[idx] = np.array(c.omega_hat0)
        self._reset_switching(idx)

    # ------------------------------------------------------------------ protocol
    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3 ``PolicyPredictor.predict``: actions for a ``(14,)`` or ``(N, 14)`` observation.

        ``state`` is ignored and None is returned in its place (the adaptive state lives in the controller);
        ``deterministic`` is ignored (the controller is deterministic).
        """
        obs, single = self._check_obs(observation)
        n = obs.shape[0]
        starts = None
        if episode_start is not None:
            starts = np.asarray(episode_start)
            if starts.ndim == 0:
                starts = starts.reshape(1)
            if starts.shape != (n,):
                raise ValueError(f"episode_start must have shape ({n},) for {n} observation(s), got {starts.shape}")
            starts = starts.astype(bool)
        if self._num_envs is not None and n != self._num_envs and starts is not None and bool(starts.all()):
            self._allocate(n)
        actions = self._guarded(obs, lambda: self._act(obs, starts))
        return (actions[0] if single else actions), None

    def act(self, obs: ArrayLike) -> FloatArray:
        """The torque for a ``(14,)`` observation (shape ``(2,)``) or an ``(N, 14)`` batch (``(N, 2)``)."""
        if (
            self._num_envs == 1 and type(obs) is np.ndarray and obs.shape == (OBS_DIM,) and obs.dtype == np.float64
        ):  # fast path: one env, one float64 observation
            lst = obs.tolist()
            if not all(map(math.isfinite, lst)):
                raise ValueError(f"the observation must be finite, got {lst}")
            if max(map(abs, lst)) > GUARD_OBSERVATION:
                return self._guarded(obs[None], lambda: np.array([self._step_scalar(lst)]))[0]
            u = self._step_scalar(lst)
            if not (math.isfinite(u[0]) and math.isfinite(u[1])):
                self._non_finite(np.array([u]), None, obs[None])
            return np.array(u)
        arr, single = self._check_obs(obs)
        actions = self._guarded(arr, lambda: self._act(arr, None))
        return actions[0] if single else actions

    __call__ = act

    def _guarded(self, obs: FloatArray, step: Callable[[], FloatArray]) -> FloatArray:
        """``step()`` (one control step on the ``(N, 14)`` observations ``obs``) such that no non-finite value
        stays in the adaptive state: an observation larger than :data:`GUARD_OBSERVATION` in magnitude runs as
        a transaction (the state is saved, and restored if the torque or any estimate comes out non-finite);
        otherwise only the torque is checked (a finite state and a moderate observation give finite updates)."""
        risky = not float(np.abs(obs).max()) <= GUARD_OBSERVATION  # NaN too: the step then rejects it
        saved = None
        if risky:
            if self._num_envs is None:
                self._allocate(obs.shape[0])
            saved = (self.internals(), None if self.history is None else len(self.history))
            with np.errstate(over="ignore", invalid="ignore"):  # an overflow here is caught below, by value
                actions = step()
        else:
            actions = step()
        if np.isfinite(actions).all() and (
            saved is None or all(np.isfinite(v).all() for v in self.internals().values())
        ):
            return actions
        self._non_finite(actions, saved, obs)
        raise AssertionError("unreachable")  # pragma: no cover

    def _non_finite(
        self, actions: FloatArray, saved: tuple[dict[str, FloatArray], int | None] | None, obs: FloatArray
    ) -> NoReturn:
        """Raise ``ValueError`` for a step that gave a non-finite torque or estimate, after making the state
        usable again: restored from ``saved`` (the state before the step), else (no saved state) the envs
        whose torque is not finite are reset to their initial state."""
        name = type(self).__name__
        size = f"{float(np.abs(obs).max()):.3g}"
        if saved is not None:
            values, length = saved
            for key, value in values.items():
                getattr(self, f"_{key}")[...] = value
            if self.history is not None and length is not None:
                self.history.truncate(length)
            raise ValueError(
                f"{name}: the step gave a non-finite torque or adaptive estimate (observations up to {size} in "
                "magnitude); the call was undone: the controller's state is as it was before it"
            )
        rows = np.flatnonzero(~np.isfinite(actions).all(axis=1))
        self.reset_envs(rows)
        raise ValueError(
            f"{name}: non-finite torque for env(s) {rows.tolist()[:10]} (observations up to {size}; its adaptive "
            f"state had left the floating-point range: check the gains and dt of {self.config!r}); "
            "those envs were reset to their initial state"
        )

    def _check_obs(self, observation: ArrayLike) -> tuple[FloatArray, bool]:
        try:
            obs = np.asarray(observation, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"the observation must be numeric of shape ({OBS_DIM},) or (N, {OBS_DIM}), got {observation!r}"
            ) from None
        shape = obs.shape
        single = obs.ndim == 1
        if single:
            obs = obs[None]
        if obs.ndim != 2 or obs.shape[1] != OBS_DIM or obs.shape[0] == 0:
            raise ValueError(f"the observation must have shape ({OBS_DIM},) or (N, {OBS_DIM}) with N >= 1, got {shape}")
        return obs, single

    def _act(self, obs: FloatArray, starts: np.ndarray | None) -> FloatArray:
        n = obs.shape[0]
        if self._num_envs is None:
            self._allocate(n)
        elif n != self._num_envs:
            raise ValueError(
                f"{type(self).__name__} holds state for {self._num_envs} env(s) but got {n} observation(s); "
                "call reset(num_envs=...) to change the batch size"
            )
        if starts is not None and starts.any():
            self.reset_envs(starts)
        if n == 1:
            lst = obs[0].tolist()
            if not all(map(math.isfinite, lst)):
                raise ValueError(f"the observation must be finite, got {lst}")
            return np.array([self._step_scalar(lst)])
        if not np.isfinite(obs).all():
            bad = np.argwhere(~np.isfinite(obs))
            raise ValueError(f"the observation must be finite; non-finite entries at (env, index) {bad.tolist()[:10]}")
        return self._step_batch(obs)

    # ------------------------------------------------------------------ batched path
    def _step_batch(self, obs: FloatArray) -> FloatArray:
        n = obs.shape[0]
        s = obs[:, 6:8] + self._lam * obs[:, 4:6]
        # Sparse basis (as ProductBasis.sparse, weights in the single-env path's order): per input the active
        # set k and fraction f, the 16 weights the outer product of (1 - f, f) over the four inputs, computed
        # with the env index last (numpy loops over N, not over 2) and then transposed to (N, 16).
        t = np.array(obs[:, 0:4].T)  # (4, N)
        np.clip(t, self._eq_lo, self._eq_hi, out=t)
        t -= self._eq_lo
        t /= self._eq_width
        k = np.floor(t)
        np.minimum(k, self._eq_kmax, out=k)
        af = np.empty((4, 2, n))
        np.subtract(t, k, out=af[:, 1])
        np.subtract(1.0, af[:, 1], out=af[:, 0])
        w01 = (af[0, :, None] * af[1, None, :]).reshape(4, 1, n)
        w23 = (af[2, :, None] * af[3, None, :]).reshape(1, 4, n)
        w = np.ascontiguousarray((w01 * w23).reshape(16, n).T)  # (N, 16)
        base = (self._strides_f @ k).astype(np.intp)
        base += self._env_base
        fidx = base[:, None] + self._offsets2  # (N, 32): both joints' active rules in the flat state
        flat = self._flat_all
        gathered = flat.take(fidx).reshape(n, 2, 16)
        u_eq = np.einsum("nij,nj->ni", gathered, w)
        u_sw, pending = self._switching_batch(s)
        u_c = self._omega_hat.copy() if self.uses_omega_hat else np.zeros_like(s)
        u = u_eq + u_sw + u_c
        if self.history is not None:
            rec = {
                "s": s,
                "theta_e_norm": np.sqrt(np.einsum("nij,nij->ni", self._theta_e, self._theta_e)),
                "omega_hat": self._omega_hat,
                **self._switching_record(),
                "u_eq": u_eq,
                "u_sw": u_sw,
                "u_c": u_c,
                "u": u,
            }
            self.history.append(rec)
        # theta_e law (4.18)/(4.29): g = gamma1 s xi, theta' g = gamma1 s u_eq; xi is w on the 16 active rules.
        dt = self.dt
        gs = self._gamma1 * s
        # (N * 2, 16) arrays, rows (env, joint): project_rows changes them in place (s may be F-ordered, so a
        # reshape of the broadcast product could be a copy: reshaped first, used as they are after)
        active = gathered.reshape(-1, 16)
        step = ((dt * gs)[:, :, None] * w[:, None, :]).reshape(-1, 16)
        if self._projection:
            project_rows(
                self._theta_e.reshape(-1, self._n_rules), active, step, (gs * u_eq).reshape(-1), self._me_rows, dt
            )
        flat[fidx] = (active + step).reshape(n, 32)
        self._adapt_switching_batch(s, pending)
        if self.uses_omega_hat:
            self._omega_hat += (dt * self._gamma) * s
        return u

    # ------------------------------------------------------------------ single-env fast path
    def _step_scalar(self, o: list[float]) -> list[float]:
        """One step for one env from the observation as a list of floats; returns ``[u1, u2]``."""
        s1 = o[6] + self._lam1 * o[4]
        s2 = o[7] + self._lam2 * o[5]
        lo, hi, width, kmax = self._eq_lo, self._eq_hi, self._eq_width, self._eq_kmax
        kf = []
        for z in o[:4]:
            if z <= lo:
                kf.append((0, 0.0))
            elif z >= hi:
                kf.append((kmax, 1.0))
            else:
                t = (z - lo) / width
                k = int(t)
                if k > kmax:
                    k = kmax
                kf.append((k, t - k))
        (k0, f0), (k1, f1), (k2, f2), (k3, f3) = kf
        st0, st1, st2, st3 = self._strides
        base = k0 * st0 + k1 * st1 + k2 * st2 + k3 * st3
        a0, a1, a2, a3 = 1.0 - f0, 1.0 - f1, 1.0 - f2, 1.0 - f3
        w01 = (a0 * a1, a0 * f1, f0 * a1, f0 * f1)
        w23 = (a2 * a3, a2 * f3, f2 * a3, f2 * f3)
        w = np.array([p * q for p in w01 for q in w23])
        flat = self._flat
        idx = self._offsets2 + base  # the 16 active rules of both joints in the flat (2 * 81,) state
        ue1, ue2 = np.einsum("ij,j->i", flat[idx].reshape(2, -1), w).tolist()  # the batched einsum, bit for bit
        usw1, usw2, pending = self._switching_scalar(s1, s2)
        if self.uses_omega_hat:
            om = self._omega_hat[0]
            uc1, uc2 = om.tolist()
        else:
            uc1 = uc2 = 0.0
        u1 = ue1 + usw1 + uc1
        u2 = ue2 + usw2 + uc2
        if self.history is not None:
            rec = {
                "s": [[s1, s2]],
                "theta_e_norm": np.sqrt(np.einsum("nij,nij->ni", self._theta_e, self._theta_e)),
                "omega_hat": self._omega_hat,
                **self._switching_record(),
                "u_eq": [[ue1, ue2]],
                "u_sw": [[usw1, usw2]],
                "u_c": [[uc1, uc2]],
                "u": [[u1, u2]],
            }
            self.history.append(rec)
        dt = self.dt
        g1 = self._gamma1 * s1
        g2 = self._gamma1 * s2
        step1 = w * (dt * g1)
        step2 = w * (dt * g2)
        th0 = self._theta_e[0]
        # project_rows for one env: its reductions by the same einsums, the rest in floats (bit for bit)
        n2 = np.einsum("ij,ij->i", th0, th0).tolist() if self._projection else [0.0, 0.0]
        at = [v > 0 and math.sqrt(v) >= m for v, m in zip(n2, (self._me1, self._me2), strict=True)]
        if at[0] or at[1]:
            act = flat[idx].reshape(2, 16)
            step = np.stack((step1, step2))
            tgs = (g1 * ue1, g2 * ue2)
            fac = [1.0 - dt * (t / v) if a and t > 0 else 1.0 for a, t, v in zip(at, tgs, n2, strict=True)]
            new = np.array(fac)[:, None] * act + step
            a2 = np.einsum("ij,ij->i", act, act).tolist()
            e2 = np.einsum("ij,ij->i", new, new).tolist()
            for j in (0, 1):
                if not at[j]:
                    continue
                grown = fac[j] * fac[j] * (n2[j] - a2[j]) + e2[j]
                c = math.sqrt(n2[j] / grown) if grown > n2[j] else 1.0
                full = fac[j] * c
                th0[j] *= full
                act[j] = act[j] * full
                if c != 1.0:
                    step[j] *= c
            flat[idx] = (act + step).reshape(32)
        else:
            flat[idx] = flat[idx] + np.concatenate((step1, step2))
        self._adapt_switching_scalar(s1, s2, pending)
        if self.uses_omega_hat:
            kg = dt * self._gamma
            om[0] += kg * s1
            om[1] += kg * s2
        return [u1, u2]

    # ------------------------------------------------------------------ subclass hooks
    @abstractmethod
    def _allocate_switching(self, n: int) -> None:
        """Allocate the switching part's state for n envs at its initial value."""

    @abstractmethod
    def _reset_switching(self, idx: np.ndarray) -> None:
        """Reset the switching part's state of the envs ``idx``."""

    @abstractmethod
    def _switching_batch(self, s: FloatArray) -> tuple[FloatArray, Any]:
        """``(u_sw, pending)`` for surfaces ``s`` of shape (N, 2); ``pending`` is passed to the update."""

    @abstractmethod
    def _adapt_switching_batch(self, s: FloatArray, pending: Any) -> None:
        """One Euler step of the switching part's adaptation law."""

    @abstractmethod
    def _switching_scalar(self, s1: float, s2: float) -> tuple[float, float, Any]:
        """Single-env version of :meth:`_switching_batch`."""

    @abstractmethod
    def _adapt_switching_scalar(self, s1: float, s2: float, pending: Any) -> None:
        """Single-env version of :meth:`_adapt_switching_batch`."""

    def _switching_record(self) -> dict[str, FloatArray]:
        """The switching part's estimates to record (copied by the history)."""
        return {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(config={self.config!r}, num_envs={self._num_envs})"
