"""The engine: policies by spec, one closed loop for every policy kind, the paper's indices and tables.

- :mod:`~afsmc_gym.sim.policies`: :class:`ControllerSpec`, :class:`AgentSpec`, :class:`PolicyObject` and
  :func:`build` (a policy and the env it runs in), :func:`resolve_specs`, :func:`discover_agents`.
- :mod:`~afsmc_gym.sim.rollout`: :func:`simulate` and :class:`Rollout` (one episode, recorded), the compiled
  closed loop of :mod:`~afsmc_gym.sim.closed_loop` where the policy has a kernel.
- :mod:`~afsmc_gym.sim.indices`: :class:`IndexTable` (IAE, ITAE, ISV per horizon, policy, joint) and
  :func:`paper_distance`.
- :mod:`~afsmc_gym.sim.paper_tables`: the paper's Tables 2 and 3.
- :mod:`~afsmc_gym.sim.harness`: :func:`evaluate` (many policies, side by side, in worker processes).

The engine imports no app: the report, the figures and the files are :mod:`afsmc_gym.paper`'s.
"""

from afsmc_gym.agents import (
    AGENT_LOADER_GROUP,
    agent_loader_names,
    load_agent,
    register_agent_loader,
    sb3_available,
    sb3_missing,
    unregister_agent_loader,
)
from afsmc_gym.sim.harness import PAPER_HORIZONS, Evaluation, default_jobs, evaluate, run_spec
from afsmc_gym.sim.indices import IndexTable, horizon_key, paper_distance
from afsmc_gym.sim.paper_tables import paper_table, paper_value
from afsmc_gym.sim.policies import AgentSpec, ControllerSpec, PolicyObject, discover_agents, resolve_specs
from afsmc_gym.sim.rollout import Rollout, simulate

__all__ = [
    "AGENT_LOADER_GROUP",
    "PAPER_HORIZONS",
    "AgentSpec",
    "ControllerSpec",
    "Evaluation",
    "IndexTable",
    "PolicyObject",
    "Rollout",
    "agent_loader_names",
    "default_jobs",
    "discover_agents",
    "evaluate",
    "horizon_key",
    "load_agent",
    "paper_distance",
    "paper_table",
    "paper_value",
    "register_agent_loader",
    "resolve_specs",
    "run_spec",
    "sb3_available",
    "sb3_missing",
    "simulate",
    "unregister_agent_loader",
]
