"""The compiled closed loop (afsmc_gym.kernels.loop) against the Python loop it replaces: bit for bit."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import afsmc_gym  # noqa: F401  (registers the env)
from afsmc_gym.controllers import make_controller
from afsmc_gym.robustness import RobustnessConfig, generate_scenarios
from afsmc_gym.robustness.runner import run_batches, run_compiled
from afsmc_gym.sim.rollout import simulate


class PythonLoop:
    """A controller behind a plain predict (not a FuzzySMCController): simulate then runs the Python loop."""

    def __init__(self, ctrl: Any) -> None:
        self.ctrl = ctrl

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        return self.ctrl.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


@pytest.mark.parametrize("name", ["CSW", "FSW", "VUFSW", "VUFSW-fit"])
@pytest.mark.parametrize(
    "env_kwargs",
    [
        {},
        {"control_period": 2e-3, "substeps": 2, "init_noise": 0.2, "param_noise": 0.1},
        {"max_velocity": 0.5},  # diverges early
        {"max_torque": 5.0},  # saturates
    ],
)
def test_simulate_compiled_equals_the_python_loop(name: str, env_kwargs: dict[str, Any]) -> None:
    dt = float(env_kwargs.get("control_period", 1e-3))
    rolls = []
    for wrap in (False, True):
        env = gym.make("TwoLinkTracking-v0", horizon=3.0, **env_kwargs)
        ctrl = make_controller(name, dt=dt)
        rolls.append(simulate(PythonLoop(ctrl) if wrap else ctrl, env, (1.0, 3.0), raw_observation=True, seed=3))
        env.close()
    fast, slow = rolls
    assert fast.diverged_at == slow.diverged_at
    assert fast.indices == slow.indices or all(
        np.array_equal(
            [fast.indices[h][j][i] for j in fast.indices[h] for i in fast.indices[h][j]],
            [slow.indices[h][j][i] for j in slow.indices[h] for i in slow.indices[h][j]],
            equal_nan=True,
        )
        for h in fast.indices
    )
    for key in ("t", "x", "u", "yd", "dyd"):
        assert np.array_equal(getattr(fast, key), getattr(slow, key)), key
    if env_kwargs.get("max_velocity") == 0.5:
        assert fast.diverged_at is not None


def test_the_env_is_left_where_the_compiled_loop_ended() -> None:
    env = gym.make("TwoLinkTracking-v0", horizon=1.0)
    simulate(make_controller("VUFSW"), env, (1.0,), raw_observation=True, seed=0)
    ref = gym.make("TwoLinkTracking-v0", horizon=1.0).unwrapped
    ctrl = make_controller("VUFSW")
    obs, _ = ref.reset(seed=0)
    for _ in range(1000):
        obs, *_ = ref.step(ctrl.act(obs))
    assert np.array_equal(env.unwrapped.state, ref.state)
    assert env.unwrapped.time == ref.time


def test_run_compiled_equals_run_batches() -> None:
    """Monte-Carlo plants, measurement noise and the sweeps' scenarios (some diverge), three controllers."""
    cfg = RobustnessConfig.from_dict({"horizon": 2.0, "monte_carlo": {"n": 6}})
    scen = generate_scenarios(cfg)[::4]
    names = ["CSW", "FSW", "VUFSW"]

    def fresh() -> list[tuple[str, Any]]:
        return [(n, make_controller(n, num_envs=len(scen))) for n in names]

    slow = run_batches([(n, PythonLoop(c)) for n, c in fresh()], scen, cfg)
    fast = run_compiled(fresh(), scen, cfg)
    assert any(s.noise_q > 0 for s in scen)
    for a, b in zip(fast, slow, strict=True):
        assert a.policy == b.policy and a.status == b.status
        for key in a.indices:
            assert np.array_equal(a.indices[key], b.indices[key], equal_nan=True), (a.policy, key)
        assert np.array_equal(a.peak_torque, b.peak_torque), a.policy
        assert np.array_equal(a.diverged_at, b.diverged_at, equal_nan=True), a.policy
