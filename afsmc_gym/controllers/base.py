"""Machinery shared by the three direct adaptive fuzzy sliding-mode controllers (DAFSMC) of the paper.

Every controller here is a fixed policy over the ``TwoLinkTracking`` observation
(:mod:`afsmc_gym.observation`): it sees only
``obs = [q1, dq1, q2, dq2, e1, e2, de1, de2, yd1, yd2, dyd1, dyd2, ddyd1, ddyd2]`` and keeps its adaptive
state itself, one copy per environment index, in arrays of shape ``(N, ...)``.

Shared parts:

- the sliding surfaces ``s_i = de_i + lambda_i e_i`` (2.5) with r_i = 2;
- the equivalent control ``u_eq,i = theta_ei' xi(x)`` (4.9), with ``xi`` the 81-rule product basis of
  :func:`afsmc_gym.fuzzy.equivalent_control_basis` over ``x = [q1, dq1, q2, dq2]``;
- its adaptation law with the projection of (4.18)/(4.29)::

      g = gamma1 s_i xi(x)
      d theta_ei/dt = g - theta_ei theta_ei' g / ||theta_ei||^2   if ||theta_ei|| >= M_ei and theta_ei' g > 0
                    = g                                           otherwise

  ("on or outside the bound", never ``== M``: an exact equality never happens in floating point; never a
  clip);
- the compensation ``omega_hat_i`` with ``d omega_hat_i / dt = gamma s_i`` (4.18), (4.29).

Timing: a call with the observation at ``t_k`` computes ``u_k`` from the current estimates, then integrates
the adaptation laws over the control period ``dt`` (config field) by explicit Euler, the derivatives evaluated
at ``t_k``. On or outside its bound the continuous projected law never increases ``||theta||``, but a plain
Euler step would: the tangential step adds ``dt^2 ||d theta/dt||^2`` to ``||theta||^2`` every step, which at
large ``s`` carried ``||theta_e||`` to several times its bound. So a step that starts on or outside the bound
and would end with a larger norm is scaled back to the norm it started with; every other step is plain Euler,
bit for bit. A step from inside may still cross the bound by at most one Euler step (as ``beta``'s bound in
VUFSW).

The laws are computed by one compiled kernel for every batch size (:mod:`afsmc_gym.kernels.controllers`); the
classes here hold the state and the parameters, and check the inputs. The dense numpy form of every law is the
oracle of ``tests/oracle.py``.

:class:`PolicyBase` is the base of every controller of the package (these three, the references of
:mod:`afsmc_gym.controllers.references` and the NMPC): the constructor ``(config=None, *, dt=1e-3, record=False,
history=None, num_envs=None)`` with its checks, the batch size and its reset, the observation and ``episode_start``
checks and SB3's predict contract, written once.

Batch size: fixed by :meth:`FuzzySMCController.reset` (``num_envs=``) or, if not given, by the first call
after the reset. A later call with another batch size raises ``ValueError``, except in
:meth:`~FuzzySMCController.predict` when ``episode_start`` is true for every environment: all states are then
re-initialised at the new size.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, NoReturn

import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.config import ConfigBase, ControllerConfig
from afsmc_gym.fuzzy import ProductBasis, equivalent_control_basis
from afsmc_gym.kernels import controllers as kc
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.typing import FloatArray
from afsmc_gym.validation import check_number

__all__ = [
    "DEFAULT_DT",
    "GUARD_OBSERVATION",
    "ControllerHistory",
    "FuzzySMCController",
    "PolicyBase",
    "check_observation",
    "episode_starts",
    "read_only",
    "sliding_surface",
]

#: Observations larger than this in magnitude (1000x the env's divergence band) make a controller step a
#: transaction: its state is saved first and restored if a torque or an estimate comes out non-finite.
GUARD_OBSERVATION = 1e6
#: The step (s) of a controller's adaptation laws when its builder gives none: the paper's 1 ms control period.
DEFAULT_DT = 1e-3


def sliding_surface(e: ArrayLike, de: ArrayLike, lam: ArrayLike) -> FloatArray:
    """``s_i = de_i + lambda_i e_i`` (2.5) with r_i = 2; shapes broadcast (``(..., 2)``)."""
    return np.asarray(de, dtype=np.float64) + np.asarray(lam, dtype=np.float64) * np.asarray(e, dtype=np.float64)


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


def read_only(arr: FloatArray) -> FloatArray:
    """A read-only view of ``arr`` (what the controllers' estimate properties return)."""
    view = arr.view()
    view.flags.writeable = False
    return view


def check_observation(observation: ArrayLike) -> tuple[FloatArray, bool]:
    """The observation as a C-contiguous float64 ``(N, 14)`` array and whether it was a single ``(14,)`` one;
    anything else raises ``ValueError`` naming the shape expected. A C-contiguous float64 array is used as it is
    (no copy)."""
    if type(observation) is np.ndarray and observation.dtype == np.float64 and observation.flags.c_contiguous:
        obs = observation  # the common case, without a conversion
    else:
        try:
            obs = np.ascontiguousarray(observation, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"the observation must be numeric of shape ({OBS_DIM},) or (N, {OBS_DIM}), got {observation!r}"
            ) from None
    shape = obs.shape
    single = obs.ndim == 1
    if single:
        obs = obs.reshape(1, -1)
    if obs.ndim != 2 or obs.shape[1] != OBS_DIM or obs.shape[0] == 0:
        raise ValueError(f"the observation must have shape ({OBS_DIM},) or (N, {OBS_DIM}) with N >= 1, got {shape}")
    return obs, single


def episode_starts(episode_start: ArrayLike | None, n: int) -> NDArray[np.bool_] | None:
    """SB3's ``episode_start`` for ``n`` observations as a boolean ``(n,)`` array (None stays None); another shape
    raises ``ValueError``."""
    if episode_start is None:
        return None
    starts = np.asarray(episode_start)
    if starts.ndim == 0:
        starts = starts.reshape(1)
    if starts.shape != (n,):
        raise ValueError(f"episode_start must have shape ({n},) for {n} observation(s), got {starts.shape}")
    return starts.astype(bool)


def _article(name: str) -> str:
    """ "an" before a name read with a vowel sound first (``NMPCConfig``: en-em-pee-cee), else "a"."""
    spelled = len(name) > 1 and name[1].isupper() and name[0] in "FHLMNRSX"
    return "an" if name[:1] in "AEIOU" or spelled else "a"


class PolicyBase:
    """The base of every controller: the constructor, the batch size, SB3's predict contract.

    - The constructor ``(config=None, *, dt=1e-3, record=False, history=None, num_envs=None)``: ``dt`` (the env's
      control period, s) must be a positive number; ``config`` None is ``config_class()``, any other type raises
      ``ValueError`` naming the class expected; ``history`` is attached as given, else a new one with ``record``
      (else none). A subclass builds what it derives from the checked config in :meth:`_setup`, then the
      constructor resets it to ``num_envs``.
    - ``reset(num_envs=None)``: ``num_envs`` an integer >= 1 fixes the batch size (the state allocated by
      :meth:`_allocate`), None defers it to the next call; the history is cleared.
    - ``reset_envs(mask_or_indices)``: a boolean ``(N,)`` mask or indices in ``[0, N)``, checked; the rows go to
      :meth:`_reset_rows`.
    - ``predict(observation, state=None, episode_start=None, deterministic=True) -> (actions, None)`` on ``(14,)``
      or ``(N, 14)`` observations (:func:`check_observation`); where ``episode_start[i]`` is true env ``i`` is reset
      first, and a call whose every env starts may change the batch size. One control step: :meth:`_control`.
    - ``act(obs)`` (also ``__call__``): ``predict`` without ``episode_start``; returns the actions.
    """

    config_class: ClassVar[type[ConfigBase]] = ConfigBase
    name: ClassVar[str] = "policy"
    #: A fair entry sees only the observation (every controller but the oracle reference).
    fair: ClassVar[bool] = True

    def __init__(
        self,
        config: ConfigBase | None = None,
        *,
        dt: float = DEFAULT_DT,
        record: bool = False,
        history: ControllerHistory | None = None,
        num_envs: int | None = None,
    ) -> None:
        dt = check_number(dt, "dt (the control period, s)", positive=True, allow_str=False, type_error=ValueError)
        if config is None:
            config = self.config_class()
        if not isinstance(config, self.config_class):
            expected = self.config_class.__name__
            raise ValueError(
                f"{type(self).__name__} needs {_article(expected)} {expected}, got {type(config).__name__}"
            )
        self.config: Any = config
        #: The control period (s) of the env the controller runs in: the step of its laws.
        self.dt = float(dt)
        self.history: ControllerHistory | None = (
            history if history is not None else (ControllerHistory() if record else None)
        )
        self._num_envs: int | None = None
        self._setup()
        self.reset(num_envs)

    def _setup(self) -> None:
        """What a controller builds from its checked ``config`` and ``dt`` before its first reset (nothing here)."""
        return None

    # ------------------------------------------------------------------ state
    @property
    def num_envs(self) -> int | None:
        """Batch size the state is allocated for (None until the first call after a reset without
        num_envs)."""
        return self._num_envs

    def reset(self, num_envs: int | None = None) -> None:
        """Every env back to its initial state and the history cleared; ``num_envs`` fixes the batch size, None
        defers it to the next call (which then fixes it)."""
        if num_envs is not None:
            check_number(num_envs, "num_envs", integer=True, minimum=1, allow_str=False, type_error=ValueError)
        if self.history is not None:
            self.history.clear()
        self._num_envs = None
        if num_envs is not None:
            self._allocate(int(num_envs))

    def _allocate(self, n: int) -> None:
        """The state of ``n`` envs at its initial value (a stateless law keeps only the size)."""
        self._num_envs = n

    def _env_rows(self, envs: ArrayLike) -> NDArray[np.intp]:
        """The rows of ``envs``: a boolean ``(N,)`` mask or integer indices in ``[0, N)``; else ``ValueError``."""
        n = self._num_envs or 0
        sel = np.asarray(envs)
        if sel.dtype == bool:
            if sel.shape != (n,):
                raise ValueError(f"an env mask must have shape ({n},), got {sel.shape}")
            return np.flatnonzero(sel)
        idx = np.atleast_1d(sel).astype(np.intp)
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise ValueError(f"env indices must be in [0, {n}), got {idx.tolist()}")
        return idx

    def reset_envs(self, envs: ArrayLike) -> None:
        """Reset some envs: a boolean mask of shape ``(N,)`` or integer indices (nothing before the batch size is
        fixed)."""
        if self._num_envs is None:
            return
        idx = self._env_rows(envs)
        if idx.size:
            self._reset_rows(idx)

    def _reset_rows(self, idx: NDArray[np.intp]) -> None:
        """Back to the initial state for the envs ``idx`` (nothing here)."""
        return None

    def _batch(self, n: int, starts: NDArray[np.bool_] | None) -> None:
        """Before a step on ``n`` observations: the state allocated (first call after a reset), the batch size
        checked, the envs that start reset."""
        if self._num_envs is None:
            self._allocate(n)
        elif n != self._num_envs:
            raise ValueError(
                f"{type(self).__name__} holds state for {self._num_envs} env(s) but got {n} observation(s); "
                "call reset(num_envs=...) to change the batch size"
            )
        if starts is not None and starts.any():
            self.reset_envs(starts)

    # ------------------------------------------------------------------ protocol
    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3 ``PolicyPredictor.predict``: actions for a ``(14,)`` or ``(N, 14)`` observation.

        ``state`` is ignored and None is returned in its place (the state lives in the controller);
        ``deterministic`` is ignored (the controller is deterministic).
        """
        obs, single = check_observation(observation)
        n = obs.shape[0]
        starts = episode_starts(episode_start, n)
        if self._num_envs is not None and n != self._num_envs and starts is not None and bool(starts.all()):
            self._allocate(n)
        actions = self._control(obs, starts)
        return (actions[0] if single else actions), None

    def act(self, obs: ArrayLike) -> FloatArray:
        """The torque for a ``(14,)`` observation (shape ``(2,)``) or an ``(N, 14)`` batch (``(N, 2)``)."""
        arr, single = check_observation(obs)
        actions = self._control(arr, None)
        return actions[0] if single else actions

    def __call__(self, obs: ArrayLike) -> FloatArray:
        return self.act(obs)

    def _control(self, obs: FloatArray, starts: NDArray[np.bool_] | None) -> FloatArray:
        """One control step on the checked ``(N, 14)`` observations: the ``(N, 2)`` torques."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}(config={self.config!r}, num_envs={self._num_envs})"


class FuzzySMCController(PolicyBase, ABC):
    """Base class: sliding surface, equivalent-control fuzzy system and its law, state, SB3 predict protocol.

    Public API (the same for CSW, FSW and VUFSW):

    - ``predict(observation, state=None, episode_start=None, deterministic=True) -> (actions, None)``: SB3's
      ``PolicyPredictor`` protocol. ``observation`` of shape ``(14,)`` gives actions of shape ``(2,)``,
      ``(N, 14)`` gives ``(N, 2)``. Where ``episode_start[i]`` is true, env i's adaptive state is reset first.
      Each call advances the adaptive state by one control period.
    - ``act(obs)``: the same without ``episode_start``; returns the actions.
    - ``reset(num_envs=None)``: every estimate back to its initial value; the batch size is ``num_envs`` or, if
      None, the size of the next call. Also clears the attached history.
    - ``reset_envs(mask_or_indices)``: reset some environments only.
    - ``history``: a :class:`ControllerHistory` or None (no recording, no cost).
    - ``theta_e`` ``(N, 2, 81)``, ``omega_hat`` ``(N, 2)`` (and ``theta_s`` / ``beta`` in subclasses): the
      current estimates (read-only views); :meth:`internals` returns copies of all of them.
    - A law's subclass sets ``config_class``, ``name`` and ``kind``, derives what it needs from its config in
      :meth:`_configure` and adds its switching state; the constructor, ``(config=None, *, dt=1e-3,
      record=False, history=None, num_envs=None)``, is :class:`PolicyBase`'s (``dt``: the step of the
      explicit-Euler adaptation laws, the control period of the env it runs in).
    """

    config_class: ClassVar[type[ControllerConfig]] = ControllerConfig
    config: ControllerConfig
    name: ClassVar[str] = "base"
    #: The controller's kind in :mod:`afsmc_gym.kernels.controllers`.
    kind: ClassVar[int] = -1
    #: Whether the compensation term omega_hat is part of the control law.
    uses_omega_hat: bool = True

    def _setup(self) -> None:
        self._configure()
        c = self.config
        self.basis: ProductBasis = equivalent_control_basis(c.eq_universe, c.eq_sets)
        self._n_rules = self.basis.n_rules
        self._params = self._parameters()
        self._theta_e = np.zeros((0, 2, self._n_rules))
        self._omega_hat = np.zeros((0, 2))
        self._theta_s = np.zeros((0, 2, 0))
        self._beta = np.zeros((0, 0))
        self._bounds = np.zeros((0, 3, 2))
        self._parts = np.zeros((0, 4, 2))
        self._scratch = np.zeros(32)
        self._scratch_idx = np.zeros(16, dtype=np.int64)

    def _configure(self) -> None:
        """What a law derives from its (checked) ``config`` before the kernel's parameters are built (its switching
        partition, its compensation switch); the base law derives nothing."""
        return None

    def _parameters(self) -> FloatArray:
        """The kernel's parameter vector (layout ``P_*`` of :mod:`afsmc_gym.kernels.controllers`)."""
        c = self.config
        p = np.zeros(kc.N_PARAMS)
        part = self.basis.partitions[0]
        p[kc.P_LAM1], p[kc.P_LAM2] = c.lam
        p[kc.P_GAMMA1] = c.gamma1
        p[kc.P_GAMMA] = c.gamma
        p[kc.P_DT] = self.dt
        p[kc.P_PROJ] = float(c.projection)
        p[kc.P_EQ_LO], p[kc.P_EQ_HI], p[kc.P_EQ_W], p[kc.P_EQ_N] = part.lo, part.hi, part.width, part.n
        p[kc.P_OMEGA] = float(self.uses_omega_hat)
        return p

    def _config_bounds(self) -> FloatArray:
        """The bounds (Me, Ms, M) of the config, shape (3, 2) (zeros where a controller has none)."""
        b = np.zeros((3, 2))
        b[kc.B_ME] = self.config.Me
        return b

    # ------------------------------------------------------------------ state
    @property
    def theta_e(self) -> FloatArray:
        """Equivalent-control consequents ``theta_ei``, shape ``(N, 2, 81)`` (read-only view)."""
        return read_only(self._theta_e)

    @property
    def omega_hat(self) -> FloatArray:
        """Compensation estimates ``omega_hat_i``, shape ``(N, 2)`` (read-only view)."""
        return read_only(self._omega_hat)

    def internals(self) -> dict[str, FloatArray]:
        """Copies of all current estimates."""
        return {"theta_e": self._theta_e.copy(), "omega_hat": self._omega_hat.copy()}

    def _allocate(self, n: int) -> None:
        self._num_envs = n
        c = self.config
        self._theta_e = np.full((n, 2, self._n_rules), float(c.theta_e0))
        self._omega_hat = np.tile(np.array(c.omega_hat0), (n, 1))
        self._bounds = np.tile(self._config_bounds(), (n, 1, 1))
        self._parts = np.zeros((n, 4, 2))
        self._allocate_switching(n)

    #: The bound fields of the config that :meth:`set_env_bounds` can set env by env.
    env_bound_fields: ClassVar[tuple[str, ...]] = ("Me",)

    def set_env_bounds(self, field: str, values: ArrayLike) -> None:
        """Give every env its own value of the per-joint bound ``field`` (``"Me"``; FSW also ``"Ms"``, VUFSW
        ``"M"``), for batched parameter studies such as the bound fit of :mod:`afsmc_gym.paper.fit`.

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
        self._bounds[:, {"Me": kc.B_ME, "Ms": kc.B_MS, "M": kc.B_M}[field]] = arr

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if "_scratch" not in state:
            self._scratch, self._scratch_idx = np.zeros(32), np.zeros(16, dtype=np.int64)
        if "_params" not in state:  # pickled before the kernels: rebuild what the kernel needs
            self._params = self._parameters()
            if self._num_envs is not None:
                self._allocate(self._num_envs)

    def _reset_rows(self, idx: NDArray[np.intp]) -> None:
        c = self.config
        self._theta_e[idx] = float(c.theta_e0)
        self._omega_hat[idx] = np.array(c.omega_hat0)
        self._reset_switching(idx)

    # ------------------------------------------------------------------ protocol
    def _control(self, obs: FloatArray, starts: NDArray[np.bool_] | None) -> FloatArray:
        return self._guarded(obs, lambda: self._act(obs, starts))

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

    def _act(self, obs: FloatArray, starts: np.ndarray | None) -> FloatArray:
        n = obs.shape[0]
        self._batch(n, starts)
        before = self._record_before() if self.history is not None else None
        u = np.empty((n, 2))
        bad = kc.controller_step(self.kind, obs, self.kernel_state(), u, self._scratch, self._scratch_idx)
        if bad >= 0:
            if n == 1:
                raise ValueError(f"the observation must be finite, got {obs[0].tolist()}")
            where = np.argwhere(~np.isfinite(obs))
            raise ValueError(
                f"the observation must be finite; non-finite entries at (env, index) {where.tolist()[:10]}"
            )
        if before is not None and self.history is not None:
            parts = self._parts
            self.history.append(
                {"s": parts[:, 0], **before, "u_eq": parts[:, 1], "u_sw": parts[:, 2], "u_c": parts[:, 3], "u": u}
            )
        return u

    def kernel_state(self) -> kc.ControllerState:
        """The state as the compiled kernels take it (:data:`afsmc_gym.kernels.controllers.ControllerState`): the
        arrays themselves, advanced in place by a kernel."""
        return kc.ControllerState(
            self._params, self._theta_e, self._omega_hat, self._theta_s, self._beta, self._bounds, self._parts
        )

    def _record_before(self) -> dict[str, FloatArray]:
        """The estimates used by this step (before its update), copied, for the history."""
        return {
            "theta_e_norm": np.sqrt(np.einsum("nij,nij->ni", self._theta_e, self._theta_e)),
            "omega_hat": self._omega_hat.copy(),
            **{k: v.copy() for k, v in self._switching_record().items()},
        }

    # ------------------------------------------------------------------ subclass hooks
    def _allocate_switching(self, n: int) -> None:
        """Allocate the switching part's state for n envs at its initial value (none by default)."""
        self._theta_s = np.zeros((n, 2, 0))
        self._beta = np.zeros((n, 0))

    @abstractmethod
    def _reset_switching(self, idx: np.ndarray) -> None:
        """Reset the switching part's state of the envs ``idx``."""

    def _switching_record(self) -> dict[str, FloatArray]:
        """The switching part's estimates to record (copied by the history)."""
        return {}
