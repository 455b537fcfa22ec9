"""Tests of the robustness benchmark (afsmc_gym.robustness) and of the batched controllers it relies on.

Kept fast: a few envs, horizons of a fraction of a second to 2 s. Tolerances are stated where a comparison is
not exact, with the reason.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from afsmc_gym._version import __version__ as afsmc_version
from afsmc_gym.cli import robustness as rcli
from afsmc_gym.controllers import make_controller
from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs.two_link_tracking import TwoLinkTrackingEnv
from afsmc_gym.envs.two_link_tracking_vector import TwoLinkTrackingVectorEnv
from afsmc_gym.paper.results import strict
from afsmc_gym.robustness import (
    DISTURBANCE_SHAPES,
    SWEEP_FACTORS,
    MeasurementNoise,
    NoiseSignal,
    RobustnessConfig,
    Scenario,
    batch_signals,
    generate_scenarios,
    load_config,
    nominal_scenario,
    run_batch,
    run_batches,
    run_benchmark,
    run_controller,
    run_controllers,
    summarize,
    write_results,
)
from afsmc_gym.robustness.noise import noisy_observation
from afsmc_gym.robustness.scenarios import HeldSine, MixedDisturbance
from afsmc_gym.robustness.tables import summary_markdown
from afsmc_gym.sim import evaluate
from afsmc_gym.vocabulary import INDICES
from afsmc_gym.vocabulary import PAPER_CONTROLLERS as CONTROLLERS

ROOT = Path(__file__).resolve().parents[2]

#: A small config: short runs, a handful of Monte-Carlo scenarios, two short sweeps.
SMALL: dict[str, Any] = {
    "horizon": 0.5,
    "monte_carlo": {"n": 6},
    "sweeps": {"m1": [-0.25, 0.0, 0.25], "disturbance_shape": ["none", "sine", "noise", "step"]},
}

#: Every Monte-Carlo range collapsed onto the paper's values.
ZERO_MC: dict[str, Any] = {
    "n": 5,
    "plant_relative": 0.0,
    "payload": [0.0, 0.0],
    "disturbance_shapes": ["square"],
    "disturbance_amplitude": [1.0, 1.0],
    "disturbance_period": [1.0, 1.0],
    "reference_amplitude": [1.0, 1.0],
    "reference_frequency": [1.0, 1.0],
    "initial_angle_offset": 0.0,
    "initial_velocity_offset": 0.0,
    "measurement_noise_q": [0.0, 0.0],
    "measurement_noise_dq": [0.0, 0.0],
}


def small_config(**changes: Any) -> RobustnessConfig:
    return RobustnessConfig.from_dict({**SMALL, **changes})


def same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b, equal_nan=True))


# ---------------------------------------------------------------------- 1. batched controllers
def closed_loop_observations(n: int, steps: int) -> np.ndarray:
    """Observations ``(steps, n, 14)`` of a closed loop of VUFSW on ``n`` perturbed plants (varied inputs)."""
    cfg = small_config(monte_carlo={"n": n})
    scen = generate_scenarios(cfg, parts=("monte_carlo",))[1:]
    ref, dist = batch_signals(scen)
    env = TwoLinkTrackingVectorEnv(num_envs=n, params=[s.params for s in scen], reference=ref, disturbance=dist)
    obs, _ = env.reset(seed=0, options={"state": np.array([s.initial_state for s in scen])})
    ctrl = make_controller("VUFSW", num_envs=n)
    out = np.empty((steps, n, 14))
    for k in range(steps):
        out[k] = obs
        obs, *_ = env.step(ctrl.act(obs))
    return out


@pytest.mark.parametrize("name", CONTROLLERS)
def test_batched_controller_equals_single_controllers(name: str) -> None:
    """One controller on N envs (numpy batch path) = N controllers on one env each (scalar fast path).

    Both see the same observations (recorded from a closed loop, so the projections are active). Tolerance
    1e-12 relative + 1e-12 absolute: the two paths sum the fuzzy basis in a different order (an einsum over 16
    active rules against a Python dot product), which moves the last bits only.
    """
    n, steps = 5, 400
    obs = closed_loop_observations(n, steps)
    batch = make_controller(name, num_envs=n)
    singles = [make_controller(name, num_envs=1) for _ in range(n)]
    restart = 250  # env 2 starts a new episode here
    for k in range(steps):
        start = np.zeros(n, dtype=bool)
        if k == 0:
            start[:] = True
        if k == restart:
            start[2] = True
        u_batch, _ = batch.predict(obs[k], episode_start=start)
        u_single = np.array(
            [c.predict(obs[k, i], episode_start=np.array([start[i]]))[0] for i, c in enumerate(singles)]
        )
        np.testing.assert_allclose(u_batch, u_single, rtol=1e-12, atol=1e-12)
    state_b = batch.internals()
    for i, c in enumerate(singles):
        for key, v in c.internals().items():
            np.testing.assert_allclose(state_b[key][i], v[0], rtol=1e-12, atol=1e-12, err_msg=key)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_batched_controller_is_per_env(name: str) -> None:
    """Env i's actions in a batch do not depend on the other envs: a batch of 3 and the same envs in a batch
    of 5 (with two others) act identically, bit for bit (every operation is element-wise per env)."""
    obs = closed_loop_observations(5, 200)
    big = make_controller(name, num_envs=5)
    small = make_controller(name, num_envs=3)
    for k in range(obs.shape[0]):
        ub = big.act(obs[k])
        us = small.act(obs[k, [0, 2, 4]])
        assert same(ub[[0, 2, 4]], us)


# ---------------------------------------------------------------------- noise
def test_noise_signal_single_equals_batch_and_is_reproducible() -> None:
    seeds = np.array([3, 17, 99])
    amp = np.array([[0.5, 1.0], [2.0, 2.0], [1.0, 0.1]])
    interval = np.array([[0.01, 0.02], [0.5, 0.5], [0.001, 0.003]])
    batch = NoiseSignal(amplitude=amp, interval=interval, seed=seeds)
    times = np.arange(0, 30.0, 0.0137)
    rows = np.stack([batch.value(np.full(3, t)) for t in times])  # the vector env's lockstep queries
    for i in range(3):
        single = NoiseSignal(amplitude=amp[i], interval=interval[i], seed=int(seeds[i]))
        assert same(single.value(times), rows[:, i])  # a whole table at once (the single env's SignalTable)
        assert same(np.stack([single.value(t) for t in times]), rows[:, i])
    again = NoiseSignal(amplitude=amp, interval=interval, seed=seeds)
    assert same(np.stack([again.value(np.full(3, t)) for t in times[::-1]])[::-1], rows)  # order-free
    assert np.all(np.abs(rows) <= amp)
    # held: constant within an interval
    v = NoiseSignal(amplitude=1.0, interval=0.5, seed=1)
    assert same(v.value(0.0), v.value(0.4999)) and not same(v.value(0.0), v.value(0.5))
    assert v.piecewise_constant and v.edges_aligned(1e-3) and not NoiseSignal(interval=0.0015).edges_aligned(1e-3)


def test_noise_disturbance_in_single_and_vector_env_agree() -> None:
    """A noise disturbance gives the same indices on the single env and as one env of a vector env."""
    sig_single = NoiseSignal(amplitude=1.5, interval=0.05, seed=7)
    env = TwoLinkTrackingEnv(disturbance=sig_single, horizon=0.3)
    obs, _ = env.reset(seed=0)
    u = np.array([1.0, -0.5])
    for _ in range(300):
        obs, _, _, _, info = env.step(u)
    venv = TwoLinkTrackingVectorEnv(
        num_envs=2,
        disturbance=NoiseSignal(amplitude=np.full((2, 2), 1.5), interval=np.full((2, 2), 0.05), seed=[7, 8]),
        reference={"kind": "sine", "amplitude": np.ones((2, 2))},
        horizon=0.3,
    )
    venv.reset(seed=0)
    for _ in range(300):
        _, _, _, _, vinfo = venv.step(np.tile(u, (2, 1)))
    for i in INDICES:
        np.testing.assert_allclose(vinfo[i][0], info[i], rtol=1e-13, atol=0)
    assert not np.allclose(vinfo["IAE"][1], info["IAE"])  # another seed, another disturbance


def test_measurement_noise_is_per_env_and_consistent() -> None:
    std = np.array([[1e-3, 1e-2, 1e-3, 1e-2], [0.0, 0.0, 0.0, 0.0], [2e-3, 0.0, 0.0, 5e-2]])
    m = MeasurementNoise(std, [1, 2, 3])
    a = np.stack([m.sample(k).copy() for k in range(5000)])
    alone = MeasurementNoise(std[2], [3])
    b = np.stack([alone.sample(k).copy() for k in range(5000)])
    assert same(a[:, 2], b[:, 0])  # env 2 alone = env 2 in the batch
    assert np.all(a[:, 1] == 0.0) and np.all(a[:, 2, 1:3] == 0.0)
    np.testing.assert_allclose(a[:, 0].std(axis=0), std[0], rtol=0.05)  # 5000 draws: ~1 % standard error
    obs = np.arange(3 * 14, dtype=np.float64).reshape(3, 14)
    n = a[7]
    seen = noisy_observation(obs, n)
    assert same(seen[:, 0:4], obs[:, 0:4] + n)
    assert same(seen[:, 4:6], obs[:, 4:6] - n[:, 0::2]) and same(seen[:, 6:8], obs[:, 6:8] - n[:, 1::2])
    assert same(seen[:, 8:], obs[:, 8:])


# ---------------------------------------------------------------------- scenarios and configs
def test_default_yaml_is_the_builtin_default() -> None:
    assert load_config(ROOT / "configs" / "robustness.yaml") == RobustnessConfig()


def test_same_seed_same_scenarios_other_seed_other_scenarios() -> None:
    a = [s.to_row() for s in generate_scenarios(small_config(seed=5))]
    b = [s.to_row() for s in generate_scenarios(small_config(seed=5))]
    c = [s.to_row() for s in generate_scenarios(small_config(seed=6))]
    assert a == b
    mc = [r for r in a if r["group"] == "monte_carlo"]
    assert mc != [r for r in c if r["group"] == "monte_carlo"]
    # the Monte-Carlo set depends on its own section only, not on the sweeps
    d = [s.to_row() for s in generate_scenarios(small_config(seed=5, sweeps=None))]
    strip = [{k: v for k, v in r.items() if k != "id"} for r in mc]
    assert strip == [{k: v for k, v in r.items() if k != "id"} for r in d if r["group"] == "monte_carlo"]


def test_scenario_from_row_inverts_to_row() -> None:
    """Every kind of scenario comes back from its record, directly and through results.json's strict JSON."""
    cfg = RobustnessConfig.from_dict({"seed": 3, "monte_carlo": {"n": 200}})
    scen = generate_scenarios(cfg)
    # the set covers every kind: the nominal one, each sweep factor, each disturbance shape, measurement noise
    assert {s.group for s in scen} == {"nominal", "sweep", "monte_carlo"}
    assert {s.factor for s in scen if s.group == "sweep"} == set(SWEEP_FACTORS)
    assert {s.disturbance_shape for s in scen if s.group == "sweep"} == set(DISTURBANCE_SHAPES)
    assert {s.disturbance_shape for s in scen if s.group == "monte_carlo"} == set(cfg.monte_carlo.disturbance_shapes)
    assert any(s.noise_q > 0 and s.noise_dq > 0 for s in scen)
    for s in scen:
        assert Scenario.from_row(s.to_row()) == s
        assert Scenario.from_row(json.loads(json.dumps(strict(s.to_row())))) == s
    # a number that does not exist is null (schema 2) or NaN (schema 1): NaN either way
    for missing in (None, math.nan):
        back = Scenario.from_row({**scen[0].to_row(), "step_time": missing})
        assert math.isnan(back.step_time)


