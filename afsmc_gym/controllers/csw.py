"""DAFSMC with a classical switching term (CSW): the comparison controller of the paper's section 5, ref. [21].

Boulkroune et al. [21] (the paper does not print its law). Reading (``docs/readings.md``, "CSW: the law of ref.
[21]"), with r_i = 2:

    s_i   = de_i + lambda_i e_i                                                            (2.5)
    u_i   = theta_ei' xi(x) + eta_i sign(s_i) [+ k0 s_i] [+ omega_hat_i]                   (4.2) with (4.9)
    d theta_ei / dt = Proj_{||theta_ei|| <= M_ei}(gamma1 s_i xi(x))                        (4.18), first line
    d omega_hat_i / dt = gamma s_i           (only with ``csw_omega_hat=True``)            (4.18), last line

with ``sign(0) = 0``, eta = (13, 6), and the projection of :mod:`afsmc_gym.controllers.base`. The bracketed
terms are switches of :class:`~afsmc_gym.config.CSWConfig` (defaults: ``k0 = 0``, ``csw_omega_hat = False``).
"""

from __future__ import annotations

import numpy as np

from afsmc_gym.config import CSWConfig
from afsmc_gym.controllers.base import FloatArray, FuzzySMCController
from afsmc_gym.kernels import controllers as kc

__all__ = ["CSWController"]


class CSWController(FuzzySMCController):
    """DAFSMC with classical switching, ref. [21]: ``u_i = theta_ei' xi(x) + eta_i sign(s_i)`` (see module
    doc).

    The history's ``u_sw`` is ``eta_i sign(s_i) + k0 s_i`` and ``u_c`` is ``omega_hat_i`` (0 unless
    ``csw_omega_hat``).
    """

    config_class = CSWConfig
    name = "CSW"
    kind = kc.CSW
    config: CSWConfig

    def _configure(self) -> None:
        self.uses_omega_hat = bool(self.config.csw_omega_hat)

    def _parameters(self) -> FloatArray:
        p = super()._parameters()
        c = self.config
        p[kc.P_ETA1], p[kc.P_ETA2] = c.eta
        p[kc.P_K0] = c.k0
        return p

    def _reset_switching(self, idx: np.ndarray) -> None:
        pass
