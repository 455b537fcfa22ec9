"""The local worker processes of the harness, the bound fit and the robustness runner.

- :func:`mp_context`: the one multiprocessing context of their pools: ``fork`` on Linux (a worker inherits the
  parent's imports and its loaded kernels), ``spawn`` elsewhere.
- :func:`loaders_for_workers` and :func:`adopt_loaders` (defined in :mod:`afsmc_gym.agents`): the agent loader
  registered at run time that a worker not forked from this process needs, sent along with the work.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
from multiprocessing.context import BaseContext

from afsmc_gym.agents import adopt_loaders, loaders_for_workers

__all__ = ["adopt_loaders", "loaders_for_workers", "mp_context"]


def mp_context() -> BaseContext:
    """The context of the local process pools: ``fork`` on Linux, ``spawn`` elsewhere."""
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if sys.platform.startswith("linux") and "fork" in methods else "spawn")
