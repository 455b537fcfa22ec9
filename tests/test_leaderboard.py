"""Tests of the robustness leaderboard (afsmc_gym/leaderboard/): protocol, scores, runners, entries, the board."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from afsmc_gym.leaderboard.protocol import (
    PROTOCOL,
    Perturbation,
    Point,
    Protocol,
    evaluation_points,
    protocol_markdown,
    quick_protocol,
)
from afsmc_gym.leaderboard.runner import Outcome, run_agent, run_controllers
from afsmc_gym.leaderboard.score import score

REPO = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------- protocol
def test_protocol_doc_is_generated_from_the_code() -> None:
    assert (REPO / "docs" / "protocol.md").read_text(encoding="utf-8") == protocol_markdown(PROTOCOL)


def test_protocol_round_trip_and_validation() -> None:
    d = json.loads(json.dumps(PROTOCOL.to_dict(), allow_nan=False))
    assert Protocol.from_dict(d) == PROTOCOL
    with pytest.raises(ValueError, match="unknown protocol key"):
        Protocol.from_dict({**d, "extra": 1})
    with pytest.raises(ValueError, match="multiple of delay_unit"):
        PROTOCOL.replace(axes=(PROTOCOL.axes[0].__class__("action_delay", "s", (0.0, 0.015), (0.0, 0.0)),))
    with pytest.raises(ValueError, match=">= 0"):
        Perturbation(payload=-1.0)


def test_protocol_points_are_fixed() -> None:
    pts = evaluation_points(PROTOCOL)
    assert PROTOCOL.version == "1.0"
    assert len(pts) == 1 + sum(len(a.points) for a in PROTOCOL.axes) + PROTOCOL.random_points
    assert [p.seed for p in pts] == list(range(PROTOCOL.eval_seed, PROTOCOL.eval_seed + len(pts)))
    assert pts == evaluation_points(PROTOCOL)  # the random set is drawn from the protocol's seed
    assert all(11 <= len(a.points) <= 21 for a in PROTOCOL.axes)
    assert pts[0].group == "nominal" and pts[0].perturbation == Perturbation()
    assert not set(PROTOCOL.training_seeds) & {p.seed for p in pts}


# ---------------------------------------------------------------------- scores
def _ok(err: float) -> Outcome:
    return Outcome(False, math.nan, (err, err / 2), (1.0, 1.0), (1.0, 1.0))


def test_score_on_synthetic_outcomes() -> None:
    proto = quick_protocol()
    pts = evaluation_points(proto)
    thr = proto.criterion.threshold
    outs = []
    for p in pts:
        if p.group == "link2_scale":  # 1 of 3 succeeds
            outs.append(_ok(thr / 2) if p.index == 0 else _ok(2 * thr))
        elif p.group == "payload":  # one diverges, one fails on joint 2 only, one succeeds
            outs.append(
                [
                    Outcome(True, 1.0, (math.nan,) * 2, (math.nan,) * 2, (math.nan,) * 2),
                    Outcome(False, math.nan, (0.0, thr), (1, 1), (1, 1)),  # == threshold fails: below is needed
                    _ok(0.0),
                ][p.index]
            )
        else:
            outs.append(_ok(thr / 10))
    s = score(pts, outs, proto)
    assert s.axes["link2_scale"] == pytest.approx(1 / 3)
    assert s.axes["payload"] == pytest.approx(1 / 3)
    others = [v for k, v in s.axes.items() if k not in ("link2_scale", "payload")]
    assert others == [1.0] * len(others)
    assert s.overall == pytest.approx(np.mean(list(s.axes.values())))
    assert s.version == proto.version and s.nominal_success
    with pytest.raises(ValueError, match="has 1 outcomes"):
        score(pts[:-1], outs[:-1], proto)


# ---------------------------------------------------------------------- runners: one implementation
class _ControllerAgent:
    """A controller behind the agent interface: ``make_env(horizon)`` and ``predict``."""

    def __init__(self, name: str) -> None:
        from afsmc_gym.controllers import make_controller

        self.controller = make_controller(name, dt=1e-3)
        self.name = name

    def make_env(self, horizon: float) -> gym.Env[Any, Any]:
        return gym.make("TwoLinkTracking-v0", horizon=horizon)

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        return self.controller.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def test_batched_runner_equals_the_wrappers_bit_for_bit() -> None:
    """Every effect at once and alone: the batched controller run equals the controller through the wrappers."""
    proto = quick_protocol().replace(criterion=quick_protocol().criterion.__class__(horizon=0.5, window=0.25))
    every = Perturbation(
        link2_scale=1.3,
        payload=0.2,
        q_noise=0.01,
        dq_noise=0.1,
        torque_noise=3.0,
        torque_tau=0.02,
        action_delay=0.02,
        observation_delay=0.01,
    )
    pts = [
        Point("nominal", 0, math.nan, Perturbation(), 11),
        Point("x", 1, math.nan, every, 12),
        Point("x", 2, math.nan, Perturbation(torque_noise=2.0, dq_noise=0.3), 13),
        Point("x", 3, math.nan, Perturbation(action_delay=0.03, torque_tau=0.05), 14),
    ]
    batched = run_controllers(["VUFSW"], pts, proto)["VUFSW"]
    single = run_agent(_ControllerAgent("VUFSW"), pts, proto)
    for a, b in zip(batched.outcomes, single.outcomes, strict=True):
        assert a.diverged == b.diverged
        assert_array_equal(a.tail_error, b.tail_error)
        assert_array_equal(a.iae, b.iae)
        assert_array_equal(a.isv, b.isv)
    assert batched.outcomes[1].iae != batched.outcomes[0].iae


def test_nominal_controllers_succeed_under_the_protocol() -> None:
    """The criterion was chosen so that every controller succeeds on the paper's scenario (measured at 20 s)."""
    pts = [evaluation_points(PROTOCOL)[0]]
    for name, o in run_controllers(["CSW", "FSW", "VUFSW", "VUFSW-fit"], pts, PROTOCOL).items():
        assert o.outcomes[0].success(PROTOCOL.criterion.threshold), name