def test_scenarios_fall_on_the_plant_grid_and_within_ranges() -> None:
    cfg = RobustnessConfig.from_dict({"monte_carlo": {"n": 300}, "sweeps": None})
    scen = generate_scenarios(cfg)[1:]
    h = cfg.plant_step
    mc = cfg.monte_carlo
    assert mc is not None
    for s in scen:
        assert abs(s.disturbance_period / (2 * h) - round(s.disturbance_period / (2 * h))) < 1e-6
        assert s.disturbance(  # every edge on a step boundary
        ).edges_aligned(h)
        for f in ("m1", "me", "l1", "lc1", "lce", "I1", "Ie", "delta_e"):
            r = getattr(s.params, f) / getattr(PlantParams(), f)
            assert 1 - mc.plant_relative <= r <= 1 + mc.plant_relative
        assert mc.payload[0] <= s.params.payload <= mc.payload[1]
    assert {s.disturbance_shape for s in scen} == set(mc.disturbance_shapes)


def test_mixed_disturbance_rows_equal_single_signals() -> None:
    cfg = small_config(monte_carlo={"n": 12})
    scen = generate_scenarios(cfg, parts=("monte_carlo",))[1:]
    _, dist = batch_signals(scen)
    assert isinstance(dist, MixedDisturbance) and dist.piecewise_constant
    for t in (0.0, 0.0005, 0.7315, 3.2105, 11.0005):
        rows = dist.value(np.full(len(scen), t))
        for i, s in enumerate(scen):
            assert same(rows[i], s.disturbance().value(t))
    held = HeldSine(amplitude=2.0, period=0.5)
    np.testing.assert_allclose(held.value(0.125), [2.0, 2.0])


