"""The residual-RL design options (baselines.residual_design): zero start, observation selection, the index reward,
the base warm-up, LayerNorm critics, and a tiny training of each algorithm with them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from afsmc_gym.wrappers.residual_reward import IndexReward, IndexRewardWeights, relative_weights
from baselines.agents import build_model, load_agent
from baselines.config import CONFIG_DIR, TrainConfig, load_train_config
from baselines.envs import make_agent_env, make_training_vec_env
from baselines.residual_design import (
    BEATS,
    TARGET,
    BaseWarmupSAC,
    LayerNormCritic,
    VecIndexReward,
    aligned_reward,
    meets,
    relative,
    time_to_beat,
    variant_config,
)
from baselines.train import Args, train

torch.set_num_threads(1)

OPTIONS = {
    "reward": {"iae": [2.5, 3.5], "itae": [2.2, 2.6], "isv": [3.4e-4, 2.3e-3]},
    "observation": ["e1", "e2", "de1", "de2", "s1", "s2", "u_base1", "u_base2"],
}


def _config(algo: str, **residual: object) -> TrainConfig:
    config = load_train_config(CONFIG_DIR / f"{algo}_residual_fit.yaml")
    d = config.to_dict()
    d["residual"] = {**d["residual"], **residual}
    d["train_horizon"] = 1.0
    return TrainConfig.from_dict(d)


def _rollout(model: object, config: TrainConfig, horizon: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Actions and total torques of a deterministic episode, and the base torques beside them."""
    env = make_agent_env(config, horizon)
    obs, _ = env.reset(seed=0)
    actions, residuals = [], []
    while True:
        a, _ = model.predict(obs, deterministic=True)  # type: ignore[attr-defined]
        obs, _, term, trunc, info = env.step(a)
        actions.append(np.asarray(a, dtype=np.float64))
        residuals.append(info["residual"])
        if term or trunc:
            break
    env.close()
    return np.array(actions), np.array(residuals)


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_zero_init_is_exactly_zero_torque_with_the_new_options(algo: str) -> None:
    extra = {"base_warmup": 100, "critic_layer_norm": True} if algo != "ppo" else {}
    config = _config(algo, zero_init=True, **OPTIONS, **extra)
    venv = make_training_vec_env(config, 0)
    model = build_model(config, venv, seed=0)
    actions, residuals = _rollout(model, config)
    assert actions.shape == (round(1.0 / config.residual.agent_period), 2)  # type: ignore[union-attr]  # 1 s
    assert np.all(actions == 0.0) and np.all(residuals == 0.0)


def test_small_init_starts_near_but_not_at_zero() -> None:
    config = _config("sac", zero_init=False, actor_init_scale=1e-3)
    model = build_model(config, make_training_vec_env(config, 0), seed=0)
    actions, residuals = _rollout(model, config)
    assert np.any(actions != 0.0)
    assert np.max(np.abs(residuals)) < 0.05 * 20.0  # below 5 % of the residual's range on joint 1
    big = build_model(_config("sac", zero_init=False), make_training_vec_env(config, 0), seed=0)
    assert np.max(np.abs(_rollout(big, config)[0])) > 100 * np.max(np.abs(actions))


def test_zero_init_and_small_init_exclude_each_other() -> None:
    with pytest.raises(ValueError, match="exclude each other"):
        _config("sac", zero_init=True, actor_init_scale=0.01)


def test_bad_options_raise_clear_errors() -> None:
    with pytest.raises(ValueError, match="unknown or repeated"):
        _config("sac", observation=["e1", "torque"])
    with pytest.raises(ValueError, match="unknown key"):
        _config("sac", reward={"iae": 1.0, "energy": 2.0})
    with pytest.raises(ValueError, match="for SAC and TD3"):
        _config("ppo", critic_layer_norm=True)
    with pytest.raises(ValueError, match="at least one of iae, itae"):
        IndexRewardWeights(iae=0.0, itae=0.0)


def test_observation_selection_keeps_the_named_entries_in_order() -> None:
    full = _config("sac")
    sel = _config("sac", observation=["u_base2", "s1", "e1"])
    a, b = make_agent_env(full, 1.0), make_agent_env(sel, 1.0)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    for _ in range(5):
        oa, *_ = a.step(np.array([0.2, -0.3], dtype=np.float32))
        ob, *_ = b.step(np.array([0.2, -0.3], dtype=np.float32))
    assert b.observation_space.shape == (3,)
    np.testing.assert_array_equal(ob, oa[[7, 4, 0]])


