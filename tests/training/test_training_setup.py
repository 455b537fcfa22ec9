"""The plain agents' training set-up (afsmc_gym.wrappers.TrackingTraining, TwoLinkTrackingTrain-v0), its configs,
the benchmark report's crossover computation, and rl-zoo3 as a client."""

from __future__ import annotations

import csv
import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import afsmc_gym  # noqa: F401  (registers the ids)
from afsmc_gym.wrappers import TRAIN_OBS_SCALE, TrackingTraining, make_training_env
from baselines.config import CONFIG_DIR, load_train_config
from baselines.envs import make_agent_env
from baselines.report import (
    Curve,
    base_crossover_table,
    beats_base,
    crossover,
    crossover_table,
    divergence_table,
    reference_of,
    seed_mean,
    targets,
)

ROOT = Path(__file__).resolve().parents[2]


def _wrapped(**kw: object) -> TrackingTraining:
    env = make_training_env(obs_scale=None, training=dict(kw))
    inner = env
    while not isinstance(inner, TrackingTraining):
        inner = inner.env  # type: ignore[assignment]
    return inner


# ---------------------------------------------------------------------- the wrapper
def test_reward_is_bounded_and_one_on_the_reference() -> None:
    w = _wrapped(torque_weight=0.05)
    assert w.reward(np.zeros(2), np.zeros(2)) == 1.0
    assert w.reward(np.array([10.0, -10.0]), np.full(2, 30.0)) == pytest.approx(-0.05)
    assert w.reward(np.array([0.25, 0.0]), np.zeros(2)) == pytest.approx(1.0 - 0.25)
    env = make_training_env(obs_scale=None)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(300):
        _, r, terminated, truncated, info = env.step(rng.uniform(-1, 1, size=2).astype(np.float32))
        assert -0.05 - 1e-12 <= r <= 1.0
        assert math.isfinite(info["index_reward"])
        if terminated or truncated:
            env.reset()


def test_leaving_the_band_terminates() -> None:
    env = make_training_env(obs_scale=None, training={"error_band": 1.5})
    env.reset(seed=0, options={"state": [3.0, 0.0, 0.0, 0.0]})  # e1 = y_d - q1 = -3 rad at once
    _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert terminated and not truncated and info["left_band"]
    env = make_training_env(obs_scale=None, training={"error_band": None})
    env.reset(seed=0, options={"state": [3.0, 0.0, 0.0, 0.0]})
    _, _, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert not terminated and not info["left_band"]


def test_randomised_starts_follow_the_seed_and_cover_the_paper_start() -> None:
    env = make_training_env(obs_scale=None)
    starts = []
    for seed in (0, 0, 1):
        obs, info = env.reset(seed=seed)
        starts.append((obs.copy(), info["reference_phase"].copy()))
    np.testing.assert_array_equal(starts[0][0], starts[1][0])
    np.testing.assert_array_equal(starts[0][1], starts[1][1])
    assert not np.array_equal(starts[0][0], starts[2][0])
    base = env.unwrapped
    obs, info = env.reset(seed=5)
    phase = info["reference_phase"]
    np.testing.assert_allclose(obs[8:10], np.sin(phase))  # y_d(0) = sin(phi)
    e0 = obs[4:6]
    assert np.all(np.abs(e0) <= 1.2) and base.time == 0.0
    # The paper's start (e = -1 rad, de = +1 rad/s at phase 0) lies inside the ranges.
    w = _wrapped()
    assert w.start_error is not None and w.start_rate is not None and w.start_error >= 1.0 and w.start_rate >= 1.0