# ---------------------------------------------------------------------- 2. zero perturbation = nominal
def test_zero_perturbation_reproduces_nominal_indices_exactly() -> None:
    """Monte-Carlo scenarios with every range collapsed onto the paper's values, and sweep levels that are
    the nominal ones, give exactly (bit for bit) the nominal scenario's indices, in a batch beside perturbed
    scenarios."""
    cfg = RobustnessConfig.from_dict(
        {
            "horizon": 0.5,
            "monte_carlo": ZERO_MC,
            "sweeps": {
                "m1": [0.0, 0.5],
                "disturbance_amplitude": [1.0, 3.0],
                "disturbance_shape": ["square", "noise"],
                "measurement_noise": [0.0, 1e-3],
            },
        }
    )
    scen = generate_scenarios(cfg)
    zero = [s for s in scen if s.group == "monte_carlo" or (s.group == "sweep" and s.level in (0.0, 1.0, "square"))]
    perturbed = [s for s in scen if s.group == "sweep" and s not in zero]
    assert len(zero) == 5 + 4 and len(perturbed) == 4
    for name in CONTROLLERS:
        runs = run_controller(name, scen, cfg)
        nominal = {i: runs.indices[i][0] for i in INDICES}
        for s in zero:
            row = int(np.flatnonzero(runs.scenario_ids == s.id)[0])
            for i in INDICES:
                assert same(runs.indices[i][row], nominal[i]), (name, s.factor, s.level, i)
        for s in perturbed:
            row = int(np.flatnonzero(runs.scenario_ids == s.id)[0])
            assert not same(runs.indices["IAE"][row], nominal["IAE"])


def test_nominal_scenario_matches_the_evaluation_harness() -> None:
    """The batched nominal run equals the harness's single-env run: exactly for CSW; for FSW and VUFSW within
    rtol 1e-12 (the controller's batch path and its single-env fast path sum the fuzzy basis in a different
    order; see test_batched_controller_equals_single_controllers)."""
    cfg = RobustnessConfig.from_dict({"horizon": 0.5, "monte_carlo": {"n": 2}, "sweeps": None})
    scen = generate_scenarios(cfg)
    ev = evaluate(list(CONTROLLERS), horizons=(0.5,), record=False)
    for name in CONTROLLERS:
        runs = run_controller(name, scen, cfg)
        for i in INDICES:
            ref = np.array([ev.table.value("0.5", name, j, i) for j in ("rod1", "rod2")])
            if name == "CSW":
                assert same(runs.indices[i][0], ref)
            else:
                np.testing.assert_allclose(runs.indices[i][0], ref, rtol=1e-12, atol=0)


# ---------------------------------------------------------------------- 3. reproducibility
def test_same_seed_same_numbers_whatever_the_batching() -> None:
    cfg = small_config()
    scen = generate_scenarios(cfg)
    a = run_controller("VUFSW", scen, cfg)
    b = run_controller("VUFSW", scen, cfg)
    c = run_controller("VUFSW", scen, cfg, batch_size=4)
    for i in INDICES:
        assert same(a.indices[i], b.indices[i])
        # batches of 4 envs instead of one of 17: every env is computed independently of the others
        assert same(a.indices[i], c.indices[i])
    assert same(a.peak_torque, b.peak_torque) and a.status == b.status


