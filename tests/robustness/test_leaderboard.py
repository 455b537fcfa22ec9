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

import afsmc_gym
from afsmc_gym.leaderboard.protocol import (
    PROTOCOL,
    PROTOCOL_1,
    Perturbation,
    Point,
    Protocol,
    evaluation_points,
    protocol_markdown,
    quick_protocol,
)
from afsmc_gym.leaderboard.runner import Outcome, run_agent, run_controllers
from afsmc_gym.leaderboard.score import score

REPO = Path(__file__).resolve().parents[2]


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
    assert PROTOCOL.version == "2.0" and PROTOCOL_1.version == "1.0"
    assert pts == evaluation_points(PROTOCOL_1)  # 2.0 changes how points are scored, not the points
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
    """Version 1.0's all-or-nothing rule: the share of points that succeed."""
    proto = quick_protocol(PROTOCOL_1)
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


def test_credit_is_the_margin_band_rule() -> None:
    """Version 2.0: credit 1 below 0.075 rad, 0 from 0.125 rad, linear between; the worse joint decides."""
    c = PROTOCOL.criterion
    assert c.threshold == 0.1 and c.margin == 0.25 and c.band == pytest.approx((0.075, 0.125))
    assert c.credit(False, (0.0, 0.0749)) == 1.0
    assert c.credit(False, (0.1, 0.01)) == pytest.approx(0.5)
    assert c.credit(False, (0.01, 0.1125)) == pytest.approx(0.25)
    assert c.credit(False, (0.125, 0.0)) == 0.0 and c.credit(False, (3.0, 0.0)) == 0.0
    assert c.credit(True, (0.0, 0.0)) == 0.0 and c.credit(False, (math.nan, 0.0)) == 0.0
    # Lipschitz: a shift of d rad moves the credit by at most d / (hi - lo) = 20 d
    e = np.linspace(0.0, 0.2, 2001)
    credits = np.array([c.credit(False, (x, 0.0)) for x in e])
    assert np.all(np.abs(np.diff(credits)) <= 20 * np.diff(e) * (1 + 1e-9))
    # the flip that version 1.0 made between machines (PPO-s0, random point 17) moves 0.06 of a point in 2.0
    assert PROTOCOL_1.criterion.credit(False, (0.0998, 0.0)) - PROTOCOL_1.criterion.credit(False, (0.1029, 0.0)) == 1
    assert c.credit(False, (0.0998, 0.0)) - c.credit(False, (0.1029, 0.0)) == pytest.approx(0.062)
    with pytest.raises(ValueError, match="margin"):
        c.__class__(margin=1.0)


def test_score_with_margin_on_synthetic_outcomes() -> None:
    proto = quick_protocol()
    pts = evaluation_points(proto)
    outs = [_ok(0.1) if p.group == "payload" else _ok(0.01) for p in pts]  # payload points: credit 0.5
    s = score(pts, outs, proto)
    assert s.axes["payload"] == pytest.approx(0.5) and s.partial["payload"] == 3
    assert s.counts["payload"] == (0, 3)  # 0.1 rad is not below the threshold: no success
    assert s.overall == pytest.approx((len(proto.groups) - 0.5) / len(proto.groups))