# ---------------------------------------------------------------------- training config: actuator section
def test_robust_training_config_applies_the_actuator_to_training_envs_only() -> None:
    from afsmc_gym.wrappers import RandomizedActuator
    from baselines.config import load_train_config
    from baselines.envs import make_agent_env

    cfg = load_train_config(REPO / "configs" / "ppo_robust.yaml")
    assert cfg.actuator is not None and cfg.actuator["param_noise"] == 0.3
    assert cfg.label() == "PPO-robust"

    def chain(env: Any) -> list[Any]:
        out = []
        while env is not None:
            out.append(env)
            env = getattr(env, "env", None)
        return out

    train = make_agent_env(cfg, 1.0, training=True)
    assert any(isinstance(e, RandomizedActuator) for e in chain(train))
    assert train.unwrapped.spec_task.param_noise == 0.3
    score_env = make_agent_env(cfg, 1.0)
    assert not any(isinstance(e, RandomizedActuator) for e in chain(score_env))
    assert score_env.unwrapped.spec_task.param_noise == 0.0
    with pytest.raises(ValueError, match="actuator must be a mapping"):
        cfg.replace(actuator={"delay": 1})


# ---------------------------------------------------------------------- entries and the board
def test_entry_folder_round_trip(tmp_path: Path) -> None:
    from afsmc_gym.leaderboard.entries import Entry, load_entries, load_entry, write_entry

    ctrl = Entry("VUFSW-fit", "controller", preset="vufsw-FIT", description="fitted bound")
    agent = Entry("ppo-s0", "agent", path="baselines/trained/ppo-s0")
    for e in (ctrl, agent):
        write_entry(tmp_path, e, f"# {e.name}\n")
    assert load_entry(tmp_path / "VUFSW-fit") == Entry(
        "VUFSW-fit", "controller", preset="VUFSW-fit", description="fitted bound"
    )
    assert [e.name for e in load_entries(tmp_path)] == ["VUFSW-fit", "ppo-s0"]
    assert load_entries(tmp_path, ["ppo-s0"]) == [agent]
    with pytest.raises(ValueError, match="preset one of"):
        Entry("x", "controller", preset="PID")
    with pytest.raises(ValueError, match="relative"):
        Entry("x", "agent", path="/abs/run")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "entry.yaml").write_text("kind: agent\npath: a\nweights: 1\n", encoding="utf-8")
    with pytest.raises(ValueError, match="unknown key"):
        load_entry(tmp_path / "bad")


def test_committed_controller_entries() -> None:
    from afsmc_gym.leaderboard.entries import load_entries

    entries = {e.name: e for e in load_entries(REPO / "leaderboard" / "entries")}
    for name in ("CSW", "FSW", "VUFSW", "VUFSW-fit"):
        assert entries[name].kind == "controller" and entries[name].preset == name
        assert (REPO / "leaderboard" / "entries" / name / "README.md").is_file()


