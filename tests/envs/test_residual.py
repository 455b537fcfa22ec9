"""Tests of ``TwoLinkTrackingResidual-v0`` (afsmc_gym/envs/residual.py)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from numpy.testing import assert_array_equal

import afsmc_gym  # noqa: F401
from afsmc_gym.controllers import make_controller
from afsmc_gym.envs import TwoLinkTrackingEnv
from afsmc_gym.envs.residual import (
    RESIDUAL_ENV_ID,
    RESIDUAL_OBS_NAMES,
    TwoLinkTrackingResidualEnv,
    register_residual,
)
from afsmc_gym.vocabulary import INDICES

register_residual()


def vufsw_indices(horizon: float) -> dict[str, np.ndarray]:
    """VUFSW alone on TwoLinkTracking-v0 at 1 ms, as the harness runs it."""
    env = gym.make("TwoLinkTracking-v0", horizon=horizon)
    ctrl = make_controller("VUFSW")
    obs, _ = env.reset(seed=0)
    start = np.ones(1, dtype=bool)
    while True:
        u, _ = ctrl.predict(obs, episode_start=start)
        start = np.zeros(1, dtype=bool)
        obs, _, terminated, truncated, info = env.step(u)
        if terminated or truncated:
            return {k: info[k].copy() for k in INDICES}


def run_residual(env: gym.Env, action_fn) -> dict:
    obs, info = env.reset(seed=0)
    while True:
        obs, _, terminated, truncated, info = env.step(action_fn(obs))
        if terminated or truncated:
            return info


def test_zero_residual_reproduces_vufsw_exactly() -> None:
    # Bit for bit, over the paper's 20 s horizon: u = u_VUFSW + scale * 0 is u_VUFSW, on the same 1 ms grid.
    env = gym.make(RESIDUAL_ENV_ID, horizon=20.0)
    info = run_residual(env, lambda obs: np.zeros(2, dtype=np.float32))
    ref = vufsw_indices(20.0)
    assert info["time"] == pytest.approx(20.0)
    for k in INDICES:
        assert_array_equal(info[k], ref[k])


@pytest.mark.parametrize("env_id", ["TwoLinkTracking-v0", RESIDUAL_ENV_ID])
def test_sb3_check_env(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env

    kwargs = {"control_period": 0.01, "substeps": 10} if env_id == "TwoLinkTracking-v0" else {}
    env = gym.make(env_id, horizon=1.0, **kwargs)
    with warnings.catch_warnings():
        # It may warn (the plain env's torque box is not [-1, 1]: the agents rescale it); it must not raise.
        warnings.simplefilter("ignore")
        check_env(env.unwrapped, warn=True)


def test_spaces_and_observation_layout() -> None:
    env = TwoLinkTrackingResidualEnv(horizon=1.0)
    assert env.action_space.shape == (2,)
    assert env.action_space.low.tolist() == [-1.0, -1.0] and env.action_space.high.tolist() == [1.0, 1.0]
    assert env.observation_space.shape == (len(RESIDUAL_OBS_NAMES),)
    obs, info = env.reset(seed=0)
    # x0 = [1, 0, 1, 0], y_d(0) = sin 0 = 0, dy_d(0) = 1: e = -1, de = 1, s = de + 5 e = -4, u_base = 0.
    assert_array_equal(obs[0:2], [-1.0, -1.0])
    assert_array_equal(obs[2:4], [1.0, 1.0])
    assert_array_equal(obs[4:6], [-4.0, -4.0])
    assert_array_equal(obs[6:8], [0.0, 0.0])
    assert_array_equal(obs[8:12], [0.0, 0.0, 1.0, 1.0])
    # The harness's view: the task at the agent's period on the 1 ms plant grid, by composition (not a subclass).
    assert not isinstance(env.unwrapped, TwoLinkTrackingEnv) and isinstance(env.unwrapped.inner, TwoLinkTrackingEnv)
    assert (env.control_period, env.substeps, env.h, env.max_steps) == (0.01, 10, 0.001, 100)
    assert env.spec_task.horizon == env.inner.spec_task.horizon


def test_residual_is_added_to_the_base_torque() -> None:
    env = TwoLinkTrackingResidualEnv(horizon=1.0, residual_scale=(4.0, 2.0))
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.5, -1.0]))
    assert_array_equal(info["residual"], [2.0, -2.0])
    assert_array_equal(info["u"], info["u_base"] + np.array([2.0, -2.0]))
    assert info["time"] == pytest.approx(0.01)
    # Actions beyond [-1, 1] are clipped.
    _, _, _, _, info = env.step(np.array([3.0, -3.0]))
    assert_array_equal(info["residual"], [4.0, -2.0])


def test_reset_resets_the_base_controller() -> None:
    env = TwoLinkTrackingResidualEnv(horizon=0.5)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(50, 2))
    runs = []
    for _ in range(2):
        env.reset(seed=0)
        for a in actions:
            obs, _, _, truncated, info = env.step(a)
        assert truncated
        runs.append((obs, info["IAE"], info["ISV"], env.controller.internals()["beta"]))
    for a, b in zip(runs[0], runs[1], strict=True):
        assert_array_equal(a, b)


def test_reward_is_the_inner_rate_over_the_agent_period() -> None:
    env = TwoLinkTrackingResidualEnv(horizon=1.0, reward_weights=(1.0, 1e-4))
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.zeros(2))
    expected = -(info["IAE"].sum() + 1e-4 * info["ISV"].sum()) / 0.01
    assert r == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"control_period": 0.01}, "control_period"),
        ({"substeps": 2}, "substeps"),
        ({"agent_period": 0.0105}, "whole number of plant steps"),
        ({"agent_period": -1.0}, "agent_period"),
        ({"horizon": 1.005}, "horizon"),
        ({"residual_scale": (1.0, 2.0, 3.0)}, "residual_scale"),
        ({"base_controller": "PID"}, "PID"),
    ],
)
def test_bad_arguments_raise(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TwoLinkTrackingResidualEnv(**kwargs)


def test_step_before_reset_and_bad_action() -> None:
    env = TwoLinkTrackingResidualEnv(horizon=1.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    env.reset()
    with pytest.raises(ValueError, match="2 finite values"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="2 finite values"):
        env.step(np.array([np.nan, 0.0]))


def _first_step(action: object) -> tuple:
    env = TwoLinkTrackingResidualEnv(horizon=1.0)
    env.reset(seed=1)
    return env.step(action)


def test_action_forms_give_the_same_step() -> None:
    """A list, a tuple, an int array, float64 and float32 arrays of the same values: the same step (clipped to
    [-1, 1] the same way); a value that does not convert is a TypeError that names the action."""
    ref = _first_step(np.array([0.5, -1.0]))
    np.testing.assert_array_equal(ref[4]["residual"], [2.5, -5.0])
    for action in ([0.5, -2], (0.5, -2.0), np.array([0.5, -2.0]), np.array([0.5, -7.0], dtype=np.float32)):
        out = _first_step(action)
        np.testing.assert_array_equal(out[0], ref[0])
        assert out[1:4] == ref[1:4]
        np.testing.assert_array_equal(out[4]["residual"], ref[4]["residual"])
    np.testing.assert_array_equal(_first_step(np.array([1, -1]))[4]["residual"], [5.0, -5.0])
    env = TwoLinkTrackingResidualEnv(horizon=1.0)
    env.reset(seed=1)
    with pytest.raises(TypeError, match="'x'"):
        env.step([0.5, "x"])


def test_registered_and_makeable() -> None:
    env = gym.make(RESIDUAL_ENV_ID, agent_period=0.005)
    assert env.unwrapped.inner_steps == 5
    register_residual()  # idempotent


class _IdentityEffect:
    """An effect at the plant's interface that changes nothing (``inner.add_effect``)."""

    def on_reset(self, obs: np.ndarray) -> np.ndarray:
        return obs

    def on_action(self, action: np.ndarray) -> np.ndarray:
        return action

    def on_obs(self, obs: np.ndarray) -> np.ndarray:
        return obs