def test_explicit_reset_options_win_over_the_randomisation() -> None:
    env = make_training_env(obs_scale=None)
    obs, info = env.reset(seed=0, options={"state": [1.0, 0.0, 1.0, 0.0], "reference": {"kind": "sine"}})
    np.testing.assert_array_equal(env.unwrapped.state, [1.0, 0.0, 1.0, 0.0])
    np.testing.assert_array_equal(info["reference_phase"], [0.0, 0.0])


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"error_scale": 0.0}, "error_scale"),
        ({"error_band": -1.0}, "error_band"),
        ({"phase_range": (1.0, 0.0)}, "lo <= hi"),
        ({"torque_weight": "a"}, "torque_weight"),
    ],
)
def test_bad_arguments_are_named(kw: dict, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        make_training_env(training=kw)


def test_registered_training_id_passes_the_checkers() -> None:
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make("TwoLinkTrackingTrain-v0")
    assert env.action_space.dtype == np.float32 and env.observation_space.dtype == np.float32
    with pytest.warns() as record:
        sb3_check(env.unwrapped, warn=True)  # the raw torque scale: SB3 warns
        gym_check(env.unwrapped, skip_render_check=True)
    assert record  # some warning about the raw env (infinite observation bounds, torque scale)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check(gym.make("TwoLinkTrackingTrain-v0"), warn=True)  # the full training stack: silent


# ---------------------------------------------------------------------- the configs
def test_plain_configs_are_the_registered_training_set_up() -> None:
    """configs/ppo.yaml (and sac, td3) describe the same env as TwoLinkTrackingTrain-v0's defaults."""
    defaults = TrackingTraining.__init__.__kwdefaults__ or {}
    for algo in ("ppo", "sac", "td3"):
        cfg = load_train_config(CONFIG_DIR / f"{algo}.yaml")
        assert cfg.training is not None
        for k, v in cfg.training.items():
            assert v == defaults[k], (algo, k)
        assert tuple(cfg.obs_scale or ()) == TRAIN_OBS_SCALE
        assert cfg.env_kwargs == {"control_period": 0.01, "substeps": 10, "max_torque": 30.0}
        assert cfg.train_horizon == 10.0 and cfg.eval_horizon == 20.0
        # scoring env: the paper's scenario, no training wrapper, 20 s
        env = make_agent_env(cfg, 20.0)
        obs, _ = env.reset(seed=0)
        np.testing.assert_array_equal(env.unwrapped.state, [1.0, 0.0, 1.0, 0.0])


def test_training_and_scoring_envs_see_the_same_observation() -> None:
    cfg = load_train_config(CONFIG_DIR / "ppo.yaml")
    a = make_agent_env(cfg, 10.0, training=True)
    b = gym.make("TwoLinkTrackingTrain-v0")
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    np.testing.assert_array_equal(oa, ob)
    act = np.array([0.3, -0.2], dtype=np.float32)
    ra = a.step(act)
    rb = b.step(act)
    np.testing.assert_array_equal(ra[0], rb[0])
    assert ra[1] == rb[1]


def test_zoo_hyperparams_equal_the_ppo_config() -> None:
    zoo = yaml.safe_load((ROOT / "baselines" / "hyperparams" / "ppo.yml").read_text())["TwoLinkTrackingTrain-v0"]
    cfg = load_train_config(CONFIG_DIR / "ppo.yaml")
    assert zoo["n_envs"] == cfg.n_envs and float(zoo["n_timesteps"]) == cfg.n_timesteps
    for k, v in cfg.hyperparams.items():
        if k == "policy_kwargs":
            assert eval(zoo[k]) == v  # the zoo writes it as a Python expression
        else:
            assert zoo[k] == pytest.approx(v), k


# ---------------------------------------------------------------------- crossover
def _curve(name: str, iae1: list[float], iae2: list[float]) -> Curve:
    steps = np.arange(len(iae1)) * 1000.0
    vals = {f"{i}_{j}": np.ones(len(iae1)) for j in ("rod1", "rod2") for i in ("IAE", "ITAE", "ISV")}
    vals["IAE_rod1"] = np.array(iae1)
    vals["IAE_rod2"] = np.array(iae2)
    return Curve(name, steps, steps / 100.0, vals)


def test_crossover_on_a_synthetic_curve() -> None:
    steps = np.array([0.0, 10.0, 20.0, 30.0])
    iae = {"rod1": np.array([5.0, 0.8, 0.5, 0.4]), "rod2": np.array([5.0, 0.5, math.nan, 0.1])}
    assert crossover(steps, iae, {"rod1": 0.9, "rod2": 0.6}, steps * 2) == (10.0, 20.0)
    hit = crossover(steps, iae, {"rod1": 0.6, "rod2": 0.6})  # the NaN at 20 counts as not below
    assert hit is not None and hit[0] == 30.0 and math.isnan(hit[1])  # no wall times given
    assert crossover(steps, iae, {"rod1": 0.1, "rod2": 0.6}) is None
    # an agent equal to the controller up to floating-point noise (a zero residual on its base) does not beat it
    noise = {j: np.array([0.4 * (1 - 1e-13), 0.3]) for j in ("rod1", "rod2")}
    hit = crossover(np.array([0.0, 10.0]), noise, {"rod1": 0.4, "rod2": 0.4})
    assert hit is not None and hit[0] == 10.0


def test_seed_mean_and_the_crossover_table() -> None:
    runs = [_curve("PPO-s0", [3, 1.0, 0.5], [3, 0.2, 0.2]), _curve("PPO-s1", [3, 0.6, 0.5], [3, 0.4, math.nan])]
    steps, wall, values = seed_mean(runs)
    np.testing.assert_allclose(values["IAE_rod1"], [3, 0.8, 0.5])
    assert math.isnan(values["IAE_rod2"][2])  # a diverged seed makes the mean NaN
    c = {"rod1": {"IAE": 0.9, "ITAE": 1, "ISV": 1}, "rod2": {"IAE": 0.35, "ITAE": 1, "ISV": 1}}
    table = {"20": {"CSW": c, "FSW": c, "VUFSW": c, "VUFSW-fit": {**c, "rod2": {"IAE": 0.1, "ITAE": 1, "ISV": 1}}}}
    text = crossover_table({"PPO": runs}, table)
    assert "| PPO | 2 | 2,000 | 1,000 steps, 0.2 min |" in text
    assert text.strip().endswith("not within budget |")
    with pytest.raises(ValueError, match="different steps"):
        seed_mean([runs[0], Curve("x", runs[0].steps * 2, runs[0].wall, runs[0].values)])


def _cells(iae: list[float], itae: list[float], isv: list[float]) -> dict[str, np.ndarray]:
    return {
        f"{i}_{j}": np.array(v, dtype=float)
        for i, v in (("IAE", iae), ("ITAE", itae), ("ISV", isv))
        for j in ("rod1", "rod2")
    }


def test_beats_base_needs_every_iae_and_itae_cell_and_at_most_5_percent_more_isv() -> None:
    base = {j: {"IAE": 1.0, "ITAE": 2.0, "ISV": 100.0} for j in ("rod1", "rod2")}
    steps = np.array([0.0, 10.0, 20.0, 30.0, 40.0])
    # step 10: ITAE not below; step 20: ISV +6 %; step 30: ISV +5 % exactly (allowed); step 40: better still
    values = _cells([1.0, 0.9, 0.9, 0.9, 0.8], [2.0, 2.0, 1.5, 1.5, 1.0], [100.0, 100.0, 106.0, 105.0, 90.0])
    assert beats_base(steps, values, base, steps / 10) == (30.0, 3.0)
    values["ITAE_rod2"][3] = math.nan  # a diverged evaluation is not a win
    assert beats_base(steps, values, base)[0] == 40.0  # type: ignore[index]
    assert beats_base(steps, values, base, isv_allowance=0.0)[0] == 40.0  # type: ignore[index]
    values["IAE_rod1"][4] = 1.0 * (1 - 1e-13)  # equal to the base up to floating-point noise
    assert beats_base(steps, values, base) is None
    for bad in (-0.1, math.nan, "5 %"):
        with pytest.raises(ValueError, match="isv_allowance"):
            beats_base(steps, values, base, isv_allowance=bad)  # type: ignore[arg-type]


def test_the_base_crossover_table_has_one_row_per_residual_group() -> None:
    base = {j: {"IAE": 1.0, "ITAE": 2.0, "ISV": 100.0} for j in ("rod1", "rod2")}
    other = {j: {"IAE": 0.1, "ITAE": 0.1, "ISV": 1.0} for j in ("rod1", "rod2")}
    table = {"20": {"CSW": other, "FSW": other, "VUFSW": other, "VUFSW-fit": base}}
    steps = np.array([0.0, 1000.0, 2000.0])

    def run(name: str, iae: float) -> Curve:
        return Curve(name, steps, steps / 100.0, _cells([1.0, 1.0, iae], [2.0, 2.0, 1.0], [100.0, 100.0, 100.0]))

    curves = {
        "PPO": [run("PPO-s0", 0.5)],
        "TD3-residual-fit": [run("TD3-residual-fit-s0", 0.5), run("TD3-residual-fit-s1", 1.3)],  # mean 0.9
        "PPO-residual-fit-robust": [run("PPO-residual-fit-robust-s0", 1.1)],
    }
    text = base_crossover_table(curves, table)
    assert "| TD3-residual-fit | 2 | VUFSW-fit | 2,000 | 2,000 steps, 0.3 min |" in text
    assert "| PPO-residual-fit-robust | 1 | VUFSW-fit | 2,000 | not within budget |" in text
    assert "| PPO |" not in text  # plain agents have no base
    assert reference_of("PPO-residual-robust") == "VUFSW" and reference_of("PPO-robust") == "CSW"


def test_the_divergence_table_counts_where_an_agent_diverges_and_its_base_does_not(tmp_path: Path) -> None:
    runs = [
        ("nominal", 0, "PPO-residual-fit-s0", "diverged"),  # not a Monte-Carlo scenario: not counted
        ("nominal", 0, "VUFSW-fit", "ok"),
        *[("monte_carlo", k, "VUFSW-fit", "diverged" if k == 2 else "ok") for k in range(1, 5)],
        *[("monte_carlo", k, "PPO-residual-fit-s0", "diverged" if k in (2, 3) else "ok") for k in range(1, 5)],
        *[("monte_carlo", k, "SAC-residual-s0", "ok") for k in range(1, 4)],
        *[("monte_carlo", k, "VUFSW", "diverged") for k in range(1, 5)],
        ("monte_carlo", 1, "PPO-s0", "diverged"),  # a plain agent: no base, not in the table
        # a scenario an agent did not run (afsmc-gym robustness --agent-monte-carlo): not counted for it
        ("monte_carlo", 5, "PPO-residual-fit-s0", "skipped"),
        ("monte_carlo", 5, "VUFSW-fit", "diverged"),
    ]
    path = tmp_path / "runs.csv"
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["scenario", "group", "policy", "status"])
        w.writerows([(k, g, p, st) for g, k, p, st in runs])
    text, ok = divergence_table([path])
    assert "| PPO-residual-fit-s0 | VUFSW-fit | 4 | 2 | 1 | 1 |" in text
    assert "| SAC-residual-s0 | VUFSW | 3 | 0 | 3 | 0 |" in text
    assert "PPO-s0" not in text and ok is False
    with open(path, "a", newline="", encoding="utf-8") as fh:
        csv.writer(fh).writerow([1, "monte_carlo", "TD3-residual-fit-robust-s0", "ok"])
    assert "| TD3-residual-fit-robust-s0 | VUFSW-fit | 1 | 0 | 0 | 0 |" in divergence_table([path])[0]
    only = tmp_path / "only.csv"
    only.write_text("scenario,group,policy,status\n1,monte_carlo,SAC-residual-s0,ok\n", encoding="utf-8")
    with pytest.raises(ValueError, match="its base VUFSW has no"):
        divergence_table([only])