def test_cvar_on_synthetic_samples() -> None:
    from afsmc_gym.leaderboard.score import cvar, tail_risk

    assert cvar(range(1, 101)) == pytest.approx(95.5)  # the mean of the worst 10 of 100
    assert cvar(np.arange(1.0, 16.0)) == pytest.approx((15 + 0.5 * 14) / 1.5)  # 1.5 samples: one and a half
    assert cvar([2.0, 1.0, 3.0], level=0.0) == pytest.approx(2.0)  # level 0: the mean
    rng = np.random.default_rng(7)
    x = rng.exponential(size=200_000)
    assert cvar(x) == pytest.approx(1 + np.log(10), rel=1e-2)  # exponential(1): VaR ln 10, CVaR 1 + ln 10
    with pytest.raises(ValueError, match="finite"):
        cvar([1.0, math.inf])
    with pytest.raises(ValueError, match="level"):
        cvar([1.0], level=1.0)
    outs = [_ok(0.01 * k) for k in range(10)] + [Outcome(True, 1.0, (math.nan,) * 2, (math.nan,) * 2, (math.nan,) * 2)]
    outs[3] = Outcome(False, math.nan, (0.01, 0.01), (5.0, 1.0), (1.0, 1.0))
    r = tail_risk(outs, threshold=0.05)
    assert r["n"] == 11 and r["diverged_rate"] == pytest.approx(1 / 11)
    assert r["failure_rate"] == pytest.approx(6 / 11)  # tail 0.05 .. 0.09 (5 points) and the diverged one
    assert r["IAE_median"] == [1.0, 1.0] and r["IAE_cvar"][0] == pytest.approx(5.0)  # m = 1: the worst alone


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


class _Raises:
    """A policy that raises ``RuntimeError("QP failed")`` at its call ``at`` (0-based) of an episode, when
    ``armed``; otherwise it is the policy it wraps."""

    def __init__(self, policy: Any, at: int, armed: bool) -> None:
        self.policy, self.at, self.armed, self.calls = policy, at, armed, 0

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        if episode_start is not None and np.all(episode_start):
            self.calls = 0
        if self.armed and self.calls == self.at:
            raise RuntimeError("QP failed")
        self.calls += 1
        return self.policy.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def _fault_points() -> tuple[Protocol, list[Point]]:
    proto = quick_protocol()
    pts = evaluation_points(proto)
    keep = [pts[0], next(p for p in pts if p.group == "torque_noise" and p.value > 0)]
    keep.append(next(p for p in pts if p.group == "action_delay" and p.value > 0))
    return proto, keep


def test_a_batched_controller_that_raises_fails_only_the_point_that_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    """A controller's exception on one point is that point's failure with its message: the batch is run again one
    point at a time, the other points keep their numbers bit for bit, the other controllers are untouched."""
    import afsmc_gym.controllers as controllers

    proto, pts = _fault_points()
    clean = run_controllers(["CSW", "PD"], pts, proto)
    real = controllers.make_controller
    alone: list[int] = []

    def make(name: str, config: Any = None, **kw: Any) -> Any:
        ctrl = real(name, config, **kw)
        if name != "PD":
            return ctrl
        if kw.get("num_envs") == 1:  # the points run again alone, in order: the second one raises at call 7
            alone.append(1)
            return _Raises(ctrl, at=7, armed=len(alone) == 2)
        return _Raises(ctrl, at=3, armed=True)  # the batch raises at call 3

    monkeypatch.setattr(controllers, "make_controller", make)
    got = run_controllers(["CSW", "PD"], pts, proto)
    assert len(alone) == len(pts)
    assert [o.to_dict() for o in got["CSW"].outcomes] == [o.to_dict() for o in clean["CSW"].outcomes]
    bad = got["PD"].outcomes[1]
    assert bad.diverged and bad.error == "RuntimeError: QP failed"
    assert bad.diverged_at == pytest.approx(7 * proto.controller_period, abs=1e-15)
    assert not bad.success(proto.criterion.threshold) and proto.criterion.credit(True, bad.tail_error) == 0.0
    for i in (0, 2):
        assert got["PD"].outcomes[i].to_dict() == clean["PD"].outcomes[i].to_dict()
        assert not got["PD"].outcomes[i].error
    assert got["PD"].meta["rerun_alone"] == "RuntimeError: QP failed"
    # the record: written with the message, read back with it; a run without an exception writes no "error"
    assert Outcome.from_dict(json.loads(json.dumps(bad.to_dict()))) == bad
    assert "error" not in clean["PD"].outcomes[0].to_dict()