def test_controllers_side_by_side_equal_each_alone() -> None:
    """run_controllers puts the controllers on one vector env (one copy of the scenarios each), a diverging
    scenario included: every number is that of the controller run alone, bit for bit."""
    cfg = small_config()
    scen = [s for s in generate_scenarios(cfg) if s.group != "sweep"][:6]
    scen = [*scen[:3], _diverging(scen[0], 99), *scen[3:]]
    together = run_controllers(CONTROLLERS, scen, cfg, batch_size=4)
    assert list(together) == list(CONTROLLERS)
    for name in CONTROLLERS:
        alone = run_controller(name, scen, cfg)
        r = together[name]
        assert r.policy == alone.policy == name and r.status == alone.status
        assert r.status.count("diverged") >= 1
        assert same(r.scenario_ids, alone.scenario_ids)
        for i in INDICES:
            assert same(r.indices[i], alone.indices[i])
        assert same(r.peak_torque, alone.peak_torque) and same(r.diverged_at, alone.diverged_at)
        assert r.cpu > 0 and r.elapsed > 0


class WrongShape:
    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        return np.zeros((len(obs), 3)), None


def test_run_batches_rejects_bad_actions_and_empty_input() -> None:
    cfg = small_config()
    scen = generate_scenarios(cfg, parts=("monte_carlo",))[1:3]
    with pytest.raises(ValueError, match="policy 'bad' returned actions of shape \\(2, 3\\); expected \\(2, 2\\)"):
        run_batches([("bad", WrongShape())], scen, cfg)
    with pytest.raises(ValueError, match="at least one scenario and one policy"):
        run_batches([], scen, cfg)
    with pytest.raises(ValueError, match="at least one controller"):
        run_controllers([], scen, cfg)
    with pytest.raises(ValueError, match="controller twice: \\['CSW', 'CSW'\\]"):
        run_controllers(["CSW", "CSW"], scen, cfg)


def test_benchmark_in_worker_processes_equals_in_process() -> None:
    cfg = small_config(policies=["CSW", "FSW"])
    scen = generate_scenarios(cfg)
    one = run_benchmark(cfg, scen, jobs=1, agents=[ControllerAgent()])
    two = run_benchmark(cfg, scen, jobs=2, agents=[ControllerAgent()])
    assert one.policies == two.policies == ["CSW", "FSW", "fake-CSW"]
    for name in ("CSW", "FSW", "fake-CSW"):
        for i in INDICES:
            assert same(one.runs[name].indices[i], two.runs[name].indices[i])


# ---------------------------------------------------------------------- divergence
def _diverging(base: Scenario, sid: int) -> Scenario:
    return Scenario(**{**base.__dict__, "id": sid, "group": "sweep", "factor": "x", "disturbance_amplitude": 3.0e4})


@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_diverging_env_is_flagged_and_isolated(name: str) -> None:
    cfg = small_config()
    scen = [s for s in generate_scenarios(cfg) if s.group != "sweep"][:5]
    bad = _diverging(scen[0], 99)
    with_bad = run_controller(name, [*scen[:2], bad, *scen[2:]], cfg)
    alone = run_controller(name, scen, cfg)
    row = int(np.flatnonzero(with_bad.scenario_ids == 99)[0])
    assert with_bad.status[row] == "diverged"
    assert 0 < with_bad.diverged_at[row] < cfg.horizon
    assert all(np.isnan(with_bad.indices[i][row]).all() for i in INDICES)
    keep = with_bad.scenario_ids != 99
    assert [s for s, k in zip(with_bad.status, keep, strict=True) if k] == alone.status == ["ok"] * 5
    for i in INDICES:  # the other envs are unaffected, bit for bit
        assert same(with_bad.indices[i][keep], alone.indices[i])


class NaNAfter:
    """A batched policy that returns NaN torques for env ``env`` from step ``k`` on."""

    def __init__(self, name: str, n: int, env: int, k: int) -> None:
        self.inner = make_controller(name, num_envs=n)
        self.env, self.k, self.calls = env, k, 0

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        u, _ = self.inner.predict(obs, episode_start=episode_start)
        if self.calls >= self.k:
            u = u.copy()
            u[self.env] = np.nan
        self.calls += 1
        return u, None


def test_a_non_finite_torque_ends_that_env_only() -> None:
    cfg = small_config()
    scen = generate_scenarios(cfg, parts=("monte_carlo",))[1:5]
    runs = run_batch(NaNAfter("FSW", 4, 1, 100), scen, cfg, name="FSW")
    ref = run_controller("FSW", scen, cfg)
    assert runs.status == ["ok", "diverged", "ok", "ok"]
    assert runs.diverged_at[1] == pytest.approx(0.1)
    for i in INDICES:
        assert same(runs.indices[i][[0, 2, 3]], ref.indices[i][[0, 2, 3]])


