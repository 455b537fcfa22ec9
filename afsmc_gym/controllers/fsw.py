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
from afsmc_gym.controllers.base import ControllerHistory, FloatArray, FuzzySMCController, project_row, project_rows
from afsmc_gym.fuzzy import switching_partition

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
        # flat offset of row (env, joint) in the (N * 2 * 7,) state
        self._sw_base = np.arange(2 * n, dtype=np.intp).reshape(n, 2) * len(self.config.theta_s0)
        self._ms_rows = np.tile(np.array(self.config.Ms), n)  # the bound of each (env, joint) row
        self._ms1, self._ms2 = self.config.Ms

    env_bound_fields = ("Me", "Ms")

    def _set_env_bounds(self, field: str, arr: FloatArray) -> None:
        if field != "Ms":
            super()._set_env_bounds(field, arr)
            return
        self._ms_rows = arr.reshape(-1)
        if arr.shape[0] == 1:
            self._ms1, self._ms2 = (float(v) for v in arr[0])

    def _reset_switching(self, idx: np.ndarray) -> None:
        self._theta_s[idx] = np.array(self.config.theta_s0)

    def _switching_record(self) -> dict[str, FloatArray]:
        return {"theta_s": self._theta_s}

    def _switch_input(self, s: FloatArray) -> FloatArray:
        if self._contracted:  # contracted_input, inline (the config checks lambda and k)
            return s / (1.0 - self._vu_lambda * np.exp(-self._vu_k * s * s))
        return s

    def _switching_batch(self, s: FloatArray) -> tuple[FloatArray, Any]:
        p = self.partition  # partition.active, inline, on the flat (N * 2 * 7,) state
        t = np.clip(self._switch_input(s), p.lo, p.hi)
        t -= p.lo
        t /= p.width
        k = np.floor(t)
        np.minimum(k, p.n - 2, out=k)
        f = t - k
        a = 1.0 - f
        fidx = k.astype(np.intp)
        fidx += self._sw_base
        flat = self._theta_s.reshape(-1)
        fidx1 = fidx + 1
        v0 = flat.take(fidx)
        v1 = flat.take(fidx1)
        u_sw = v0 * a + v1 * f
        return u_sw, (fidx, fidx1, a, f, v0, v1, u_sw)

    def _adapt_switching_batch(self, s: FloatArray, pending: Any) -> None:
        fidx, fidx1, a, f, v0, v1, u_sw = pending
        dt = self.dt
        dg = dt * (self._gamma2 * s)
        flat = self._theta_s.reshape(-1)
        if self.config.projection:  # theta_s' g = gamma2 s u_sw, the two active sets of each row
            active = np.stack([v0, v1], axis=-1).reshape(-1, 2)
            step = np.stack([dg * a, dg * f], axis=-1).reshape(-1, 2)
            tg = (self._gamma2 * s * u_sw).reshape(-1)
            project_rows(flat.reshape(-1, self._theta_s.shape[2]), active, step, tg, self._ms_rows, dt)
            new = (active + step).reshape(*v0.shape, 2)
            flat[fidx] = new[..., 0]
            flat[fidx1] = new[..., 1]
            return
        flat[fidx] = v0 + dg * a
        flat[fidx1] = v1 + dg * f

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
        st0, st1 = dg * (1.0 - f), dg * f
        if self._projection:  # project_rows for one row; theta_s' g = g u
            full, c = project_row(sum(map(operator.mul, row, row)), (row[k], row[k + 1]), (st0, st1), g * u, ms, dt)
            if full != 1.0 or c != 1.0:
                row = [v * full for v in row]
                row[k] = row[k] + st0 * c
                row[k + 1] = row[k + 1] + st1 * c
                ts0[i] = row
                return
        ts0[i, k] = row[k] + st0
        ts0[i, k + 1] = row[k + 1] + st1
