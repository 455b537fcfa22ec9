"""The local worker processes of the harness, the bound fit and the robustness runner.

- :func:`mp_context`: the one multiprocessing context of their pools: ``fork`` on Linux (a worker inherits the
  parent's imports and its loaded kernels), ``spawn`` elsewhere.
- :func:`loaders_for_workers` and :func:`adopt_loaders`: the agent loader registered in the parent at run time
  (:func:`afsmc_gym.evaluation.policies.register_agent_loader`) that loads its agents, which a worker that was not
  forked from it does not have: a spawned process imports the package afresh, and a Ray worker runs on its own.
  The pools send it along with the work, and the worker registers it before it loads an agent.
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
import sys
from multiprocessing.context import BaseContext

from afsmc_gym.vocabulary import AgentLoader

__all__ = ["adopt_loaders", "loaders_for_workers", "mp_context"]


def mp_context() -> BaseContext:
    """The context of the local process pools: ``fork`` on Linux, ``spawn`` elsewhere."""
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if sys.platform.startswith("linux") and "fork" in methods else "spawn")


def loaders_for_workers(start_method: str | None) -> dict[str, AgentLoader]:
    """What workers started by ``start_method`` need to be sent to load agents as this process does: the
    registered loader that :func:`~afsmc_gym.evaluation.policies.load_agent` would use here (the latest
    registered), if it is a registered one (a worker finds the entry points itself). Nothing for ``"fork"`` (a
    forked worker inherits the registrations). For ``"spawn"`` and ``"forkserver"`` it must pickle (a module-level
    function or class does, a lambda or a local function does not: ``ValueError`` naming it); ``None`` is a Ray
    cluster, which sends it with cloudpickle."""
    from afsmc_gym.evaluation.policies import agent_loader_names, registered_agent_loaders  # (harness imports us)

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
    :func:`~afsmc_gym.evaluation.policies.load_agent` uses here too (already registered: nothing changes)."""
    from afsmc_gym.evaluation.policies import register_agent_loader, registered_agent_loaders

    have = registered_agent_loaders()
    for name, loader in loaders.items():
        if have.get(name) is not loader:
            register_agent_loader(name, loader)
