"""Deprecated: the evaluation harness moved to :mod:`afsmc_gym.sim` (the engine) and :mod:`afsmc_gym.paper` (the
files and figures); the agent-loader registry to :mod:`afsmc_gym.agents`. This package re-exports the old names
for one minor version (CHANGELOG.md): ``afsmc_gym.evaluation.X`` is the new module itself."""

import warnings

from afsmc_gym.agents import (
    AGENT_LOADER_GROUP,
    agent_loader_names,
    load_agent,
    register_agent_loader,
    sb3_available,
    sb3_missing,
    unregister_agent_loader,
)
from afsmc_gym.paper.results import write_figures, write_results
from afsmc_gym.sim import (
    PAPER_HORIZONS,
    AgentSpec,
    ControllerSpec,
    Evaluation,
    IndexTable,
    PolicyObject,
    Rollout,
    default_jobs,
    discover_agents,
    evaluate,
    horizon_key,
    paper_table,
    paper_value,
    resolve_specs,
    run_spec,
    simulate,
)
from afsmc_gym.vocabulary import CONTROLLER_NAMES, INDICES, JOINTS, atomic_write

warnings.warn(
    "afsmc_gym.evaluation moved to afsmc_gym.sim and afsmc_gym.paper; the old path goes in afsmc-gym 0.7",
    DeprecationWarning,
    stacklevel=2,
)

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
