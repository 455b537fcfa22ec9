"""Tests of the batched residual env (afsmc_gym/envs/residual_vector.py) and of its SB3 adapter
(baselines/vec_env.py): the same numbers as single residual envs, bit for bit, in every autoreset mode, and the
same training as ``DummyVecEnv`` over them."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode
from numpy.testing import assert_array_equal
from stable_baselines3.common.env_util import make_vec_env

import afsmc_gym  # noqa: F401  (registers the envs)
from afsmc_gym.envs.residual import RESIDUAL_ENV_ID, TwoLinkTrackingResidualEnv, TwoLinkTrackingResidualVectorEnv
from baselines.agents import build_model
from baselines.config import CONFIG_DIR, load_train_config
from baselines.envs import make_agent_env, make_training_vec_env, native_vector_applies
from baselines.vec_env import VectorEnvAdapter

N = 4
INFO_KEYS = ("time", "e", "u", "disturbance", "IAE", "ITAE", "ISV", "saturated", "diverged", "u_base", "residual")


def _check_row(single: tuple[Any, ...], batched: tuple[Any, ...], i: int) -> None:
    """One single-env step result against row ``i`` of a batched one, bit for bit."""
    obs, reward, terminated, truncated, info = single
    assert_array_equal(obs, batched[0][i])
    assert reward == batched[1][i]
    assert (terminated, truncated) == (batched[2][i], batched[3][i])
    for key in INFO_KEYS:
        assert_array_equal(np.asarray(info[key]), batched[4][key][i], err_msg=key)


@pytest.mark.parametrize(
    ("base", "kwargs"),
    [
        ("VUFSW", {"horizon": 0.05}),
        ("VUFSW-fit", {"residual_scale": (20.0, 10.0), "horizon": 0.08}),
        ("CSW", {"max_torque": 12.0, "horizon": 0.05}),  # the sum saturates
        ("FSW", {"reward_weights": (1.0, 1e-3), "horizon": 0.06}),
    ],
)
def test_next_step_autoreset_equals_single_envs_bit_for_bit(base: str, kwargs: dict[str, Any]) -> None:
    """Env ``i`` of the batch reset with ``seed`` is a single residual env reset with ``seed + i``, through episode
    ends (``NEXT_STEP``: the step after an end returns the reset observation, reward 0) and a reset of one env
    alone that takes the batch out of lockstep."""
    venv = gym.make_vec(
        RESIDUAL_ENV_ID, num_envs=N, vectorization_mode="vector_entry_point", base_controller=base, **kwargs
    )
    assert isinstance(venv, TwoLinkTrackingResidualVectorEnv)
    singles = [TwoLinkTrackingResidualEnv(base_controller=base, **kwargs) for _ in range(N)]
    vobs, _ = venv.reset(seed=3)
    assert_array_equal(vobs, np.stack([e.reset(seed=3 + i)[0] for i, e in enumerate(singles)]))
    rng = np.random.default_rng(0)
    done = np.zeros(N, dtype=bool)
    ends = 0
    for t in range(24):
        if t == 5:
            mask = np.arange(N) == 1
            vobs, _ = venv.reset(options={"reset_mask": mask})
            assert_array_equal(vobs[1], singles[1].reset()[0])
            done[1] = False
            continue
        a = rng.uniform(-1.2, 1.2, (N, 2))
        out = venv.step(a)
        for i, env in enumerate(singles):
            if done[i]:
                assert_array_equal(out[0][i], env.reset()[0])
                assert out[1][i] == 0.0 and not out[2][i] and not out[3][i]
                done[i] = False
                continue
            single = env.step(a[i])
            _check_row(single, out, i)
            done[i] = single[2] or single[3]
            ends += done[i]
    assert ends >= N
    for i, env in enumerate(singles):  # the base controllers' adaptive states too
        assert_array_equal(venv.controller.kernel_state()[1][i], env.controller.kernel_state()[1][0])


def test_same_step_autoreset_gives_the_final_observation_and_info() -> None:
    kwargs = {"horizon": 0.03}
    venv = TwoLinkTrackingResidualVectorEnv(num_envs=2, autoreset_mode="same_step", **kwargs)
    singles = [TwoLinkTrackingResidualEnv(**kwargs) for _ in range(2)]
    venv.reset(seed=0)
    for i, env in enumerate(singles):
        env.reset(seed=i)
    a = np.array([[0.5, -0.5], [-1.0, 1.0]])
    for _ in range(2):
        out = venv.step(a)
        assert "final_obs" not in out[4]
        for i, env in enumerate(singles):
            env.step(a[i])
    obs, reward, terminated, truncated, info = venv.step(a)
    assert truncated.all() and not terminated.any()
    assert info["_final_obs"].all() and info["_final_info"].all()
    for i, env in enumerate(singles):
        last = env.step(a[i])
        assert_array_equal(info["final_obs"][i], last[0])
        assert reward[i] == last[1]
        for key in INFO_KEYS:
            assert_array_equal(np.asarray(last[4][key]), info["final_info"][key][i], err_msg=key)
        assert_array_equal(obs[i], env.reset()[0])  # the row is the reset's
    assert_array_equal(info["IAE"], np.zeros((2, 2)))
    assert_array_equal(info["residual"], np.zeros((2, 2)))


def test_disabled_autoreset_holds_ended_envs_until_a_masked_reset() -> None:
    venv = TwoLinkTrackingResidualVectorEnv(num_envs=2, autoreset_mode=AutoresetMode.DISABLED, horizon=0.02)
    venv.reset(seed=0)
    venv.step(np.zeros((2, 2)))
    obs, _, _, truncated, info = venv.step(np.zeros((2, 2)))
    assert truncated.all()
    t_end = info["time"].copy()
    held, reward, _, truncated2, info2 = venv.step(np.ones((2, 2)))
    assert_array_equal(held, obs) and truncated2.all() and (reward == 0).all()
    assert_array_equal(info2["time"], t_end)
    venv.reset(options={"reset_mask": np.array([True, False])})
    _, _, _, truncated3, info3 = venv.step(np.zeros((2, 2)))
    assert list(truncated3) == [False, True]
    assert info3["time"][0] == pytest.approx(0.01) and info3["time"][1] == t_end[1]


def test_an_env_diverges_alone_with_the_single_envs_penalty() -> None:
    """Env 1 is pushed to divergence (a large residual, a low velocity bound); env 0 goes on."""
    kwargs = {"residual_scale": (400.0, 400.0), "max_torque": 400.0, "max_velocity": 30.0}
    venv = TwoLinkTrackingResidualVectorEnv(num_envs=2, **kwargs)
    single = TwoLinkTrackingResidualEnv(**kwargs)
    venv.reset(seed=0)
    single.reset(seed=1)
    a = np.array([[0.0, 0.0], [1.0, 1.0]])
    for _ in range(200):
        out = venv.step(a)
        ref = single.step(a[1])
        _check_row(ref, out, 1)
        if ref[2]:
            break
    assert out[2][1] and out[4]["diverged"][1] and not out[2][0]
    assert venv.inner._steps[1] == single.inner._steps
    nxt = venv.step(a)  # NEXT_STEP: env 1 is reset, env 0 goes on
    assert nxt[1][1] == 0.0 and nxt[4]["time"][1] == 0.0 and nxt[4]["time"][0] > out[4]["time"][0]


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"num_envs": 0}, ValueError, "num_envs must be an integer >= 1"),
        ({"num_envs": 2, "autoreset_mode": "sometimes"}, ValueError, "autoreset_mode must be one of"),
        ({"num_envs": 2, "render_mode": "rgb_array"}, ValueError, "does not render"),
        ({"num_envs": 2, "agent_period": 0.0105}, ValueError, "whole number of plant steps"),
        ({"num_envs": 2, "residual_scale": -1.0}, ValueError, "residual_scale"),
    ],
)
def test_bad_arguments_name_the_value(kwargs: dict[str, Any], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        TwoLinkTrackingResidualVectorEnv(**kwargs)


def test_bad_actions_and_step_before_reset() -> None:
    venv = TwoLinkTrackingResidualVectorEnv(num_envs=2)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 2)))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 2\).*got shape \(2,\)"):
        venv.step(np.zeros(2))
    with pytest.raises(ValueError, match=r"envs \[1\] have non-finite"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(TypeError, match="actions must be an array"):
        venv.step("left")  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------- the SB3 adapter
def _residual_config(n_envs: int = 2, horizon: float = 0.2) -> Any:
    return load_train_config(CONFIG_DIR / "ppo_residual_fit.yaml").replace(train_horizon=horizon, n_envs=n_envs)


def test_adapter_equals_dummy_vec_env_over_the_single_envs() -> None:
    """Observations (scaled, float32), float32 rewards, dones, ``TimeLimit.truncated`` and terminal observations
    of the native training env equal ``make_vec_env``'s over :func:`make_agent_env`, bit for bit."""
    cfg = _residual_config(n_envs=3, horizon=0.1)  # 20 agent steps of 5 ms an episode
    assert native_vector_applies(cfg)
    dummy = make_vec_env(lambda: make_agent_env(cfg, cfg.train_horizon, training=True), n_envs=3, seed=7)
    native = make_training_vec_env(cfg, 7)
    assert native.observation_space == dummy.observation_space and native.action_space == dummy.action_space
    assert_array_equal(native.reset(), dummy.reset())
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(50):
        act = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        a, b = dummy.step(act), native.step(act)
        for x, y in zip(a[:3], b[:3], strict=True):
            assert_array_equal(x, y)
            assert x.dtype == y.dtype
        for ia, ib in zip(a[3], b[3], strict=True):
            assert ia["TimeLimit.truncated"] == ib["TimeLimit.truncated"]
            assert ("terminal_observation" in ia) == ("terminal_observation" in ib)
            if "terminal_observation" in ia:
                ends += 1
                assert_array_equal(ia["terminal_observation"], ib["terminal_observation"])
                assert ia["episode"]["l"] == ib["episode"]["l"]
            for key in ("IAE", "u_base", "residual"):
                assert_array_equal(ia[key], ib[key])
    assert ends >= 6


