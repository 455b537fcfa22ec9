"""Every kind of bad input is named before any work starts (issue 12): malformed YAML, wrong types in numeric
fields, output paths that cannot be written, existing run names, unknown folders, values the command line
overrides, non-finite controller internals, and no half-made folders after a failure."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import afsmc_gym  # noqa: F401  (registers the envs)
from afsmc_gym import validation as checks
from afsmc_gym.cli import main
from afsmc_gym.cli import robustness as rcli
from afsmc_gym.config import load_configs
from afsmc_gym.controllers import make_controller
from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs.two_link_tracking import TwoLinkTrackingEnv
from afsmc_gym.robustness.config import load_config
from afsmc_gym.signals import reference_from_config, signal_from_config

MALFORMED = "horizon: 2.0\nmonte_carlo: {n: 3\nseed: 1\n"  # the flow mapping never closes


# ---------------------------------------------------------------------- malformed YAML
@pytest.mark.parametrize("loader", [load_configs, load_config, checks.read_yaml])
def test_malformed_yaml_names_file_and_line(loader: Any, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(MALFORMED, encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad\.yaml, line \d+, column \d+: not valid YAML"):
        loader(bad)
    with pytest.raises(FileNotFoundError, match=r"ghost\.yaml"):
        loader(tmp_path / "ghost.yaml")


def test_malformed_training_config(tmp_path: Path) -> None:
    from baselines.config import load_train_config

    bad = tmp_path / "bad.yaml"
    bad.write_text("algo: sac\nhyperparams: [1, 2\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad\.yaml, line \d+, column \d+"):
        load_train_config(bad)


@pytest.mark.parametrize("command", ["evaluate", "robustness"])
def test_cli_malformed_yaml_is_an_error_line(command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(MALFORMED, encoding="utf-8")
    rc = main([command, "--config", str(bad), "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("afsmc-gym: error: ") and "bad.yaml, line" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------- wrong types in numeric fields
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"control_period": "fast"}, "control_period"),
        ({"max_torque": [1, 2]}, "max_torque"),
        ({"substeps": 2.0}, "substeps"),
        ({"reward_weights": ("a", 1.0)}, r"reward_weights\[0\]"),
        ({"reward_weights": 3}, "reward_weights"),
        ({"initial_state": [1, "a", 0, 0]}, r"initial state\[1\]"),
        ({"init_noise": None}, "init_noise"),
        ({"params": {"m1": "heavy"}}, "PlantParams.m1"),
        ({"params": {"me": [1.0]}}, "PlantParams.me"),
        ({"disturbance": {"kind": "square", "amplitude": "big"}}, "amplitude"),
        ({"disturbance": {"kind": "square", "period": ["a", 1]}}, "period"),
        ({"disturbance": {"kind": "noise", "amplitude": 1.0, "interval": 0.5, "seed": "s"}}, "seed"),
        ({"reference": {"kind": "sine", "amplitude": {"a": 1}}}, "amplitude"),
    ],
)
def test_env_kwargs_of_the_wrong_type_name_the_key(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(TypeError, match=match):
        TwoLinkTrackingEnv(**kwargs)


def test_numeric_strings_still_read_as_numbers() -> None:
    """PyYAML reads 1e-3 as a string: such strings are numbers (as in the controller configs)."""
    env = TwoLinkTrackingEnv(control_period="1e-3", max_torque="50")
    assert env.control_period == 1e-3
    assert PlantParams.from_dict({"m1": "1.5"}).m1 == 1.5


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"state": [1, "a", 0, 0]}, r"options\['state'\]\[1\]"),
        ({"params": {"m1": "x"}}, "PlantParams.m1"),
        ({"disturbance": {"kind": "square", "period": "x"}}, "period"),
        ({"reference": {"kind": "sine", "frequency": "x"}}, "frequency"),
    ],
)
def test_reset_options_of_the_wrong_type_name_the_key(options: dict[str, Any], match: str) -> None:
    env = TwoLinkTrackingEnv()
    with pytest.raises(TypeError, match=match):
        env.reset(seed=0, options=options)
    vec = gym.make_vec("TwoLinkTracking-v0", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(TypeError, match=r"options\['state'\]|PlantParams|period|frequency"):
        vec.reset(seed=0, options=options)


def test_signal_configs_name_unknown_and_bad_parameters() -> None:
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['amp'\].*valid parameters"):
        signal_from_config({"kind": "square", "amp": 1.0})
    with pytest.raises(TypeError, match="amplitude"):
        signal_from_config({"kind": "sine", "amplitude": True})
    with pytest.raises(ValueError, match="frequency"):
        reference_from_config({"kind": "sine", "frequency": math.nan})


# ---------------------------------------------------------------------- output paths, checked first
def test_output_dir_checks(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(NotADirectoryError, match=r"--out .*exists and is not a folder"):
        checks.check_output_dir(f)
    with pytest.raises(NotADirectoryError, match="is a file"):
        checks.check_output_dir(f / "sub" / "deeper")
    assert checks.check_output_dir(tmp_path / "new" / "deep") == tmp_path / "new" / "deep"
    assert not (tmp_path / "new").exists()  # checked, not made
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # the write probe is gone


def test_unwritable_output_dir() -> None:
    target = Path("/proc/afsmc-gym-out")  # /proc takes no new files, even for root
    if not Path("/proc").is_dir():
        pytest.skip("no /proc here")
    with pytest.raises(PermissionError, match="not writable"):
        checks.check_output_dir(target)


@pytest.mark.parametrize("command", ["evaluate", "robustness", "report", "fit"])
def test_cli_checks_out_before_any_work(command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    rc = main([command, "--out", str(f), "--no-progress"])  # would run minutes if the check came last
    assert rc == 2
    assert "afsmc-gym: error: --out" in capsys.readouterr().err


def test_robustness_checks_docs_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    assert rcli.main(["--docs", str(f), "--out", str(tmp_path / "o"), "--n", "1"]) == 2
    assert "--docs" in capsys.readouterr().err and not (tmp_path / "o").exists()


# ---------------------------------------------------------------------- unknown folders
def test_missing_agents_dir_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["evaluate", "--out", str(tmp_path / "o"), "--agents-dir", str(tmp_path / "ghost"), "--no-progress"])
    assert rc == 2
    assert "--agents-dir" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_default_agents_dir_missing_says_where_it_looked(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)  # outside a clone: no baselines/trained
    args = [
        "evaluate",
        "--out",
        "o",
        "--policy",
        "CSW",
        "--horizons",
        "0.05",
        "--no-figures",
        "--no-progress",
        "--discover",
    ]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "found no agents" in err and str(tmp_path / "baselines" / "trained") in err


# ---------------------------------------------------------------------- values the command line overrides
def test_robustness_notes_overridden_file_values(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "r.yaml"
    cfg.write_text("horizon: 0.05\nseed: 3\nmonte_carlo: {n: 2}\nsweeps: null\npolicies: [CSW]\n", encoding="utf-8")
    args = ["--config", str(cfg), "--out", str(tmp_path / "o"), "--horizon", "0.02", "--n", "1", "--seed", "3"]
    assert rcli.main([*args, "--no-progress", "--no-figures", "--jobs", "1"]) == 0
    err = capsys.readouterr().err
    assert "--horizon 0.02 overrides horizon: 0.05" in err and "--n 1 overrides monte_carlo.n: 2" in err
    assert "--seed" not in err  # the same value overrides nothing


def test_evaluate_refuses_a_controller_dt(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A controller's step is the env's control period, not a config value: a dt key is refused, with why."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text("CSW: {dt: 0.002}\n", encoding="utf-8")
    args = ["evaluate", "--config", str(cfg), "--policy", "CSW", "--horizons", "0.05", "--out", str(tmp_path / "o")]
    assert main([*args, "--no-figures", "--no-progress", "--no-discover"]) != 0
    err = capsys.readouterr().err
    assert "dt is not a CSWConfig key" in err and "control period" in err
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------- non-finite controller internals
def _obs() -> np.ndarray:
    obs, _ = TwoLinkTrackingEnv().reset(seed=0)
    return obs


@pytest.mark.parametrize("name", ["CSW", "FSW", "VUFSW", "VUFSW-fit"])
@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("entry", ["act", "predict"])
def test_non_finite_internals_raise_and_leave_the_state_as_before(name: str, n: int, entry: str) -> None:
    obs = _obs() if n == 1 else np.tile(_obs(), (n, 1))
    ctrl = make_controller(name, num_envs=n, record=True)
    ref = make_controller(name, num_envs=n)
    ctrl.act(obs)
    ref.act(obs)
    before, steps = ctrl.internals(), len(ctrl.history)  # type: ignore[arg-type]
    huge = np.array(obs, copy=True)
    huge[..., 4] = huge[..., 6] = 1e308  # e and de: s = de + 5 e overflows
    call = ctrl.act if entry == "act" else (lambda o: ctrl.predict(o)[0])
    with pytest.raises(ValueError, match=r"non-finite .*undone"):
        call(huge)
    after = ctrl.internals()
    assert all(np.array_equal(before[k], after[k]) for k in before)
    assert len(ctrl.history) == steps  # type: ignore[arg-type]
    np.testing.assert_array_equal(ctrl.act(obs), ref.act(obs))  # the next call is as if nothing happened


def test_a_poisoned_state_from_an_extreme_gain_is_reset() -> None:
    ctrl = make_controller("CSW", gamma1=1e306)  # finite, valid, and absurd: theta_e overflows within steps
    obs = _obs()
    with pytest.raises(ValueError, match=r"non-finite torque for env\(s\) \[0\].*reset"):
        for _ in range(10):
            obs = obs * 1.5
            ctrl.act(obs)
    assert all(np.isfinite(v).all() for v in ctrl.internals().values())


# ---------------------------------------------------------------------- no half-made folders
def test_cleanup_on_failure_removes_only_what_it_made(tmp_path: Path) -> None:
    keep = tmp_path / "keep"
    keep.mkdir()
    with pytest.raises(RuntimeError), checks.cleanup_on_failure(keep):
        (keep / "x").write_text("x")
        raise RuntimeError
    assert (keep / "x").exists()
    made = tmp_path / "a" / "b"
    with pytest.raises(RuntimeError), checks.cleanup_on_failure(made):
        made.mkdir(parents=True)
        raise RuntimeError
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep"]


def test_failed_training_leaves_no_run_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("stable_baselines3")
    from baselines import train as train_mod

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("the model could not be built")

    monkeypatch.setattr(train_mod, "build_model", broken)
    out = tmp_path / "runs"
    with pytest.raises(RuntimeError, match="could not be built"):
        train_mod.train(train_mod.Args(algo="ppo", out=str(out), name="r", progress=False))
    assert not out.exists()


def test_existing_run_name_is_refused_before_training(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("stable_baselines3")
    from baselines import train as train_mod

    (tmp_path / "runs" / "mine").mkdir(parents=True)
    (tmp_path / "runs" / "mine" / "best_model.zip").write_text("precious")
    rc = train_mod.main(["--algo", "ppo", "--out", str(tmp_path / "runs"), "--name", "mine", "--timesteps", "64"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "python -m baselines.train: error: run folder" in err and "exists already" in err
    assert (tmp_path / "runs" / "mine" / "best_model.zip").read_text() == "precious"


@pytest.mark.parametrize("dt", [0.0, -1e-3, math.nan, math.inf, True, "1e-3"])
def test_controller_dt_must_be_a_positive_number(dt: Any) -> None:
    with pytest.raises(ValueError, match=r"dt \(the control period, s\) must be (a real number|finite|> 0), got"):
        make_controller("VUFSW", dt=dt)