# ---------------------------------------------------------------------- results, summary, CLI
def test_summary_and_files(tmp_path: Path) -> None:
    cfg = small_config(policies=["CSW", "VUFSW"])
    scen = generate_scenarios(cfg)
    bad = _diverging(scen[0], len(scen))
    bad = Scenario(**{**bad.__dict__, "group": "monte_carlo", "factor": "all"})
    result = run_benchmark(cfg, [*scen, bad], jobs=1)
    summary = summarize(result)
    for name in ("CSW", "VUFSW"):
        e = summary[name]
        assert e["n"] == 7 and e["diverged"] == pytest.approx(1 / 7)
        st = e["indices"]["IAE"]["rod1"]
        assert st["q25"] <= st["median"] <= st["q75"] <= st["worst"]
    paths = write_results(result, tmp_path)
    assert {p.name for p in paths.values()} >= {
        "runs.csv",
        "scenarios.csv",
        "results.json",
        "summary.md",
        "robustness_sweeps.png",
        "robustness_monte_carlo.png",
    }
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["runs"]) == 2 * len(result.scenarios)
    assert data["meta"]["config"]["seed"] == cfg.seed
    assert RobustnessConfig.from_dict(yaml.safe_load((tmp_path / "config.yaml").read_text())) == cfg
    lines = (tmp_path / "runs.csv").read_text().splitlines()
    assert len(lines) == 1 + 2 * len(result.scenarios)
    md = summary_markdown(result)
    assert "| CSW | 7 |" in md and "diverged" in md
    assert not list(tmp_path.glob(".*.tmp"))


def test_interrupted_write_leaves_previous_results_intact(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from afsmc_gym.robustness import files as files_mod

    cfg = small_config(policies=["CSW"], sweeps=None)
    result = run_benchmark(cfg, generate_scenarios(cfg), jobs=1)
    write_results(result, tmp_path, figures=False)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    calls = {"n": 0}
    real_csv = files_mod._csv

    def dying_csv(rows: Any) -> str:  # the second CSV (runs.csv) dies half-way through its write
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real_csv(rows)

    monkeypatch.setattr(files_mod, "_csv", dying_csv)
    other = run_benchmark(cfg.replace(seed=99), generate_scenarios(cfg.replace(seed=99)), jobs=1)
    with pytest.raises(KeyboardInterrupt):
        write_results(other, tmp_path, figures=False)
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert set(after) == set(before)  # no temporary file left behind
    assert after["runs.csv"] == before["runs.csv"] and after["results.json"] == before["results.json"]


def test_cli_runs_and_writes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg_path = tmp_path / "r.yaml"
    cfg_path.write_text(yaml.safe_dump({**SMALL, "policies": ["CSW"]}))
    code = rcli.main(["--config", str(cfg_path), "--out", str(tmp_path / "out"), "--no-progress", "--n", "3"])
    assert code == 0
    out = capsys.readouterr().out
    assert "| CSW | 3 |" in out
    assert (tmp_path / "out" / "summary.md").is_file()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--policy", "LQR"], "LQR"),
        (["--n", "-3"], "-3"),
        (["--horizon", "abc"], "abc"),
        (["--horizon", "0"], "'0'"),
        (["--jobs", "0"], "'0'"),
        (["--config", "/nonexistent/r.yaml"], "/nonexistent/r.yaml"),
        (["--agent", "/nonexistent/agent"], "/nonexistent/agent"),
        (["--horizon", "0.0005"], "whole number of control periods"),
        (["--parts", "everything"], "everything"),
    ],
)
def test_cli_rejects_bad_arguments(argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]) -> None:
    try:
        code = rcli.main([*argv, "--no-progress", "--n", "1"] if "--n" not in argv else [*argv, "--no-progress"])
    except SystemExit as exc:  # argparse's own errors
        code = int(exc.code or 0)
    assert code == 2
    assert needle in capsys.readouterr().err


def test_cli_subparser_wiring(tmp_path: Path) -> None:
    import argparse

    parser = argparse.ArgumentParser(prog="afsmc-gym")
    rcli.add_subparser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["robustness", "--policy", "CSW", "--n", "2", "--horizon", "0.1", "--out", str(tmp_path)])
    assert args.func is rcli.run and args.command == "robustness"


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ({"sed": 1}, "sed"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"horizon": "long"}, "horizon"),
        ({"horizon": -1.0}, "horizon"),
        ({"control_period": 0.0}, "control_period"),
        ({"torque_bound": float("nan")}, "torque_bound"),
        ({"policies": ["CSW", "PID"]}, "PID"),
        ({"policies": "CSW"}, "policies"),
        ({"policies": ["CSW", "csw"]}, "twice"),
        ({"policies": [], "agents": []}, "no policy"),
        ({"agents": "a/b"}, "agents"),
        ({"monte_carlo": {"n": 0}}, "monte_carlo.n"),
        ({"monte_carlo": {"samples": 3}}, "samples"),
        ({"monte_carlo": {"plant_relative": 1.5}}, "plant_relative"),
        ({"monte_carlo": {"payload": [1.0, 0.5]}}, "monte_carlo.payload"),
        ({"monte_carlo": {"payload": [1.0]}}, "monte_carlo.payload"),
        ({"monte_carlo": {"disturbance_shapes": ["triangle"]}}, "triangle"),
        ({"monte_carlo": {"disturbance_period": [0.0, 1.0]}}, "disturbance_period"),
        ({"monte_carlo": {"measurement_noise_q": [-1.0, 1.0]}}, "measurement_noise_q"),
        ({"sweeps": {"mass": [0.1]}}, "mass"),
        ({"sweeps": {"m1": []}}, "sweeps.m1"),
        ({"sweeps": {"m1": [-1.0]}}, "sweeps.m1"),
        ({"sweeps": {"disturbance_shape": ["saw"]}}, "saw"),
        ({"sweeps": {"reference_frequency": [0.0]}}, "reference_frequency"),
        ({"horizon": 0.0015}, "whole number"),
        ({"agent_monte_carlo": -1}, "agent_monte_carlo"),
        ({"controller_config": 3}, "controller_config"),
    ],
)
def test_config_rejects_bad_values(data: dict[str, Any], needle: str) -> None:
    with pytest.raises(ValueError, match=None) as info:
        RobustnessConfig.from_dict(data)
    assert needle in str(info.value)