def test_ppo_trains_the_same_on_the_native_and_the_dummy_vec_env() -> None:
    """A few hundred PPO steps on each give the same policy parameters, bit for bit: the native vector env changes
    the speed of a residual training, not its result."""
    cfg = _residual_config(n_envs=2, horizon=0.3)
    hp = {**cfg.hyperparams, "n_steps": 64, "batch_size": 32, "n_epochs": 2}
    cfg = cfg.replace(hyperparams=hp)
    torch.set_num_threads(1)
    params = []
    for env in (
        make_vec_env(lambda: make_agent_env(cfg, cfg.train_horizon, training=True), n_envs=2, seed=4),
        make_training_vec_env(cfg, 4),
    ):
        model = build_model(cfg, env, 4)
        model.learn(256)
        params.append([p.detach().clone() for p in model.policy.parameters()])
    for p, q in zip(*params, strict=True):
        assert torch.equal(p, q)


def test_adapter_rejects_other_autoreset_modes_and_checks_the_scale() -> None:
    with pytest.raises(ValueError, match="SAME_STEP"):
        VectorEnvAdapter(TwoLinkTrackingResidualVectorEnv(num_envs=2))
    same = TwoLinkTrackingResidualVectorEnv(num_envs=2, autoreset_mode=AutoresetMode.SAME_STEP)
    with pytest.raises(ValueError, match="one value per observation entry"):
        VectorEnvAdapter(same, obs_scale=[1.0, 2.0])
    with pytest.raises(ValueError, match="finite and > 0"):
        VectorEnvAdapter(same, obs_scale=[0.0] * 12)
    adapter = VectorEnvAdapter(same)
    with pytest.raises(RuntimeError, match="step_async"):
        adapter.step_wait()
    assert adapter.get_attr("inner_steps", [0, 1]) == [10, 10]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_vector_env_of_one_equals_the_single_env_bit_for_bit(mode: AutoresetMode) -> None:
    """At N = 1 the residual vector env is the single residual env, bit for bit, through episode ends in each
    autoreset mode (the core's autoreset: NEXT_STEP returns the reset row one step later with reward 0, SAME_STEP
    in the same step with the last row in ``final_obs``/``final_info``, DISABLED holds the env until a masked
    reset); the single env is reset by hand where the mode resets."""
    kwargs: dict[str, Any] = {"horizon": 0.04, "base_controller": "VUFSW", "residual_scale": (20.0, 10.0)}
    venv = TwoLinkTrackingResidualVectorEnv(num_envs=1, autoreset_mode=mode, **kwargs)
    env = TwoLinkTrackingResidualEnv(**kwargs)
    vobs, _ = venv.reset(seed=11)
    assert_array_equal(vobs[0], env.reset(seed=11)[0])
    rng = np.random.default_rng(5)
    done = False
    ends = 0
    for _ in range(15):
        a = rng.uniform(-1.0, 1.0, (1, 2))
        out = venv.step(a)
        if done and mode is AutoresetMode.NEXT_STEP:
            assert_array_equal(out[0][0], env.reset()[0])
            assert out[1][0] == 0.0 and not out[2][0] and not out[3][0]
            done = False
            continue
        if done and mode is AutoresetMode.DISABLED:  # held: the same row, reward 0, the flags it ended with
            assert out[1][0] == 0.0 and (out[2][0] or out[3][0])
            vobs, _ = venv.reset(options={"reset_mask": np.ones(1, dtype=bool)})
            assert_array_equal(vobs[0], env.reset()[0])
            done = False
            continue
        single = env.step(a[0])
        if mode is AutoresetMode.SAME_STEP and (single[2] or single[3]):
            info = out[4]
            assert info["_final_obs"][0] and info["_final_info"][0]
            assert_array_equal(info["final_obs"][0], single[0])
            assert out[1][0] == single[1] and (out[2][0], out[3][0]) == (single[2], single[3])
            for key in INFO_KEYS:
                assert_array_equal(np.asarray(single[4][key]), info["final_info"][key][0], err_msg=key)
            assert_array_equal(out[0][0], env.reset()[0])  # the row is the reset's
            ends += 1
            continue
        _check_row(single, out, 0)
        done = bool(single[2] or single[3])
        ends += done
    assert ends >= 2
    assert_array_equal(venv.controller.kernel_state().theta_e[0], env.controller.kernel_state().theta_e[0])
    assert_array_equal(venv.state[0], env.state)


def test_plain_and_residual_vector_envs_autoreset_through_the_core(monkeypatch: pytest.MonkeyPatch) -> None:
    """Both vector envs end and reset their episodes by the plant core's one autoreset
    (``PlantCore.autoreset_envs``): a step of each calls it once, on the core the env steps."""
    from afsmc_gym.envs.core import PlantCore
    from afsmc_gym.envs.tracking import TwoLinkTrackingVectorEnv

    calls: list[PlantCore] = []
    original = PlantCore.autoreset_envs

    def spy(self: PlantCore, *args: Any, **kwargs: Any) -> dict[str, Any]:
        calls.append(self)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(PlantCore, "autoreset_envs", spy)
    plain = TwoLinkTrackingVectorEnv(num_envs=2)
    plain.reset(seed=0)
    plain.step(np.zeros((2, 2)))
    residual = TwoLinkTrackingResidualVectorEnv(num_envs=2, autoreset_mode="same_step")
    residual.reset(seed=0)
    residual.step(np.zeros((2, 2)))
    assert calls == [plain.core, residual.inner.core]
    assert residual.inner.core.autoreset is AutoresetMode.SAME_STEP