def test_an_agent_that_raises_fails_only_that_point() -> None:
    """An agent's ``predict`` raising on a point ends that point as a failure naming the exception; the points
    before and after run as without it."""
    proto, pts = _fault_points()

    class Faulty(_ControllerAgent):
        episodes = 0

        def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
            if episode_start is not None:
                self.episodes += 1
                self.k = 0
            self.k += 1
            if self.episodes == 2 and self.k == 12:
                raise FloatingPointError("overflow in the solve")
            return super().predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)

    clean = run_agent(_ControllerAgent("PD"), pts, proto)
    got = run_agent(Faulty("PD"), pts, proto)
    bad = got.outcomes[1]
    assert bad.diverged and bad.error == "FloatingPointError: overflow in the solve"
    assert bad.diverged_at == pytest.approx(11 * proto.controller_period, abs=1e-12)
    assert math.isnan(bad.iae[0]) and math.isnan(bad.tail_error[1])
    for i in (0, 2):
        assert got.outcomes[i].to_dict() == clean.outcomes[i].to_dict()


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
    quick = f"{PROTOCOL.version}-quick"
    assert doc["protocol_version"] == quick
    assert {e["name"] for e in doc["entries"]} == {"CSW", "tiny"}
    for e in doc["entries"]:
        assert e["score"]["protocol_version"] == quick
        assert len(e["points"]) == len(evaluation_points(quick_protocol()))
    md = (out / "leaderboard.md").read_text(encoding="utf-8")
    assert "| tiny | agent |" in md and f"{quick} |" in md
    assert f"(afsmc-gym {afsmc_gym.__version__})" in md  # the version from the one source, never typed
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


# ---------------------------------------------------------------------- the command: merge, bad input, locks
def _controller_entries(root: Path, names: tuple[str, ...] = ("CSW", "VUFSW")) -> Path:
    for n in names:
        (root / n).mkdir(parents=True)
        (root / n / "entry.yaml").write_text(f"kind: controller\npreset: {n}\n", encoding="utf-8")
    return root


