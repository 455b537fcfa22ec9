"""Tests of afsmc_gym.sim.policies: how the harness finds agent loaders (registered, or by entry point),
its errors, and that the installed harness runs without the training package ``baselines``."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Iterator
from importlib.metadata import EntryPoint
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import afsmc_gym  # noqa: F401  (registers the env)
from afsmc_gym import agents
from afsmc_gym.cli import main
from afsmc_gym.controllers import make_controller
from afsmc_gym.robustness import RobustnessConfig, generate_scenarios, run_agent
from afsmc_gym.sim import (
    AGENT_LOADER_GROUP,
    AgentSpec,
    agent_loader_names,
    evaluate,
    load_agent,
    policies,
    register_agent_loader,
    unregister_agent_loader,
)

ROOT = Path(__file__).resolve().parents[2]


class ControllerAgent:
    """A stand-in trained agent (the TrainedAgent protocol): CSW on the plain env, under an agent's name."""

    name = "fake-agent"

    def __init__(self, path: str) -> None:
        self.path = path
        self.controller = make_controller("CSW")

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        return self.controller.predict(observation, state, episode_start, deterministic)

    def make_env(self, horizon: float) -> gym.Env[Any, Any]:
        return gym.make("TwoLinkTracking-v0", horizon=horizon)


