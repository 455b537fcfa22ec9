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

import importlib.util
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import Any

import gymnasium as gym

from afsmc_gym.config import CONFIG_CLASSES, ControllerConfig, base_controller_name
from afsmc_gym.vocabulary import CONTROLLER_NAMES, AgentLoader, PolicyPredictor, TrainedAgent, canonical_name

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

#: The entry-point group in which a distribution declares its agent loaders (``name = "module:function"``).
AGENT_LOADER_GROUP = "afsmc_gym.agent_loaders"
#: The name of the repository's loader (``baselines.agents:load_agent``), the one that needs stable-baselines3.
SB3_LOADER = "sb3"
#: The loaders registered in this process by :func:`register_agent_loader`, in registration order.
_REGISTERED: dict[str, AgentLoader] = {}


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
        cls = CONFIG_CLASSES[base_controller_name(canonical)]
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


def sb3_available() -> bool:
    """True when stable-baselines3 can be imported (checked without importing it)."""
    return importlib.util.find_spec("stable_baselines3") is not None


def register_agent_loader(name: str, loader: AgentLoader) -> None:
    """Make ``loader`` the agent loader ``name`` in this process, ahead of (and in place of a namesake among) the
    entry points of :data:`AGENT_LOADER_GROUP`. The harness's and the robustness runner's worker processes get
    the one in use too: forked ones inherit it, spawned ones and Ray workers are sent it (:mod:`afsmc_gym.workers`)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"an agent loader's name must be a non-empty string, got {name!r}")
    if not callable(loader):
        raise TypeError(f"agent loader {name!r} must be callable (path -> agent), got {loader!r}")
    _REGISTERED.pop(name, None)
    _REGISTERED[name] = loader


def registered_agent_loaders() -> dict[str, AgentLoader]:
    """The loaders :func:`register_agent_loader` registered in this process, in registration order (a copy)."""
    return dict(_REGISTERED)


def unregister_agent_loader(name: str) -> None:
    """Forget the loader that :func:`register_agent_loader` registered as ``name`` (none: nothing happens)."""
    _REGISTERED.pop(name, None)


def _entry_points() -> dict[str, EntryPoint]:
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=AGENT_LOADER_GROUP):
        found.setdefault(ep.name, ep)
    return found


def agent_loader_names() -> list[str]:
    """The agent loaders there are, in the order :func:`load_agent` prefers them: the registered ones (latest
    first), then the entry points of :data:`AGENT_LOADER_GROUP` by name."""
    registered = list(reversed(_REGISTERED))
    return registered + sorted(set(_entry_points()) - set(registered))


def agent_loader(name: str) -> AgentLoader:
    """The agent loader ``name``: the registered one, or else the entry point's target, imported.

    An unknown name raises ``ValueError`` naming the known ones; an entry point whose target does not import
    raises ``ImportError`` naming it.
    """
    if name in _REGISTERED:
        return _REGISTERED[name]
    ep = _entry_points().get(name)
    if ep is None:
        raise ValueError(f"no agent loader {name!r}; there are {agent_loader_names()} (group {AGENT_LOADER_GROUP!r})")
    try:
        loader: AgentLoader = ep.load()
    except ImportError as exc:
        raise ImportError(
            f"the agent loader {name!r} = {ep.value!r} of the entry-point group {AGENT_LOADER_GROUP!r} does not "
            f"import: {exc}"
        ) from exc
    return loader


def _chosen_loader(loader: str | None) -> str | None:
    names = agent_loader_names()
    return loader if loader is not None else (names[0] if names else None)


def sb3_missing(loader: str | None = None) -> bool:
    """True when loading an agent by ``loader`` (default: the one :func:`load_agent` would use) needs
    stable-baselines3 and it is not installed: the loader is the repository's :data:`SB3_LOADER`, or there is
    none (the repository's is what to install)."""
    return _chosen_loader(loader) in (None, SB3_LOADER) and not sb3_available()


def load_agent(path: str, loader: str | None = None, env: gym.Env[Any, Any] | None = None) -> TrainedAgent:
    """The trained agent at ``path`` (a run folder or a model zip), loaded by the agent loader ``loader``
    (default: the first of :func:`agent_loader_names`), with errors that say what is missing: the path,
    stable-baselines3 (for the repository's loader :data:`SB3_LOADER`), or any loader at all. With ``env``, the
    agent's ``check_env(env)`` must accept it: an env that differs from the one the agent was trained for (env
    id, base controller, period, scale, wrappers, spaces) raises ``ValueError`` naming the difference."""
    if not Path(path).exists():
        raise FileNotFoundError(f"agent path {path!r} does not exist")
    name = _chosen_loader(loader)
    if sb3_missing(name):
        raise ImportError(
            f"scoring the agent at {path!r} needs stable-baselines3, which is not installed: "
            "pip install -e '.[rl]' (or make install)"
        )
    if name is None:
        raise ImportError(
            f"scoring the agent at {path!r} needs an agent loader, and the entry-point group "
            f"{AGENT_LOADER_GROUP!r} has none: install the repository with its training package "
            f"(pip install -e '.[rl]' in the clone, again after pyproject.toml changes; it declares "
            f"{SB3_LOADER} = baselines.agents:load_agent), or call "
            "afsmc_gym.evaluation.register_agent_loader(name, loader)"
        )
    agent = agent_loader(name)(str(path))
    if env is not None:
        check = getattr(agent, "check_env", None)
        if check is None:
            raise TypeError(f"the agent loader {name!r} returned an agent without check_env: cannot check {env!r}")
        check(env)
    return agent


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

    controller = make_controller(spec.name, spec.config, **dict(spec.overrides), dt=control_period)
    lam = tuple(float(v) for v in controller.config.lam)
    meta = {"config": controller.config.to_dict(), "dt": controller.dt}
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
