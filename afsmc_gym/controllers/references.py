"""The model-based references beside the paper's controllers: joint-space PD, computed torque (CTC) with the
nominal model, and computed torque with the true plant and the disturbance ahead (CTC-oracle, not a fair entry).

The plant (5.1)-(5.2) is ``qdd = M(q2)^{-1} (u - C(q, dq) dq) + D(t)``; ``M_n``, ``C_n`` are its nominal form
(the paper's coefficients a1..a4, :data:`afsmc_gym.config.NOMINAL_MODEL`), which PD and CTC keep on whatever plant
they run. With ``e = y_d - y`` and ``de = dy_d - dy`` from the observation:

- :class:`PDController` (``PD``): ``u = K_P e + K_D de`` with ``K_P = wn^2 M_n(q_lin)``,
  ``K_D = 2 zeta wn M_n(q_lin)``. Rule: the nominal model linearised at rest at ``q2 = q2_lin`` is
  ``qdd = M_n(q_lin)^{-1} u``, on which this PD gives ``dde + 2 zeta wn de + wn^2 e = 0`` per joint (both poles at
  ``-wn`` for ``zeta = 1``; ``tests/test_references.py`` checks the poles with python-control). No feedforward
  and no model on the trajectory: the reference's acceleration and the disturbance leave an error of order
  ``1 / wn^2``.
- :class:`CTCController` (``CTC``, and ``CTC-plain`` without its remedies): feedback linearisation with the
  nominal model, PD on the error and the reference's acceleration fed forward,

      u = M_n(q2) (ddy_d + K_D de + K_P e + K_I int e dt - d_hat) + C_n(q, dq) dq

  With the exact model and no disturbance the error obeys ``dde + K_D de + K_P e + K_I int e = 0``: gains
  ``K_D = 2 wn``, ``K_P = wn^2`` (poles of ``(s + wn)^2``), or with ``integral`` ``K_D = 3 wn``, ``K_P = 3 wn^2``,
  ``K_I = wn^3`` (``(s + wn)^3``). The disturbance enters as ``dde + ... = -(D - d_hat)``. The remedies against
  the unknown square wave: the integral action (it removes a constant offset, not a square wave's), and the
  disturbance observer (``observer_bandwidth`` L > 0): ``d_hat`` follows the acceleration the nominal model
  does not explain, ``(dq_k - dq_{k-1}) / dt - M_n^{-1}(u_{k-1} - C_n dq_{k-1})``, through a first-order filter
  of bandwidth L (one period late; it also absorbs the mismatch of a perturbed plant). ``docs/references.md``
  gives what each buys, measured.
- :class:`CTCOracleController` (``CTC-oracle``): the same law with the scenario's true ``M``, ``C`` and the
  disturbance of the coming control period in place of ``d_hat`` (``K_D = 2 wn``, ``K_P = wn^2``, no integral).
  It needs what no policy may know, so it is built from the env it runs in (``make_controller("CTC-oracle",
  env=env)``; the harness does that), carries ``fair = False``, and is a reference that is never ranked.

PD and CTC run on the compiled kernel :mod:`afsmc_gym.kernels.references`, in the same compiled closed loop as
the paper's controllers; CTC-oracle is a Python-level policy (it reads the env at every step).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.config import ConfigBase, CTCConfig, CTCOracleConfig, PDConfig, ReferenceConfig
from afsmc_gym.controllers.base import DEFAULT_DT, ControllerHistory, read_only
from afsmc_gym.dynamics import sincos
from afsmc_gym.kernels import controllers as kc
from afsmc_gym.kernels import references as kr
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.typing import FloatArray
from afsmc_gym.validation import check_number

__all__ = [
    "CTCController",
    "CTCOracleController",
    "KernelReference",
    "PDController",
    "check_observation",
    "nominal_terms",
]


def nominal_terms(q2: ArrayLike, dq: ArrayLike, a: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``M(q2)`` (..., 2, 2) and ``C(q, dq) dq`` (..., 2) of (5.2) for the coefficients ``a = [a1, a2, a3, a4]``
    (batched over leading axes; ``sin q2``, ``cos q2`` by :func:`afsmc_gym.dynamics.sincos`, as the plant)."""
    q2 = np.asarray(q2, dtype=np.float64)
    dq = np.asarray(dq, dtype=np.float64)
    a1, a2, a3, a4 = (float(v) for v in np.asarray(a, dtype=np.float64))
    s, c = sincos(q2)
    m12 = a2 + a3 * c + a4 * s
    m11 = a1 + 2.0 * a3 * c + 2.0 * a4 * s
    m = np.stack([np.stack([m11, m12], -1), np.stack([m12, np.full_like(m11, a2)], -1)], -2)
    h = a3 * s - a4 * c
    dq1, dq2 = dq[..., 0], dq[..., 1]
    cdq = np.stack([-h * dq2 * dq1 - h * (dq1 + dq2) * dq2, h * dq1 * dq1], -1)
    return m, cdq