def test_index_reward_sums_to_the_weighted_indices() -> None:
    """Sum of rewards times the agent period is minus the weighted sum of the episode's indices, per joint."""
    config = _config("sac")
    env = make_agent_env(config, 1.0)
    w = IndexRewardWeights(iae=[2.0, 3.0], itae=[0.5, 1.5], isv=[1e-4, 4e-4])
    wrapped = IndexReward(env, iae=w.iae, itae=w.itae, isv=w.isv)
    wrapped.reset(seed=0)
    total, info = 0.0, {}
    rng = np.random.default_rng(0)
    while True:
        _, r, term, trunc, info = wrapped.step(rng.uniform(-1, 1, 2).astype(np.float32))
        total += r
        if term or trunc:
            break
    expected = -(w.iae @ info["IAE"] + w.itae @ info["ITAE"] + w.isv @ info["ISV"])
    assert total * 0.01 == pytest.approx(expected, rel=1e-12)


def test_vector_index_reward_equals_the_single_env_wrapper() -> None:
    """The batched env's wrapper gives the single-env wrapper's rewards, env by env, across an episode's end."""
    d = _config("ppo", **OPTIONS).to_dict()
    d["n_envs"] = 2
    d["train_horizon"] = 0.05  # 10 agent steps: the loop below crosses an episode end
    config = TrainConfig.from_dict(d)
    venv = make_training_vec_env(config, 7)
    assert isinstance(venv.venv.venv, VecIndexReward)  # VecMonitor(VecSelectObservation(VecIndexReward(...)))
    singles = [make_agent_env(config, 0.05, training=True) for _ in range(2)]
    vobs = venv.reset()
    for i, e in enumerate(singles):
        e.reset(seed=7 + i)
    rng = np.random.default_rng(1)
    for _ in range(15):
        a = rng.uniform(-1, 1, (2, 2)).astype(np.float32)
        vobs, vr, vd, _ = venv.step(a)
        for i, e in enumerate(singles):
            o, r, term, trunc, _ = e.step(a[i])
            assert vr[i] == pytest.approx(r, rel=1e-6)
            if term or trunc:
                o, _ = e.reset()
            np.testing.assert_allclose(vobs[i], o, rtol=1e-6)


def test_relative_weights_and_aligned_reward() -> None:
    base = {"rod1": {"IAE": 0.5, "ITAE": 2.0, "ISV": 1000.0}, "rod2": {"IAE": 0.25, "ITAE": 4.0, "ISV": 100.0}}
    w = relative_weights(base, iae=1.0, itae=0.5, energy=2.0)
    assert w == {"iae": [2.0, 4.0], "itae": [0.25, 0.125], "isv": [0.002, 0.02]}
    a = aligned_reward(1.0, scale=1.0)
    assert a["iae"][0] == pytest.approx(1 / 0.398, rel=1e-3) and a["isv"][1] == pytest.approx(1 / 436.5, rel=1e-3)
    b = aligned_reward(2.0, itae=0.5, scale=0.15)
    assert b["isv"][0] == pytest.approx(0.3 / 2898, rel=1e-3) and b["itae"][1] == pytest.approx(0.075 / 0.380, rel=1e-3)
    with pytest.raises(ValueError, match="finite and > 0"):
        relative_weights({"rod1": {"IAE": 0.0, "ITAE": 1, "ISV": 1}, "rod2": base["rod2"]})


def test_layer_norm_critics_are_built_and_copied_to_the_target() -> None:
    config = _config("td3", critic_layer_norm=True)
    model = build_model(config, make_training_vec_env(config, 0), seed=0)
    critic = model.policy.critic  # type: ignore[attr-defined]
    assert isinstance(critic, LayerNormCritic)
    norms = [m for m in critic.q_networks[0] if isinstance(m, torch.nn.LayerNorm)]
    assert len(norms) == 2  # one per hidden layer of [64, 64]
    for p, q in zip(critic.parameters(), model.policy.critic_target.parameters(), strict=True):  # type: ignore[attr-defined]
        assert torch.equal(p, q)
    n_opt = sum(p.numel() for g in critic.optimizer.param_groups for p in g["params"])
    assert n_opt == sum(p.numel() for p in critic.parameters())


def test_base_warmup_acts_with_the_base_plus_seeded_noise() -> None:
    config = _config("sac", base_warmup=50, base_warmup_noise=0.1)
    model = build_model(config, make_training_vec_env(config, 0), seed=4)
    assert isinstance(model, BaseWarmupSAC)
    model._last_obs = model.env.reset()  # type: ignore[attr-defined,union-attr]
    a, b = model._sample_action(learning_starts=1000)
    np.testing.assert_allclose(a, b, atol=1e-7)  # the env's action and the buffer's scaled one: [-1, 1] both
    assert a.shape == (1, 2) and 0.0 < np.abs(a).max() < 0.6
    model2 = build_model(config, make_training_vec_env(config, 0), seed=4)
    model2._last_obs = model2.env.reset()  # type: ignore[attr-defined,union-attr]
    np.testing.assert_array_equal(model2._sample_action(learning_starts=1000)[0], a)
    model.num_timesteps = 50  # past the warm-up: SB3's own warm-up (uniform in [-1, 1] before learning_starts)
    uniform = np.concatenate([model._sample_action(learning_starts=1000)[0] for _ in range(200)])
    assert np.abs(uniform).max() > 0.9


