"""``train_env_kwargs``: env keyword arguments of the training envs alone (randomised initial errors, randomised
plants). The training envs draw them from their seeds; the periodic paper-scenario evaluation, the agent spec and
scoring never see them."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.config import CONFIG_DIR, TRAIN_ONLY_ENV_KWARGS, load_train_config
from baselines.envs import make_agent_env, make_training_vec_env
from baselines.spec import agent_spec

FIT = load_train_config(CONFIG_DIR / "ppo_residual_fit.yaml")
NOISY = FIT.replace(train_env_kwargs={"init_noise": 0.3})


def _first_obs(config, *, training: bool, seed: int) -> np.ndarray:
    env = make_agent_env(config, 1.0, training=training)
    obs, _ = env.reset(seed=seed)
    env.close()
    return np.asarray(obs, dtype=np.float64)


def test_the_training_env_draws_initial_errors_and_the_evaluation_env_does_not() -> None:
    paper = _first_obs(FIT, training=False, seed=0)
    assert np.array_equal(_first_obs(NOISY, training=False, seed=0), paper)  # the evaluation: the paper's x0
    assert np.array_equal(_first_obs(FIT, training=True, seed=0), paper)  # without the key: the paper's x0
    a, b = _first_obs(NOISY, training=True, seed=0), _first_obs(NOISY, training=True, seed=1)
    assert np.array_equal(a, _first_obs(NOISY, training=True, seed=0))  # seeded
    assert not np.array_equal(a, paper) and not np.array_equal(a, b)
    # e = q - y_d moves by at most init_noise, seen through obs_scale 0.1 on e
    scale = np.asarray(FIT.obs_scale, dtype=np.float64)
    assert np.all(np.abs((a - paper)[:2] * scale[:2]) <= 0.3 + 1e-6)


def test_the_batched_training_env_draws_them_per_env() -> None:
    venv = make_training_vec_env(NOISY.replace(n_envs=3), seed=4)
    obs = np.asarray(venv.reset(), dtype=np.float64)
    venv.close()
    paper = _first_obs(FIT, training=False, seed=0)
    assert obs.shape[0] == 3
    assert not np.array_equal(obs[0], obs[1]) and not any(np.array_equal(o, paper) for o in obs)
    plain = make_training_vec_env(FIT.replace(n_envs=3), seed=4)
    assert np.array_equal(np.asarray(plain.reset(), dtype=np.float64), np.tile(paper, (3, 1)))
    plain.close()


def test_the_agent_spec_and_the_round_trip() -> None:
    assert agent_spec(NOISY)["env_kwargs"] == agent_spec(FIT)["env_kwargs"]
    assert "init_noise" not in agent_spec(NOISY)["env_kwargs"]
    assert NOISY.to_dict()["train_env_kwargs"] == {"init_noise": 0.3}
    assert type(NOISY).from_dict(NOISY.to_dict()) == NOISY
    assert set(TRAIN_ONLY_ENV_KWARGS) == {"init_noise", "param_noise"}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"horizon": 5.0}, r"unknown key\(s\) \['horizon'\]"),
        ({"reward_weights": [1, 0]}, r"unknown key\(s\) \['reward_weights'\]"),
        ({"init_noise": -0.1}, r"train_env_kwargs.init_noise must be a finite number >= 0, got -0.1"),
        ({"init_noise": float("inf")}, r"train_env_kwargs.init_noise must be a finite number >= 0, got inf"),
        ({"init_noise": "0.3"}, r"train_env_kwargs.init_noise must be a finite number >= 0, got '0.3'"),
        ({"param_noise": True}, r"train_env_kwargs.param_noise must be a finite number >= 0, got True"),
    ],
)
def test_bad_train_env_kwargs_are_named(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        FIT.replace(train_env_kwargs=kwargs)


def test_a_key_set_in_two_places_is_refused() -> None:
    with pytest.raises(ValueError, match=r"train_env_kwargs.init_noise=0.2 and env_kwargs.init_noise=0.1"):
        FIT.replace(env_kwargs={**FIT.env_kwargs, "init_noise": 0.1}, train_env_kwargs={"init_noise": 0.2})
    with pytest.raises(ValueError, match="param_noise is set in both train_env_kwargs and actuator"):
        FIT.replace(train_env_kwargs={"param_noise": 0.1}, actuator={"param_noise": 0.1})
    with pytest.raises(ValueError, match="train_env_kwargs must be a mapping"):
        type(FIT).from_dict({**FIT.to_dict(), "train_env_kwargs": [0.3]})
