"""The agent-loader registry: how a path becomes a trained agent, for the harness, the runners and their workers.

A loader turns a run folder or a model zip into a :class:`~afsmc_gym.vocabulary.TrainedAgent`. Loaders come from
the entry-point group :data:`AGENT_LOADER_GROUP` (the repository's training package declares ``sb3``) or are
registered in this process (:func:`register_agent_loader`), which then come first. :func:`loaders_for_workers`
and :func:`adopt_loaders` carry a loader registered at run time to worker processes that were not forked.
"""

from __future__ import annotations

import importlib.util
import pickle
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import TYPE_CHECKING, Any

from afsmc_gym.typing import AgentLoader, TrainedAgent

if TYPE_CHECKING:
    import gymnasium as gym

__all__ = [
    "AGENT_LOADER_GROUP",
    "SB3_LOADER",
    "adopt_loaders",
    "agent_loader",
    "agent_loader_names",
    "load_agent",
    "loaders_for_workers",
    "register_agent_loader",
    "registered_agent_loaders",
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


def sb3_available() -> bool:
    """True when stable-baselines3 can be imported (checked without importing it)."""
    return importlib.util.find_spec("stable_baselines3") is not None


def register_agent_loader(name: str, loader: AgentLoader) -> None:
    """Make ``loader`` the agent loader ``name`` in this process, ahead of (and in place of a namesake among) the
    entry points of :data:`AGENT_LOADER_GROUP`. The harness's and the robustness runner's worker processes get
    the one in use too: forked ones inherit it, spawned ones and Ray workers are sent it
    (:func:`loaders_for_workers`)."""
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
            f"{SB3_LOADER} = afsmc_baselines.agents:load_agent), or call "
            "afsmc_gym.agents.register_agent_loader(name, loader)"
        )
    agent = agent_loader(name)(str(path))
    if env is not None:
        check = getattr(agent, "check_env", None)
        if check is None:
            raise TypeError(f"the agent loader {name!r} returned an agent without check_env: cannot check {env!r}")
        check(env)
    return agent


def loaders_for_workers(start_method: str | None) -> dict[str, AgentLoader]:
    """What workers started by ``start_method`` need to be sent to load agents as this process does: the
    registered loader that :func:`load_agent` would use here (the latest
    registered), if it is a registered one (a worker finds the entry points itself). Nothing for ``"fork"`` (a
    forked worker inherits the registrations). For ``"spawn"`` and ``"forkserver"`` it must pickle (a module-level
    function or class does, a lambda or a local function does not: ``ValueError`` naming it); ``None`` is a Ray
    cluster, which sends it with cloudpickle."""
    registered = registered_agent_loaders()
    names = agent_loader_names()
    if start_method == "fork" or not names or names[0] not in registered:
        return {}
    name, loader = names[0], registered[names[0]]
    if start_method is not None:
        try:
            pickle.dumps(loader)
        except Exception as exc:
            raise ValueError(
                f"the agent loader {name!r} ({loader!r}) cannot reach {start_method!r} worker processes: it does "
                f"not pickle ({type(exc).__name__}: {exc}); register a module-level function, or run with jobs=1"
            ) from None
    return {name: loader}


def adopt_loaders(loaders: dict[str, AgentLoader]) -> None:
    """Register, in this (worker) process, the loader that :func:`loaders_for_workers` gave, so that it is the one
    :func:`load_agent` uses here too (already registered: nothing changes)."""
    have = registered_agent_loaders()
    for name, loader in loaders.items():
        if have.get(name) is not loader:
            register_agent_loader(name, loader)