def test_entry_is_merged_into_the_board_and_keeps_the_other_rows(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``--entry CSW`` re-runs CSW alone and merges its row into the board of --out: VUFSW stays as it was."""
    from afsmc_gym.cli import main
    from afsmc_gym.leaderboard import board

    entries = _controller_entries(tmp_path / "entries")
    out = tmp_path / "board"
    argv = ["leaderboard", "--quick", "--entries-dir", str(entries), "--out", str(out), "--no-figure"]
    monkeypatch.setattr("sys.argv", ["afsmc-gym", *argv])  # the command a board records is the one typed
    assert main(argv) == 0
    before = json.loads((out / "leaderboard.json").read_text(encoding="utf-8"))
    assert [e["name"] for e in before["entries"]] == ["CSW", "VUFSW"]
    ran: list[list[str]] = []
    real = board.run_board

    def spy(entries: Any, *a: Any, **k: Any) -> Any:
        ran.append([e.name for e in entries])
        return real(entries, *a, **k)

    monkeypatch.setattr(board, "run_board", spy)
    monkeypatch.setattr("sys.argv", ["afsmc-gym", *argv, "--entry", "CSW"])
    assert main([*argv, "--entry", "CSW"]) == 0
    assert ran == [["CSW"]]  # only the named entry was run
    after = json.loads((out / "leaderboard.json").read_text(encoding="utf-8"))
    assert [e["name"] for e in after["entries"]] == ["CSW", "VUFSW"]
    old, new = ({e["name"]: e for e in d["entries"]} for d in (before, after))
    assert new["VUFSW"] == old["VUFSW"]  # kept as it was, its command included
    assert new["CSW"]["points"] == old["CSW"]["points"]  # re-run: the same outcomes
    assert new["CSW"]["command"].endswith("--entry CSW") and not old["CSW"]["command"].endswith("--entry CSW")
    assert after["command"] == before["command"]  # the board is still the full run's, one row re-run
    md = (out / "leaderboard.md").read_text(encoding="utf-8")
    assert "| VUFSW | controller |" in md and "| **CSW** | controller |" in md
    assert "re-run since, and merged into this board: CSW by" in md
    assert f"(afsmc-gym {afsmc_gym.__version__})" in md
    assert len((out / "leaderboard.csv").read_text(encoding="utf-8").splitlines()) == 3
    # a board of another protocol is not merged into: refused before anything runs
    doc = json.loads((out / "leaderboard.json").read_text(encoding="utf-8"))
    doc["protocol"]["random_seed"] += 1
    (out / "leaderboard.json").write_text(json.dumps(doc), encoding="utf-8")
    ran.clear()
    assert main([*argv, "--entry", "CSW"]) == 2
    assert ran == []
    # --out naming a new folder: a board of the entry alone, where --out says so
    alone = tmp_path / "alone"
    argv_alone = ["leaderboard", "--quick", "--entries-dir", str(entries), "--out", str(alone), "--no-figure"]
    assert main([*argv_alone, "--entry", "CSW"]) == 0
    assert [e["name"] for e in json.loads((alone / "leaderboard.json").read_text())["entries"]] == ["CSW"]


def _fake_agent(folder: Path) -> Path:
    folder.mkdir(parents=True)
    (folder / "best_model.zip").write_bytes(b"PK")
    (folder / "config.yaml").write_text("algo: ppo\nrun: {seed: 3, command: train}\n", encoding="utf-8")
    return folder


def test_add_agent_refuses_an_existing_entry_and_a_folder_without_agent(tmp_path: Path) -> None:
    from afsmc_gym.leaderboard.entries import add_agent_entry, load_entry

    entries = tmp_path / "entries"
    run = _fake_agent(tmp_path / "runs" / "ppo-s3")
    add_agent_entry(entries, run, "PPO-s3", repo=tmp_path)
    assert load_entry(entries / "PPO-s3").path == "runs/ppo-s3"
    with pytest.raises(FileExistsError, match=r"'PPO-s3' exists already.*--force"):
        add_agent_entry(entries, run, "PPO-s3", repo=tmp_path)
    other = _fake_agent(tmp_path / "runs" / "ppo-s4")
    add_agent_entry(entries, other, "PPO-s3", repo=tmp_path, force=True)
    assert load_entry(entries / "PPO-s3").path == "runs/ppo-s4"
    empty = tmp_path / "runs" / "empty"
    empty.mkdir()
    (empty / "config.yaml").write_text("algo: ppo\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"holds no agent.*best_model\.zip is missing"):
        add_agent_entry(entries, empty, "E", repo=tmp_path)
    assert not (entries / "E").exists()
    with pytest.raises(FileNotFoundError, match="does not exist"):
        add_agent_entry(entries, tmp_path / "nowhere", "N", repo=tmp_path)
    with pytest.raises(ValueError, match="entry name"):
        add_agent_entry(entries, other, "../x", repo=tmp_path)


def test_cli_bad_input_is_refused_before_any_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from afsmc_gym.cli import main
    from afsmc_gym.leaderboard import board
    from afsmc_gym.leaderboard.cli import main as module_main  # python -m afsmc_gym.leaderboard

    def never(*a: Any, **k: Any) -> Any:
        raise AssertionError("the protocol ran")

    monkeypatch.setattr(board, "run_board", never)
    entries = _controller_entries(tmp_path / "entries", ("CSW",))
    a_file = tmp_path / "a_file"
    a_file.write_text("x", encoding="utf-8")
    base = ["--quick", "--entries-dir", str(entries)]
    for run in (lambda argv: main(["leaderboard", *argv]), module_main):
        assert run([*base, "--out", str(a_file)]) == 2
        assert "--out" in capsys.readouterr().err
    # a malformed entry: the file and the line, no parser traceback
    (entries / "BAD").mkdir()
    (entries / "BAD" / "entry.yaml").write_text("kind: controller\npreset: [CSW\n", encoding="utf-8")
    assert module_main([*base, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "BAD/entry.yaml, line 3" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
    # an agent entry whose folder holds no agent
    (entries / "BAD" / "entry.yaml").write_text("kind: agent\npath: runs/none\n", encoding="utf-8")
    (tmp_path / "runs" / "none").mkdir(parents=True)
    assert module_main([*base, "--repo", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "entry 'BAD'" in capsys.readouterr().err
    # --add-agent over an existing entry, and --force without --add-agent
    run_dir = _fake_agent(tmp_path / "runs" / "ppo")
    add = ["leaderboard", "--entries-dir", str(entries), "--repo", str(tmp_path), "--add-agent", str(run_dir)]
    assert main([*add, "--name", "CSW"]) == 2
    assert "exists already" in capsys.readouterr().err
    assert load_entry_kind(entries / "CSW") == "controller"
    assert main(["leaderboard", "--force"]) == 2
    assert main(["leaderboard", "--entry", "../etc"]) == 2


def load_entry_kind(folder: Path) -> str:
    from afsmc_gym.leaderboard.entries import load_entry

    return load_entry(folder).kind


def test_folder_lock_refuses_a_second_writer(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Two runs on one --out: the second is refused at once (naming the folder and the holder); the lock goes with
    the first run, in another process as in this one."""
    import subprocess
    import sys

    from afsmc_gym.cli import main
    from afsmc_gym.io import LOCK_NAME, FolderInUseError, folder_lock
    from afsmc_gym.leaderboard import board

    out = tmp_path / "board"
    with folder_lock(out):
        assert (out / LOCK_NAME).is_file()
        with pytest.raises(FolderInUseError, match=r"'.*board' is in use by another run \(pid"), folder_lock(out):
            pass
        probe = f"from afsmc_gym.io import folder_lock\nwith folder_lock(r'{out}'):\n    pass\n"
        child = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=REPO)
        assert child.returncode == 1 and "FolderInUseError" in child.stderr

        def never(*a: Any, **k: Any) -> Any:
            raise AssertionError("the protocol ran")

        monkeypatch.setattr(board, "run_board", never)
        entries = _controller_entries(tmp_path / "entries", ("CSW",))
        assert main(["leaderboard", "--quick", "--entries-dir", str(entries), "--out", str(out)]) == 2
    assert not (out / LOCK_NAME).exists()
    with folder_lock(out):  # free again
        pass


