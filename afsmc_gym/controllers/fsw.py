"""DAFSMC with a fuzzy switching term (FSW), section 4.2 of the paper.

With r_i = 2 and ``s_i = de_i + lambda_i e_i`` (2.5):

    u_i = theta_ei' xi(x) + theta_si' xi_s(s_i) + omega_hat_i                              (4.13), u_ci =
    omega_hat_i d theta_ei / dt  = Proj_{||theta_ei|| <= M_ei}(gamma1 s_i xi(x))                       (4.18)
    d theta_si / dt  = Proj_{||theta_si|| <= M_si}(gamma2 s_i xi_s(s_i))                   (4.18)
    d omega_hat_i/dt = gamma s_i                                                           (4.18)

``xi_s`` is the 7-set switching basis on [-2, 2] (Table 1, rules NB..PB, shoulders) and theta_si(0) =
[-3, -2, -1, 0, 1, 2, 3]. Eq. (4.11) writes the basis at ``s_i / alpha_i(s_i)``; by default FSW uses the fixed
universe (alpha = 1), the variable universe being what defines VUFSW, and ``fsw_contracted_input=True``
switches to the literal reading. ``Proj`` is the vector projection of :mod:`afsmc_gym.controllers.base`.
"""

from __future__ import annotations

import math
import operator
from typing import Any

import numpy as np

from afsmc_gym.config import FSWConfig
from afsmc_gym.controllers.base import ControllerHistory, FloatArray, FuzzySMCController
from afsmc_gym.fuzzy import contracted_input, switching_partition

__all__ = ["FSWController"]


class FSWController(FuzzySMCController):
    """DAFSMC with FSW: control law (4.13), adaptation laws (4.18) (see the module docstring).

    Extra state: ``theta_s`` of shape ``(N, 2, 7)``; the history records it under ``"theta_s"``.
    """

    config_class = FSWConfig
    name = "FSW"
    config: FSWConfig

    def __init__(
        self,
        config: FSWConfig | None = None,
        *,
        record: bool = False,
        history: ControllerHistory | None = None,
        num_envs: int | None = None,
    ) -> None:
        if config is not None and not isinstance(config, FSWConfig):
            raise ValueError(f"{type(self).__name__} needs a FSWConfig, got {type(config).__name__}")
        self._theta_s = np.zeros((0, 2, 7))
        super().__init__(config, record=record, history=history, num_envs=num_envs)
        c = self.config
        self.partition = switching_partition(c.sw_universe, len(c.theta_s0))
        self._gamma2 = float(c.gamma2)
        self._ms = np.array(c.Ms)
        self._ms1, self._ms2 = c.Ms
        self._contracted = bool(c.fsw_contracted_input)
        self._vu_lambda = float(c.vu_lambda)
        self._vu_k = float(c.vu_k)

    @property
    def theta_s(self) -> FloatArray:
        """Switching consequents ``theta_si``, shape ``(N, 2, 7)`` (read-only view)."""
        v = self._theta_s.view()
        v.flags.writeable = False
        return v

    def internals(self) -> dict[str, FloatArray]:
        return {**super().internals(), "theta_s": self._theta_s.copy()}

    def _allocate_switching(self, n: int) -> None:
        self._theta_s = np.tile(np.array(self.config.theta_s0), (n, 2, 1))

    def _reset_switching(self, idx: np.ndarray) -> None:
        self._theta_s[idx] = np.array(self.config.theta_s0)

    def _switching_record(self) -> dict[str, FloatArray]:
        return {"theta_s": self._theta_s}

    def _switch_input(self, s: FloatArray) -> FloatArray:
        return contracted_input(s, self._vu_lambda, self._vu_k) if self._contracted else s

    def _switching_batch(self, s: FloatArray) -> tuple[FloatArray, Any]:
        k, f = self.partition.active(self._switch_input(s))  # (N, 2)
        kk = np.stack([k, k + 1], axis=-1)  # (N, 2, 2)
        ww = np.stack([1.0 - f, f], axis=-1)
        vals = np.take_along_axis(self._theta_s, kk, axis=2)
        u_sw = np.einsum("nij,nij->ni", vals, ww)
        return u_sw, (kk, ww, u_sw)

    def _adapt_switching_batch(self, s: FloatArray, pending: Any) -> None:
        kk, ww, u_sw = pending
        dt = self.dt
        gs = self._gamma2 * s
        ts = self._theta_s
        if self.config.projection:
            tg = gs * u_sw  # theta_s' g with g = gamma2 s xi_s
            nrm2 = np.einsum("nij,nij->ni", ts, ts)
            active = (np.sqrt(nrm2) >= self._ms) & (tg > 0) & (nrm2 > 0)
            if active.any():
                factor = 1.0 - dt * np.where(active, tg / np.where(nrm2 > 0, nrm2, 1.0), 0.0)
                ts *= factor[:, :, None]
        vals = np.take_along_axis(ts, kk, axis=2)
        np.put_along_axis(ts, kk, vals + dt * gs[:, :, None] * ww, axis=2)

    def _active1(self, s: float) -> tuple[int, float]:
        if self._contracted:
            s = s / (1.0 - self._vu_lambda * math.exp(-self._vu_k * s * s))
        return self.partition.active_scalar(s)

    def _switching_scalar(self, s1: float, s2: float) -> tuple[float, float, Any]:
        r1, r2 = self._theta_s[0].tolist()
        k1, f1 = self._active1(s1)
        k2, f2 = self._active1(s2)
        u1 = r1[k1] * (1.0 - f1) + r1[k1 + 1] * f1
        u2 = r2[k2] * (1.0 - f2) + r2[k2 + 1] * f2
        return u1, u2, ((r1, k1, f1, u1), (r2, k2, f2, u2))

    def _adapt_switching_scalar(self, s1: float, s2: float, pending: Any) -> None:
        (r1, k1, f1, u1), (r2, k2, f2, u2) = pending
        ts0 = self._theta_s[0]
        self._adapt_row(ts0, 0, r1, k1, f1, u1, s1, self._ms1)
        self._adapt_row(ts0, 1, r2, k2, f2, u2, s2, self._ms2)

    def _adapt_row(
        self, ts0: FloatArray, i: int, row: list[float], k: int, f: float, u: float, s: float, ms: float
    ) -> None:
        dt = self.dt
        g = self._gamma2 * s
        dg = dt * g
        tg = g * u  # theta_s' g with g = gamma2 s xi_s
        if tg > 0 and self._projection:
            n2 = sum(map(operator.mul, row, row))
            if n2 > 0 and math.sqrt(n2) >= ms:
                fac = 1.0 - dt * (tg / n2)
                row = [v * fac for v in row]
                row[k] = row[k] + dg * (1.0 - f)
                row[k + 1] = row[k + 1] + dg * f
                ts0[i] = row
                return
        ts0[i, k] = row[k] + dg * (1.0 - f)
        ts0[i, k + 1] = row[k + 1] + dg * f