def _python_loop(env: TwoLinkTrackingResidualEnv) -> TwoLinkTrackingResidualEnv:
    """The same env with its inner loop run in Python (an effect installed on the inner env, as measurement noise
    installs one, turns the compiled agent period off)."""
    env.inner.add_effect(_IdentityEffect())
    return env


@pytest.mark.parametrize(
    ("base", "kwargs"),
    [
        ("VUFSW", {}),
        ("VUFSW-fit", {"residual_scale": (20.0, 10.0), "horizon": 0.3}),
        ("CSW", {"max_torque": 12.0}),  # the sum saturates: the clipped torque and the flag
        ("FSW", {"reward_weights": (1.0, 1e-3)}),
    ],
)
def test_compiled_agent_period_equals_the_python_loop_bit_for_bit(base: str, kwargs: dict) -> None:
    """The compiled agent period (one closed-loop kernel call) against the loop of ``controller.act`` and
    ``inner.step``: observations, rewards, flags and every info entry equal bit for bit, episode end included."""
    fast = TwoLinkTrackingResidualEnv(base_controller=base, **kwargs)
    slow = _python_loop(TwoLinkTrackingResidualEnv(base_controller=base, **kwargs))
    rng = np.random.default_rng(5)
    for env in (fast, slow):
        env.reset(seed=3)
    assert fast.compiled and not slow.compiled
    ended = False
    for _ in range(60):
        a = rng.uniform(-1.2, 1.2, size=2).astype(np.float32)
        out_f, out_s = fast.step(a), slow.step(a)
        np.testing.assert_array_equal(out_f[0], out_s[0])
        assert out_f[1:4] == out_s[1:4]
        assert out_f[4].keys() == out_s[4].keys()
        for key in out_f[4]:
            np.testing.assert_array_equal(out_f[4][key], out_s[4][key], err_msg=key)
        if out_f[2] or out_f[3]:
            ended = True
            break
    assert ended == (kwargs.get("horizon") is not None)
    np.testing.assert_array_equal(fast.controller.kernel_state()[1], slow.controller.kernel_state()[1])


