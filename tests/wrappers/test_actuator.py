"""Tests of the realistic-actuator effects and wrappers (afsmc_gym/wrappers/actuator.py)."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import RescaleAction
from numpy.testing import assert_allclose, assert_array_equal

import afsmc_gym  # noqa: F401
from afsmc_gym.robustness.noise import MeasurementNoise
from afsmc_gym.wrappers import (
    ActionDelay,
    Delay,
    FirstOrderLag,
    GaussianNoise,
    ObservationDelay,
    ScaleObservation,
    SensorNoise,
    TorqueNoise,
    TorqueResponse,
    apply_actuator,
    effect_period,
    physical_env,
)
from afsmc_gym.wrappers.actuator import MEASUREMENT_STREAM, periods

STEPS = 60


def _actions(n: int = STEPS, seed: int = 5) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-3.0, 3.0, size=(n, 2))


def _run(env: gym.Env[Any, Any], actions: np.ndarray, seed: int = 0) -> dict[str, np.ndarray]:
    """Open-loop rollout: observations seen, applied torques (info['u']) and true states."""
    obs, _ = env.reset(seed=seed)
    seen, applied, states = [np.asarray(obs, dtype=np.float64)], [], [env.unwrapped.state.copy()]
    for a in actions:
        obs, _, terminated, truncated, info = env.step(a)
        seen.append(np.asarray(obs, dtype=np.float64))
        applied.append(np.asarray(info["u"], dtype=np.float64))
        states.append(env.unwrapped.state.copy())
        assert not (terminated or truncated)
    return {"obs": np.array(seen), "u": np.array(applied), "x": np.array(states), "iae": np.asarray(info["IAE"])}


def _plain(**kw: Any) -> gym.Env[Any, Any]:
    return gym.make("TwoLinkTracking-v0", **kw)


# ---------------------------------------------------------------------- effects
@pytest.mark.parametrize("k", [0, 1, 3])
def test_delay_line_shifts_by_k(k: int) -> None:
    xs = np.arange(20.0).reshape(10, 1, 2)
    d = Delay(k, 1, 2)
    d.reset(-1.0)
    out = np.array([d(x) for x in xs])
    expected = np.concatenate([np.full((k, 1, 2), -1.0), xs[: len(xs) - k]])
    assert_array_equal(out, expected)


def test_delay_line_per_env_steps() -> None:
    d = Delay([0, 2], 2, 1)
    d.reset(0.0)
    out = np.array([d(np.array([[j], [j]], dtype=float)) for j in range(1, 6)])[:, :, 0]
    assert_array_equal(out[:, 0], [1, 2, 3, 4, 5])
    assert_array_equal(out[:, 1], [0, 0, 1, 2, 3])


def test_first_order_lag_step_response_is_analytic() -> None:
    tau, dt = 0.05, 1e-3
    lag = FirstOrderLag(tau, dt, 1)
    u = np.array([lag(np.array([[2.0, -1.0]]))[0] for _ in range(200)])
    t = dt * np.arange(1, 201)
    # The exact discretisation of a held step is exact at the sample times: rounding only.
    assert_allclose(u[:, 0], 2.0 * (1.0 - np.exp(-t / tau)), rtol=1e-12, atol=1e-14)
    assert_allclose(u[:, 1], -1.0 * (1.0 - np.exp(-t / tau)), rtol=1e-12, atol=1e-14)


def test_first_order_lag_zero_tau_is_identity_per_env() -> None:
    lag = FirstOrderLag([0.0, 0.1], 1e-3, 2)
    x = np.array([[0.1 + 0.2, 1.0 / 3.0], [1.0, 1.0]])
    out = lag(x)
    assert_array_equal(out[0], x[0])
    assert out[1, 0] < 1.0


def test_gaussian_noise_reproduces_measurement_noise_bit_for_bit() -> None:
    """The robustness benchmark's MeasurementNoise is GaussianNoise with its stream: a later swap changes nothing."""
    std = np.array([[1e-3, 1e-2, 2e-3, 3e-2], [0.0, 0.0, 0.0, 0.0], [1e-3, 0, 1e-3, 0]])
    seeds = [3, 4, 5]
    old = MeasurementNoise(std, seeds)
    new = GaussianNoise(std, seeds, width=4, stream=MEASUREMENT_STREAM)
    for k in (0, 1, 4095, 4096, 9000):
        assert_array_equal(old.sample(k), new.sample(k))


def test_gaussian_noise_hold() -> None:
    n = GaussianNoise(1.0, [7], width=2, hold=10)
    rows = np.array([n.sample(k)[0] for k in range(30)])
    assert_array_equal(rows[0:10], np.repeat(rows[:1], 10, axis=0))
    assert not np.array_equal(rows[0], rows[10])