def test_targets_on_a_synthetic_table() -> None:
    def row(iae: float, itae: float, isv: float) -> dict:
        return {j: {"IAE": iae, "ITAE": itae, "ISV": isv} for j in ("rod1", "rod2")}

    table = {
        h: {
            "CSW": row(1, 1, 10),
            "FSW": row(2, 2, 5),
            "VUFSW": row(1, 1, 10),
            "VUFSW-fit": row(1, 1, 10),
            "PPO-s0": row(0.5, 0.5, 9),
            "PPO-s1": row(0.7, 0.9, 10),
            "SAC-residual-fit-s0": row(0.79, 0.49, 10.5),  # IAE -21 %, ITAE -51 %, ISV +5 %: the target exactly
        }
        for h in ("20", "100")
    }
    got = [ok for _, ok, _ in targets(table)]
    # PPO's mean (0.6, 0.7, 9.5) has a higher ITAE: no plain agent dominates; the stretch target compares with the
    # paper's own VUFSW rows
    assert got == [True, True, True, True, False]
    for h in ("20", "100"):
        table[h]["SAC-residual-fit-s0"] = row(0.79, 0.49, 10.6)  # ISV +6 %
    assert [ok for s, ok, _ in targets(table) if s.startswith("Residual on VUFSW-fit")] == [False]
    for h in ("20", "100"):
        table[h]["SAC-residual-fit-s0"] = row(0.79, 0.49, 10.5)
        table[h]["TD3-s0"] = row(0.79, 0.49, 10.5)  # as good everywhere: dominates (at least as good)
        table[h]["SAC-residual-s0"] = row(0.99, 0.5, 10)
    res = {s: (ok, d) for s, ok, d in targets(table)}
    dom = [v for s, v in res.items() if s.startswith("No plain agent dominates SAC-residual-fit")]
    assert dom == [(False, "dominated by TD3")]
    pub = [ok for s, ok, _ in targets(table) if s.startswith("Residual on the published VUFSW (SAC-residual")]
    assert pub == [True]
    table["100"]["SAC-residual-s0"] = row(1.0, 0.5, 10)  # equal to VUFSW-fit's IAE at 100 s: not below
    assert [ok for s, ok, _ in targets(table) if s.startswith("Residual on the published VUFSW")] == [False]
    for h in ("20", "100"):
        del table[h]["TD3-s0"], table[h]["SAC-residual-s0"]
    for h in ("20", "100"):
        table[h]["PPO-s9"] = row(1e-3, 1e-3, 1.0)
    assert targets(table)[-1][1:] == (True, "PPO-s9")
    for h in ("20", "100"):
        del table[h]["PPO-s9"]
    table["100"]["PPO-s1"] = row(math.nan, math.nan, math.nan)
    table["20"]["SAC-residual-fit-s0"] = row(0.81, 0.7, 10)
    res = {s: ok for s, ok, _ in targets(table)}
    assert res["Plain PPO: no seed diverges over 100 s"] is False
    assert [ok for s, ok, _ in targets(table) if s.startswith("Residual on VUFSW-fit")] == [False]
    # several seeded residual groups: one line each (the target is for the best algorithm, the one with seeds)
    for h in ("20", "100"):
        for s in range(2):
            table[h][f"PPO-residual-fit-s{s}"] = row(0.7, 0.45, 9)
            table[h][f"SAC-residual-fit-s{s + 1}"] = row(0.81, 0.7, 10)
    fit = {s.split("(")[1].split(",")[0]: ok for s, ok, _ in targets(table) if s.startswith("Residual on VUFSW-fit")}
    assert fit == {"SAC-residual-fit": False, "PPO-residual-fit": True}


