"""Tests of the command line (afsmc_gym.cli): files written, errors reported clearly."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from afsmc_gym.cli import main

FIGURES = ("fig1_tracking", "fig2_tracking_error", "fig3_sliding_surface", "fig4_torque")


def test_evaluate_writes_every_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "eval"
    rc = main(["evaluate", "--out", str(out), "--horizons", "1", "2", "--no-progress", "--no-discover"])
    assert rc == 0
    data = json.loads((out / "results.json").read_text())
    assert set(data) == {"1", "2", "schema_version", "divergence"}
    assert set(data["2"]) == {"CSW", "FSW", "VUFSW", "VUFSW-fit"}
    assert set(data["2"]["FSW"]) == {"rod1", "rod2"}
    assert set(data["2"]["FSW"]["rod2"]) == {"IAE", "ITAE", "ISV"}
    assert (out / "results.csv").read_text().startswith("horizon,policy,joint,index,value,paper,ratio")
    assert "| VUFSW | rod2 |" in (out / "results.md").read_text()
    for stem in FIGURES:
        png = out / f"{stem}.png"
        assert png.is_file() and png.stat().st_size > 1000
    printed = capsys.readouterr().out
    assert "| CSW | rod1 |" in printed and "results.json" in printed


def test_evaluate_some_policies_serially(tmp_path: Path) -> None:
    args = ["evaluate", "--out", str(tmp_path), "--policy", "vufsw", "--horizons", "0.5", "--jobs", "1"]
    (tmp_path / "none").mkdir()
    rc = main([*args, "--no-figures", "--no-progress", "--agents-dir", str(tmp_path / "none")])
    assert rc == 0
    assert json.loads((tmp_path / "results.json").read_text()).keys() == {"0.5", "schema_version", "divergence"}
    assert list(json.loads((tmp_path / "results.json").read_text())["0.5"]) == ["VUFSW"]
    assert not (tmp_path / "fig1_tracking.png").exists()


def test_unknown_policy_names_the_valid_ones(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["evaluate", "--out", str(tmp_path), "--policy", "PID", "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "unknown policy 'PID'" in err and "CSW" in err and "FSW" in err and "VUFSW" in err
    assert not (tmp_path / "results.json").exists()


def test_missing_agent_path(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["evaluate", "--out", str(tmp_path), "--agent", str(tmp_path / "ghost"), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "ghost" in err and "does not exist" in err
    assert not (tmp_path / "results.json").exists()


def test_bad_arguments_exit_with_usage(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--horizons", "-3"])
    assert exc.value.code == 2
    assert "expected a finite number > 0" in capsys.readouterr().err


def test_module_entry_point_runs() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "afsmc_gym.cli", "evaluate", "--help"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0 and "--agent" in proc.stdout


def test_quick_report(tmp_path: Path) -> None:
    rc = main(["report", "--out", str(tmp_path), "--quick", "--no-progress", "--no-fit"])
    assert rc == 0
    text = (tmp_path / "reproduction.md").read_text()
    assert "Ablation" in text and "fsw_contracted_input" in text
    for stem in FIGURES:
        assert (tmp_path / "figures" / f"{stem}.png").stat().st_size > 1000


def test_scores_a_trained_agent(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """End to end with a real SB3 agent: train a tiny TD3 (64 steps) with baselines.train, score it with --agent."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("baselines.agents")
    train = ["--algo", "td3", "--timesteps", "64", "--eval-freq", "64", "--out", str(tmp_path / "runs")]
    cmd = [sys.executable, "-m", "baselines.train", *train, "--no-progress"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    (run,) = (tmp_path / "runs").iterdir()
    out = tmp_path / "eval"
    args = ["evaluate", "--out", str(out), "--policy", "CSW", "--agent", str(run), "--horizons", "0.5"]
    rc = main([*args, "--no-progress", "--no-figures", "--no-discover"])
    assert rc == 0, capsys.readouterr().err
    data = json.loads((out / "results.json").read_text())
    (agent,) = set(data["0.5"]) - {"CSW"}
    assert set(data["0.5"][agent]["rod1"]) == {"IAE", "ITAE", "ISV"}


def test_missing_stable_baselines3_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import afsmc_gym.sim as evaluation
    from afsmc_gym import agents

    monkeypatch.setattr(agents, "sb3_available", lambda: False)
    agent = tmp_path / "agent"
    agent.mkdir()
    rc = main(["evaluate", "--out", str(tmp_path / "out"), "--agent", str(agent), "--no-progress"])
    assert rc == 2
    assert "needs stable-baselines3" in capsys.readouterr().err
    with pytest.raises(ImportError, match=r"pip install -e '\.\[rl\]'"):
        evaluation.evaluate([evaluation.AgentSpec(str(agent))], horizons=(0.1,))
    # Agents found by discovery are skipped with a note instead.
    trained = tmp_path / "trained"
    (trained / "some-run").mkdir(parents=True)
    args = ["evaluate", "--out", str(tmp_path / "out"), "--agents-dir", str(trained), "--horizons", "0.1"]
    rc = main([*args, "--no-progress", "--no-figures"])
    assert rc == 0
    assert "not scored: stable-baselines3 is not installed" in capsys.readouterr().err


def test_robustness_is_a_subcommand_of_the_main_cli(capsys: pytest.CaptureFixture[str]) -> None:
    from afsmc_gym.cli import build_parser

    args = build_parser().parse_args(["robustness", "--n", "3", "--horizon", "2", "--policy", "CSW"])
    assert args.command == "robustness" and args.n == 3 and args.horizon == 2.0
    with pytest.raises(SystemExit) as exc:
        main(["robustness", "--horizon", "-1"])
    assert exc.value.code == 2
    assert "--horizon" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "discovers", "scored"),
    [
        (["--policy", "CSW"], False, ["CSW"]),
        (["--policy", "CSW", "--discover"], True, ["CSW"]),
        ([], True, ["CSW", "FSW", "VUFSW", "VUFSW-fit"]),
    ],
)
def test_explicit_policies_mean_exactly_those(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, extra: list[str], discovers: bool, scored: list[str]
) -> None:
    """Discovery of agents only when no policy is named, or with --discover (the stand-in finds none)."""
    import afsmc_gym.sim as sim

    looked: list[str] = []
    monkeypatch.setattr(sim, "discover_agents", lambda folder: looked.append(str(folder)) or [])
    out = tmp_path / "out"
    argv = ["evaluate", "--out", str(out), "--horizons", "0.02", "--no-figures", "--no-progress", "--jobs", "1"]
    assert main([*argv, *extra]) == 0
    assert bool(looked) is discovers
    assert sorted(json.loads((out / "results.json").read_text())["0.02"]) == sorted(scored)


def test_discover_and_no_discover_contradict(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--out", str(tmp_path / "o"), "--discover", "--no-discover"]) == 2
    assert "--discover and --no-discover contradict" in capsys.readouterr().err