# ---------------------------------------------------------------------- wrappers: zero is the identity
@pytest.mark.parametrize(
    "make",
    [
        lambda e: ActionDelay(e, 0),
        lambda e: ObservationDelay(e, 0),
        lambda e: TorqueNoise(e, 0.0),
        lambda e: TorqueResponse(e, 0.0),
        lambda e: SensorNoise(e, 0.0),
        lambda e: apply_actuator(e),
    ],
)
def test_zero_setting_is_identity_bit_for_bit(make: Any) -> None:
    acts = _actions()
    ref = _run(_plain(), acts)
    got = _run(make(_plain()), acts)
    for key in ref:
        assert_array_equal(got[key], ref[key])


# ---------------------------------------------------------------------- delays are shifts
@pytest.mark.parametrize("k", [1, 3])
def test_action_delay_equals_shifted_commands(k: int) -> None:
    acts = _actions()
    shifted = np.concatenate([np.zeros((k, 2)), acts[:-k]])
    ref = _run(_plain(), shifted)
    got = _run(ActionDelay(_plain(), k), acts)
    for key in ref:
        assert_array_equal(got[key], ref[key])


@pytest.mark.parametrize("k", [1, 4])
def test_observation_delay_shifts_observations(k: int) -> None:
    acts = _actions()
    ref = _run(_plain(), acts)
    got = _run(ObservationDelay(_plain(), k), acts)
    expected = np.concatenate([np.repeat(ref["obs"][:1], k, axis=0), ref["obs"][: len(ref["obs"]) - k]])
    assert_array_equal(got["obs"], expected)
    assert_array_equal(got["x"], ref["x"])  # the plant is untouched


def test_delays_act_at_the_plant_under_rescale_and_scaling() -> None:
    """Through RescaleAction and ScaleObservation, the effect is the same as on the bare env (in N*m, rad)."""
    acts = _actions() / 3.0  # in [-1, 1] for the rescaled env: torque = 30 a
    ref = _run(ActionDelay(_plain(max_torque=30.0), 2), 30.0 * acts)
    env = ScaleObservation(RescaleAction(_plain(max_torque=30.0), np.float32(-1.0), np.float32(1.0)), [2.0] * 14)
    got = _run(TorqueNoise(ActionDelay(env, 2), 0.0), acts)
    assert_allclose(got["u"], ref["u"], rtol=1e-6)
    assert_allclose(got["obs"] * 2.0, ref["obs"], rtol=1e-5, atol=1e-6)


# ---------------------------------------------------------------------- noise is seeded
@pytest.mark.parametrize(
    "make",
    [lambda e: TorqueNoise(e, [0.5, 0.2]), lambda e: SensorNoise(e, [1e-3, 1e-2, 1e-3, 1e-2])],
)
def test_noise_is_seeded_by_the_reset_seed(make: Any) -> None:
    acts = _actions()
    a = _run(make(_plain()), acts, seed=1)
    b = _run(make(_plain()), acts, seed=1)
    c = _run(make(_plain()), acts, seed=2)
    clean = _run(_plain(), acts, seed=1)
    for key in a:
        assert_array_equal(a[key], b[key])
    assert not np.array_equal(a["obs"], c["obs"])
    assert not np.array_equal(a["obs"], clean["obs"])


def test_torque_noise_statistics_and_units() -> None:
    acts = np.zeros((2000, 2))
    got = _run(TorqueNoise(_plain(), [0.5, 0.2]), acts, seed=3)
    assert_allclose(got["u"].std(axis=0), [0.5, 0.2], rtol=0.1)


def test_sensor_noise_keeps_the_plant_and_the_error_consistent() -> None:
    acts = _actions()
    ref = _run(_plain(), acts)
    got = _run(SensorNoise(_plain(), 1e-2), acts)
    assert_array_equal(got["x"], ref["x"])  # the measurement does not act on the plant (open loop)
    assert_array_equal(got["iae"], ref["iae"])  # indices on the true state
    obs = got["obs"]
    assert_allclose(obs[:, 4], obs[:, 8] - obs[:, 0], atol=1e-12)  # e = y_d - measured q
    assert_allclose(obs[:, 7], obs[:, 11] - obs[:, 3], atol=1e-12)


def test_torque_response_wrapper_step() -> None:
    tau = 0.02
    acts = np.tile([1.0, -2.0], (50, 1))
    got = _run(TorqueResponse(_plain(), tau), acts)
    t = 1e-3 * np.arange(1, 51)
    assert_allclose(got["u"][:, 0], 1.0 - np.exp(-t / tau), rtol=1e-12)


# ---------------------------------------------------------------------- residual env: effects at the inner plant
def test_residual_env_effects_act_on_the_inner_plant() -> None:
    env = gym.make("TwoLinkTrackingResidual-v0", horizon=1.0)
    assert physical_env(env) is env.unwrapped.inner
    assert math.isclose(effect_period(env), 1e-3)
    acts = np.zeros((20, 2))
    ref = _run(gym.make("TwoLinkTrackingResidual-v0", horizon=1.0), acts)
    same = _run(apply_actuator(gym.make("TwoLinkTrackingResidual-v0", horizon=1.0), action_delay=0), acts)
    for key in ref:
        assert_array_equal(same[key], ref[key])
    lagged = _run(TorqueResponse(env, 0.05), acts)  # VUFSW's own torque goes through the actuator
    assert not np.array_equal(lagged["x"], ref["x"])