def test_reference_rows_are_labelled_and_not_ranked(tmp_path: Path) -> None:
    """An entry with ``reference: true`` sits after the ranked rows whatever its score, without a rank, labelled
    in the table, the tail-risk table, the CSV and the JSON; a written board reads back to the same rows."""
    from afsmc_gym.leaderboard.board import BoardRow, board_markdown, load_board, risk_markdown, write_board
    from afsmc_gym.leaderboard.entries import Entry
    from afsmc_gym.leaderboard.runner import Outcomes

    proto = quick_protocol()
    pts = evaluation_points(proto)

    def row(name: str, err: float, reference: bool = False) -> BoardRow:
        outs = Outcomes(pts, [_ok(err) for _ in pts], elapsed=1.0, cpu=1.0, meta={"cost": {"median_us": 2.5}})
        entry = Entry(name, "controller", preset="CSW", reference=reference)
        return BoardRow(entry, score(pts, outs.outcomes, proto), outs, meta=dict(outs.meta))

    rows = [row("B", 0.2), row("ORACLE", 0.0, reference=True), row("A", 0.01)]
    md = board_markdown(rows, proto)
    lines = [ln for ln in md.splitlines() if ln.startswith("| ") and not ln.startswith("| #")]
    assert [ln.split(" | ")[1] for ln in lines] == ["**A**", "B", "ORACLE"]
    assert lines[0].startswith("| 1 |") and lines[1].startswith("| 2 |") and lines[2].startswith("| - |")
    assert "controller (reference, not ranked)" in lines[2]
    assert "| ORACLE (reference) |" in risk_markdown(rows, proto)
    write_board(rows, proto, tmp_path, command="test", figure=False)
    csv_rows = (tmp_path / "leaderboard.csv").read_text(encoding="utf-8").splitlines()
    head = csv_rows[0].split(",")
    assert [r.split(",")[0] for r in csv_rows[1:]] == ["A", "B", "ORACLE"]
    assert [r.split(",")[head.index("reference")] for r in csv_rows[1:]] == ["false", "false", "true"]
    assert [r.split(",")[head.index("cost_us_median")] for r in csv_rows[1:]] == ["2.5"] * 3
    back = load_board(tmp_path, proto)
    assert [(r.entry, r.score.overall) for r in back] == [
        (r.entry, r.score.overall) for r in sorted(rows, key=lambda r: (r.entry.reference, -r.score.overall))
    ]
    assert back[2].entry.reference and "Rows marked *reference, not ranked* (ORACLE)" in (
        tmp_path / "leaderboard.md"
    ).read_text(encoding="utf-8")


