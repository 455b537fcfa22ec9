"""DAFSMC with a classical switching term (CSW): the comparison controller of the paper's section 5, ref.
[21].

Boulkroune et al. [21] (the paper does not print its law). Reading (DESIGN.md), with r_i = 2:

    s_i   = de_i + lambda_i e_i                                                            (2.5)
    u_i   = theta_ei' xi(x) + eta_i sign(s_i) [+ k0 s_i] [+ omega_hat_i]                   (4.2) with (4.9)
    d theta_ei / dt = Proj_{||theta_ei|| <= M_ei}(gamma1 s_i xi(x))                        (4.18), first line
    d omega_hat_i / dt = gamma s_i           (only with ``csw_omega_hat=True``)            (4.18), last line

with ``sign(0) = 0``, eta = (13, 6), and the projection of :mod:`afsmc_gym.controllers.base`. The bracketed
terms are switches of :class:`~afsmc_gym.config.CSWConfig` (defaults: ``k0 = 0``, ``csw_omega_hat = False``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from afsmc_gym.config import CSWConfig
from afsmc_gym.controllers.base import ControllerHistory, FloatArray, FuzzySMCController

__all__ = ["CSWController"]


class CSWController(FuzzySMCController):
    """DAFSMC with classical switching, ref. [21]: ``u_i = theta_ei' xi(x) + eta_i sign(s_i)`` (see module
    doc).

    The history's ``u_sw`` is ``eta_i sign(s_i) + k0 s_i`` and ``u_c`` is ``omega_hat_i`` (0 unless
    ``csw_omega_hat``).
    """

    config_class = CSWConfig
    name = "CSW"
    config: CSWConfig

    def __init__(
        self,
        config: CSWConfig | None = None,
        *,
        record: bool = False,
        history: ControllerHistory | None = None,
        num_envs: int | None = None,
    ) -> None:
        super().__init__(config, record=record, history=history, num_envs=num_envs)
        c = self.config
        self.uses_omega_hat = bool(c.csw_omega_hat)
        self._eta = np.array(c.eta)
        self._eta1, self._eta2 = c.eta
        self._k0 = float(c.k0)

    def _allocate_switching(self, n: int) -> None:
        pass

    def _reset_switching(self, idx: np.ndarray) -> None:
        pass

    def _switching_batch(self, s: FloatArray) -> tuple[FloatArray, Any]:
        return self._eta * np.sign(s) + self._k0 * s, None

    def _adapt_switching_batch(self, s: FloatArray, pending: Any) -> None:
        pass

    def _switching_scalar(self, s1: float, s2: float) -> tuple[float, float, Any]:
        k0 = self._k0
        sg1 = float((s1 > 0) - (s1 < 0))
        sg2 = float((s2 > 0) - (s2 < 0))
        return self._eta1 * sg1 + k0 * s1, self._eta2 * sg2 + k0 * s2, None

    def _adapt_switching_scalar(self, s1: float, s2: float, pending: Any) -> None:
        pass
