"""DAFSMC with a fuzzy switching term (FSW), section 4.2 of the paper.

With r_i = 2 and ``s_i = de_i + lambda_i e_i`` (2.5):

    u_i = theta_ei' xi(x) + theta_si' xi_s(s_i) + omega_hat_i                              (4.13), u_ci = omega_hat_i
    d theta_ei / dt  = Proj_{||theta_ei|| <= M_ei}(gamma1 s_i xi(x))                       (4.18)
    d theta_si / dt  = Proj_{||theta_si|| <= M_si}(gamma2 s_i xi_s(s_i))                   (4.18)
    d omega_hat_i/dt = gamma s_i                                                           (4.18)

``xi_s`` is the 7-set switching basis on [-2, 2] (Table 1, rules NB..PB, shoulders) and theta_si(0) =
[-3, -2, -1, 0, 1, 2, 3]. Eq. (4.11) writes the basis at ``s_i / alpha_i(s_i)``; by default FSW uses the fixed
universe (alpha = 1), the variable universe being what defines VUFSW, and ``fsw_contracted_input=True``
switches to the literal reading. ``Proj`` is the vector projection of :mod:`afsmc_gym.controllers.base`.
"""

from __future__ import annotations

import numpy as np

from afsmc_gym.config import FSWConfig
from afsmc_gym.controllers.base import FloatArray, FuzzySMCController, read_only
from afsmc_gym.fuzzy import switching_partition
from afsmc_gym.kernels import controllers as kc

__all__ = ["FSWController"]


class FSWController(FuzzySMCController):
    """DAFSMC with FSW: control law (4.13), adaptation laws (4.18) (see the module docstring).

    Extra state: ``theta_s`` of shape ``(N, 2, 7)``; the history records it under ``"theta_s"``.
    """

    config_class = FSWConfig
    name = "FSW"
    kind = kc.FSW
    config: FSWConfig

    def _configure(self) -> None:
        self.partition = switching_partition(self.config.sw_universe, len(self.config.theta_s0))

    def _parameters(self) -> FloatArray:
        p = super()._parameters()
        c = self.config
        part = self.partition
        p[kc.P_GAMMA_SW] = c.gamma2
        p[kc.P_CONTRACT] = float(c.fsw_contracted_input)
        p[kc.P_VU_LAM], p[kc.P_VU_K] = c.vu_lambda, c.vu_k
        p[kc.P_SW_LO], p[kc.P_SW_HI], p[kc.P_SW_W], p[kc.P_SW_N] = part.lo, part.hi, part.width, part.n
        return p

    def _config_bounds(self) -> FloatArray:
        b = super()._config_bounds()
        b[kc.B_MS] = self.config.Ms
        return b

    @property
    def theta_s(self) -> FloatArray:
        """Switching consequents ``theta_si``, shape ``(N, 2, 7)`` (read-only view)."""
        return read_only(self._theta_s)

    def internals(self) -> dict[str, FloatArray]:
        return {**super().internals(), "theta_s": self._theta_s.copy()}

    def _allocate_switching(self, n: int) -> None:
        self._theta_s = np.tile(np.array(self.config.theta_s0), (n, 2, 1))
        self._beta = np.zeros((n, 0))

    env_bound_fields = ("Me", "Ms")

    def _reset_switching(self, idx: np.ndarray) -> None:
        self._theta_s[idx] = np.array(self.config.theta_s0)

    def _switching_record(self) -> dict[str, FloatArray]:
        return {"theta_s": self._theta_s}
