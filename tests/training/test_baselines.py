"""Tests of the SB3 agents (baselines/): configs, training, saving, loading, scoring by the harness.

Training budgets are a few hundred steps: these tests check the plumbing, not the learning.
"""

from __future__ import annotations

import csv
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from numpy.testing import assert_array_equal

from afsmc_gym.wrappers import TrackingTraining
from baselines.agents import build_model, load_agent
from baselines.config import ALGO_NAMES, CONFIG_DIR, TrainConfig, default_config_path, load_train_config
from baselines.envs import ScaleObservation, make_agent_env
from baselines.scoring import rollout_indices
from baselines.train import Args, run_name, train

REPO = Path(__file__).resolve().parents[2]
TRAINED = REPO / "baselines" / "trained"
CASES = [
    ("ppo", None),
    ("sac", None),
    ("td3", None),
    ("sac", "vufsw"),
    ("td3", "vufsw"),
    ("ppo", "vufsw"),
    ("sac", "vufsw-fit"),
]


def tiny_config(algo: str, residual: str | None, tmp_path: Path) -> Path:
    """The shipped config with a budget of a few hundred steps and 1 s episodes, written to tmp_path."""
    cfg = load_train_config(default_config_path(algo, residual))
    hp = dict(cfg.hyperparams)
    if algo == "ppo":
        hp.update(n_steps=64, batch_size=32, n_epochs=1)
    else:
        hp.update(learning_starts=50, buffer_size=1000, batch_size=32)
    tiny = cfg.replace(n_timesteps=200, eval_freq=100, checkpoint_freq=100, train_horizon=1.0, hyperparams=hp)
    path = tmp_path / f"{algo}{'_residual' if residual else ''}.yaml"
    path.write_text(yaml.safe_dump(tiny.to_dict(), sort_keys=False), encoding="utf-8")
    return path


def train_tiny(algo: str, residual: str | None, tmp_path: Path, seed: int = 0, name: str | None = None) -> Path:
    config = tiny_config(algo, residual, tmp_path)
    args = Args(algo=algo, residual=residual, seed=seed, config=str(config), out=str(tmp_path / "runs"), progress=False)
    args.name = name
    return train(args, ["--algo", algo])


def _chain(env: object) -> list[object]:
    out = []
    while env is not None:
        out.append(env)
        env = getattr(env, "env", None)
    return out


# ---------------------------------------------------------------------- configs
TRAINING_CONFIGS = sorted(p for a in ALGO_NAMES for p in CONFIG_DIR.glob(f"{a}*.yaml"))  # and residual variants


@pytest.mark.parametrize("path", TRAINING_CONFIGS, ids=lambda p: p.name)
def test_shipped_configs_load(path: Path) -> None:
    cfg = load_train_config(path)
    assert cfg.is_residual == ("_residual" in path.stem)
    if path.stem.endswith("_residual_fit"):
        assert cfg.residual is not None and cfg.residual.base_controller == "VUFSW-fit"
        assert default_config_path(cfg.algo, "vufsw-fit") == path
    env = make_agent_env(cfg, 1.0)
    assert env.action_space.shape == (2,)
    assert float(env.action_space.low.min()) == -1.0 and float(env.action_space.high.max()) == 1.0
    arch = cfg.hyperparams["policy_kwargs"]["net_arch"]
    assert arch == [64, 64]
    # plain agents train with the TrackingTraining set-up, residual agents on the index reward
    assert (cfg.training is not None) == (not cfg.is_residual)
    if cfg.training is not None:
        train_env = make_agent_env(cfg, 1.0, training=True)
        assert any(isinstance(e, TrackingTraining) for e in _chain(train_env))  # the training env has it
        assert not any(isinstance(e, TrackingTraining) for e in _chain(env))  # scoring never sees it


def test_config_rejects_unknown_and_bad_values(tmp_path: Path) -> None:
    base = load_train_config(default_config_path("sac")).to_dict()
    for change, match in [
        ({"learning_rate": 1.0}, "unknown key"),
        ({"algo": "dqn"}, "algo"),
        ({"n_timesteps": "lots"}, "n_timesteps"),
        ({"obs_scale": [0.0] * 14}, "obs_scale"),
        ({"env_id": "TwoLinkTrackingResidual-v0"}, "residual"),
        ({"env_kwargs": {"horizon": 5.0}}, "horizon"),
    ]:
        path = tmp_path / "bad.yaml"
        path.write_text(yaml.safe_dump({**base, **change}), encoding="utf-8")
        with pytest.raises(ValueError, match=match):
            load_train_config(path)
    with pytest.raises(FileNotFoundError, match=r"nowhere\.yaml"):
        load_train_config(tmp_path / "nowhere.yaml")