def check_observation(observation: ArrayLike) -> tuple[FloatArray, bool]:
    """The observation as a C-contiguous float64 ``(N, 14)`` array and whether it was a single ``(14,)`` one;
    anything else raises ``ValueError`` naming the shape expected."""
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


def _episode_starts(episode_start: ArrayLike | None, n: int) -> NDArray[np.bool_] | None:
    if episode_start is None:
        return None
    starts = np.asarray(episode_start)
    if starts.ndim == 0:
        starts = starts.reshape(1)
    if starts.shape != (n,):
        raise ValueError(f"episode_start must have shape ({n},) for {n} observation(s), got {starts.shape}")
    return starts.astype(bool)


class KernelReference:
    """Base of the references that run on :mod:`afsmc_gym.kernels.references`: state per env, SB3's predict
    protocol, and the kernel state the compiled closed loop takes (``kind``, :meth:`kernel_state`).

    Public API (as :class:`~afsmc_gym.controllers.FuzzySMCController`'s): ``predict(observation, state=None,
    episode_start=None, deterministic=True) -> (actions, None)`` on ``(14,)`` or ``(N, 14)`` observations, with
    env ``i`` reset where ``episode_start[i]``; ``act(obs)``; ``reset(num_envs=None)``; ``reset_envs(mask)``;
    ``history`` (keys ``e``, ``u_feedback``, ``u_model``, ``u_disturbance``, ``u``, each (N, 2) per step) or None;
    ``integral`` (N, 2) and ``d_hat`` (N, 2) read-only views. ``fair`` is True: it sees only the observation.
    """

    config_class: ClassVar[type[ReferenceConfig]] = ReferenceConfig
    name: ClassVar[str] = "reference"
    kind: ClassVar[int] = -1
    #: A fair entry sees only the observation (the oracle does not).
    fair: ClassVar[bool] = True

    def __init__(
        self,
        config: ReferenceConfig | None = None,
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
            raise ValueError(f"{type(self).__name__} needs a {self.config_class.__name__}, got {type(config).__name__}")
        self.config = config
        self.dt = float(dt)
        self.history: ControllerHistory | None = (
            history if history is not None else (ControllerHistory() if record else None)
        )
        self._params = self._parameters()
        self._num_envs: int | None = None
        self._z = np.zeros((0, 2))
        self._mem = np.zeros((0, 2, kr.N_MEMORY))
        self._parts = np.zeros((0, 4, 2))
        self._unused3 = np.zeros((0, 2, 0))
        self._unused2 = np.zeros((0, 0))
        self._bounds = np.zeros((0, 3, 2))
        self._scratch = np.zeros(32)
        self._scratch_idx = np.zeros(16, dtype=np.int64)
        self.reset(num_envs)

    def gains(self) -> dict[str, FloatArray]:
        """The gain matrices ``K_P``, ``K_D`` (2, 2) and ``K_I`` (2,) of the law."""
        p = self._params
        return {
            "K_P": p[kr.R_KP : kr.R_KP + 4].reshape(2, 2).copy(),
            "K_D": p[kr.R_KD : kr.R_KD + 4].reshape(2, 2).copy(),
            "K_I": p[kr.R_KI : kr.R_KI + 2].copy(),
        }

    def _parameters(self) -> FloatArray:
        p = np.zeros(kr.N_REF_PARAMS)
        p[kr.R_DT] = self.dt
        p[kr.R_A : kr.R_A + 4] = self.config.model
        return p

    # ------------------------------------------------------------------ state
    @property
    def num_envs(self) -> int | None:
        """Batch size the state is allocated for (None until the first call after a reset without num_envs)."""
        return self._num_envs

    @property
    def integral(self) -> FloatArray:
        """The integral of the error ``int e dt`` per env, (N, 2) (read-only view)."""
        return read_only(self._z)

    @property
    def d_hat(self) -> FloatArray:
        """The disturbance observer's estimate of D per env, (N, 2) (read-only view; zeros without observer)."""
        return read_only(self._mem[:, :, 3])

    def internals(self) -> dict[str, FloatArray]:
        """Copies of the state."""
        return {"z": self._z.copy(), "mem": self._mem.copy()}

    def reset(self, num_envs: int | None = None) -> None:
        """Every env back to its initial state; the batch size is ``num_envs`` or the size of the next call."""
        if num_envs is not None:
            check_number(num_envs, "num_envs", integer=True, minimum=1, allow_str=False, type_error=ValueError)
            self._allocate(int(num_envs))
        else:
            self._num_envs = None
        if self.history is not None:
            self.history.clear()

    def _allocate(self, n: int) -> None:
        self._num_envs = n
        self._z = np.zeros((n, 2))
        self._mem = np.zeros((n, 2, kr.N_MEMORY))
        self._parts = np.zeros((n, 4, 2))
        self._unused3 = np.zeros((n, 2, 0))
        self._unused2 = np.zeros((n, 0))
        self._bounds = np.zeros((n, 3, 2))

    def reset_envs(self, envs: ArrayLike) -> None:
        """Reset some envs: a boolean mask of shape ``(N,)`` or integer indices."""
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
        self._z[idx] = 0.0
        self._mem[idx] = 0.0

    def kernel_state(self) -> kc.ControllerState:
        """The state as the compiled kernels take it (:data:`afsmc_gym.kernels.controllers.ControllerState`): the
        parameters, the integral in ``omega_hat``'s place, the observer's memory in ``theta_s``'s."""
        return self._params, self._unused3, self._z, self._mem, self._unused2, self._bounds, self._parts

    # ------------------------------------------------------------------ protocol
    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3 ``PolicyPredictor.predict``: actions for a ``(14,)`` or ``(N, 14)`` observation (``state`` and
        ``deterministic`` are ignored; None is returned as the state)."""
        obs, single = check_observation(observation)
        n = obs.shape[0]
        starts = _episode_starts(episode_start, n)
        if self._num_envs is not None and n != self._num_envs and starts is not None and bool(starts.all()):
            self._allocate(n)
        actions = self._act(obs, starts)
        return (actions[0] if single else actions), None

    def act(self, obs: ArrayLike) -> FloatArray:
        """The torque for a ``(14,)`` observation (shape ``(2,)``) or an ``(N, 14)`` batch (``(N, 2)``)."""
        arr, single = check_observation(obs)
        actions = self._act(arr, None)
        return actions[0] if single else actions

    __call__ = act

    def _act(self, obs: FloatArray, starts: NDArray[np.bool_] | None) -> FloatArray:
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
        u = np.empty((n, 2))
        saved = self.internals()
        bad = kc.controller_step(self.kind, obs, self.kernel_state(), u, self._scratch, self._scratch_idx)
        if bad >= 0:
            where = np.argwhere(~np.isfinite(obs))
            raise ValueError(
                f"the observation must be finite; non-finite entries at (env, index) {where.tolist()[:10]}"
            )
        if not np.isfinite(u).all():
            self._z[...], self._mem[...] = saved["z"], saved["mem"]
            rows = np.flatnonzero(~np.isfinite(u).all(axis=1))
            raise ValueError(
                f"{type(self).__name__}: non-finite torque for env(s) {rows.tolist()[:10]} (observations up to "
                f"{float(np.abs(obs).max()):.3g}); the call was undone"
            )
        if self.history is not None:
            pt = self._parts
            self.history.append(
                {"e": pt[:, 0], "u_feedback": pt[:, 1], "u_model": pt[:, 2], "u_disturbance": pt[:, 3], "u": u}
            )
        return u

    def __repr__(self) -> str:
        return f"{type(self).__name__}(config={self.config!r}, num_envs={self._num_envs})"


def _mass_matrix(a: ArrayLike, q2: float) -> FloatArray:
    m, _ = nominal_terms(np.array(q2), np.zeros(2), a)
    return m


class PDController(KernelReference):
    """Joint-space PD ``u = K_P e + K_D de``, ``K_P = wn^2 M_n(q_lin)``, ``K_D = 2 zeta wn M_n(q_lin)`` (see the
    module docstring); knob ``wn``."""

    config_class = PDConfig
    name = "PD"
    kind = kr.PD
    config: PDConfig

    def _parameters(self) -> FloatArray:
        p = super()._parameters()
        c = self.config
        m0 = _mass_matrix(c.model, c.q2_lin)
        p[kr.R_KP : kr.R_KP + 4] = (c.wn**2 * m0).ravel()
        p[kr.R_KD : kr.R_KD + 4] = (2.0 * c.zeta * c.wn * m0).ravel()
        return p


class CTCController(KernelReference):
    """Computed torque with the nominal model, integral action and a disturbance observer (see the module
    docstring); knob ``wn``; ``CTC-plain`` is the preset without either remedy."""

    config_class = CTCConfig
    name = "CTC"
    kind = kr.CTC
    config: CTCConfig

    def _parameters(self) -> FloatArray:
        p = super()._parameters()
        c = self.config
        wn = c.wn
        kd, kp, ki = (3.0 * wn, 3.0 * wn**2, wn**3) if c.integral else (2.0 * wn, wn**2, 0.0)
        p[kr.R_KP : kr.R_KP + 4] = (kp, 0.0, 0.0, kp)
        p[kr.R_KD : kr.R_KD + 4] = (kd, 0.0, 0.0, kd)
        p[kr.R_KI : kr.R_KI + 2] = ki
        p[kr.R_ALPHA] = 1.0 - math.exp(-c.observer_bandwidth * self.dt) if c.observer_bandwidth > 0.0 else 0.0
        p[kr.R_UMAX] = c.torque_limit
        return p


class CTCOracleController:
    """Computed torque with the scenario's true plant and the disturbance of the coming control period:
    ``u = M(q2) (ddy_d + 2 wn de + wn^2 e - D_k) + C(q, dq) dq`` with ``M``, ``C`` of the env's current plant
    (``env.unwrapped.params``) and ``D_k`` the mean of the env's disturbance over the plant steps of the period
    about to start (``env.unwrapped.disturbance`` at their midpoints, where the env samples a piecewise-constant
    signal).

    NOT A FAIR ENTRY (``fair = False``): it reads the env, not only the observation. It is a reference of what
    knowing the plant and the disturbance buys, labelled as such and never ranked. One env at a time (the env
    it was built on); ``predict`` follows SB3's protocol with ``(14,)`` or ``(1, 14)`` observations.
    """

    config_class: ClassVar[type[ConfigBase]] = CTCOracleConfig
    name: ClassVar[str] = "CTC-oracle"
    fair: ClassVar[bool] = False

    def __init__(
        self,
        config: CTCOracleConfig | None = None,
        *,
        env: gym.Env[Any, Any] | None = None,
        dt: float = DEFAULT_DT,
        record: bool = False,
        history: ControllerHistory | None = None,
        num_envs: int | None = None,
    ) -> None:
        from afsmc_gym.envs.tracking import TwoLinkTrackingEnv

        if env is None:
            raise ValueError(
                "CTC-oracle needs the env it runs in (it reads the scenario's plant and its disturbance, which no "
                "fair policy may know): make_controller('CTC-oracle', env=env); the harness builds it so"
            )
        base = env.unwrapped
        if not isinstance(base, TwoLinkTrackingEnv):
            raise TypeError(f"CTC-oracle needs a TwoLinkTracking env, got {type(base).__name__}")
        if num_envs not in (None, 1):
            raise ValueError(f"CTC-oracle runs one env (the one it reads), got num_envs={num_envs!r}")
        if config is None:
            config = CTCOracleConfig()
        if not isinstance(config, CTCOracleConfig):
            raise ValueError(f"CTCOracleController needs a CTCOracleConfig, got {type(config).__name__}")
        self.config = config
        self.dt = float(check_number(dt, "dt", positive=True, allow_str=False, type_error=ValueError))
        self.env = base
        self.history: ControllerHistory | None = (
            history if history is not None else (ControllerHistory() if record else None)
        )
        self._kp, self._kd = config.wn**2, 2.0 * config.wn
        self._coef_key: Any = None
        self._coef = np.zeros(4)
        self._offsets = np.zeros(0)

    def preview(self) -> FloatArray:
        """The disturbance the env applies over the control period about to start, (2,) (its plant steps'
        midpoint values, averaged)."""
        base = self.env
        n, h = base.substeps, base.h
        if self._offsets.shape[0] != n:
            self._offsets = (np.arange(n) + 0.5) * h
        t0 = base.time  # the plant step count times h, the env's own clock
        d = np.asarray(base.disturbance.value(t0 + self._offsets), dtype=np.float64)
        return d.mean(axis=0)

    def coefficients(self) -> FloatArray:
        """The true plant's a1..a4 (5.3), of the env's current episode."""
        params = self.env.params
        if params is not self._coef_key:
            self._coef = params.coefficients()
            self._coef_key = params
        return self._coef

    def reset(self, num_envs: int | None = None) -> None:
        """Nothing to reset (the law has no state); clears the history."""
        if num_envs not in (None, 1):
            raise ValueError(f"CTC-oracle runs one env, got num_envs={num_envs!r}")
        if self.history is not None:
            self.history.clear()

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3 ``PolicyPredictor.predict`` for the env the oracle was built on."""
        obs, single = check_observation(observation)
        if obs.shape[0] != 1:
            raise ValueError(f"CTC-oracle runs one env (the one it reads), got {obs.shape[0]} observations")
        _episode_starts(episode_start, 1)
        if not np.isfinite(obs).all():
            raise ValueError(f"the observation must be finite, got {obs[0].tolist()}")
        o = obs[0]
        m, cdq = nominal_terms(np.array(o[2]), o[[1, 3]], self.coefficients())
        d = self.preview()
        v = o[12:14] + self._kd * o[6:8] + self._kp * o[4:6] - d
        u = m @ v + cdq
        if self.history is not None:
            self.history.append({"e": o[None, 4:6], "d": d[None], "u": u[None]})
        return (u if single else u[None]), None

    def act(self, obs: ArrayLike) -> FloatArray:
        """The torque for one observation."""
        return self.predict(np.asarray(obs))[0]

    __call__ = act

    def __repr__(self) -> str:
        return f"CTCOracleController(config={self.config!r}, env={type(self.env).__name__})"
