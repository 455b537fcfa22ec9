"""The residual's reward shaping for off-policy actors: ``residual.action_penalty`` and ``residual.reward_scale``
(baselines.residual.ActionPenalty / VecActionPenalty), their validation, and that they leave the default set-up and
the scoring alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from baselines.agents import load_agent
from baselines.config import CONFIG_DIR, TrainConfig, load_train_config
from baselines.envs import make_agent_env, make_training_vec_env
from baselines.residual import ActionPenalty, VecActionPenalty, shaped_reward
from baselines.spec import agent_spec, make_spec_env, spec_mismatches
from baselines.train import Args, train

torch.set_num_threads(1)


def _config(algo: str = "td3", **residual: object) -> TrainConfig:
    d = load_train_config(CONFIG_DIR / f"{algo}_residual_fit.yaml").to_dict()
    d["residual"] = {**d["residual"], **residual}
    d["train_horizon"] = 0.2
    return TrainConfig.from_dict(d)


def _rewards(env: object, actions: np.ndarray) -> np.ndarray:
    env.reset(seed=3)  # type: ignore[attr-defined]
    out = []
    for a in actions:
        _, r, term, trunc, _ = env.step(a)  # type: ignore[attr-defined]
        out.append(r)
        assert not (term or trunc)
    return np.array(out)


def test_defaults_leave_the_reward_alone() -> None:
    res = _config().residual
    assert res is not None and res.action_penalty == (0.0, 0.0) and res.reward_scale == 1.0
    assert not res.shapes_reward
    env = make_agent_env(_config())
    inner = env
    while hasattr(inner, "env"):
        assert not isinstance(inner, ActionPenalty)
        inner = inner.env  # type: ignore[assignment]


def test_penalty_and_scale_are_exact_on_every_step() -> None:
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.5, 1.5, size=(12, 2)).astype(np.float32)  # some beyond the bounds: clipped
    plain = _rewards(make_agent_env(_config(), training=True), actions)
    shaped_env = make_agent_env(_config(action_penalty=[0.05, 0.2], reward_scale=3.0), training=True)
    shaped = _rewards(shaped_env, actions)
    a = np.clip(actions.astype(np.float64), -1.0, 1.0)
    expected = 3.0 * (plain - (0.05 * a[:, 0] ** 2 + 0.2 * a[:, 1] ** 2))
    np.testing.assert_allclose(shaped, expected, rtol=1e-12, atol=1e-12)
    # the plant sees the same actions: the indices are the same
    env = make_agent_env(_config())
    env.reset(seed=3)
    shaped_env.reset(seed=3)
    for act in actions:
        *_, info = env.step(act)
        *_, info_s = shaped_env.step(act)
    np.testing.assert_array_equal(info["IAE"], info_s["IAE"])
    np.testing.assert_array_equal(info["ISV"], info_s["ISV"])


def test_the_evaluation_env_keeps_the_unshaped_reward() -> None:
    actions = np.full((6, 2), 0.5, dtype=np.float32)
    shaped = _config(action_penalty=[0.05, 0.2], reward_scale=3.0)
    np.testing.assert_array_equal(
        _rewards(make_agent_env(shaped), actions), _rewards(make_agent_env(_config()), actions)
    )


def test_zero_action_costs_nothing() -> None:
    w = np.array([0.3, 0.7])
    assert shaped_reward(-1.25, np.zeros(2), w, 1.0) == -1.25
    np.testing.assert_array_equal(shaped_reward(np.array([-1.0, -2.0]), np.zeros((2, 2)), w, 2.0), [-2.0, -4.0])


def test_vector_form_matches_the_single_env(tmp_path: Path) -> None:
    d = _config("ppo", action_penalty=[0.1, 0.02], reward_scale=0.5).to_dict()
    d.update(n_envs=2, train_horizon=0.2)
    config = TrainConfig.from_dict(d)
    venv = make_training_vec_env(config, seed=0)
    assert any(isinstance(w, VecActionPenalty) for w in _vec_chain(venv))
    venv.reset()
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, size=(5, 2, 2)).astype(np.float32)
    vec_rewards = []
    for a in actions:
        _, r, _, _ = venv.step(a)
        vec_rewards.append(r)
    venv.close()
    for i in range(2):
        env = make_agent_env(config, training=True)
        env.reset(seed=i)
        single = [env.step(a[i])[1] for a in actions]
        np.testing.assert_allclose(np.array(vec_rewards)[:, i], single, rtol=1e-6)


def _vec_chain(venv: object) -> list[object]:
    out = [venv]
    while hasattr(out[-1], "venv"):
        out.append(out[-1].venv)  # type: ignore[attr-defined]
    return out


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("action_penalty", [-0.1, 0.0], r"action_penalty must be >= 0 on each joint, got \[-0.1, 0.0\]"),
        ("action_penalty", [0.1, 0.2, 0.3], r"one number or two"),
        ("action_penalty", [float("nan"), 0.0], r"action_penalty must be finite"),
        ("action_penalty", True, r"one number or two"),
        ("reward_scale", 0.0, r"reward_scale must be finite and > 0, got 0.0"),
        ("reward_scale", float("inf"), r"reward_scale must be finite and > 0"),
        ("reward_scale", "big", r"reward_scale must be a number, got 'big'"),
    ],
)
def test_bad_values_are_refused_with_the_value(key: str, value: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        _config(**{key: value})


def test_one_number_is_both_joints_and_the_config_round_trips() -> None:
    config = _config(action_penalty=0.05, reward_scale=10)
    assert config.residual.action_penalty == (0.05, 0.05)  # type: ignore[union-attr]
    again = TrainConfig.from_dict(yaml.safe_load(yaml.safe_dump(config.to_dict())))
    assert again == config


def test_wrapper_refuses_bad_weights() -> None:
    env = make_agent_env(_config())
    with pytest.raises(ValueError, match=r"action_penalty must be two finite values >= 0"):
        ActionPenalty(env, [0.1, -1.0])
    with pytest.raises(ValueError, match=r"reward_scale must be finite and > 0, got -2"):
        ActionPenalty(env, [0.1, 0.1], -2)


def test_the_penalty_is_not_part_of_the_replay_spec() -> None:
    """The penalty changes the reward alone: the agent's spec lists the same wrappers as without it, and its own
    env (penalty included) and the spec's env (SB3 alone) both match the spec."""
    config = _config(action_penalty=[0.05, 0.05], reward_scale=2.0)
    spec = agent_spec(config, "TD3-residual-fit-s0")
    assert spec["wrappers"] == agent_spec(_config(), "TD3-residual-fit-s0")["wrappers"]
    assert spec_mismatches(spec, make_agent_env(config, 20.0)) == []
    assert spec_mismatches(spec, make_spec_env(spec, 20.0)) == []


@pytest.mark.slow
def test_tiny_td3_training_with_the_penalty_runs_and_scores_on_indices(tmp_path: Path) -> None:
    d = _config("td3", action_penalty=[0.05, 0.05], reward_scale=2.0, base_warmup=150).to_dict()
    d.update(n_timesteps=300, eval_freq=150, checkpoint_freq=150, train_horizon=1.0, actor_warmup=150)
    d["hyperparams"] = {**d["hyperparams"], "learning_starts": 100, "batch_size": 64}
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(d), encoding="utf-8")
    run = train(
        Args(algo="td3", residual="vufsw-fit", config=str(path), seed=0, out=str(tmp_path), name="r", progress=False)
    )
    agent = load_agent(run / "final_model.zip")
    assert agent.config.residual.action_penalty == (0.05, 0.05)  # type: ignore[union-attr]
    params = torch.nn.utils.parameters_to_vector(agent.model.policy.parameters())
    assert torch.isfinite(params).all()