def test_yaml_exponent_strings_are_numbers(tmp_path: Path) -> None:
    base = {**load_train_config(default_config_path("sac")).to_dict(), "n_timesteps": 20000}
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(base).replace("n_timesteps: 20000", "n_timesteps: 2e4"), encoding="utf-8")
    assert load_train_config(path).n_timesteps == 20_000


def test_observation_scaling() -> None:
    cfg = load_train_config(default_config_path("sac", "vufsw"))
    env = make_agent_env(cfg, 1.0)
    assert isinstance(env, ScaleObservation)
    obs, _ = env.reset(seed=0)
    raw = env.unwrapped._agent_obs()
    assert obs.dtype == np.float32
    assert_array_equal(obs, (raw / np.asarray(cfg.obs_scale)).astype(np.float32))


def test_run_name_says_env_algo_seed_time() -> None:
    cfg = load_train_config(default_config_path("td3", "vufsw"))
    assert run_name(cfg, 3, "20260101-120000") == "TwoLinkTrackingResidual-v0__td3-residual-vufsw__s3__20260101-120000"


# ---------------------------------------------------------------------- zero residual
@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_untrained_residual_agent_is_exactly_vufsw(algo: str) -> None:
    cfg = load_train_config(default_config_path(algo, "vufsw"))
    env = make_agent_env(cfg, 2.0)
    model = build_model(cfg, env, seed=0)
    plain = make_agent_env(cfg, 2.0)
    got, _ = rollout_indices(model, env, (1.0, 2.0))
    ref, _ = rollout_indices(_Zero(), plain, (1.0, 2.0))
    assert got == ref  # exact equality of every float


class _Zero:
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(2, dtype=np.float32), None


# ---------------------------------------------------------------------- train, save, load, score
@pytest.mark.slow
@pytest.mark.parametrize(("algo", "residual"), CASES)
def test_train_save_load_and_score_by_the_harness(algo: str, residual: str | None, tmp_path: Path) -> None:
    from afsmc_gym.sim import evaluate
    from afsmc_gym.sim.policies import AgentSpec

    run_dir = train_tiny(algo, residual, tmp_path)
    for name in ("best_model.zip", "final_model.zip", "config.yaml", "evaluations.csv"):
        assert (run_dir / name).is_file(), name
    assert any((run_dir / "tb").rglob("events.out.tfevents.*"))
    assert any((run_dir / "checkpoints").glob("*.zip"))
    with zipfile.ZipFile(run_dir / "best_model.zip") as zf:
        assert not any("replay_buffer" in n for n in zf.namelist())
    meta = yaml.safe_load((run_dir / "config.yaml").read_text())["run"]
    assert meta["seed"] == 0 and meta["timesteps_requested"] == 200 and "torch" in meta["versions"]
    # the steps trained: whole rollouts (PPO here: 8 envs x 64 steps), one env step at a time for SAC and TD3
    assert meta["timesteps"] == (512 if algo == "ppo" else 200) and meta["status"] == "finished"
    assert (run_dir / "agent.json").is_file() and (run_dir / "status.json").is_file()
    with open(run_dir / "evaluations.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[0]["timesteps"]) == 0.0 and len(rows) >= 3

    agent = load_agent(run_dir)
    label = algo.upper() + {None: "", "vufsw": "-residual", "vufsw-fit": "-residual-fit"}[residual]
    assert agent.name == f"{label}-s0"
    ev = evaluate([AgentSpec(str(run_dir))], horizons=(0.5, 1.0), record=False)
    table = ev.to_dict()
    assert set(table) == {"0.5", "1"}
    vals = table["1"][agent.name]
    assert set(vals) == {"rod1", "rod2"} and set(vals["rod1"]) == {"IAE", "ITAE", "ISV"}
    # The harness and this package's scorer agree (same env, same protocol).
    mine, _ = rollout_indices(agent, agent.make_env(1.0), (0.5, 1.0), strict=False)
    if np.isfinite(mine["1"]["rod1"]["IAE"]):
        assert mine["1"] == vals


@pytest.mark.slow
def test_training_is_deterministic_given_the_seed(tmp_path: Path) -> None:
    a = train_tiny("td3", "vufsw", tmp_path, seed=1, name="a")
    b = train_tiny("td3", "vufsw", tmp_path, seed=1, name="b")

    def rows(run: Path) -> list[dict[str, str]]:  # every column but the wall time
        with open(run / "evaluations.csv", newline="") as fh:
            return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(fh)]

    assert rows(a) == rows(b) and len(rows(a)) > 1