# ---------------------------------------------------------------------- rl-zoo3
@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl-zoo3 is not installed (extra [zoo])")
def test_rl_zoo3_trains_and_replays_the_training_set_up(tmp_path: Path) -> None:
    conf = ROOT / "baselines" / "hyperparams" / "ppo.yml"
    common = ["--algo", "ppo", "--env", "TwoLinkTrackingTrain-v0", "--gym-packages", "afsmc_gym"]
    train = [
        sys.executable,
        "-m",
        "rl_zoo3.train",
        *common,
        "-conf",
        str(conf),
        "-n",
        "4096",
        "--seed",
        "0",
        "--log-folder",
        str(tmp_path),
        "--eval-freq",
        "-1",
        "--verbose",
        "0",
    ]
    subprocess.run(train, check=True, cwd=tmp_path, timeout=600, capture_output=True)
    model = tmp_path / "ppo" / "TwoLinkTrackingTrain-v0_1" / "TwoLinkTrackingTrain-v0.zip"
    assert model.is_file()
    enjoy = [sys.executable, "-m", "rl_zoo3.enjoy", *common, "-f", str(tmp_path), "--no-render", "-n", "200"]
    out = subprocess.run(enjoy, check=True, cwd=tmp_path, timeout=600, capture_output=True, text=True)
    assert "Loading" in out.stdout + out.stderr
    # The zoo's model scores on the paper's scenario through the same observation and action layout.
    from stable_baselines3 import PPO

    agent = PPO.load(model, device="cpu")
    cfg = load_train_config(CONFIG_DIR / "ppo.yaml")
    env = make_agent_env(cfg, 1.0)
    obs, _ = env.reset(seed=0)
    a, _ = agent.predict(obs, deterministic=True)
    assert a.shape == (2,) and np.all(np.abs(a) <= 1.0 + 1e-6)