@pytest.mark.slow
def test_board_quick_with_a_controller_and_a_tiny_agent(tmp_path: Path) -> None:
    """The board in quick mode for two entries: a controller and an agent trained here for a few hundred steps,
    added with --add-agent; the files are strict JSON, the protocol version is recorded."""
    import yaml

    from afsmc_gym.cli import main
    from baselines.config import default_config_path, load_train_config
    from baselines.train import Args, train

    cfg = load_train_config(default_config_path("ppo"))
    hp = {**cfg.hyperparams, "n_steps": 64, "batch_size": 32, "n_epochs": 1}
    tiny = cfg.replace(n_timesteps=128, eval_freq=64, checkpoint_freq=64, train_horizon=1.0, n_envs=2, hyperparams=hp)
    cpath = tmp_path / "ppo.yaml"
    cpath.write_text(yaml.safe_dump(tiny.to_dict(), sort_keys=False), encoding="utf-8")
    repo = tmp_path / "repo"
    args = Args(algo="ppo", seed=0, config=str(cpath), out=str(repo / "runs"), progress=False)
    args.name = "tiny-ppo"
    run = train(args, ["--algo", "ppo"])
    entries = repo / "leaderboard" / "entries"
    (entries / "CSW").mkdir(parents=True)
    (entries / "CSW" / "entry.yaml").write_text("kind: controller\npreset: CSW\n", encoding="utf-8")
    assert (
        main(
            [
                "leaderboard",
                "--entries-dir",
                str(entries),
                "--repo",
                str(repo),
                "--add-agent",
                str(run),
                "--name",
                "tiny",
            ]
        )
        == 0
    )
    assert (entries / "tiny" / "entry.yaml").read_text(encoding="utf-8").startswith("kind: agent\npath: runs/tiny-ppo")
    out = tmp_path / "board"
    argv = ["leaderboard", "--quick", "--entries-dir", str(entries), "--repo", str(repo), "--out", str(out)]
    assert main([*argv, "--jobs", "2"]) == 0
    doc = json.loads((out / "leaderboard.json").read_text(encoding="utf-8"))
    assert doc["protocol_version"] == "1.0-quick"
    assert {e["name"] for e in doc["entries"]} == {"CSW", "tiny"}
    for e in doc["entries"]:
        assert e["score"]["protocol_version"] == "1.0-quick"
        assert len(e["points"]) == len(evaluation_points(quick_protocol()))
    md = (out / "leaderboard.md").read_text(encoding="utf-8")
    assert "| tiny | agent |" in md and "1.0-quick |" in md
    assert (out / "leaderboard.csv").read_text(encoding="utf-8").splitlines()[0].startswith("entry,kind,overall,")
    assert (out / "figures" / "leaderboard.png").stat().st_size > 0
    # the same board from one process: the numbers do not depend on --jobs
    out1 = tmp_path / "board1"
    assert (
        main(
            [
                "leaderboard",
                "--quick",
                "--entries-dir",
                str(entries),
                "--repo",
                str(repo),
                "--out",
                str(out1),
                "--no-figure",
            ]
        )
        == 0
    )
    doc1 = json.loads((out1 / "leaderboard.json").read_text(encoding="utf-8"))
    assert [e["points"] for e in doc1["entries"]] == [e["points"] for e in doc["entries"]]


def test_cli_errors() -> None:
    from afsmc_gym.cli import main

    assert main(["leaderboard", "--entry", "no-such-entry"]) == 2
    assert main(["leaderboard", "--add-agent", "baselines/trained/ppo-s0"]) == 2


class _ZeroResidual:
    """A residual agent whose action is always zero: the residual env is then VUFSW exactly."""

    def make_env(self, horizon: float) -> gym.Env[Any, Any]:
        return gym.make("TwoLinkTrackingResidual-v0", horizon=horizon)

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        return np.zeros(2, dtype=np.float32), state


def test_residual_agent_gets_the_effects_on_its_inner_plant() -> None:
    """A zero residual under deterministic effects (plant, delays, response) scores exactly as batched VUFSW:
    the effects act on the torque that VUFSW and the residual make together, at the 1 ms plant step."""
    crit = quick_protocol().criterion.__class__(horizon=0.5, window=0.25)
    proto = quick_protocol().replace(criterion=crit)
    pts = [
        Point("nominal", 0, math.nan, Perturbation(), 21),
        Point("x", 1, math.nan, Perturbation(link2_scale=1.3, action_delay=0.02, torque_tau=0.02), 22),
        Point("x", 2, math.nan, Perturbation(observation_delay=0.01, payload=0.3), 23),
    ]
    batched = run_controllers(["VUFSW"], pts, proto)["VUFSW"]
    residual = run_agent(_ZeroResidual(), pts, proto)
    assert residual.meta["control_period"] == pytest.approx(1e-3)
    for a, b in zip(batched.outcomes, residual.outcomes, strict=True):
        assert_array_equal(a.iae, b.iae)
        assert_array_equal(a.tail_error, b.tail_error)


def test_sensor_observation_equals_the_robustness_noisy_observation() -> None:
    from afsmc_gym.robustness.noise import noisy_observation
    from afsmc_gym.wrappers.actuator import sensor_observation

    rng = np.random.default_rng(0)
    obs, noise = rng.normal(size=(5, 14)), rng.normal(size=(5, 4))
    assert_array_equal(sensor_observation(obs, noise), noisy_observation(obs, noise))