@pytest.mark.slow
def test_training_command_in_a_subprocess(tmp_path: Path) -> None:
    config = tiny_config("sac", "vufsw", tmp_path)
    out = tmp_path / "runs"
    cmd = [sys.executable, "-m", "baselines.train", "--algo", "sac", "--residual", "vufsw", "--timesteps", "150"]
    cmd += ["--seed", "2", "--config", str(config), "--out", str(out), "--eval-freq", "100"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = out.iterdir()
    assert run_dir.name.startswith("TwoLinkTrackingResidual-v0__sac-residual-vufsw__s2__")
    assert (run_dir / "best_model.zip").is_file() and (run_dir / "config.yaml").is_file()
    meta = yaml.safe_load((run_dir / "config.yaml").read_text())["run"]
    assert "--timesteps 150" in meta["command"] and meta["timesteps"] == 150
    bad = subprocess.run(
        [sys.executable, "-m", "baselines.train", "--algo", "sac", "--config", str(tmp_path / "none.yaml")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "none.yaml" in bad.stderr


# ---------------------------------------------------------------------- loading errors
@pytest.fixture(scope="module")
def trained_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("agent")
    cfg = load_train_config(default_config_path("sac", "vufsw"))
    run = tmp / "run"
    run.mkdir()
    model = build_model(cfg, make_agent_env(cfg, 1.0), seed=0)
    model.save(run / "best_model.zip")
    doc = {**cfg.to_dict(), "run": {"name": "SAC-residual-s0", "seed": 0}}
    (run / "config.yaml").write_text(yaml.safe_dump(doc), encoding="utf-8")
    return run


def test_load_agent_by_folder_or_zip(trained_run: Path) -> None:
    for path in (trained_run, trained_run / "best_model.zip"):
        agent = load_agent(path)
        assert agent.name == "SAC-residual-s0"
        env = agent.make_env(0.5)
        obs, _ = env.reset(seed=0)
        action, _ = agent.predict(obs)
        assert_array_equal(action, [0.0, 0.0])  # zero-initialised residual


def test_load_agent_missing(tmp_path: Path, trained_run: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nothing-here"):
        load_agent(tmp_path / "nothing-here")
    lonely = tmp_path / "lonely"
    lonely.mkdir()
    (lonely / "best_model.zip").write_bytes((trained_run / "best_model.zip").read_bytes())
    with pytest.raises(FileNotFoundError, match=r"config\.yaml"):
        load_agent(lonely)


def test_load_agent_corrupt_zip(tmp_path: Path, trained_run: Path) -> None:
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "config.yaml").write_bytes((trained_run / "config.yaml").read_bytes())
    (bad / "best_model.zip").write_bytes(b"this is not a zip file")
    with pytest.raises(ValueError, match=r"best_model\.zip.*SAC"):
        load_agent(bad)


def test_load_agent_mismatched_algo_or_space(tmp_path: Path, trained_run: Path) -> None:
    doc = yaml.safe_load((trained_run / "config.yaml").read_text())
    model = (trained_run / "best_model.zip").read_bytes()
    wrong_algo = tmp_path / "algo"
    wrong_algo.mkdir()
    (wrong_algo / "best_model.zip").write_bytes(model)
    td3 = TrainConfig.from_dict({k: v for k, v in doc.items() if k != "run"} | {"algo": "td3", "hyperparams": {}})
    (wrong_algo / "config.yaml").write_text(yaml.safe_dump(td3.to_dict()), encoding="utf-8")
    with pytest.raises(ValueError, match=r"td3|TD3"):
        load_agent(wrong_algo)
    wrong_space = tmp_path / "space"
    wrong_space.mkdir()
    (wrong_space / "best_model.zip").write_bytes(model)
    plain = load_train_config(default_config_path("sac"))
    (wrong_space / "config.yaml").write_text(yaml.safe_dump(plain.to_dict()), encoding="utf-8")
    with pytest.raises(ValueError, match=r"observation space of shape \(12,\).*\(14,\)"):
        load_agent(wrong_space)


# ---------------------------------------------------------------------- committed models
COMMITTED = sorted(p for p in TRAINED.iterdir() if p.is_dir()) if TRAINED.is_dir() else []


@pytest.mark.parametrize("run", COMMITTED, ids=lambda p: p.name)
def test_committed_models_are_small_and_load(run: Path) -> None:
    for f in run.iterdir():
        assert f.stat().st_size < 2_000_000, f
    agent = load_agent(run)
    assert agent.name.lower() == run.name
    assert "command" in agent.run and "python -m baselines.train" in agent.run["command"]


@pytest.mark.slow
def test_actor_warmup_keeps_the_residual_at_zero(tmp_path: Path) -> None:
    config = tiny_config("td3", "vufsw", tmp_path)
    cfg = load_train_config(config).replace(actor_warmup=10_000)
    config.write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False), encoding="utf-8")
    args = Args(algo="td3", residual="vufsw", config=str(config), out=str(tmp_path / "runs"), progress=False)
    run_dir = train(args, [])
    agent = load_agent(run_dir / "final_model.zip")
    env = agent.make_env(0.5)
    obs, _ = env.reset(seed=0)
    assert_array_equal(agent.predict(obs)[0], [0.0, 0.0])  # the critics learnt, the actor did not move


# ---------------------------------------------------------------------- the training command's messages and bad input
def test_help_and_run_folder_name_the_env_the_agent_trains_on(capsys: pytest.CaptureFixture[str]) -> None:
    from baselines.train import parse_args

    with pytest.raises(SystemExit):
        parse_args(["--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "a plain agent on TwoLinkTrackingTrain-v0" in help_text
    assert "a residual agent on TwoLinkTrackingResidual-v0" in help_text
    plain = load_train_config(default_config_path("ppo"))
    assert run_name(plain, 0, "20260101-120000") == "TwoLinkTrackingTrain-v0__ppo__s0__20260101-120000"
    robust = plain.replace(actuator={"torque_noise": 0.5})
    assert run_name(robust, 1, "x").startswith("TwoLinkTrackingTrain-v0+actuator__ppo__s1__")


@pytest.mark.slow
def test_the_command_reports_the_steps_it_trained(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """PPO trains whole rollouts (here 8 envs x 64 steps = 512): asked for 100 steps it trains 512 and says so."""
    from baselines.train import main

    config = tiny_config("ppo", None, tmp_path)
    argv = ["--algo", "ppo", "--config", str(config), "--timesteps", "100", "--out", str(tmp_path), "--name", "r"]
    assert main([*argv, "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert (
        "PPO-s0: 512 steps (100 asked; SB3 ends a training at the end of a rollout) on TwoLinkTrackingTrain-v0" in out
    )
    meta = yaml.safe_load((tmp_path / "r" / "config.yaml").read_text())["run"]
    assert (meta["timesteps"], meta["timesteps_requested"], meta["training_env"]) == (
        512,
        100,
        "TwoLinkTrackingTrain-v0",
    )


@pytest.mark.parametrize("seed", ["-1", str(2**32)])
def test_a_bad_seed_is_named(seed: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from baselines.train import main

    assert main(["--algo", "ppo", "--seed", seed, "--out", str(tmp_path)]) == 2
    assert f"error: --seed must be a whole number in [0, 2**32 - 1], got {seed}" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(TypeError, match=r"--seed must be a whole number .* got 1\.5 \(float\)"):
        train(Args(algo="ppo", seed=1.5, out=str(tmp_path)))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("learning_rate", "fast", "hyperparams.learning_rate must be a number, got 'fast'"),
        ("batch_size", 32.5, "hyperparams.batch_size must be a whole number (finite), got 32.5"),
        ("gamma", [0.9], "hyperparams.gamma must be a number, got [0.9]"),
        ("n_steps", "1e400", "hyperparams.n_steps must be a whole number (finite), got '1e400'"),
    ],
)
def test_a_bad_hyperparameter_is_named(
    key: str, value: object, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from baselines.train import main

    cfg = load_train_config(default_config_path("ppo"))
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(cfg.replace(hyperparams={**cfg.hyperparams, key: value}).to_dict()))
    out = tmp_path / "out"
    assert main(["--algo", "ppo", "--config", str(path), "--out", str(out), "--no-progress"]) == 2
    assert f"error: {message}" in capsys.readouterr().err
    assert not out.exists()  # the failed training left no run folder


def test_yaml_exponent_strings_of_other_hyperparameters_are_numbers() -> None:
    from baselines.agents import _hyperparams

    cfg = load_train_config(default_config_path("sac"))
    hp = _hyperparams(cfg.replace(hyperparams={**cfg.hyperparams, "tau": "5e-3", "ent_coef": "auto_0.1"}), 2)
    assert hp["tau"] == 5e-3 and isinstance(hp["tau"], float) and hp["ent_coef"] == "auto_0.1"
    assert hp["buffer_size"] == cfg.hyperparams["buffer_size"]  # numbers pass unchanged


@pytest.mark.parametrize("name", ["../x", "a/b", "..", "/abs", ""])
def test_the_run_folder_stays_inside_out(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from baselines.train import main

    out = tmp_path / "out"
    assert main(["--algo", "ppo", "--out", str(out), "--name", name, "--no-progress"]) == 2
    assert f"error: --name must be a single folder name inside --out (no '/', '\\' or '..'), got {name!r}" in (
        capsys.readouterr().err
    )
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------- the committed agents' own configs
#: The robust residual's and the SAC-residual-fit agents' configs (their ``run.command`` names them with
#: ``--config``) and the residual tries (baselines/tries/README.md): a tiny training of each runs, names its agent,
#: and its untrained residual is exactly the base (zero torque added).
FINAL_CONFIGS = [
    ("td3", "vufsw-fit", "baselines/tries/td3_residual_fit_stable.yaml", "TD3-residual-fit"),
    ("td3", "vufsw", "baselines/tries/td3_residual_stable.yaml", "TD3-residual"),
    ("td3", "vufsw-fit", "baselines/tries/td3_residual_fit_small.yaml", "TD3-residual-fit"),
    ("sac", "vufsw-fit", "baselines/tries/sac_residual_fit_p5ms.yaml", "SAC-residual-fit"),
    ("td3", "vufsw-fit", "baselines/tries/td3_residual_fit_pen.yaml", "TD3-residual-fit"),
    ("td3", "vufsw-fit", "baselines/tries/td3_residual_fit_nstep.yaml", "TD3-residual-fit"),
    ("sac", "vufsw-fit", "baselines/tries/sac_residual_fit_nstep.yaml", "SAC-residual-fit"),
    ("td3", "vufsw-fit", "baselines/tries/td3_residual_fit_nou.yaml", "TD3-residual-fit"),
    ("td3", "vufsw", "baselines/tries/td3_residual_n20_scale20.yaml", "TD3-residual"),
    ("td3", "vufsw", "baselines/tries/td3_residual_small_pen.yaml", "TD3-residual"),
    ("ppo", "vufsw", "baselines/tries/ppo_residual_scale40.yaml", "PPO-residual"),
    ("ppo", "vufsw", "baselines/tries/ppo_residual_scale40_j1.yaml", "PPO-residual"),
    ("ppo", "vufsw-fit", "afsmc_gym/data/configs/ppo_residual_fit_robust.yaml", "PPO-residual-fit-robust"),
    ("sac", "vufsw-fit", "afsmc_gym/data/configs/sac_residual_fit_n20.yaml", "SAC-residual-fit"),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("algo", "residual", "file", "label"), FINAL_CONFIGS, ids=[Path(c[2]).name for c in FINAL_CONFIGS]
)
def test_a_tiny_training_of_each_final_config_runs(
    algo: str, residual: str, file: str, label: str, tmp_path: Path
) -> None:
    cfg = load_train_config(REPO / file)
    assert cfg.label() == label and cfg.residual is not None and cfg.residual.zero_init
    hp = dict(cfg.hyperparams)
    if algo == "ppo":
        hp.update(n_steps=64, batch_size=32, n_epochs=1)
    else:
        hp.update(learning_starts=50, buffer_size=1000, batch_size=32)
    tiny = cfg.replace(n_timesteps=200, eval_freq=100, checkpoint_freq=100, train_horizon=1.0, hyperparams=hp)
    path = tmp_path / Path(file).name
    path.write_text(yaml.safe_dump(tiny.to_dict(), sort_keys=False), encoding="utf-8")
    args = Args(algo=algo, residual=residual, config=str(path), out=str(tmp_path / "runs"), progress=False)
    run_dir = train(args, ["--algo", algo, "--config", str(path)])
    meta = yaml.safe_load((run_dir / "config.yaml").read_text())["run"]
    assert meta["status"] == "finished" and meta["name"] == f"{label}-s0"
    assert meta["training_env"] == "TwoLinkTrackingResidual-v0" + ("+actuator" if cfg.actuator else "")
    agent = load_agent(run_dir)
    assert agent.name == f"{label}-s0"
    # the periodic evaluation before any training is the base controller itself: the residual starts at zero
    with open(run_dir / "evaluations.csv", newline="") as fh:
        first = next(csv.DictReader(fh))
    base = cfg.residual.base_controller
    untrained = build_model(cfg, make_agent_env(cfg, 1.0), seed=0)
    zero, _ = rollout_indices(untrained, make_agent_env(cfg, 20.0), (20.0,))
    from afsmc_gym.sim import evaluate

    ref = evaluate([base], horizons=(20.0,), record=False).to_dict()["20"][base]
    assert zero["20"] == ref  # bit for bit
    assert float(first["IAE_rod1"]) == ref["rod1"]["IAE"] and float(first["IAE_rod2"]) == ref["rod2"]["IAE"]
