"""The one runner and the one scenario record under both protocols (afsmc_gym/robustness/runner.py,
afsmc_gym/robustness/scenarios.py; the leaderboard's runner is a client of them).

- The leaderboard's points and the robustness scenarios give, through the one runner, the numbers of the code
  before the two runners were merged (``tests/data/runner_reference.json``), bit for bit.
- The committed board (``docs/leaderboard.json``, protocol 1.0) re-scores to its committed scores exactly, and the
  re-run sample keeps every committed verdict.
- A leaderboard point as a :class:`Scenario`: its row, its effects, its seeds.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from afsmc_gym.robustness.config import RobustnessConfig
from afsmc_gym.robustness.leaderboard.protocol import PROTOCOL, PROTOCOL_1, Perturbation, Point, evaluation_points
from afsmc_gym.robustness.leaderboard.runner import (
    Outcome,
    effect_settings,
    point_scenario,
    run_agent,
    run_controllers,
    run_settings,
)
from afsmc_gym.robustness.leaderboard.score import score
from afsmc_gym.robustness.runner import run_agent as run_agent_scenarios
from afsmc_gym.robustness.runner import run_batch, run_batches
from afsmc_gym.robustness.runner import run_controllers as run_scenario_controllers
from afsmc_gym.robustness.scenarios import Scenario, generate_scenarios, nominal_scenario

REPO = Path(__file__).resolve().parents[2]
REFERENCE = json.loads((REPO / "tests" / "data" / "runner_reference.json").read_text(encoding="utf-8"))
BOARD = json.loads((REPO / "docs" / "leaderboard.json").read_text(encoding="utf-8"))
PPO = REPO / "baselines" / "trained" / "ppo-s0"

#: Relative tolerance of a tail error re-run against the committed board: the controllers' kernels moved by at most
#: 1e-9 relative on the sample since the board was committed (the reference sine now comes from dynamics.sincos).
BOARD_RTOL = 1e-6


def _points(keys: list[list[Any]]) -> list[Point]:
    by_key = {(p.group, p.index): p for p in evaluation_points(PROTOCOL_1)}
    return [by_key[(g, i)] for g, i in keys]


def _runs(r: Any) -> dict[str, Any]:
    """A robustness run as the reference file writes it (floats by repr: bit for bit)."""
    return {
        "ids": r.scenario_ids.tolist(),
        "status": r.status,
        "diverged_at": [repr(float(v)) for v in r.diverged_at],
        "peak": [[repr(float(v)) for v in row] for row in r.peak_torque],
        "indices": {k: [[repr(float(v)) for v in row] for row in a] for k, a in r.indices.items()},
    }


def _committed(name: str) -> dict[str, Any]:
    return next(e for e in BOARD["entries"] if e["name"] == name)


@pytest.fixture(scope="module")
def controllers() -> dict[str, Any]:
    return run_controllers(["CSW", "VUFSW-fit", "PD"], _points(REFERENCE["leaderboard_points"]), PROTOCOL_1)


# ---------------------------------------------------------------------- the leaderboard through the one runner
def test_leaderboard_controllers_reproduce_the_reference_bit_for_bit(controllers: dict[str, Any]) -> None:
    """CSW, VUFSW-fit and PD on one point per axis (its far end), the nominal point and three random points."""
    for name, ref in REFERENCE["leaderboard_controllers"].items():
        got = [o.to_dict() for o in controllers[name].outcomes]
        assert got == ref, name
    assert any(o["diverged"] for o in REFERENCE["leaderboard_controllers"]["VUFSW-fit"])  # the sample has both kinds
    assert controllers["CSW"].meta == {"batched_envs": 3 * len(REFERENCE["leaderboard_points"])}


#: The random point (every perturbation at once) of the agent sample, where the closed loop amplifies the last-bit
#: differences of torch's and numpy's CPU dispatch (docs/reproducibility.md): measured here against the reference's
#: machine, 2.3 % on a tail error and 0.8 % on an IAE; the single-axis and nominal points stay the same bits.
AGENT_RANDOM_RTOL = 0.05


def test_leaderboard_agent_reproduces_the_reference_bit_for_bit() -> None:
    """PPO-s0 one episode per point, with measurement noise, torque noise and an observation delay: the nominal
    and single-axis points bit for bit, the random point's figures within :data:`AGENT_RANDOM_RTOL` and its
    divergence verdict the same."""
    from afsmc_gym.agents import load_agent

    points = REFERENCE["leaderboard_agent_points"]
    out = run_agent(load_agent(str(PPO)), _points(points), PROTOCOL_1, name="PPO-s0")
    got = [o.to_dict() for o in out.outcomes]
    assert len(got) == len(REFERENCE["leaderboard_agent"])
    for (axis, _), g, want in zip(points, got, REFERENCE["leaderboard_agent"], strict=True):
        if axis != "random":
            assert g == want, axis
            continue
        assert g["diverged"] == want["diverged"] and g["diverged_at"] == want["diverged_at"]
        for key in ("tail_error", "IAE", "ISV"):
            np.testing.assert_allclose(g[key], want[key], rtol=AGENT_RANDOM_RTOL, err_msg=key)
    assert out.meta["control_period"] == pytest.approx(0.01) and out.meta["cost"]["steps"] > 0


def test_the_committed_board_rescores_exactly_and_keeps_its_verdicts(controllers: dict[str, Any]) -> None:
    """Every committed entry's stored outcomes give its committed scores under the board's protocol (2.0), the
    controllers' outcomes give protocol 1.0's scores of the 1.0 board (VUFSW-fit 0.7621, CSW 0.5020, VUFSW 0.4586,
    to 4 decimals), and the re-run controllers keep every point's verdict under 1.0 and 2.0, their tail errors
    within :data:`BOARD_RTOL`."""
    assert BOARD["protocol_version"] == PROTOCOL.version == "2.0"
    points = evaluation_points(PROTOCOL)
    assert points == evaluation_points(PROTOCOL_1)
    for e in BOARD["entries"]:
        outs = [Outcome.from_dict(p) for p in e["points"]]
        s = score(points, outs, PROTOCOL)
        assert s.overall == e["score"]["overall"], e["name"]
        assert s.axes == e["score"]["axes"], e["name"]
    for name, v in (("VUFSW-fit", 0.7621), ("CSW", 0.5020), ("VUFSW", 0.4586)):
        outs = [Outcome.from_dict(p) for p in _committed(name)["points"]]
        assert score(points, outs, PROTOCOL_1).overall == pytest.approx(v, abs=5e-5), name
    index = {(p.group, p.index): i for i, p in enumerate(points)}
    threshold = PROTOCOL_1.criterion.threshold
    for name in ("CSW", "VUFSW-fit"):
        stored = _committed(name)["points"]
        for (g, i), got in zip(REFERENCE["leaderboard_points"], controllers[name].outcomes, strict=True):
            want = Outcome.from_dict(stored[index[(g, i)]])
            assert got.diverged == want.diverged, (name, g, i)
            assert got.success(threshold) == want.success(threshold), (name, g, i)
            for c in (PROTOCOL_1.criterion, PROTOCOL.criterion):
                assert c.credit(got.diverged, got.tail_error) == pytest.approx(
                    c.credit(want.diverged, want.tail_error), abs=1e-6
                )
            if not want.diverged:
                np.testing.assert_allclose(got.tail_error, want.tail_error, rtol=BOARD_RTOL)
                np.testing.assert_allclose(got.iae, want.iae, rtol=BOARD_RTOL)


# ---------------------------------------------------------------------- the robustness benchmark, the same runner
def _robustness_sample() -> tuple[RobustnessConfig, list[Scenario]]:
    cfg = RobustnessConfig()
    by_id = {s.id: s for s in generate_scenarios(cfg)}
    return cfg, [by_id[i] for i in REFERENCE["robustness_ids"]]


def test_robustness_scenarios_reproduce_the_reference_bit_for_bit() -> None:
    """Monte-Carlo scenarios (and the noisiest sweep) in the compiled loop and in the batched python loop."""
    from afsmc_gym.controllers import make_controller

    cfg, sample = _robustness_sample()
    assert sum(s.group == "monte_carlo" for s in sample) == 10
    compiled = run_scenario_controllers(["CSW", "VUFSW"], sample, cfg)
    assert {k: _runs(v) for k, v in compiled.items()} == REFERENCE["robustness_compiled"]
    ctrls = [(n, make_controller(n, num_envs=len(sample), dt=cfg.control_period)) for n in ("CSW", "VUFSW")]
    batched = run_batches(ctrls, sample, cfg)
    assert {r.policy: _runs(r) for r in batched} == REFERENCE["robustness_batched"]
    assert all(r.tail_error is None and not r.error for r in batched)


def test_robustness_agent_reproduces_the_reference_bit_for_bit() -> None:
    cfg, sample = _robustness_sample()
    noisy = [s for s in sample if s.id in REFERENCE["robustness_agent_ids"]]
    assert all(s.noise_q > 0 and s.seed is None for s in noisy)
    assert _runs(run_agent_scenarios(str(PPO), noisy, cfg)) == REFERENCE["robustness_agent"]


# ---------------------------------------------------------------------- one record
def test_a_point_is_a_scenario_with_its_effects_and_seeds() -> None:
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
    point = Point("x", 1, 0.5, every, 12)
    s = point_scenario(point, PROTOCOL, sid=7)
    assert (s.id, s.group, s.level, s.seed) == (7, "x", 0.5, 12)
    assert s.params == every.params() and s.measurement_std == (0.01, 0.1, 0.01, 0.1)
    assert s.has_actuator_effects and s.torque_noise_interval == PROTOCOL.torque_noise_interval
    assert s.torque_noise_seed != s.noise_seed and min(s.torque_noise_seed, s.noise_seed) > 0
    assert effect_settings(point, PROTOCOL, 0.01) == {
        "action_delay": 2,
        "observation_delay": 1,
        "torque_noise": 3.0,
        "torque_noise_hold": 1,
        "torque_tau": 0.02,
        "sensor_noise": [0.01, 0.1, 0.01, 0.1],
    }
    assert s.effect_settings(1e-3)["torque_noise_hold"] == 10 and s.effect_settings(1e-3)["action_delay"] == 20
    with pytest.raises(ValueError, match="action delay"):
        s.effect_settings(0.015)
    # the row holds the effects and comes back; a Monte-Carlo row holds none of the new keys (its files unchanged)
    assert Scenario.from_row(json.loads(json.dumps(s.to_row()))) == s
    mc = generate_scenarios(RobustnessConfig())[-1]
    assert not ({"seed", "action_delay", "torque_noise_seed"} & set(mc.to_row()))
    assert Scenario.from_row(mc.to_row()) == mc and not mc.has_actuator_effects and mc.seed is None
    # the nominal point is the robustness benchmark's nominal scenario with the point's seed
    nominal = point_scenario(evaluation_points(PROTOCOL)[0], PROTOCOL)
    base = nominal_scenario()
    assert (nominal.params, nominal.initial_state, nominal.disturbance_shape) == (
        base.params,
        base.initial_state,
        base.disturbance_shape,
    )
    settings = run_settings(PROTOCOL)
    assert (settings.horizon, settings.control_period, settings.substeps) == (20.0, 1e-3, 1)


def test_actuator_effects_on_an_agent_need_the_scenarios_reset_seed() -> None:
    s = Scenario(0, "x", "x", None, nominal_scenario().params, action_delay=0.01)
    with pytest.raises(ValueError, match="reset seed"):
        run_agent_scenarios(object(), [s], RobustnessConfig(horizon=0.01))


class _Raise:
    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        if episode_start is None:
            raise ZeroDivisionError("at the second call")
        return np.zeros((obs.shape[0], 2)), None


def test_run_batches_catches_a_policys_exception_only_when_asked() -> None:
    cfg = RobustnessConfig(horizon=0.01)
    sc = [nominal_scenario(), Scenario(1, "sweep", "payload", 1.0, nominal_scenario().params.replace(payload=1.0))]
    with pytest.raises(ZeroDivisionError):
        run_batch(_Raise(), sc, cfg)
    runs = run_batch(_Raise(), sc, cfg, catch=True, window=0.005)
    assert runs.error == "ZeroDivisionError: at the second call"
    assert runs.status == ["diverged", "diverged"] and runs.notes == {0: runs.error, 1: runs.error}
    assert np.allclose(runs.diverged_at, 1e-3) and runs.tail_error is not None
    assert all(math.isnan(v) for v in runs.tail_error.ravel())
    with pytest.raises(ValueError, match="window"):
        run_batch(_Raise(), sc, cfg, window=0.02)


def test_actuator_effects_never_pass_the_compiled_loop_silently() -> None:
    """The compiled loop cannot apply actuator effects: it refuses them, and run_controllers runs such a batch in the
    python loop, which applies them (a delay changes the numbers; the same numbers as run_batches)."""
    from afsmc_gym.controllers import make_controller
    from afsmc_gym.robustness.runner import run_compiled

    cfg = RobustnessConfig(horizon=0.5)
    base = nominal_scenario()
    delayed = Scenario(1, "x", "x", None, base.params, action_delay=0.02)
    with pytest.raises(ValueError, match=r"takes no actuator effects, but scenario\(s\) \[1\]"):
        run_compiled([("CSW", make_controller("CSW", num_envs=2))], [base, delayed], cfg)
    got = run_scenario_controllers(["CSW"], [base, delayed], cfg)["CSW"]
    want = run_batch(make_controller("CSW", num_envs=2), [base, delayed], cfg)
    assert np.array_equal(got.indices["IAE"], want.indices["IAE"])
    assert not np.array_equal(got.indices["IAE"][0], got.indices["IAE"][1])
    alone = run_scenario_controllers(["CSW"], [base], cfg)["CSW"]  # the compiled loop: the same first row
    assert np.array_equal(alone.indices["IAE"][0], got.indices["IAE"][0])
