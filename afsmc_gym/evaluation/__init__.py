"""Evaluation harness: run policies on the paper's scenario, tabulate IAE/ITAE/ISV, draw Figures 1-4.

- :func:`evaluate` runs policies (controller names, :class:`ControllerSpec`, :class:`AgentSpec`,
  :class:`PolicyObject`) and returns an :class:`Evaluation` (an :class:`IndexTable` and one :class:`Rollout`
  per policy).
- :func:`write_results` writes ``results.json`` / ``.csv`` / ``.md`` and the PNG figures, atomically.
- :func:`paper_table` gives the paper's Tables 2 and 3 in the same layout.

``CONTROLLER_NAMES``, ``JOINTS``, ``INDICES`` and ``atomic_write`` are re-exported from :mod:`afsmc_gym.vocabulary`.
"""

from afsmc_gym.evaluation.harness import PAPER_HORIZONS, Evaluation, default_jobs, evaluate, run_spec
from afsmc_gym.evaluation.indices import IndexTable, horizon_key
from afsmc_gym.evaluation.paper import paper_table, paper_value
from afsmc_gym.evaluation.policies import (
    AGENT_LOADER_GROUP,
    AgentSpec,
    ControllerSpec,
    PolicyObject,
    agent_loader_names,
    discover_agents,
    load_agent,
    register_agent_loader,
    resolve_specs,
    sb3_available,
    sb3_missing,
    unregister_agent_loader,
)
from afsmc_gym.evaluation.results import write_figures, write_results
from afsmc_gym.evaluation.rollout import Rollout, simulate
from afsmc_gym.vocabulary import CONTROLLER_NAMES, INDICES, JOINTS, atomic_write

__all__ = [
    "AGENT_LOADER_GROUP",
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
    "agent_loader_names",
    "atomic_write",
    "default_jobs",
    "discover_agents",
    "evaluate",
    "horizon_key",
    "load_agent",
    "paper_table",
    "paper_value",
    "register_agent_loader",
    "resolve_specs",
    "run_spec",
    "sb3_available",
    "sb3_missing",
    "simulate",
    "unregister_agent_loader",
    "write_figures",
    "write_results",
]
