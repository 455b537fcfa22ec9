"""The paper app: Tables 2-3 and Figures 1-4 as files, the readings study and the fit, the report.

- :mod:`~afsmc_gym.paper.results`: :func:`write_results` (``results.json``/``.csv``/``.md`` and the figures).
- :mod:`~afsmc_gym.paper.plotting`: :func:`plot_quantity` (Figures 1-4), :func:`plot_ratios`, :func:`plot_grid`.
- :mod:`~afsmc_gym.paper.report`: :func:`build_report` (``docs/reproduction.md``).
- :mod:`~afsmc_gym.paper.fit` and :mod:`~afsmc_gym.paper.fit_report`: the fitted bound of ``VUFSW-fit``.
- :mod:`~afsmc_gym.paper.bound`: the clairvoyant bound, the least IAE any controller could reach under per-joint
  ISV budgets, by open-loop optimal control with the true plant and the known disturbance (CasADi, extra ``[mpc]``).
- :mod:`~afsmc_gym.paper.pareto`: Pareto dominance over IAE-ISV points, as pure functions.
- :mod:`~afsmc_gym.paper.front`: ``afsmc-gym front``, every family swept along its trade-off on the IAE-ISV plane
  with the bound as its floor (docs/front.md).

Submodules are imported on use: ``import afsmc_gym.paper`` stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["build_report", "plot_grid", "plot_quantity", "plot_ratios", "write_figures", "write_results"]

_HOME = {
    "build_report": "afsmc_gym.paper.report",
    "plot_grid": "afsmc_gym.paper.plotting",
    "plot_quantity": "afsmc_gym.paper.plotting",
    "plot_ratios": "afsmc_gym.paper.plotting",
    "write_figures": "afsmc_gym.paper.results",
    "write_results": "afsmc_gym.paper.results",
}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        return getattr(importlib.import_module(_HOME[name]), name)
    raise AttributeError(f"module 'afsmc_gym.paper' has no attribute {name!r}")
