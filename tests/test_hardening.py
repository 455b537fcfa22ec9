"""Hardening: long runs without NaN or drift, and clear errors for every kind of bad input a user can pass.

The 1000 s runs (1e6 control steps per controller) are in ``benchmarks/bench_robustness.py --hardening``; here
each controller runs 100 s (1e5 steps, a few seconds on the single-env fast path).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import afsmc_gym  # noqa: F401  (registers the env)
from afsmc_gym.config import CONFIG_CLASSES, load_configs
from afsmc_gym.controllers import make_controller
from afsmc_gym.envs.two_link_tracking import TwoLinkTrackingEnv
from afsmc_gym.envs.two_link_tracking_vector import TwoLinkTrackingVectorEnv
from afsmc_gym.paper.results import write_json
from afsmc_gym.vocabulary import PAPER_CONTROLLERS as CONTROLLERS
from afsmc_gym.vocabulary import atomic_write


# ---------------------------------------------------------------------- long runs
@pytest.mark.parametrize("name", CONTROLLERS)
def test_long_run_stays_finite_without_drift(name: str) -> None:
    """100 s on the paper's scenario: every estimate finite, the projected ones on their bounds (crossed by at
    most one Euler step, see afsmc_gym.controllers.base: 1e-3 here), and no drift: the compensation
    omega_hat moves less over the last 25 s than over the 25 s before, and the tracking error over the last
    25 s is at most 1.5 times that of the 25 s before.
    """
    env = TwoLinkTrackingEnv(horizon=None)
    ctrl = make_controller(name, num_envs=1)
    cfg = ctrl.config
    obs, _ = env.reset(seed=0)
    marks: dict[int, tuple[dict[str, np.ndarray], np.ndarray]] = {}
    for k in range(1, 100_001):
        obs, _, terminated, _, info = env.step(ctrl.act(obs))
        assert not terminated, f"{name} diverged at {env.time} s"
        if k % 25_000 == 0:
            marks[k] = (ctrl.internals(), np.array(info["IAE"]))
    st, _ = marks[100_000]
    for v in st.values():
        assert np.all(np.isfinite(v))
    assert np.all(np.isfinite(obs))
    norms = np.linalg.norm(st["theta_e"][0], axis=-1)
    assert np.all(norms <= np.array(cfg.Me) * (1 + 1e-3)), norms
    if "theta_s" in st:
        ts = np.linalg.norm(st["theta_s"][0], axis=-1)
        bound = np.maximum(np.array(cfg.Ms), np.linalg.norm(cfg.theta_s0))  # type: ignore[attr-defined]
        assert np.all(ts <= bound * (1 + 1e-3)), ts
    if "beta" in st:
        beta = np.abs(st["beta"][0])
        bound = np.maximum(np.array(cfg.M), np.abs(np.array(cfg.beta0)))  # type: ignore[attr-defined]
        # beta may cross its bound by one Euler step (dt gamma3 |s| |theta_s' zeta_s| <= 0.1 in the transient)
        # before the projection freezes it; after that it must not move outward.
        assert np.all(beta <= bound + 0.1), beta
        assert np.all(beta <= np.maximum(np.abs(marks[50_000][0]["beta"][0]), bound) + 1e-12), beta
    (s50, i50), (s75, i75), (s100, i100) = marks[50_000], marks[75_000], marks[100_000]
    if ctrl.uses_omega_hat:
        # omega_hat integrates s with no projection (4.18), (4.29): it moves while s has a mean, and must
        # settle, not run away. FSW's is still settling at 100 s (it levels off near -1.6 rad/s^2 after
        # ~750 s: benchmarks/bench_robustness.py --hardening): the test asks for a slowing, bounded motion.
        early = np.abs(s75["omega_hat"] - s50["omega_hat"])
        late_move = np.abs(s100["omega_hat"] - s75["omega_hat"])
        assert np.all(late_move <= early + 1e-3), (s50["omega_hat"], s75["omega_hat"], s100["omega_hat"])
        assert np.all(np.abs(s100["omega_hat"]) < 5.0)
    late, before = i100 - i75, i75 - i50
    assert np.all(late <= 1.5 * before + 1e-6), (before, late)


def test_vector_env_long_batched_run_is_finite() -> None:
    """A batch of perturbed plants for 5 s per controller: no env diverges, every index is finite."""
    from afsmc_gym.robustness import RobustnessConfig, generate_scenarios, run_benchmark

    cfg = RobustnessConfig.from_dict({"horizon": 5.0, "monte_carlo": {"n": 3}, "sweeps": None})
    result = run_benchmark(cfg, generate_scenarios(cfg), jobs=1)
    for name, runs in result.runs.items():
        assert runs.status == ["ok"] * 4, name
        for v in runs.indices.values():
            assert np.all(np.isfinite(v))


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_pickled_controller_resets(name: str, n: int) -> None:
    """Both paths keep views of theta_e; pickling must rebuild them, not copy them apart."""
    import pickle

    one = np.array([0.5, 0.1, 0.4, 0.0, 0.3, 0.2, 0.1, 0.1, 0.8, 0.6, 0.5, 0.8, -0.8, -0.6])
    obs = one if n == 1 else np.tile(one, (n, 1))
    ctrl = pickle.loads(pickle.dumps(make_controller(name, num_envs=n)))
    for _ in range(5):
        ctrl.act(obs)
    ctrl.reset_envs(list(range(n)))
    np.testing.assert_array_equal(ctrl.act(obs), make_controller(name, num_envs=n).act(obs))


# ---------------------------------------------------------------------- env kwargs
@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"control_period": -1e-3}, "control_period"),
        ({"control_period": "fast"}, "control_period"),
        ({"substeps": 0}, "substeps"),
        ({"substeps": 1.5}, "substeps"),
        ({"horizon": 0.0}, "horizon"),
        ({"horizon": 0.0015}, "horizon"),
        ({"params": {"m1": 1.0, "mass": 2.0}}, "mass"),
        ({"params": {"m1": -1.0}}, "m1"),
        ({"params": {"delta_e": math.nan}}, "delta_e"),
        ({"params": "heavy"}, "params"),
        ({"disturbance": {"kind": "saw"}}, "saw"),
        ({"disturbance": {"kind": "square", "periode": 1.0}}, "periode"),
        ({"disturbance": "loud"}, "loud"),
        ({"reference": {"kind": "cosine"}}, "cosine"),
        ({"initial_state": [1.0, 0.0]}, "initial state"),
        ({"init_noise": -0.1}, "init_noise"),
        ({"param_noise": 1.5}, "param_noise"),
        ({"max_torque": 0.0}, "max_torque"),
        ({"reward_weights": (1.0,)}, "reward_weights"),
    ],
)
def test_env_kwargs_are_validated(kwargs: dict[str, Any], needle: str) -> None:
    with pytest.raises((ValueError, TypeError)) as info:
        gym.make("TwoLinkTracking-v0", **kwargs)
    assert needle in str(info.value)
    with pytest.raises((ValueError, TypeError)) as info:
        TwoLinkTrackingVectorEnv(num_envs=2, **kwargs)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"num_envs": 0}, "num_envs"),
        ({"num_envs": True}, "num_envs"),
        ({"num_envs": 2, "params": [{"m1": 1.0}]}, "params"),
        ({"num_envs": 2, "render_mode": "human"}, "render_mode"),
    ],
)
def test_vector_env_kwargs_are_validated(kwargs: dict[str, Any], needle: str) -> None:
    with pytest.raises((ValueError, TypeError)) as info:
        TwoLinkTrackingVectorEnv(**kwargs)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        ({"stat": [1, 0, 1, 0]}, "stat"),
        ({"state": [1.0, 0.0, 1.0]}, "state"),
        ({"state": [1.0, math.inf, 1.0, 0.0]}, "state"),
        ({"params": {"l1": 0.0}}, "l1"),
        ({"disturbance": {"kind": "brown-noise"}}, "brown-noise"),
        ({"reference": 3.0}, "reference"),
        ("state", "options"),
    ],
)
def test_reset_options_are_validated(options: Any, needle: str) -> None:
    for env in (TwoLinkTrackingEnv(), TwoLinkTrackingVectorEnv(num_envs=2)):
        with pytest.raises((ValueError, TypeError)) as info:
            env.reset(seed=0, options=options)
        assert needle in str(info.value), type(env).__name__


def test_actions_are_validated() -> None:
    env = TwoLinkTrackingVectorEnv(num_envs=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"envs \[1\]"):
        env.step(np.array([[0.0, 0.0], [math.nan, 0.0]]))
    single = TwoLinkTrackingEnv()
    single.reset(seed=0)
    with pytest.raises((ValueError, TypeError)):
        single.step(np.array([math.nan, 0.0]))


# ---------------------------------------------------------------------- controllers and configs
@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda: make_controller("PID"), "PID"),
        (lambda: make_controller("CSW", {"gain": 1.0}), "gain"),
        (lambda: make_controller("VUFSW", M=(1.0,)), "M"),
        (lambda: make_controller("FSW", gamma2=-1.0), "gamma2"),
        (lambda: make_controller("CSW", num_envs=0), "num_envs"),
        (lambda: make_controller("CSW").act(np.zeros(13)), "shape"),
        (lambda: make_controller("CSW").act(np.full(14, math.nan)), "finite"),
        (lambda: make_controller("FSW", num_envs=3).act(np.full((3, 14), math.nan)), "finite"),
        (lambda: make_controller("FSW", num_envs=3).act(np.zeros((2, 14))), "3 env"),
        (lambda: make_controller("VUFSW").predict(np.zeros((2, 14)), episode_start=np.ones(3)), "episode_start"),
    ],
)
def test_controller_input_is_validated(make: Any, needle: str) -> None:
    with pytest.raises((ValueError, TypeError)) as info:
        make()
    assert needle in str(info.value)


def test_controller_config_files_are_validated(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text("VUFSW:\n  gamma3: fast\n")
    with pytest.raises(ValueError, match="gamma3"):
        load_configs(p)
    p.write_text("LQR:\n  q: 1\n")
    with pytest.raises(ValueError, match="LQR"):
        load_configs(p)
    assert set(CONFIG_CLASSES) == {"CSW", "FSW", "VUFSW"}


# ---------------------------------------------------------------------- policy names, model paths, CLI
def test_policy_names_and_model_paths_are_validated(tmp_path: Path) -> None:
    from afsmc_gym.sim import resolve_specs

    with pytest.raises(ValueError, match="LQR"):
        resolve_specs(["CSW", "LQR"])
    with pytest.raises(FileNotFoundError, match="missing_agent"):
        resolve_specs(["CSW"], agents=[str(tmp_path / "missing_agent")])
    pytest.importorskip("stable_baselines3")
    from baselines.agents import load_agent

    with pytest.raises(FileNotFoundError, match="missing_agent"):
        load_agent(tmp_path / "missing_agent")
    (tmp_path / "run").mkdir()
    with pytest.raises(FileNotFoundError, match=r"best_model\.zip"):
        load_agent(tmp_path / "run")


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["evaluate", "--policy", "LQR", "--no-discover", "--no-progress"], "LQR"),
        (["evaluate", "--agent", "/nonexistent/agent", "--no-discover", "--no-progress"], "/nonexistent/agent"),
        (["evaluate", "--horizons", "-1"], "-1"),
        (["evaluate", "--jobs", "zero"], "zero"),
        (["frobnicate"], "frobnicate"),
    ],
)
def test_cli_arguments_are_validated(argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]) -> None:
    from afsmc_gym.cli import main

    try:
        code = main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    assert code == 2
    assert needle in capsys.readouterr().err


# ---------------------------------------------------------------------- atomic writes
def test_interrupted_atomic_write_keeps_the_previous_file(tmp_path: Path) -> None:
    target = tmp_path / "results.json"
    write_json(target, {"old": 1})
    before = target.read_bytes()

    def dies_half_way(fh: Any) -> None:
        fh.write('{"new": [1, 2, 3')
        raise KeyboardInterrupt  # Ctrl-C in the middle of the write

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, dies_half_way)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]  # no temporary file left


def test_atomic_write_creates_and_replaces(tmp_path: Path) -> None:
    target = tmp_path / "deep" / "folder" / "x.csv"
    atomic_write(target, lambda fh: fh.write("a,b\n"))
    atomic_write(target, lambda fh: fh.write("c,d\n"))
    assert target.read_text() == "c,d\n"