@pytest.fixture(autouse=True)
def no_registrations(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the loader that tests/conftest.py registers for the other tests."""
    monkeypatch.setattr(agents, "_REGISTERED", {})


@pytest.fixture
def no_entry_points(monkeypatch: pytest.MonkeyPatch) -> None:
    """As if no installed distribution declared an agent loader."""
    monkeypatch.setattr(agents, "entry_points", lambda group: [])


@pytest.fixture
def fake_loader(no_entry_points: None) -> Iterator[list[str]]:
    """The loader "fake", registered for the test; yields the paths it was called with."""
    calls: list[str] = []

    def load(path: str) -> ControllerAgent:
        calls.append(path)
        return ControllerAgent(path)

    register_agent_loader("fake", load)
    yield calls
    unregister_agent_loader("fake")


def test_a_registered_loader_scores_the_agent(tmp_path: Path, fake_loader: list[str]) -> None:
    run = tmp_path / "run"
    run.mkdir()
    ev = evaluate(["CSW", AgentSpec(str(run))], horizons=(0.2,), record=False, jobs=1)
    assert fake_loader == [str(run)]
    assert ev.table.policies == ["CSW", "fake-agent"]
    # the same controller on the same env: the Python loop gives the compiled loop's numbers
    for j in ("rod1", "rod2"):
        got, want = ev.table.values["0.2"]["fake-agent"][j]["IAE"], ev.table.values["0.2"]["CSW"][j]["IAE"]
        assert math.isclose(got, want, rel_tol=1e-12)


def test_a_registered_loader_needs_no_stable_baselines3(
    tmp_path: Path, fake_loader: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(agents, "sb3_available", lambda: False)
    agent = load_agent(str(tmp_path))
    assert agent.name == "fake-agent" and fake_loader == [str(tmp_path)]
    assert not agents.sb3_missing()
    out = tmp_path / "out"
    args = ["evaluate", "--out", str(out), "--policy", "CSW", "--agent", str(tmp_path), "--horizons", "0.05"]
    assert main([*args, "--jobs", "1", "--no-figures", "--no-progress", "--no-discover"]) == 0
    assert list(json.loads((out / "results.json").read_text())["0.05"]) == ["CSW", "fake-agent"]


def test_the_robustness_runner_loads_through_the_registered_loader(tmp_path: Path, fake_loader: list[str]) -> None:
    cfg = RobustnessConfig.from_dict({"horizon": 0.05, "monte_carlo": {"n": 2}, "sweeps": None, "policies": ["CSW"]})
    runs = run_agent(str(tmp_path), generate_scenarios(cfg), cfg)
    assert runs.policy == "fake-agent" and fake_loader == [str(tmp_path)]


def test_registered_loaders_come_before_the_entry_points(monkeypatch: pytest.MonkeyPatch) -> None:
    ep = EntryPoint(name="sb3", value="afsmc_gym.sim.policies:discover_agents", group=AGENT_LOADER_GROUP)
    monkeypatch.setattr(agents, "entry_points", lambda group: [ep] if group == AGENT_LOADER_GROUP else [])
    assert agent_loader_names() == ["sb3"]
    register_agent_loader("mine", ControllerAgent)
    try:
        assert agent_loader_names() == ["mine", "sb3"]
        assert agents.agent_loader("sb3") is policies.discover_agents  # the entry point's target, imported
    finally:
        unregister_agent_loader("mine")
    with pytest.raises(ValueError, match=r"no agent loader 'other'; there are \['sb3'\]"):
        agents.agent_loader("other")


def test_an_entry_point_that_does_not_import_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ep = EntryPoint(name="broken", value="no_such_module_here:load", group=AGENT_LOADER_GROUP)
    monkeypatch.setattr(agents, "entry_points", lambda group: [ep])
    with pytest.raises(ImportError, match=r"'broken' = 'no_such_module_here:load' of the entry-point group"):
        load_agent(str(tmp_path))


def test_no_loader_is_an_import_error_naming_the_group(tmp_path: Path, no_entry_points: None) -> None:
    if not agents.sb3_available():
        pytest.skip("without stable-baselines3 the error asks for it first")
    with pytest.raises(ImportError, match=r"entry-point group 'afsmc_gym.agent_loaders' has none.*pip install -e"):
        load_agent(str(tmp_path))


def test_missing_path_and_missing_sb3_keep_their_errors(
    tmp_path: Path, no_entry_points: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    with pytest.raises(FileNotFoundError, match="ghost"):
        load_agent(str(tmp_path / "ghost"))
    monkeypatch.setattr(agents, "sb3_available", lambda: False)
    assert agents.sb3_missing()
    with pytest.raises(ImportError, match=r"needs stable-baselines3.*pip install -e '\.\[rl\]'"):
        load_agent(str(tmp_path))


def test_the_repository_declares_its_sb3_loader() -> None:
    """pyproject.toml registers afsmc_baselines.agents:load_agent as "sb3" (the clone's baselines/ under the name
    the wheel installs it as, setup.py), and the entry point resolves to the function of baselines/agents.py."""
    import inspect

    pytest.importorskip("stable_baselines3")
    tomllib = pytest.importorskip("tomllib")  # Python 3.11
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    declared = meta["project"]["entry-points"][AGENT_LOADER_GROUP]
    assert declared == {agents.SB3_LOADER: "afsmc_baselines.agents:load_agent"}
    pytest.importorskip("afsmc_baselines", reason="the clone is installed with an older pyproject.toml: pip install -e")
    ep = EntryPoint(name=agents.SB3_LOADER, value=declared[agents.SB3_LOADER], group=AGENT_LOADER_GROUP)
    source = inspect.getsourcefile(ep.load())
    assert source is not None and Path(source).name == "agents.py" and Path(source).parent.name == "baselines"


BLOCKED = """
import sys
sys.modules["baselines"] = None  # "import baselines" (and any baselines.x) raises ImportError
import afsmc_gym.sim as evaluation
from afsmc_gym.cli import main

out = sys.argv[1]
rc = main(["evaluate", "--out", out, "--policy", "CSW", "--horizons", "0.05", "--no-figures", "--no-progress",
           "--no-discover"])
assert rc == 0, rc
ev = evaluation.evaluate(["VUFSW"], horizons=(0.05,), record=False, jobs=1)
assert ev.table.policies == ["VUFSW"]
assert not [m for m in sys.modules if m.startswith("baselines.")]
print("ok")
"""


def test_the_harness_runs_without_the_training_package(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", BLOCKED, str(tmp_path / "out")], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("ok")
    assert (tmp_path / "out" / "results.json").is_file()


# ---------------------------------------------------------------------- worker processes
@pytest.fixture
def spawned_workers(monkeypatch: pytest.MonkeyPatch) -> None:
    """The harness's and the robustness runner's pools start their workers by ``spawn`` (as on macOS and Windows):
    a worker imports the package afresh and has none of this process's registrations."""
    import multiprocessing as mp

    from afsmc_gym.robustness import runner
    from afsmc_gym.sim import harness

    ctx = mp.get_context("spawn")
    monkeypatch.setattr(harness, "mp_context", lambda: ctx)
    monkeypatch.setattr(runner, "mp_context", lambda: ctx)


@pytest.mark.slow
def test_registered_loaders_reach_spawned_workers(tmp_path: Path, no_entry_points: None, spawned_workers: None) -> None:
    """A loader registered here (a class, so it pickles by reference) scores the agent in spawned workers of the
    harness and of the robustness runner, with the numbers of one process."""
    register_agent_loader("mine", ControllerAgent)
    policies_ = ["CSW", AgentSpec(str(tmp_path))]
    two = evaluate(policies_, horizons=(0.05,), record=False, jobs=2)
    one = evaluate(policies_, horizons=(0.05,), record=False, jobs=1)
    assert two.table.policies == ["CSW", "fake-agent"]
    assert two.table.values == one.table.values
    cfg = RobustnessConfig.from_dict({"horizon": 0.05, "monte_carlo": {"n": 2}, "sweeps": None, "policies": ["CSW"]})
    from afsmc_gym.robustness import run_benchmark

    result = run_benchmark(cfg, generate_scenarios(cfg), jobs=2, agents=[str(tmp_path)])
    assert list(result.runs) == ["CSW", "fake-agent"]
    alone = run_agent(str(tmp_path), generate_scenarios(cfg), cfg)
    for key, values in alone.indices.items():
        np.testing.assert_array_equal(result.runs["fake-agent"].indices[key], values)


def test_a_loader_that_cannot_reach_spawned_workers_is_named(
    tmp_path: Path, no_entry_points: None, spawned_workers: None
) -> None:
    register_agent_loader("local", lambda path: ControllerAgent(path))
    with pytest.raises(ValueError, match=r"agent loader 'local' .* cannot reach 'spawn' worker processes.*jobs=1"):
        evaluate(["CSW", AgentSpec(str(tmp_path))], horizons=(0.05,), record=False, jobs=2)
    # without agents to load nothing is sent, so nothing has to pickle
    assert evaluate(["CSW", "FSW"], horizons=(0.05,), record=False, jobs=2).table.policies == ["CSW", "FSW"]


def test_what_workers_are_sent(no_entry_points: None) -> None:
    """The registered loader that load_agent would use here, and only to workers that were not forked."""
    from afsmc_gym.parallel import adopt_loaders, loaders_for_workers, mp_context

    if sys.platform.startswith("linux"):
        assert mp_context().get_start_method() == "fork"
    assert loaders_for_workers("spawn") == {}  # nothing registered
    register_agent_loader("local", lambda path: ControllerAgent(path))
    register_agent_loader("mine", ControllerAgent)
    assert loaders_for_workers("fork") == {}  # a forked worker inherits the registrations
    assert loaders_for_workers("spawn") == {"mine": ControllerAgent}  # the latest only: the one load_agent uses
    register_agent_loader("local", lambda path: ControllerAgent(path))
    assert list(loaders_for_workers(None)) == ["local"]  # Ray: cloudpickle sends lambdas too
    with pytest.raises(ValueError, match="'local'"):
        loaders_for_workers("forkserver")
    sent = loaders_for_workers(None)
    unregister_agent_loader("local")
    assert agent_loader_names() == ["mine"]
    adopt_loaders(sent)
    assert agent_loader_names() == ["local", "mine"]