def test_config_file_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"nope\.yaml"):
        load_config(tmp_path / "nope.yaml")
    p = tmp_path / "bad.yaml"
    p.write_text("seed: [1,\n")
    with pytest.raises(ValueError, match=r"bad\.yaml"):
        load_config(p)
    p.write_text("seed: 1\nhorizon: 1e-3\n")  # PyYAML reads 1e-3 as a string: converted explicitly
    assert load_config(p).horizon == pytest.approx(1e-3)


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda: NoiseSignal(seed=-1), "seed"),
        (lambda: NoiseSignal(seed=1.5), "seed"),
        (lambda: NoiseSignal(interval=0.0), "interval"),
        (lambda: NoiseSignal(amplitude=np.ones((3, 2)), seed=[1, 2]), "number of envs"),
        (lambda: MeasurementNoise(np.ones(3), [1]), "std"),
        (lambda: MeasurementNoise(-np.ones(4), [1]), "std"),
        (lambda: MeasurementNoise(np.ones(4), 1), "seeds"),
        (lambda: MixedDisturbance(["saw"], 1.0, 1.0, 0.0, [0]), "saw"),
        (lambda: run_controller("CSW", [nominal_scenario()], RobustnessConfig(), batch_size=0), "batch_size"),
        (lambda: run_controller("PID", [nominal_scenario()], RobustnessConfig()), "PID"),
        (lambda: run_benchmark(RobustnessConfig(), [], jobs=1), "scenario"),
        (lambda: run_benchmark(RobustnessConfig(), [nominal_scenario()], jobs=0), "jobs"),
        (lambda: generate_scenarios(RobustnessConfig(), parts=("all",)), "all"),
    ],
)
def test_api_rejects_bad_values(make: Any, needle: str) -> None:
    with pytest.raises((ValueError, TypeError)) as info:
        make()
    assert needle in str(info.value)


def test_missing_agent_path_is_named(tmp_path: Path) -> None:
    from afsmc_gym.robustness import run_agent

    cfg = small_config()
    with pytest.raises(FileNotFoundError, match="no_agent_here"):
        run_agent(str(tmp_path / "no_agent_here"), [nominal_scenario()], cfg)


def test_summary_handles_no_finite_runs() -> None:
    cfg = small_config(policies=["CSW"], sweeps=None, monte_carlo={"n": 1})
    scen = generate_scenarios(cfg)
    bad = Scenario(**{**_diverging(scen[0], 1).__dict__, "group": "monte_carlo"})
    result = run_benchmark(cfg, [scen[0], bad], jobs=1)
    e = summarize(result)["CSW"]
    assert e["diverged"] == 1.0 and math.isnan(e["indices"]["IAE"]["rod1"]["median"])
    assert "diverged" in summary_markdown(result)


# ---------------------------------------------------------------------- agents
class ControllerAgent:
    """A stand-in for a trained agent (``predict`` + ``make_env``): a controller on the plain single env."""

    name = "fake-CSW"

    def __init__(self) -> None:
        # built on first use, in the process that runs it (a pickled single-env controller loses the views of
        # its fast path: see test_hardening.test_pickled_single_env_controller_resets)
        self.ctrl: Any = None

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        if self.ctrl is None:
            self.ctrl = make_controller("CSW", num_envs=1)
        return self.ctrl.predict(obs, state, episode_start, deterministic)

    def make_env(self, horizon: float) -> Any:
        import gymnasium as gym

        return gym.make("TwoLinkTracking-v0", horizon=horizon)


def test_agent_path_equals_the_batched_path() -> None:
    """An agent runs one scenario at a time on its own env, the scenario set by reset options and the
    measurement noise added to its observation: for CSW (whose single-env and batch paths agree bit for bit)
    this gives the batched numbers, noise disturbances and measurement noise included: IAE and ISV exactly,
    ITAE within rtol 1e-12 (the single env and the vector env accumulate t |e| in a different order)."""
    from afsmc_gym.robustness import run_agent

    cfg = small_config()
    scen = generate_scenarios(cfg)
    assert any(s.noise_q > 0 for s in scen) and {"noise", "sine", "step"} <= {s.disturbance_shape for s in scen}
    agent = run_agent(ControllerAgent(), scen, cfg)
    batched = run_controller("CSW", scen, cfg)
    assert agent.policy == "fake-CSW" and agent.status == batched.status
    assert same(agent.indices["IAE"], batched.indices["IAE"]) and same(agent.indices["ISV"], batched.indices["ISV"])
    np.testing.assert_allclose(agent.indices["ITAE"], batched.indices["ITAE"], rtol=1e-12, atol=0)


class ResidualZeroAgent:
    name = "zero-residual"

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        return np.zeros(2, dtype=np.float32), None

    def make_env(self, horizon: float) -> Any:
        import gymnasium as gym

        from afsmc_gym.envs.residual import RESIDUAL_ENV_ID, register_residual

        register_residual()
        return gym.make(RESIDUAL_ENV_ID, horizon=horizon)


def test_residual_agent_sees_measurement_noise_through_its_inner_env() -> None:
    """A zero residual is VUFSW alone; with measurement noise on the inner env's observation (which feeds both
    VUFSW and the agent) it matches the batched VUFSW run with the same noise. Tolerance rtol 1e-9: the
    residual env's VUFSW takes the single-env path, the batched one the numpy path (last-bit differences,
    see test_batched_controller_equals_single_controllers, grown a little by 0.5 s of closed loop)."""
    from afsmc_gym.robustness import run_agent

    cfg = small_config(monte_carlo={"n": 3})
    scen = generate_scenarios(cfg)
    assert sum(s.noise_q > 0 for s in scen) == 3
    runs = run_agent(ResidualZeroAgent(), scen, cfg)
    batched = run_controller("VUFSW", scen, cfg)
    assert runs.status == batched.status == ["ok"] * len(scen)
    np.testing.assert_allclose(runs.indices["IAE"], batched.indices["IAE"], rtol=1e-9)


