"""What the harness can evaluate: the paper's controllers by name, SB3 agents by path, or any policy object.

Specs are small picklable descriptions, so that runs can go to worker processes; :func:`build` turns one into a
policy and the env to run it on. A controller's ``dt`` is always set to the env's control period (the
adaptation laws are integrated over the control period).

Agents are loaded by an :class:`~afsmc_gym.vocabulary.AgentLoader`, found without importing any training package
by name: one given to :func:`register_agent_loader` in this process, or else one that an installed distribution
declares in the entry-point group :data:`AGENT_LOADER_GROUP`. The repository declares its SB3 loader there
(pyproject.toml)::

    [project.entry-points."afsmc_gym.agent_loaders"]
    sb3 = "baselines.agents:load_agent"
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

from afsmc_gym.agents import (
    AGENT_LOADER_GROUP,
    SB3_LOADER,
    agent_loader,
    agent_loader_names,
    load_agent,
    register_agent_loader,
    registered_agent_loaders,
    sb3_available,
    sb3_missing,
    unregister_agent_loader,
)
from afsmc_gym.config import ControllerConfig, config_class
from afsmc_gym.typing import PolicyPredictor
from afsmc_gym.vocabulary import CONTROLLER_NAMES, ORACLE_NAMES, canonical_name

__all__ = [
    "AGENT_LOADER_GROUP",
    "SB3_LOADER",
    "AgentSpec",
    "BuiltPolicy",
    "ControllerSpec",
    "PolicyObject",
    "PolicySpec",
    "agent_loader",
    "agent_loader_names",
    "build",
    "discover_agents",
    "load_agent",
    "register_agent_loader",
    "registered_agent_loaders",
    "resolve_specs",
    "sb3_available",
    "sb3_missing",
    "unregister_agent_loader",
]


@dataclass(frozen=True)
class ControllerSpec:
    """One of the controllers: ``name`` ("CSW", "FSW", "VUFSW", "VUFSW-fit", case-insensitive), an optional
    config (default: the paper's, section 5, or the preset's), field ``overrides`` and the ``label`` it is
    reported under (default: the canonical name)."""

    name: str
    config: ControllerConfig | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    label: str | None = None

    def __post_init__(self) -> None:
        canonical = canonical_name(self.name, "policy")
        object.__setattr__(self, "name", canonical)
        if "dt" in self.overrides:
            raise ValueError(
                "a controller's dt is set by the harness to the env's control period; "
                "set control_period instead of overriding dt"
            )
        cls = config_class(canonical)
        if self.config is not None and not isinstance(self.config, cls):
            raise ValueError(f"{canonical} needs a {cls.__name__}, got {type(self.config).__name__}")

    @property
    def display(self) -> str:
        return self.label or self.name


@dataclass(frozen=True)
class AgentSpec:
    """A trained agent, loaded from ``path`` by :func:`load_agent`; reported under the agent's own name unless
    ``label`` is given. An ``optional`` agent (one found by :func:`discover_agents`)
    that fails to load or run is skipped with a warning instead of failing the evaluation."""

    path: str
    label: str | None = None
    optional: bool = False

    @property
    def display(self) -> str:
        return self.label or Path(self.path).name


@dataclass(frozen=True)
class PolicyObject:
    """Any object with SB3's ``predict``, acting on the raw observation and torque of ``TwoLinkTracking-v0``
    (it must be picklable to run in a worker process)."""

    name: str
    policy: Any

    @property
    def display(self) -> str:
        return self.name


PolicySpec = ControllerSpec | AgentSpec | PolicyObject


@dataclass
class BuiltPolicy:
    """A policy ready to run: the predictor, its env, and whether the policy sees the env's own observation."""

    name: str
    policy: PolicyPredictor
    env: gym.Env[Any, Any]
    raw_observation: bool
    lam: tuple[float, float] = (5.0, 5.0)
    meta: dict[str, Any] = field(default_factory=dict)


def build(
    spec: PolicySpec, horizon: float, control_period: float = 1e-3, substeps: int = 1, **env_kwargs: Any
) -> BuiltPolicy:
    """The policy and env for ``spec``, with the env's horizon ``horizon`` seconds."""
    if isinstance(spec, AgentSpec):
        agent = load_agent(spec.path)
        env = agent.make_env(horizon)
        base = env.unwrapped
        meta = {"agent_path": spec.path, "agent_control_period": getattr(base, "control_period", None)}
        return BuiltPolicy(spec.label or str(agent.name), agent, env, raw_observation=False, meta=meta)
    env = gym.make(
        "TwoLinkTracking-v0", control_period=control_period, substeps=substeps, horizon=horizon, **env_kwargs
    )
    if isinstance(spec, PolicyObject):
        return BuiltPolicy(spec.name, spec.policy, env, raw_observation=True)
    from afsmc_gym.controllers import make_controller

    # an oracle reference (ORACLE_NAMES: not a fair entry) is built from the env it reads; every other controller
    # sees only the observation
    scenario: dict[str, Any] = {"env": env} if spec.name in ORACLE_NAMES else {}
    controller = make_controller(spec.name, spec.config, **dict(spec.overrides), dt=control_period, **scenario)
    lam = tuple(float(v) for v in getattr(controller.config, "lam", (5.0, 5.0)))
    meta = {"config": controller.config.to_dict(), "dt": controller.dt}
    if not getattr(controller, "fair", True):
        meta["fair"] = False  # a reference that knows the scenario: labelled, never ranked
    return BuiltPolicy(spec.display, controller, env, True, lam=(lam[0], lam[1]), meta=meta)


def discover_agents(folder: str | Path = "baselines/trained") -> list[AgentSpec]:
    """One :class:`AgentSpec` per sub-folder of ``folder`` (none if it does not exist)."""
    root = Path(folder)
    if not root.is_dir():
        return []
    return [AgentSpec(str(p)) for p in sorted(root.iterdir()) if p.is_dir() and not p.name.startswith(".")]


def resolve_specs(
    names: Sequence[str] | None = None,
    agents: Sequence[str] = (),
    configs: Mapping[str, ControllerConfig] | None = None,
) -> list[PolicySpec]:
    """Specs for controller ``names`` (default: all of ``CONTROLLER_NAMES``, in table order) and agent paths.

    Unknown names raise ``ValueError`` naming the valid ones; a missing agent path raises
    ``FileNotFoundError`` (checked here, before any run starts). ``configs`` maps a controller name to its
    config (e.g. from :func:`afsmc_gym.config.load_configs`).
    """
    configs = configs or {}
    specs: list[PolicySpec] = []
    for n in CONTROLLER_NAMES if names is None else names:
        spec = ControllerSpec(n)
        specs.append(ControllerSpec(spec.name, configs.get(spec.name)))
    for path in agents:
        if not Path(path).exists():
            raise FileNotFoundError(f"agent path {path!r} does not exist")
        specs.append(AgentSpec(str(path)))
    return specs
