"""TwoLinkTracking-v0: registration, checkers, contracts, validation, divergence."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from numpy.testing import assert_allclose

import afsmc_gym
from afsmc_gym.dynamics import PlantParams, rk4_step
from afsmc_gym.envs import TwoLinkTrackingEnv
from afsmc_gym.signals import SquareWave, Zero


def test_registered_after_import() -> None:
    env = gym.make("TwoLinkTracking-v0")
    assert isinstance(env.unwrapped, TwoLinkTrackingEnv)
    env.close()


def test_make_with_module_prefix_without_import() -> None:
    code = "import gymnasium as gym; e = gym.make('afsmc_gym:TwoLinkTracking-v0'); print(type(e.unwrapped).__name__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "TwoLinkTrackingEnv"


def test_gymnasium_env_checker() -> None:
    check_env(gym.make("TwoLinkTracking-v0").unwrapped, skip_render_check=True)


def test_sb3_env_checker() -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with pytest.warns(UserWarning, match="symmetric and normalized"):
        sb3_checker.check_env(TwoLinkTrackingEnv())
    # The README's remedy: rescale the action space to [-1, 1] with float32 bounds; SB3's checker is then silent.
    wrapped = gym.wrappers.RescaleAction(gym.make("TwoLinkTracking-v0"), np.float32(-1), np.float32(1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(wrapped)


def test_gymnasium_env_checker_warns_only_about_the_unbounded_observations() -> None:
    """What the README says of Gymnasium's checker on the rescaled env: only the (true) unbounded observation
    space and the advice to check the unwrapped env."""
    from gymnasium.utils.env_checker import check_env

    wrapped = gym.wrappers.RescaleAction(gym.make("TwoLinkTracking-v0"), np.float32(-1), np.float32(1))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(wrapped)
    messages = sorted(str(w.message) for w in caught)
    assert len(messages) == 3, messages
    assert sum("infinity" in m for m in messages) == 2 and sum("unwrapped" in m for m in messages) == 1


def test_paper_scenario_defaults() -> None:
    env = TwoLinkTrackingEnv()
    obs, info = env.reset(seed=0)
    assert env.control_period == 1e-3 and env.max_steps == 20_000
    assert env.state.dtype == np.float64 and env.state.shape == (4,)
    assert_allclose(env.state, [1.0, 0.0, 1.0, 0.0])
    assert env.time == 0.0
    # e = y_d - y = sin 0 - 1, de = cos 0 - 0, reference sin t and its derivatives.
    assert_allclose(obs, [1, 0, 1, 0, -1, -1, 1, 1, 0, 0, 1, 1, 0, 0], atol=1e-15)
    assert info["diverged"] is False


def test_step_matches_rk4_and_disturbance() -> None:
    env = TwoLinkTrackingEnv()
    env.reset(seed=0)
    u = np.array([3.0, -2.0])
    x = np.array([1.0, 0.0, 1.0, 0.0])
    a = PlantParams().coefficients()
    for k in range(600):  # across the edge at t = 0.5 s
        obs, reward, term, trunc, info = env.step(u)
        d = 1.0 if (k // 500) % 2 == 0 else -1.0
        x = rk4_step(x, u, (np.full(2, d),) * 3, 1e-3, a)
        assert info["disturbance"][0] == d
    assert_allclose(env.state, x, rtol=1e-12, atol=1e-14)
    assert math.isclose(env.time, 0.6, rel_tol=0, abs_tol=1e-15)
    assert_allclose(obs[4:6], np.sin(0.6) - x[0::2], rtol=1e-12)


def test_indices_and_reward_are_consistent() -> None:
    """Sum of rewards times dt = -(w_e IAE + w_u ISV) summed over joints; ISV of a held torque is exact."""
    env = TwoLinkTrackingEnv(horizon=1.0, reward_weights=(1.0, 1e-4))
    env.reset(seed=0)
    total = 0.0
    u = np.array([4.0, 1.0])
    trunc = False
    while not trunc:
        _, r, _, trunc, info = env.step(u)
        total += r
    assert_allclose(info["ISV"], [16.0, 1.0], rtol=1e-12)
    expected = -(info["IAE"].sum() + 1e-4 * info["ISV"].sum())
    assert_allclose(total * 1e-3, expected, rtol=1e-10)
    assert info["ITAE"][0] < info["IAE"][0] * 1.0  # t <= 1 s over the episode


def test_truncation_follows_the_horizon_for_any_control_period() -> None:
    for dt, sub in ((1e-3, 1), (1e-2, 10), (5e-3, 5)):
        env = TwoLinkTrackingEnv(control_period=dt, substeps=sub, horizon=0.5)
        env.reset(seed=0)
        n = 0
        trunc = False
        while not trunc:
            _, _, _, trunc, _ = env.step(np.zeros(2))
            n += 1
        assert n == round(0.5 / dt)
        assert math.isclose(env.time, 0.5, abs_tol=1e-12)
        with pytest.raises(RuntimeError, match="reset"):
            env.step(np.zeros(2))


def test_substeps_equal_fine_control_with_held_torque() -> None:
    """10 ms control with 10 plant sub-steps equals 1 ms control repeating the same torque 10 times."""
    coarse = TwoLinkTrackingEnv(control_period=1e-2, substeps=10)
    fine = TwoLinkTrackingEnv()
    coarse.reset(seed=0)
    fine.reset(seed=0)
    for j in range(30):
        u = np.array([math.sin(j), math.cos(j)]) * 5
        _, _, _, _, ic = coarse.step(u)
        for _ in range(10):
            _, _, _, _, i_f = fine.step(u)
    assert_allclose(coarse.state, fine.state, rtol=1e-13)
    for key in ("IAE", "ITAE", "ISV"):
        assert_allclose(ic[key], i_f[key], rtol=1e-12)


def test_seeded_determinism_with_randomisation() -> None:
    def run(seed: int) -> np.ndarray:
        env = TwoLinkTrackingEnv(init_noise=0.2, param_noise=0.1)
        obs, _ = env.reset(seed=seed)
        for _ in range(50):
            obs, *_ = env.step(np.array([1.0, 1.0]))
        return obs

    assert np.array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_reset_options_set_state_params_disturbance_exactly() -> None:
    env = TwoLinkTrackingEnv(init_noise=0.5, param_noise=0.2)
    params = PlantParams(me=3.0)
    obs, _ = env.reset(seed=1, options={"state": [0.1, 0.2, 0.3, 0.4], "params": params, "disturbance": Zero()})
    assert_allclose(env.state, [0.1, 0.2, 0.3, 0.4])
    assert env.params == params
    _, _, _, _, info = env.step(np.zeros(2))
    assert_allclose(info["disturbance"], [0.0, 0.0])
    # Options last one episode.
    env.reset(seed=1)
    assert env.params != params
    env.reset(options={"disturbance": {"kind": "square", "amplitude": 2.0}})
    _, _, _, _, info = env.step(np.zeros(2))
    assert_allclose(info["disturbance"], [2.0, 2.0])


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"stat": [0, 0, 0, 0]}, "unknown reset option"),
        ({"state": [0, 0, 0]}, "shape"),
        ({"state": [0, 0, np.nan, 0]}, "finite"),
        ({"params": {"mass": 1}}, "mass"),
        ({"disturbance": {"kind": "whitenoise"}}, "signal kind"),
        ({"disturbance": {"kind": "noise", "interval": 0.0}}, "interval"),
    ],
)
def test_bad_reset_options(options: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TwoLinkTrackingEnv().reset(options=options)


@pytest.mark.parametrize(
    ("action", "exc", "match"),
    [
        (np.zeros(3), ValueError, "shape"),
        (np.zeros((1, 2)), ValueError, "shape"),
        (np.array([np.nan, 0.0]), ValueError, "finite"),
        (np.array([0.0, np.inf]), ValueError, "finite"),
        ("ab", (TypeError, ValueError), "action"),
    ],
)
def test_bad_actions_raise(action: object, exc: type[Exception], match: str) -> None:
    env = TwoLinkTrackingEnv()
    env.reset(seed=0)
    with pytest.raises(exc, match=match):
        env.step(action)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"control_period": -1e-3}, "control_period"),
        ({"substeps": 0}, "substeps"),
        ({"horizon": 0.0105}, "whole number"),
        ({"max_torque": 0.0}, "max_torque"),
        ({"reward_weights": (1.0, -1.0)}, "reward_weights"),
        ({"initial_state": (1.0, 0.0)}, "shape"),
        ({"param_noise": 1.5}, "param_noise"),
        ({"init_noise": -0.1}, "init_noise"),
        ({"disturbance": SquareWave(amplitude=np.ones((3, 2)))}, "one parameter row .* got 1 and 3 rows"),
    ],
)
def test_bad_kwargs_raise(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TwoLinkTrackingEnv(**kwargs)  # type: ignore[arg-type]


def test_unknown_kwarg_raises() -> None:
    with pytest.raises(TypeError, match="unexpected keyword"):
        gym.make("TwoLinkTracking-v0", control_perod=1e-3)


def test_torque_is_clipped_and_flagged() -> None:
    env = TwoLinkTrackingEnv(max_torque=10.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([50.0, -3.0]))
    assert info["saturated"] is True
    assert_allclose(info["u"], [10.0, -3.0])


def test_divergence_terminates_cleanly() -> None:
    env = TwoLinkTrackingEnv(max_velocity=50.0, disturbance=None)
    obs, _ = env.reset(seed=0)
    term = False
    steps = 0
    while not term:
        obs, reward, term, trunc, info = env.step(np.array([100.0, -100.0]))
        steps += 1
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)
        assert steps < 5000
    assert info["diverged"] is True and not trunc
    assert np.all(np.abs(env.state[1::2]) <= 50.0)
    assert reward == pytest.approx(-10.0 * (20_000 - steps + 1))
    with pytest.raises(RuntimeError):
        env.step(np.zeros(2))


def test_nan_state_terminates_without_nan_observation() -> None:
    env = TwoLinkTrackingEnv()
    env.reset(seed=0, options={"params": PlantParams(Ie=1e-300, I1=1e-300, me=1e-300, m1=1e-300)})
    obs, reward, term, _, info = env.step(np.array([1.0, 1.0]))
    assert term and info["diverged"]
    assert np.all(np.isfinite(obs)) and math.isfinite(reward)


def test_square_wave_warns_when_edges_miss_the_grid() -> None:
    with pytest.warns(UserWarning, match="plant-step boundaries"):
        TwoLinkTrackingEnv(disturbance=SquareWave(period=1.0005))


def test_render_rgb_array() -> None:
    env = TwoLinkTrackingEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None and frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 0  # something was drawn
    env.close()


def test_version() -> None:
    assert afsmc_gym.__version__