class TruncatedObservationAgent(ControllerAgent):
    """An agent whose env shows it only part of the observation: measurement noise cannot be placed."""

    def make_env(self, horizon: float) -> Any:
        import gymnasium as gym

        env = super().make_env(horizon)
        space = gym.spaces.Box(-np.inf, np.inf, shape=(12,), dtype=np.float64)
        return gym.wrappers.TransformObservation(env, lambda o: o[:12], observation_space=space)


def test_agent_skips_what_it_cannot_take_and_the_monte_carlo_limit() -> None:
    from afsmc_gym.robustness import run_agent

    cfg = small_config(monte_carlo={"n": 4})
    scen = generate_scenarios(cfg)
    noisy = [s.noise_q > 0 or s.noise_dq > 0 for s in scen]

    class Half(TruncatedObservationAgent):
        def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
            return np.zeros(2), None

    runs = run_agent(Half(), scen, cfg)
    assert [st == "skipped" for st in runs.status] == noisy
    assert all("measurement noise" in runs.notes[s.id] for s, n in zip(scen, noisy, strict=True) if n)
    limited = run_benchmark(
        cfg.replace(policies=["CSW"], agent_monte_carlo=1), scen, jobs=1, agents=[ControllerAgent()]
    )
    r = limited.runs["fake-CSW"]
    mc = [s.id for s in scen if s.group == "monte_carlo"]
    assert [r.status[int(np.flatnonzero(r.scenario_ids == i)[0])] for i in mc] == [
        "ok",
        "skipped",
        "skipped",
        "skipped",
    ]
    assert summarize(limited)["fake-CSW"]["n"] == 1 and summarize(limited)["CSW"]["n"] == 4