def test_a_point_ended_by_an_exception_is_listed_on_the_page(tmp_path: Path) -> None:
    """The page lists every point a policy's exception ended, with the exception; the JSON keeps it per point; a
    board without one has no such section."""
    from afsmc_gym.leaderboard.board import BoardRow, errors_markdown, load_board, write_board
    from afsmc_gym.leaderboard.entries import Entry
    from afsmc_gym.leaderboard.runner import Outcomes, failed

    proto = quick_protocol()
    pts = evaluation_points(proto)
    outs = [_ok(0.01) for _ in pts]
    outs[4] = failed(0.25, "LinAlgError: Singular | matrix")
    o = Outcomes(pts, outs, elapsed=1.0, cpu=1.0, meta={"cost": {"median_us": 1.0}})
    rows = [BoardRow(Entry("NMPC", "controller", preset="NMPC"), score(pts, outs, proto), o, meta=dict(o.meta))]
    table = errors_markdown(rows)
    assert (
        table.splitlines()[2]
        == f"| NMPC | `{pts[4].group}` {pts[4].index} | 0.250 | LinAlgError: Singular \\| matrix |"
    )
    write_board(rows, proto, tmp_path, command="test", figure=False)
    page = (tmp_path / "leaderboard.md").read_text(encoding="utf-8")
    assert "## Points ended by an exception" in page and table in page
    back = load_board(tmp_path, proto)
    assert back[0].outcomes.outcomes[4].error == "LinAlgError: Singular | matrix"
    assert back[0].score.overall == rows[0].score.overall < 1.0
    clean = [BoardRow(rows[0].entry, score(pts, [_ok(0.01)] * len(pts), proto), Outcomes(pts, [_ok(0.01)] * len(pts)))]
    assert errors_markdown(clean) == ""


def test_oracle_entries_are_references_and_run_on_their_own_env() -> None:
    """CTC-oracle reads the env it runs in: it may only enter as a reference, and the board runs it one point at a
    time on its own env (it cannot share the batch), scoring it like every entry."""
    from afsmc_gym.leaderboard.board import run_board
    from afsmc_gym.leaderboard.entries import Entry

    with pytest.raises(ValueError, match="reference: true"):
        Entry("CTC-oracle", "controller", preset="CTC-oracle")
    proto = quick_protocol()
    oracle = Entry("CTC-oracle", "controller", preset="ctc-ORACLE", reference=True)
    rows, _ = run_board([oracle, Entry("CSW", "controller", preset="CSW")], proto)
    assert [r.entry.name for r in rows] == ["CSW", "CTC-oracle"] and rows[1].entry.reference
    assert rows[1].outcomes.meta["control_period"] == pytest.approx(proto.controller_period)
    assert len(rows[1].outcomes.outcomes) == len(evaluation_points(proto))
    assert all(math.isfinite(v) for v in rows[1].score.nominal_iae)
