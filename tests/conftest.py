"""Shared set-up: the repository's agent loader, registered in the test process as pyproject.toml declares it.

An editable install carries the entry points of the pyproject.toml it was installed from, which may predate the
group ``afsmc_gym.agent_loaders``; the tests run the tree's code, so they register the tree's loader
(:func:`afsmc_gym.agents.register_agent_loader`) rather than depend on the install's metadata.
``tests/sim/test_policies.py`` checks the declaration and the look-up by entry point, the wheel test (slow) a real
install.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from afsmc_gym.sim import register_agent_loader, unregister_agent_loader
from afsmc_gym.sim.policies import SB3_LOADER

# tests/oracle.py (the dense numpy laws) is shared by suites in several folders
sys.path.append(str(Path(__file__).resolve().parent))


def _sb3_load_agent(path: str) -> Any:
    from baselines.agents import load_agent  # imported on first use: torch and SB3 are slow to import

    return load_agent(path)


@pytest.fixture(autouse=True, scope="session")
def sb3_agent_loader() -> Iterator[None]:
    register_agent_loader(SB3_LOADER, _sb3_load_agent)
    yield
    unregister_agent_loader(SB3_LOADER)