def test_cli_writes_the_docs_page(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cfg_path = tmp_path / "r.yaml"
    cfg_path.write_text(yaml.safe_dump({**SMALL, "policies": ["VUFSW"]}))
    argv = [
        "--config",
        str(cfg_path),
        "--out",
        str(tmp_path / "out"),
        "--docs",
        str(tmp_path / "docs"),
        "--no-progress",
    ]
    monkeypatch.setattr("sys.argv", ["afsmc-gym", "robustness", *argv])
    assert rcli.main(argv) == 0
    page = (tmp_path / "docs" / "robustness.md").read_text()
    assert f"`python -m afsmc_gym.robustness {' '.join(argv)}`" in page
    assert f"afsmc-gym {afsmc_version}" in page  # the version from afsmc_gym/_version.py
    assert "## Findings" in page and "figures/robustness_sweeps.png" in page
    for stem in ("robustness_sweeps", "robustness_monte_carlo"):
        png = tmp_path / "docs" / "figures" / f"{stem}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size < 200_000


def test_results_round_trip_and_replot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """results.json holds everything: loading it back gives the same summary and the same pages."""
    from afsmc_gym.robustness.files import load_results, run_rows, write_docs

    cfg = small_config(policies=["CSW", "VUFSW"])
    scen = generate_scenarios(cfg)
    result = run_benchmark(cfg, [*scen, _diverging(scen[0], len(scen))], jobs=1, agents=[ControllerAgent()])
    write_results(result, tmp_path / "out", figures=False)
    back = load_results(tmp_path / "out")
    assert back.config == cfg and [s.to_row() for s in back.scenarios] == [s.to_row() for s in result.scenarios]
    assert json.dumps(summarize(back)) == json.dumps(summarize(result))
    assert summary_markdown(back) == summary_markdown(result)
    for name in result.policies:
        assert same(back.runs[name].peak_torque, result.runs[name].peak_torque)
        assert back.runs[name].status == result.runs[name].status
    # schema 2: strict JSON, null for the diverged run's indices and for every finished run's diverged_at
    text = (tmp_path / "out" / "results.json").read_text(encoding="utf-8")
    doc = json.loads(text, parse_constant=lambda token: pytest.fail(f"non-strict JSON token {token}"))
    assert doc["schema_version"] == 2
    finished = [r for r in doc["runs"] if r["status"] != "diverged"]
    diverged = [r for r in doc["runs"] if r["status"] == "diverged"]
    assert finished and diverged
    assert all(r["diverged_at"] is None for r in finished)
    assert all(r["IAE_rod1"] is None and r["diverged_at"] > 0 for r in diverged)
    # a version 1 file (bare NaN, no schema_version: what the writer did before) loads to the same result
    v1 = {k: v for k, v in json.loads(text).items() if k != "schema_version"}
    v1["summary"], v1["runs"] = summarize(result), run_rows(result)
    (tmp_path / "v1").mkdir()
    (tmp_path / "v1" / "results.json").write_text(json.dumps(v1), encoding="utf-8")
    assert "NaN" in (tmp_path / "v1" / "results.json").read_text(encoding="utf-8")
    old = load_results(tmp_path / "v1")
    assert json.dumps(summarize(old)) == json.dumps(summarize(result))
    for name in result.policies:
        assert same(old.runs[name].diverged_at, result.runs[name].diverged_at)
        assert all(same(old.runs[name].indices[i], result.runs[name].indices[i]) for i in INDICES)
    write_docs(back, tmp_path / "docs", command="x")
    assert rcli.main(["--from-results", str(tmp_path / "out"), "--docs", str(tmp_path / "docs2")]) == 0
    assert "| VUFSW |" in capsys.readouterr().out
    with pytest.raises(FileNotFoundError, match=r"results\.json"):
        load_results(tmp_path / "nothing")
    (tmp_path / "bad.json").write_text('{"meta": {}}')
    with pytest.raises(ValueError, match=r"bad\.json"):
        load_results(tmp_path / "bad.json")


def test_noise_and_mixed_grid_values_equal_lockstep_values() -> None:
    """The block evaluation of the noise and of a mixed batch (what the vector env's table uses) gives the
    values of lockstep queries one time at a time, across a generator block's edge too."""
    seeds = np.array([3, 17, 99])
    amp = np.array([[0.5, 1.0], [2.0, 2.0], [1.0, 0.1]])
    interval = np.array([[0.001, 0.002], [0.5, 0.5], [0.001, 0.003]])
    noise = NoiseSignal(amplitude=amp, interval=interval, seed=seeds)
    times = (np.arange(4000, 4300) + 0.5) * 1e-3  # interval 1 ms: draw 4096 starts the next generator block
    grid = noise.grid_value(times)
    fresh = NoiseSignal(amplitude=amp, interval=interval, seed=seeds)
    assert same(grid, np.stack([fresh.value(np.full(3, t)) for t in times]))
    cfg = small_config(monte_carlo={"n": 12})
    scen = generate_scenarios(cfg, parts=("monte_carlo",))[1:]
    _, dist = batch_signals(scen)
    grid = dist.grid_value(times)
    assert grid.shape == (times.size, len(scen), 2)
    assert same(grid, np.stack([dist.value(np.full(len(scen), t)) for t in times]))


# ---------------------------------------------------------------------- tail risk and the output lock
def test_cvar_on_synthetic_samples() -> None:
    from afsmc_gym.robustness.stats import cvar

    assert cvar(np.arange(1.0, 101.0)) == pytest.approx(95.5)  # the mean of the worst 10 of 100
    assert cvar(np.arange(1.0, 16.0)) == pytest.approx((15 + 0.5 * 14) / 1.5)  # 1.5 samples: one and a half
    assert cvar([3.0, 1.0, 2.0], level=0.0) == pytest.approx(2.0)  # level 0: the mean
    x = np.random.default_rng(3).exponential(size=200_000)
    assert cvar(x) == pytest.approx(1 + math.log(10), rel=1e-2)  # exponential(1): CVaR90 = 1 + ln 10
    assert math.isnan(cvar([]))
    with pytest.raises(ValueError, match="finite"):
        cvar([1.0, math.nan])
    with pytest.raises(ValueError, match="level"):
        cvar([1.0], level=1.5)


def test_summary_reports_cvar_and_failure_rate() -> None:
    from afsmc_gym.robustness.stats import cvar

    cfg = small_config(policies=["CSW"], sweeps=None, monte_carlo={"n": 9})
    scen = generate_scenarios(cfg)
    bad = Scenario(**{**_diverging(scen[0], len(scen)).__dict__, "group": "monte_carlo"})
    result = run_benchmark(cfg, [*scen, bad], jobs=1)
    e = summarize(result)["CSW"]
    assert e["n"] == 10 and e["failure_rate"] == e["diverged"] == pytest.approx(0.1)
    runs = result.runs["CSW"]
    pos = {int(s): r for r, s in enumerate(runs.scenario_ids.tolist())}
    finished = [runs.indices["IAE"][pos[s.id], 0] for s in scen if s.group == "monte_carlo"]
    st = e["indices"]["IAE"]["rod1"]
    assert st["cvar90"] == pytest.approx(cvar(finished)) and st["median"] <= st["cvar90"] <= st["worst"]
    # 9 finished runs: the worst 10 % is 0.9 of the worst run
    assert st["cvar90"] == pytest.approx(max(finished))
    assert "CVaR90" in summary_markdown(result) and "failure rate" in summary_markdown(result)


def test_cli_refuses_an_output_folder_in_use(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from afsmc_gym.io import LOCK_NAME, folder_lock

    out = tmp_path / "out"
    with folder_lock(out):
        assert rcli.main(["--policy", "CSW", "--n", "1", "--out", str(out), "--no-progress"]) == 2
        assert "is in use by another run" in capsys.readouterr().err
        assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]  # nothing written beside the holder's lock
    assert not out.joinpath(LOCK_NAME).exists()


@pytest.mark.parametrize("n_scenarios", [1, 3])
def test_controllers_run_together_score_as_alone(n_scenarios: int) -> None:
    """Several controllers in one compiled call each start from the scenarios' own initial state: with one scenario
    the plants' state slices are contiguous views of the shared initial observations unless copied, and CSW after
    VUFSW-fit then started where VUFSW-fit ended (joint-1 IAE 0.560 against 0.497 over 1 s)."""
    from afsmc_gym.robustness.runner import run_controllers

    cfg = RobustnessConfig.from_dict({"horizon": 0.5, "monte_carlo": {"n": 2}, "sweeps": None, "policies": ["CSW"]})
    scenarios = generate_scenarios(cfg)[:n_scenarios]
    alone = run_controllers(["CSW"], scenarios, cfg)["CSW"]
    together = run_controllers(["VUFSW-fit", "FSW", "CSW"], scenarios, cfg)["CSW"]
    for key in ("IAE", "ITAE", "ISV"):
        np.testing.assert_array_equal(together.indices[key], alone.indices[key])
    np.testing.assert_array_equal(together.peak_torque, alone.peak_torque)
