"""Evaluation harness: run policies on the paper's scenario, tabulate IAE/ITAE/ISV, draw Figures 1-4.

- :func:`evaluate` runs policies (controller names, :class:`ControllerSpec`, :class:`AgentSpec`,
  :class:`PolicyObject`) and returns an :class:`Evaluation` (an :class:`IndexTable` and one :class:`Rollout`
  per policy).
- :func:`write_results` writes ``results.json`` / ``.csv`` / ``.md`` and the PNG figures, atomically.
- :func:`paper_table` gives the paper's Tables 2 and 3 in the same layout.
"""

from afsmc_gym.evaluation.harness import PAPER_HORIZONS, Evaluation, default_jobs, evaluate, run_spec
from afsmc_gym.evaluation.indices import INDICES, JOINTS, IndexTable, horizon_key
from afsmc_gym.evaluation.paper import paper_table, paper_value
from afsmc_gym.evaluation.policies import (
    CONTROLLER_NAMES,
    AgentSpec,
    ControllerSpec,
    PolicyObject,
    discover_agents,
    resolve_specs,
    sb3_available,
)
from afsmc_gym.evaluation.results import atomic_write, write_figures, write_results
from afsmc_gym.evaluation.rollout import Rollout, simulate

__all__ = [
    "CONTROLLER_NAMES",
    "INDICES",
    "JOINTS",
    "PAPER_HORIZONS",
    "AgentSpec",
    "ControllerSpec",
    "Evaluation",
    "IndexTable",
    "PolicyObject",
    "Rollout",
    "atomic_write",
    "default_jobs",
    "discover_agents",
    "evaluate",
    "horizon_key",
    "paper_table",
    "paper_value",
    "resolve_specs",
    "run_spec",
    "sb3_available",
    "simulate",
    "write_figures",
    "write_results",
]
