"""DAFSMC with a variable-universe fuzzy switching term (VUFSW), section 4.3 of the paper.

With r_i = 2 and ``s_i = de_i + lambda_i e_i`` (2.5):

    u_i = theta_ei' xi(x) + beta_i zeta_s(s_i)' theta_si + omega_hat_i                     (4.24)
    d theta_ei / dt  = Proj_{||theta_ei|| <= M_ei}(gamma1 s_i xi(x))                       (4.29)
    d beta_i / dt    = gamma3 s_i theta_si' zeta_s(s_i), set to 0 when |beta_i| >= M_i and
                       the update points outward (sign(beta_i) * update > 0)               (4.29)
    d omega_hat_i/dt = gamma s_i                                                           (4.29)

``zeta_s(s) = xi_s(s / alpha(s))`` is the 7-set switching basis on [-2, 2] (Table 1, shoulders) evaluated on
the contracted universe, ``alpha(s) = 1 - lambda exp(-k s^2)`` (3.4)-(3.5), lambda = 0.95, k = 1 (section 5).
theta_si stays at its initial value [-3, -2, -1, 0, 1, 2, 3]; beta(0) = diag(5, 1) with M = (2, 2) (beta_1
starts outside its bound and, by the rule above, can then only shrink).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from afsmc_gym.config import VUFSWConfig
from afsmc_gym.controllers.base import ControllerHistory, FloatArray, FuzzySMCController
from afsmc_gym.fuzzy import switching_partition

__all__ = ["VUFSWController"]


class VUFSWController(FuzzySMCController):
    """DAFSMC with VUFSW: control law (4.24), adaptation laws (4.29) (see the module docstring).

    Extra state: ``beta`` of shape ``(N, 2)``; the history records it under ``"beta"``.
    """

    config_class = VUFSWConfig
    name = "VUFSW"
    config: VUFSWConfig

    def __init__(
        self,
        config: VUFSWConfig | None = None,
        *,
        record: bool = False,
        history: ControllerHistory | None = None,
        num_envs: int | None = None,
    ) -> None:
        if config is not None and not isinstance(config, VUFSWConfig):
            raise ValueError(f"{type(self).__name__} needs a VUFSWConfig, got {type(config).__name__}")
        self._beta = np.zeros((0, 2))
        super().__init__(config, record=record, history=history, num_envs=num_envs)
        c = self.config
        self.partition = switching_partition(c.sw_universe, len(c.theta_s0))
        self._ts = np.array(c.theta_s0)
        self._ts_list = list(c.theta_s0)
        self._gamma3 = float(c.gamma3)
        self._m = np.array(c.M)
        self._m1, self._m2 = c.M
        self._vu_lambda = float(c.vu_lambda)
        self._vu_k = float(c.vu_k)

    @property
    def beta(self) -> FloatArray:
        """Output scaling factors ``beta_i``, shape ``(N, 2)`` (read-only view)."""
        v = self._beta.view()
        v.flags.writeable = False
        return v

    @property
    def theta_s(self) -> FloatArray:
        """The fixed switching consequents ``theta_si``, shape ``(7,)`` (the same for both joints)."""
        v = self._ts.view()
        v.flags.writeable = False
        return v

    def internals(self) -> dict[str, FloatArray]:
        return {**super().internals(), "beta": self._beta.copy()}

    def _allocate_switching(self, n: int) -> None:
        self._beta = np.tile(np.array(self.config.beta0), (n, 1))
        self._m = np.array(self.config.M)
        self._m1, self._m2 = self.config.M

    env_bound_fields = ("Me", "M")

    def _set_env_bounds(self, field: str, arr: FloatArray) -> None:
        if field != "M":
            super()._set_env_bounds(field, arr)
            return
        self._m = arr
        if arr.shape[0] == 1:
            self._m1, self._m2 = (float(v) for v in arr[0])

    def _reset_switching(self, idx: np.ndarray) -> None:
        self._beta[idx] = np.array(self.config.beta0)

    def _switching_record(self) -> dict[str, FloatArray]:
        return {"beta": self._beta}

    def _switching_batch(self, s: FloatArray) -> tuple[FloatArray, Any]:
        # partition.active(contracted_input(s)), inline (the config checks lambda and k)
        p = self.partition
        t = np.clip(s / (1.0 - self._vu_lambda * np.exp(-self._vu_k * s * s)), p.lo, p.hi)
        t -= p.lo
        t /= p.width
        k = np.floor(t)
        np.minimum(k, p.n - 2, out=k)
        f = t - k
        ki = k.astype(np.intp)
        ts = self._ts
        phi = ts.take(ki) * (1.0 - f) + ts.take(ki + 1) * f  # zeta_s(s)' theta_s, (N, 2)
        return self._beta * phi, phi

    def _adapt_switching_batch(self, s: FloatArray, pending: Any) -> None:
        raw = self._gamma3 * s * pending
        if self.config.projection:
            b = self._beta
            outward = (np.abs(b) >= self._m) & (np.sign(b) * raw > 0)
            if outward.any():
                raw[outward] = 0.0
        raw *= self.dt
        self._beta += raw

    def _phi1(self, s: float) -> float:
        z = s / (1.0 - self._vu_lambda * math.exp(-self._vu_k * s * s))
        k, f = self.partition.active_scalar(z)
        ts = self._ts_list
        return ts[k] * (1.0 - f) + ts[k + 1] * f

    def _switching_scalar(self, s1: float, s2: float) -> tuple[float, float, Any]:
        b1, b2 = self._beta[0].tolist()
        p1 = self._phi1(s1)
        p2 = self._phi1(s2)
        return b1 * p1, b2 * p2, (b1, b2, p1, p2)

    def _adapt_switching_scalar(self, s1: float, s2: float, pending: Any) -> None:
        b1, b2, p1, p2 = pending
        r1 = self._gamma3 * s1 * p1
        r2 = self._gamma3 * s2 * p2
        if self.config.projection:
            if abs(b1) >= self._m1 and ((b1 > 0) - (b1 < 0)) * r1 > 0:
                r1 = 0.0
            if abs(b2) >= self._m2 and ((b2 > 0) - (b2 < 0)) * r2 > 0:
                r2 = 0.0
        bt = self._beta[0]
        bt[0] = b1 + self.dt * r1
        bt[1] = b2 + self.dt * r2
