"""The model-based references beside the paper's controllers: joint-space PD, computed torque (CTC) with the
nominal model, and computed torque with the true plant and the disturbance ahead (CTC-oracle, not a fair entry).

The plant (5.1)-(5.2) is ``qdd = M(q2)^{-1} (u - C(q, dq) dq) + D(t)``; ``M_n``, ``C_n`` are its nominal form
(the paper's coefficients a1..a4, :data:`afsmc_gym.config.NOMINAL_MODEL`), which PD and CTC keep on whatever plant
they run. With ``e = y_d - y`` and ``de = dy_d - dy`` from the observation:

- :class:`PDController` (``PD``): ``u = K_P e + K_D de`` with ``K_P = wn^2 M_n(q_lin)``,
  ``K_D = 2 zeta wn M_n(q_lin)``. Rule: the nominal model linearised at rest at ``q2 = q2_lin`` is
  ``qdd = M_n(q_lin)^{-1} u``, on which this PD gives ``dde + 2 zeta wn de + wn^2 e = 0`` per joint (both poles at
  ``-wn`` for ``zeta = 1``; ``tests/controllers/test_references.py`` checks the poles with python-control). No
  feedforward and no model on the trajectory: the reference's acceleration and the disturbance leave an error of order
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
from afsmc_gym.controllers.base import (
    DEFAULT_DT,
    ControllerHistory,
    PolicyBase,
    check_observation,
    episode_starts,
    read_only,
)
from afsmc_gym.dynamics import sincos
from afsmc_gym.kernels import controllers as kc
from afsmc_gym.kernels import references as kr
from afsmc_gym.typing import FloatArray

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


#: The old name of :func:`afsmc_gym.controllers.base.episode_starts`.
_episode_starts = episode_starts


class KernelReference(PolicyBase):
    """Base of the references that run on :mod:`afsmc_gym.kernels.references`: state per env, SB3's predict
    protocol, and the kernel state the compiled closed loop takes (``kind``, :meth:`kernel_state`).

    Public API (as :class:`~afsmc_gym.controllers.FuzzySMCController`'s): ``predict(observation, state=None,
    episode_start=None, deterministic=True) -> (actions, None)`` on ``(14,)`` or ``(N, 14)`` observations, with
    env ``i`` reset where ``episode_start[i]``; ``act(obs)``; ``reset(num_envs=None)``; ``reset_envs(mask)``;
    ``history`` (keys ``e``, ``u_feedback``, ``u_model``, ``u_disturbance``, ``u``, each (N, 2) per step) or None;
    ``integral`` (N, 2) and ``d_hat`` (N, 2) read-only views. ``fair`` is True: it sees only the observation.
    """

    config_class: ClassVar[type[ReferenceConfig]] = ReferenceConfig
    config: ReferenceConfig
    name: ClassVar[str] = "reference"
    kind: ClassVar[int] = -1

    def _setup(self) -> None:
        self._params = self._parameters()
        self._z = np.zeros((0, 2))
        self._mem = np.zeros((0, 2, kr.N_MEMORY))
        self._parts = np.zeros((0, 4, 2))
        self._unused3 = np.zeros((0, 2, 0))
        self._unused2 = np.zeros((0, 0))
        self._bounds = np.zeros((0, 3, 2))
        self._scratch = np.zeros(32)
        self._scratch_idx = np.zeros(16, dtype=np.int64)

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

    def _allocate(self, n: int) -> None:
        self._num_envs = n
        self._z = np.zeros((n, 2))
        self._mem = np.zeros((n, 2, kr.N_MEMORY))
        self._parts = np.zeros((n, 4, 2))
        self._unused3 = np.zeros((n, 2, 0))
        self._unused2 = np.zeros((n, 0))
        self._bounds = np.zeros((n, 3, 2))

    def _reset_rows(self, idx: NDArray[np.intp]) -> None:
        self._z[idx] = 0.0
        self._mem[idx] = 0.0

    def kernel_state(self) -> kc.ControllerState:
        """The state as the compiled kernels take it (:data:`afsmc_gym.kernels.controllers.ControllerState`): the
        parameters, the integral in ``omega_hat``'s place, the observer's memory in ``theta_s``'s."""
        return kc.ControllerState(
            self._params, self._unused3, self._z, self._mem, self._unused2, self._bounds, self._parts
        )

    # ------------------------------------------------------------------ protocol
    def _control(self, obs: FloatArray, starts: NDArray[np.bool_] | None) -> FloatArray:
        n = obs.shape[0]
        self._batch(n, starts)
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


class CTCOracleController(PolicyBase):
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
        self.env = base
        super().__init__(config, dt=dt, record=record, history=history, num_envs=num_envs)

    def _setup(self) -> None:
        self._kp, self._kd = self.config.wn**2, 2.0 * self.config.wn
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
        episode_starts(episode_start, 1)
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

    def __repr__(self) -> str:
        return f"CTCOracleController(config={self.config!r}, env={type(self.env).__name__})"
