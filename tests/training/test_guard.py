"""The training guard (baselines/guard.py) and the report's refusal of failed and degenerate runs.

A training forced to NaN (a parameter, a logged loss, a reward, an evaluation index) stops with a clear error, keeps
its run folder marked failed, saves no model, and ``baselines.report`` neither collects nor scores it; an agent
that is its zero action (an untrained residual, a zero-torque plain agent) is refused; every committed agent is
finite and differs from its base. Training budgets are a few hundred steps.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
import yaml
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecEnvWrapper
from test_baselines import COMMITTED, tiny_config

import baselines.train as train_module
from baselines.agents import build_model, load_agent, zero_last_actor_layer
from baselines.config import default_config_path, load_train_config
from baselines.envs import make_agent_env
from baselines.guard import FiniteGuard, NonFiniteTrainingError, check_array, check_buffer, check_losses
from baselines.report import collect, degenerate_reason, score
from baselines.train import Args, main, train

NAN = float("nan")


def _train(algo: str, residual: str | None, tmp_path: Path, name: str = "run") -> Path:
    config = tiny_config(algo, residual, tmp_path)
    args = Args(algo=algo, residual=residual, config=str(config), out=str(tmp_path / "runs"), name=name, progress=False)
    return train(args, ["--algo", algo])


def _assert_failed_without_model(run: Path, match: str) -> None:
    status = json.loads((run / "status.json").read_text())
    assert status["status"] == "failed" and match in status["error"]
    assert yaml.safe_load((run / "config.yaml").read_text())["run"]["status"] == "failed"
    for f in ("best_model.zip", "final_model.zip", "agent.json"):
        assert not (run / f).exists(), f
    assert not (run / "checkpoints").exists()
    assert (run / "evaluations.csv").is_file()  # the learning curve up to the failure stays


def _poison_parameter_after_first_update(monkeypatch: pytest.MonkeyPatch) -> None:
    original = TD3.train

    def poisoned(self: Any, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        with torch.no_grad():
            self.policy.actor.mu[0].weight[0, 0] = NAN

    monkeypatch.setattr(TD3, "train", poisoned)


def _poison_loss(monkeypatch: pytest.MonkeyPatch) -> None:
    original = TD3.train

    def poisoned(self: Any, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        self.logger.record("train/critic_loss", NAN)

    monkeypatch.setattr(TD3, "train", poisoned)


class _NaNRewardAfter(VecEnvWrapper):
    def __init__(self, venv: Any, after: int) -> None:
        super().__init__(venv)
        self.after, self.steps = after, 0

    def reset(self) -> Any:
        return self.venv.reset()

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        self.steps += 1
        if self.steps > self.after:
            rewards = np.full_like(rewards, NAN)
        return obs, rewards, dones, infos


def _poison_reward(monkeypatch: pytest.MonkeyPatch) -> None:
    original = train_module.make_training_vec_env
    monkeypatch.setattr(train_module, "make_training_vec_env", lambda *a: _NaNRewardAfter(original(*a), 120))


def _poison_evaluation_index(monkeypatch: pytest.MonkeyPatch) -> None:
    import gymnasium as gym

    class NaNIndex(gym.Wrapper[Any, Any, Any, Any]):
        calls = 0

        def reset(self, **kwargs: Any) -> Any:
            NaNIndex.calls += 1
            return self.env.reset(**kwargs)

        def step(self, action: Any) -> Any:
            obs, r, term, trunc, info = self.env.step(action)
            if NaNIndex.calls > 1:  # the evaluation before training is clean, the next one is not
                info = {**info, "ISV": np.array([info["ISV"][0], NAN])}
            return obs, r, term, trunc, info

    original = train_module.make_agent_env
    monkeypatch.setattr(train_module, "make_agent_env", lambda *a, **k: NaNIndex(original(*a, **k)))


POISONS = {
    "parameter": (_poison_parameter_after_first_update, "non-finite"),
    "loss": (_poison_loss, "loss train/critic_loss"),
    "reward": (_poison_reward, "non-finite reward"),
    "evaluation index": (_poison_evaluation_index, "non-finite index rod2 ISV at 20 s"),
}


@pytest.mark.slow
@pytest.mark.parametrize("poison", list(POISONS))
def test_a_training_forced_to_nan_fails_and_leaves_no_model(
    poison: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    setup, match = POISONS[poison]
    setup(monkeypatch)
    with pytest.raises(NonFiniteTrainingError, match=match) as info:
        _train("td3", "vufsw", tmp_path)
    run = tmp_path / "runs" / "run"
    assert "no model saved" in str(info.value) and str(run) in str(info.value)
    _assert_failed_without_model(run, match)
    with pytest.raises(ValueError, match="training failed"):
        load_agent(run)
    trained = tmp_path / "trained"
    trained.mkdir()
    capsys.readouterr()
    assert collect(tmp_path / "runs", trained) == []
    assert list(trained.iterdir()) == []
    assert f"refusing run {run}: the training failed: " in capsys.readouterr().err


@pytest.mark.slow
def test_the_command_line_reports_the_failure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _poison_loss(monkeypatch)
    config = tiny_config("td3", "vufsw", tmp_path)
    argv = ["--algo", "td3", "--residual", "vufsw", "--config", str(config), "--out", str(tmp_path), "--name", "x"]
    assert main([*argv, "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "error: TD3-residual-s0: training stopped: non-finite loss train/critic_loss = nan at step" in err
    _assert_failed_without_model(tmp_path / "x", "train/critic_loss")


@pytest.mark.slow
def test_a_finished_training_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = _train("sac", "vufsw", tmp_path)
    assert json.loads((run / "status.json").read_text()) == {"status": "finished", "timesteps": 200}
    meta = yaml.safe_load((run / "config.yaml").read_text())["run"]
    assert meta["status"] == "finished" and meta["timesteps"] == 200 and meta["timesteps_requested"] == 200
    assert "SAC-residual-s0: 200 steps on TwoLinkTrackingResidual-v0 in" in capsys.readouterr().out


# ---------------------------------------------------------------------- the checks themselves
def test_check_array_names_what_and_counts() -> None:
    check_array("x", np.array([1.0, 2.0]))
    check_array("ints", np.array([1, 2]))  # integers cannot be NaN
    with pytest.raises(NonFiniteTrainingError, match=r"non-finite action at step 7: 1 NaN and 2 infinite of 4"):
        check_array("action", np.array([NAN, np.inf, -np.inf, 0.0]), step=7)
    with pytest.raises(NonFiniteTrainingError, match=r"parameter w: 1 NaN and 0 infinite of 3"):
        check_array("parameter w", torch.tensor([0.0, NAN, 1.0]))


def test_check_losses_reads_only_the_training_keys() -> None:
    check_losses({"train/actor_loss": 0.5, "rollout/ep_rew_mean": NAN, "train/note": "text"})
    with pytest.raises(NonFiniteTrainingError, match=r"non-finite loss train/actor_loss = inf at step 3"):
        check_losses({"train/actor_loss": math.inf}, step=3)
    with pytest.raises(NonFiniteTrainingError, match=r"training statistic train/ent_coef = nan"):
        check_losses({"train/ent_coef": NAN})


def test_check_buffer_reads_the_filled_part_only() -> None:
    import gymnasium as gym

    box = gym.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
    buf = ReplayBuffer(10, box, box, device="cpu", n_envs=1)
    buf.rewards[5] = NAN  # beyond pos: not yet an entry
    for _ in range(3):
        buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1), np.zeros(1), [{}])
    check_buffer(buf)
    buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.array([[0.0, NAN]]), np.zeros(1), np.zeros(1), [{}])
    with pytest.raises(NonFiniteTrainingError, match=r"replay buffer actions: 1 NaN"):
        check_buffer(buf)


def test_guard_frequency_is_checked() -> None:
    for bad in (0, -5, 1.5, True, "100"):
        with pytest.raises(ValueError, match=r"check_freq must be a whole number >= 1"):
            FiniteGuard(bad)  # type: ignore[arg-type]


def test_check_model_finds_a_nan_anywhere_in_the_policy() -> None:
    from baselines.guard import check_model

    cfg = load_train_config(default_config_path("sac", "vufsw"))
    model = build_model(cfg, make_agent_env(cfg, 1.0), seed=0)
    check_model(model)
    assert isinstance(model, SAC)
    with torch.no_grad():
        model.policy.critic_target.qf0[0].bias[3] = NAN
    with pytest.raises(NonFiniteTrainingError, match=r"parameter critic_target\.qf0\.0\.bias"):
        check_model(model)


# ---------------------------------------------------------------------- degenerate agents
def _saved_agent(folder: Path, algo: str, residual: str | None, name: str, *, zero: bool) -> Path:
    cfg = load_train_config(default_config_path(algo, residual))
    model = build_model(cfg, make_agent_env(cfg, 1.0), seed=3)
    if zero:
        zero_last_actor_layer(model)
    else:  # an actor that moves: its output layer off zero
        with torch.no_grad():
            layer = model.policy.actor.mu if algo == "sac" else model.policy.action_net
            layer.weight.normal_(0.0, 0.5, generator=torch.Generator().manual_seed(3))
    folder.mkdir(parents=True)
    model.save(folder / "best_model.zip")
    doc = {**cfg.to_dict(), "run": {"name": name, "seed": 3, "wall_time_s": 1.0, "command": "python -m ..."}}
    (folder / "config.yaml").write_text(yaml.safe_dump(doc), encoding="utf-8")
    return folder


@pytest.mark.parametrize(
    ("algo", "residual", "what"),
    [("sac", "vufsw", "its base controller VUFSW alone"), ("ppo", None, "the zero-torque policy")],
)
def test_a_degenerate_agent_is_refused(
    algo: str, residual: str | None, what: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    name = f"{algo.upper()}{'-residual' if residual else ''}-s3"
    run = _saved_agent(tmp_path / "runs" / "zero", algo, residual, name, zero=True)
    reason = degenerate_reason(run)
    assert reason is not None and reason.startswith(f"degenerate: its 20 s indices equal those of {what}")
    trained = tmp_path / "trained"
    trained.mkdir()
    assert collect(tmp_path / "runs", trained) == []
    assert f"refusing run {run}: degenerate" in capsys.readouterr().err
    (trained / "zero").mkdir()
    for f in ("best_model.zip", "config.yaml"):
        (trained / "zero" / f).write_bytes((run / f).read_bytes())
    with pytest.raises(ValueError, match=r"must not be published; remove them: zero: degenerate"):
        score(trained)


@pytest.mark.parametrize(("algo", "residual"), [("sac", "vufsw"), ("ppo", None)])
def test_an_agent_that_acts_is_collected(algo: str, residual: str | None, tmp_path: Path) -> None:
    name = f"{algo.upper()}{'-residual' if residual else ''}-s3"
    _saved_agent(tmp_path / "runs" / "moving", algo, residual, name, zero=False)
    trained = tmp_path / "trained"
    (dest,) = collect(tmp_path / "runs", trained)
    assert dest == trained / name.lower()
    assert (dest / "agent.json").is_file()  # written on collection for a run without one
    assert load_agent(dest).name == name


@pytest.mark.slow
@pytest.mark.parametrize("run", COMMITTED, ids=lambda p: p.name)
def test_every_committed_agent_is_finite_and_differs_from_its_base(run: Path) -> None:
    """No committed agent is failed, non-finite, or its zero action (for a residual agent: its base controller;
    for a plain one: zero torque); every return of its learning curve is finite (an evaluation whose plant
    diverged has NaN indices there, a measured outcome)."""
    assert not (run / "status.json").exists() or json.loads((run / "status.json").read_text())["status"] == "finished"
    assert degenerate_reason(run) is None
    with open(run / "evaluations.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and all(math.isfinite(float(r["return"])) for r in rows)


def test_the_report_retabulates_a_results_file_without_rescoring(tmp_path: Path) -> None:
    from baselines.report import tabulated

    committed = json.loads((COMMITTED[0].parent / "results.json").read_text())
    trained = tmp_path / "trained"
    trained.mkdir()
    shutil.copytree(COMMITTED[0], trained / COMMITTED[0].name)
    name = yaml.safe_load((COMMITTED[0] / "config.yaml").read_text())["run"]["name"]
    table = tabulated(COMMITTED[0].parent / "results.json", trained)
    assert list(table["20"]) == ["CSW", "FSW", "VUFSW", "VUFSW-fit", name]
    for h in ("20", "100"):
        assert table[h][name] == committed[h][name]
    del committed["20"][name]
    (tmp_path / "results.json").write_text(json.dumps(committed))
    with pytest.raises(ValueError, match=rf"has no 20 s indices of \['{name}'\]"):
        tabulated(tmp_path / "results.json", trained)
