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

import numpy as np

from afsmc_gym.config import VUFSWConfig
from afsmc_gym.controllers.base import FloatArray, FuzzySMCController, read_only
from afsmc_gym.fuzzy import switching_partition
from afsmc_gym.kernels import controllers as kc

__all__ = ["VUFSWController"]


class VUFSWController(FuzzySMCController):
    """DAFSMC with VUFSW: control law (4.24), adaptation laws (4.29) (see the module docstring).

    Extra state: ``beta`` of shape ``(N, 2)``; the history records it under ``"beta"``.
    """

    config_class = VUFSWConfig
    name = "VUFSW"
    kind = kc.VUFSW
    config: VUFSWConfig

    def _configure(self) -> None:
        self.partition = switching_partition(self.config.sw_universe, len(self.config.theta_s0))
        self._ts = np.array(self.config.theta_s0)

    def _parameters(self) -> FloatArray:
        p = super()._parameters()
        c = self.config
        part = self.partition
        p[kc.P_GAMMA_SW] = c.gamma3
        p[kc.P_VU_LAM], p[kc.P_VU_K] = c.vu_lambda, c.vu_k
        p[kc.P_SW_LO], p[kc.P_SW_HI], p[kc.P_SW_W], p[kc.P_SW_N] = part.lo, part.hi, part.width, part.n
        return np.concatenate([p, self._ts])

    def _config_bounds(self) -> FloatArray:
        b = super()._config_bounds()
        b[kc.B_M] = self.config.M
        return b

    @property
    def beta(self) -> FloatArray:
        """Output scaling factors ``beta_i``, shape ``(N, 2)`` (read-only view)."""
        return read_only(self._beta)

    @property
    def theta_s(self) -> FloatArray:
        """The fixed switching consequents ``theta_si``, shape ``(7,)`` (the same for both joints)."""
        return read_only(self._ts)

    def internals(self) -> dict[str, FloatArray]:
        return {**super().internals(), "beta": self._beta.copy()}

    def _allocate_switching(self, n: int) -> None:
        self._theta_s = np.zeros((n, 2, 0))
        self._beta = np.tile(np.array(self.config.beta0), (n, 1))

    env_bound_fields = ("Me", "M")

    def _reset_switching(self, idx: np.ndarray) -> None:
        self._beta[idx] = np.array(self.config.beta0)

    def _switching_record(self) -> dict[str, FloatArray]:
        return {"beta": self._beta}