def test_study_designs_build() -> None:
    for name in ("ppo-today", "ppo-aligned", "ppo-10ms", "sac-all", "td3-all"):
        config = variant_config(name)
        assert config.residual is not None
    assert variant_config("ppo-10ms").residual.agent_period == 0.01  # type: ignore[union-attr]
    assert variant_config("ppo-today").n_timesteps == 160_000
    with pytest.raises(ValueError, match="unknown design"):
        variant_config("nope")


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_tiny_training_with_the_new_options_runs(algo: str, tmp_path: Path) -> None:
    extra = {"base_warmup": 150, "critic_layer_norm": True} if algo != "ppo" else {}
    d = _config(algo, **OPTIONS, **extra).to_dict()
    d.update(
        n_timesteps=256 if algo == "ppo" else 300,
        eval_freq=150,
        checkpoint_freq=150,
        train_horizon=1.0,
        n_envs=2 if algo == "ppo" else 1,
    )
    hp = dict(d["hyperparams"])
    if algo == "ppo":
        hp.update(n_steps=64, batch_size=64, n_epochs=2)
    else:
        hp.update(learning_starts=100, batch_size=64)
        d["actor_warmup"] = 150
    d["hyperparams"] = hp
    path = tmp_path / "c.yaml"
    import yaml

    path.write_text(yaml.safe_dump(d), encoding="utf-8")
    run = train(
        Args(algo=algo, residual="vufsw-fit", config=str(path), seed=0, out=str(tmp_path), name="r", progress=False)
    )
    rows = (run / "evaluations.csv").read_text().strip().splitlines()
    # header, the evaluation before training, at 150 steps and at the end (256 for PPO: 2 x 64-step rollouts)
    assert len(rows) == 1 + 3
    assert float(rows[-1].split(",")[0]) == (256 if algo == "ppo" else 300)
    agent = load_agent(run / "final_model.zip")
    params = torch.nn.utils.parameters_to_vector(agent.model.policy.parameters())
    assert torch.isfinite(params).all()
    actions, _ = _rollout(agent.model, agent.config, horizon=0.2)
    assert np.all(np.isfinite(actions))
    if algo != "ppo":  # the actor moved off zero after its warm-up (300 steps, updates from step 150 on)
        assert np.any(actions != 0.0)


def _cells(iae: float, itae: float, isv: float) -> dict[str, dict[str, dict[str, float]]]:
    row = {"IAE": iae, "ITAE": itae, "ISV": isv}
    return {h: {"rod1": dict(row), "rod2": dict(row)} for h in ("20", "100")}


def test_meets_is_strict_on_the_errors_and_allows_five_percent_more_energy() -> None:
    base = _cells(1.0, 1.0, 100.0)
    assert not meets(relative(base, base), BEATS)  # equal to the base: not beating it
    assert meets(relative(_cells(0.99, 0.99, 104.9), base), BEATS)
    assert not meets(relative(_cells(0.99, 0.99, 105.1), base), BEATS)
    assert not meets(relative(_cells(0.85, 0.4, 100.0), base), TARGET)  # IAE -15 %: short of -20 %
    assert meets(relative(_cells(0.79, 0.49, 104.0), base), TARGET)
    nan = _cells(0.5, 0.5, 100.0)
    nan["100"]["rod2"]["IAE"] = float("nan")  # a diverged episode never meets anything
    assert not meets(relative(nan, base), BEATS)


def test_time_to_beat_reads_the_seed_mean_of_the_curves_and_checkpoints() -> None:
    base = _cells(1.0, 1.0, 100.0)
    keys = ["timesteps", "wall_s"] + [f"{i}_{j}" for j in ("rod1", "rod2") for i in ("IAE", "ITAE", "ISV")]

    def curve(iae: list[float]) -> dict[str, np.ndarray]:
        c = {k: np.zeros(3) for k in keys}
        c["timesteps"] = np.array([0.0, 10.0, 20.0])
        c["wall_s"] = np.array([0.0, 60.0, 120.0])
        for j in ("rod1", "rod2"):
            c[f"IAE_{j}"] = np.array(iae)
            c[f"ITAE_{j}"] = np.array(iae)
            c[f"ISV_{j}"] = np.full(3, 100.0)
        return c

    ck = {"10": _cells(1.1, 0.9, 100.0), "20": _cells(0.9, 0.9, 100.0)}
    runs = [
        {"curve": curve([1.0, 0.9, 0.8]), "scores": {"checkpoints": ck}},
        {"curve": curve([1.0, 1.05, 0.8]), "scores": {"checkpoints": ck}},  # the mean at step 10 is 0.975 < 1
    ]
    t = time_to_beat(runs, base)
    assert t["20"] == (10, 60.0) and t["both"] == (20, 120.0)
    runs[1]["curve"] = curve([1.0, 1.2, 1.3])
    assert time_to_beat(runs, base)["20"] is None
