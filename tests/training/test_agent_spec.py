"""The agent spec (``agent.json``, baselines/spec.py): replaying a committed agent with Gymnasium and SB3 alone, and
the loaders' refusal of an env that is not the agent's."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

import afsmc_gym  # noqa: F401  (registers the env ids)
from afsmc_gym.agents import load_agent as harness_load_agent
from baselines.agents import load_agent
from baselines.scoring import rollout_indices
from baselines.spec import make_spec_env, read_agent_spec, spec_mismatches

REPO = Path(__file__).resolve().parents[2]
TRAINED = REPO / "baselines" / "trained"
RESIDUAL_FIT = TRAINED / "sac-residual-fit-s0"
PLAIN = TRAINED / "ppo-s0"


def readme_replay_block() -> str:
    text = (REPO / "baselines" / "README.md").read_text(encoding="utf-8")
    match = re.search(r"## Replay with SB3 alone.*?```python\n(.*?)```", text, re.S)
    assert match is not None, "baselines/README.md has no replay block"
    return match.group(1)


@pytest.mark.slow
def test_the_readme_lines_replay_an_agent_with_sb3_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    """Exactly the README's lines, from the repository's root; their indices are the project loader's, bit for
    bit (the harness scores agents through that loader)."""
    block = readme_replay_block()
    assert not re.search(r"(from|import)\s+baselines\b|\bbaselines\.", block)  # not this package's loader
    monkeypatch.chdir(REPO)
    namespace: dict[str, Any] = {}
    exec(compile(block, "baselines/README.md", "exec"), namespace)
    info = namespace["info"]
    assert float(info["time"]) == pytest.approx(20.0, abs=1e-9)
    agent = load_agent(namespace["run"])
    ref, _ = rollout_indices(agent, agent.make_env(20.0), (20.0,))
    for j, joint in enumerate(("rod1", "rod2")):
        for name in ("IAE", "ITAE", "ISV"):
            assert float(info[name][j]) == ref["20"][joint][name], (joint, name)


@pytest.mark.parametrize("loader", [load_agent, harness_load_agent], ids=["baselines", "afsmc_gym"])
def test_a_residual_agent_refuses_the_default_residual_env(loader: Any) -> None:
    env = gym.make("TwoLinkTrackingResidual-v0", horizon=20.0)
    with pytest.raises(ValueError) as info:
        loader(str(RESIDUAL_FIT), env=env)
    msg = str(info.value)
    assert "cannot be stepped in this env" in msg
    assert "base_controller='VUFSW' (its default), the agent's is 'VUFSW-fit'" in msg
    assert "residual_scale=[5.0, 5.0] (its default), the agent's is [20.0, 10.0]" in msg
    assert "wrappers [] (inner to outer), the agent's are ['ScaleObservation']" in msg
    assert "observation_space dtype 'float64', the agent's is 'float32'" in msg


@pytest.mark.parametrize("loader", [load_agent, harness_load_agent], ids=["baselines", "afsmc_gym"])
def test_a_plain_agent_refuses_the_raw_env_and_a_wrong_period(loader: Any) -> None:
    with pytest.raises(ValueError, match=r"control_period=0\.001 \(its default\), the agent's is 0\.01"):
        loader(str(PLAIN), env=gym.make("TwoLinkTracking-v0"))
    spec = read_agent_spec(PLAIN)
    wrong = make_spec_env({**spec, "env_kwargs": {**spec["env_kwargs"], "max_torque": 50.0}}, 20.0)
    with pytest.raises(ValueError, match=r"max_torque=50\.0 \(given\), the agent's is 30\.0"):
        loader(str(PLAIN), env=wrong)
    with pytest.raises(ValueError, match=r"env id 'TwoLinkTrackingResidual-v0', the agent's is 'TwoLinkTracking-v0'"):
        loader(str(PLAIN), env=gym.make("TwoLinkTrackingResidual-v0"))


@pytest.mark.parametrize("run", [RESIDUAL_FIT, PLAIN], ids=lambda p: p.name)
def test_the_agents_own_envs_are_accepted(run: Path) -> None:
    agent = load_agent(run)
    assert spec_mismatches(agent.spec, agent.make_env(20.0)) == []
    assert spec_mismatches(agent.spec, make_spec_env(read_agent_spec(run), 100.0)) == []
    harness_load_agent(str(run), env=agent.make_env(100.0))  # no error


def test_an_agent_json_that_disagrees_with_the_config_is_refused(tmp_path: Path) -> None:
    run = tmp_path / "run"
    shutil.copytree(RESIDUAL_FIT, run)
    spec = json.loads((run / "agent.json").read_text())
    spec["env_kwargs"]["base_controller"] = "VUFSW"
    (run / "agent.json").write_text(json.dumps(spec))
    with pytest.raises(ValueError, match=r"agent\.json: env_kwargs .*'VUFSW'.* disagrees with config\.yaml"):
        load_agent(run)
    (run / "agent.json").write_text('{"format": "afsmc-gym-agent/1",\n "algo": }')
    with pytest.raises(ValueError, match=r"agent\.json, line 2, column 10: not valid JSON"):
        load_agent(run)
    (run / "agent.json").write_text('{"format": "other/2"}')
    with pytest.raises(ValueError, match=r"not an agent spec of format 'afsmc-gym-agent/1' \(format 'other/2'\)"):
        load_agent(run)


def test_every_committed_agent_has_its_spec() -> None:
    runs = sorted(p for p in TRAINED.iterdir() if (p / "config.yaml").is_file())
    assert runs
    for run in runs:
        spec = read_agent_spec(run)
        assert spec["model"] == "best_model.zip" and (run / spec["model"]).is_file()
        assert "horizon" not in spec["env_kwargs"]
        if spec["env_id"] == "TwoLinkTrackingResidual-v0":
            assert {"base_controller", "agent_period", "residual_scale"} <= set(spec["env_kwargs"])
        else:
            assert spec["wrappers"][0]["entry_point"] == "gymnasium.wrappers:RescaleAction"


@pytest.mark.parametrize("folder", ["td3-residual-fit-s0", "sac-residual-fit-s0"])
def test_an_agent_with_layernorm_critics_loads_outside_the_clone(folder: str, tmp_path: Path) -> None:
    """The LayerNorm-critic models (TD3 and SAC residuals) name their policy class by the clone's module
    (``baselines.residual``); the loaders give the class itself, so the installed package (``afsmc_baselines``)
    loads them from anywhere."""
    run = TRAINED / folder
    assert yaml_flag(run, "critic_layer_norm")
    code = f"from afsmc_gym.agents import load_agent; print(load_agent({str(run)!r}).name)"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == read_agent_spec(run)["name"]


def yaml_flag(run: Path, key: str) -> bool:
    import yaml

    return bool(yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8"))["residual"][key])