def test_periods_and_validation() -> None:
    assert periods(0.02, 1e-3) == 20
    assert periods(0.02, 0.01) == 2
    with pytest.raises(ValueError, match="whole number"):
        periods(0.015, 0.01)
    with pytest.raises(ValueError, match=">= 0"):
        ActionDelay(_plain(), -1)
    with pytest.raises(ValueError, match="finite and >= 0"):
        TorqueNoise(_plain(), -0.1)
    with pytest.raises(TypeError, match="TwoLinkTracking"):
        ActionDelay(gym.make("Pendulum-v1"), 1)


def test_randomized_actuator_draws_settings_per_reset_and_is_seeded() -> None:
    from afsmc_gym.wrappers import RandomizedActuator

    def make() -> gym.Env[Any, Any]:
        return RandomizedActuator(
            _plain(control_period=0.01, substeps=10),
            action_delay=(0.0, 0.02),
            observation_delay=(0.0, 0.02),
            torque_noise=(0.0, 5.0),
            torque_tau=(0.0, 0.05),
            q_noise=(0.0, 0.01),
            dq_noise=(0.0, 0.1),
        )

    acts = _actions(30)
    a, b = make(), make()
    ra, rb = _run(a, acts, seed=4), _run(b, acts, seed=4)
    for key in ra:
        assert_array_equal(ra[key], rb[key])
    assert a.settings == b.settings
    first = dict(a.settings)
    _run(a, acts, seed=5)
    assert a.settings != first
    assert a.settings["action_delay"] in (0.0, 0.01, 0.02)
    zero = RandomizedActuator(_plain())
    assert_array_equal(_run(zero, acts)["x"], _run(_plain(), acts)["x"])
    with pytest.raises(ValueError, match="unknown actuator setting"):
        RandomizedActuator(_plain(), payload=(0, 1))


@pytest.mark.parametrize(
    ("make", "error", "match"),
    [
        (lambda env: ActionDelay(env, float("nan")), ValueError, "action delay .* must be an integer"),
        (lambda env: ActionDelay(env, 10**12), ValueError, "at most 100000 control periods"),
        (lambda env: ActionDelay(env, "3"), TypeError, "action delay"),
        (lambda env: ObservationDelay(env, -2), ValueError, "observation delay .* >= 0"),
        (lambda env: ObservationDelay(env, 2.5), ValueError, "observation delay .* must be an integer"),
        (lambda env: TorqueResponse(env, float("nan")), ValueError, "tau .* finite and >= 0"),
        (lambda env: TorqueResponse(env, -0.01), ValueError, "tau .* finite and >= 0"),
        (lambda env: TorqueNoise(env, float("inf")), ValueError, r"torque noise std \(N\*m\) must be finite"),
        (lambda env: TorqueNoise(env, 1.0, hold=0), ValueError, "hold must be an integer >= 1"),
        (lambda env: SensorNoise(env, [0.1, -1.0, 0.1, 0.1]), ValueError, "sensor noise std"),
        (lambda env: _randomized(env, torque_noise_interval=-0.01), ValueError, "torque_noise_interval .* > 0"),
        (lambda env: _randomized(env, torque_noise_interval=math.nan), ValueError, "torque_noise_interval .* finite"),
        (lambda env: _randomized(env, torque_noise_interval=0.0105), ValueError, "whole number of control periods"),
        (lambda env: _randomized(env, action_delay=(0.0, 1e9)), ValueError, "at most 100000"),
        (lambda env: _randomized(env, observation_delay=(0.0, math.nan)), ValueError, "finite and >= 0"),
        (lambda env: _randomized(env, torque_tau=(0.2, 0.1)), ValueError, "lo <= hi"),
    ],
)
def test_bad_settings_are_refused_and_leave_the_env_untouched(make: Any, error: type, match: str) -> None:
    """NaN, negative and absurd delays, intervals, time constants and noise levels raise an error naming the
    setting before the wrapper installs anything: the env underneath still steps as before."""
    env = _plain()
    step = env.unwrapped.step
    with pytest.raises(error, match=match):
        make(env)
    assert env.unwrapped.step == step and "step" not in vars(env.unwrapped)


def _randomized(env: gym.Env[Any, Any], **kw: Any) -> gym.Env[Any, Any]:
    from afsmc_gym.wrappers import RandomizedActuator

    return RandomizedActuator(env, **kw)


def test_delay_lines_are_bounded_in_memory() -> None:
    with pytest.raises(ValueError, match="GiB of history"):
        Delay(50_000, 10_000, 14)
    assert Delay(100_000, 1, 14).size == 100_001  # the longest delay of one env is allowed