def test_compiled_agent_period_divergence_equals_the_python_loop() -> None:
    """A divergence inside an agent period: the same termination, penalty, last finite state and step count."""
    kwargs = {"residual_scale": (400.0, 400.0), "max_torque": 400.0, "max_velocity": 30.0}
    fast = TwoLinkTrackingResidualEnv(**kwargs)
    slow = _python_loop(TwoLinkTrackingResidualEnv(**kwargs))
    for env in (fast, slow):
        env.reset(seed=0)
    for _ in range(200):
        out_f, out_s = fast.step(np.ones(2)), slow.step(np.ones(2))
        assert out_f[1:4] == out_s[1:4]
        np.testing.assert_array_equal(out_f[0], out_s[0])
        if out_f[2]:
            break
    assert out_f[2] and out_f[4]["diverged"]
    assert fast.inner._steps == slow.inner._steps and fast.time == slow.time
    with pytest.raises(RuntimeError, match="reset"):
        fast.step(np.zeros(2))


def test_hooks_on_the_inner_env_turn_the_compiled_period_off() -> None:
    """Measurement noise and actuator wrappers hook the inner env's step: the agent period then runs in Python,
    where they act."""
    from afsmc_gym.wrappers.actuator import ActionDelay

    env = TwoLinkTrackingResidualEnv()
    env.reset(seed=0)
    assert env.compiled
    wrapped = ActionDelay(env, 2)
    assert not env.compiled
    wrapped.reset(seed=0)
    wrapped.step(np.zeros(2, dtype=np.float32))
