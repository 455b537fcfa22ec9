"""The env core (:mod:`afsmc_gym.envs.core`): the single env is its N = 1 adapter and the vector env its N adapter
(bit for bit), the plain and residual envs run on it, effects enter through its explicit hook; seeds, set-up
cost per env, frames at the render rate and the agents' observation dtype."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

import afsmc_gym  # noqa: F401  (registers the envs)
from afsmc_gym.envs import PlantCore, TwoLinkTrackingEnv, TwoLinkTrackingVectorEnv
from afsmc_gym.envs.core import PortEffect, check_seed
from afsmc_gym.envs.residual import (
    ResidualCore,
    TwoLinkTrackingResidualEnv,
    TwoLinkTrackingResidualVectorEnv,
)

INFO_KEYS = ("time", "e", "u", "disturbance", "IAE", "ITAE", "ISV", "saturated", "diverged")
TRAINED = Path(__file__).resolve().parents[2] / "baselines" / "trained"


def _equal(a: Any, b: Any) -> bool:
    """Bit for bit: same values (NaN included) and same float64/bool kind."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype.kind == b.dtype.kind and np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"init_noise": 0.3, "param_noise": 0.2},
        {"control_period": 1e-2, "substeps": 10},
        {"max_angle": 1.2},  # diverges within the episode (|q| leaves 1.2 rad under the torque below)
    ],
)
def test_single_env_equals_vector_env_at_n_1_bit_for_bit(kwargs: dict[str, Any]) -> None:
    """Observations, rewards, flags and every info entry over two episodes with the vector env's NEXT_STEP
    autoreset (the step after an episode ends is the single env's reset)."""
    single = TwoLinkTrackingEnv(horizon=0.2, **kwargs)
    vec = TwoLinkTrackingVectorEnv(num_envs=1, horizon=0.2, **kwargs)
    o_s, info_s = single.reset(seed=7)
    o_v, info_v = vec.reset(seed=7)
    assert _equal(o_s, o_v[0])
    for key in INFO_KEYS:
        assert _equal(info_s[key], info_v[key][0]), key
    rng = np.random.default_rng(1)
    ends = resets = 0
    for _ in range(2 * round(0.2 / single.control_period) + 5):
        u = rng.uniform(-60.0, 60.0, size=2) + (40.0 if "max_angle" in kwargs else 0.0)
        o_v, r_v, te_v, tr_v, info_v = vec.step(u[None, :])
        if ends > resets:  # NEXT_STEP: this step of the vector env is the reset
            o_s, _ = single.reset()
            resets += 1
            assert _equal(o_s, o_v[0]) and r_v[0] == 0.0 and not te_v[0] and not tr_v[0]
            continue
        o_s, r_s, te_s, tr_s, info_s = single.step(u)
        assert _equal(o_s, o_v[0])
        assert r_s == r_v[0] and (te_s, tr_s) == (bool(te_v[0]), bool(tr_v[0]))
        for key in INFO_KEYS:
            assert _equal(info_s[key], info_v[key][0]), key
        ends += te_s or tr_s
    assert ends >= 2 and resets >= 1
    if "max_angle" in kwargs:
        assert ends > 2  # divergences ended episodes before the horizon


def test_plain_and_residual_envs_run_on_one_core() -> None:
    single, vec = TwoLinkTrackingEnv(), TwoLinkTrackingVectorEnv(num_envs=3)
    res, res_vec = TwoLinkTrackingResidualEnv(), TwoLinkTrackingResidualVectorEnv(num_envs=3)
    cores = [single.core, vec.core, res.inner.core, res_vec.inner.core]
    assert all(type(c) is PlantCore for c in cores)
    assert [c.num_envs for c in cores] == [1, 3, 1, 3]
    # the residual core runs the plain env's core (the same object), not a copy of its arrays
    assert isinstance(res.core, ResidualCore) and isinstance(res_vec.core, ResidualCore)
    assert res.core.plant is res.inner.core and res_vec.core.plant is res_vec.inner.core
    res.reset(seed=0)
    res_vec.reset(seed=0)
    res.step(np.zeros(2, dtype=np.float32))
    res_vec.step(np.zeros((3, 2), dtype=np.float32))
    assert res.inner.core.k.tolist() == [res.inner_steps]
    assert res_vec.inner.core.k.tolist() == [res_vec.inner_steps] * 3
    np.testing.assert_array_equal(res.state, res.inner.core.x[0])


class _Recorder:
    """An effect that scales the torque by 0.5 and records what passes through it."""

    def __init__(self, log: list[tuple[str, str]], name: str) -> None:
        self.log, self.name = log, name

    def on_reset(self, obs: np.ndarray) -> np.ndarray:
        self.log.append(("reset", self.name))
        return obs

    def on_action(self, action: Any) -> Any:
        self.log.append(("action", self.name))
        return 0.5 * np.asarray(action, dtype=np.float64)

    def on_obs(self, obs: np.ndarray) -> np.ndarray:
        self.log.append(("obs", self.name))
        return obs + 1.0


def test_effects_enter_through_the_hook_in_stacking_order() -> None:
    log: list[tuple[str, str]] = []
    env, ref = TwoLinkTrackingEnv(), TwoLinkTrackingEnv()
    assert env.effects == ()
    near, far = _Recorder(log, "near"), _Recorder(log, "far")
    env.add_effect(near)
    env.add_effect(far)
    assert env.effects == (near, far) and isinstance(near, PortEffect)
    o, _ = env.reset(seed=0)
    o_ref, _ = ref.reset(seed=0)
    np.testing.assert_array_equal(o, o_ref)  # on_reset passes the observation through
    assert log == [("reset", "near"), ("reset", "far")]
    log.clear()
    o, *_ = env.step(np.array([8.0, -4.0]))
    o_ref, *_ = ref.step(np.array([2.0, -1.0]))  # 0.5 * 0.5 * the command
    np.testing.assert_array_equal(o, o_ref + 1.0 + 1.0)
    assert log == [("action", "far"), ("action", "near"), ("obs", "near"), ("obs", "far")]
    assert "step" not in vars(env) and "reset" not in vars(env)  # nothing replaced on the instance
    with pytest.raises(TypeError, match="PortEffect"):
        env.add_effect(object())  # type: ignore[arg-type]


def test_actuator_wrappers_use_the_hook_and_turn_the_compiled_period_off() -> None:
    from afsmc_gym.wrappers.actuator import ActionDelay, SensorNoise

    env = TwoLinkTrackingResidualEnv()
    assert env.compiled
    env.reset(seed=0)
    assert env.compiled
    wrapped = SensorNoise(ActionDelay(env, 2), 0.01)
    assert not env.compiled and len(env.inner.effects) == 2
    assert "step" not in vars(env.inner) and "reset" not in vars(env.inner)
    wrapped.reset(seed=0)
    wrapped.step(np.zeros(2, dtype=np.float32))
    assert env.inner.core.k[0] == env.inner_steps


@pytest.mark.parametrize("make", [TwoLinkTrackingEnv, TwoLinkTrackingResidualEnv])
def test_numpy_integer_seeds_are_accepted_and_give_the_int_seeds_numbers(make: Any) -> None:
    a, b = make(init_noise=0.2), make(init_noise=0.2)
    o_a, _ = a.reset(seed=np.int64(3))
    o_b, _ = b.reset(seed=3)
    np.testing.assert_array_equal(o_a, o_b)
    o_a, *_ = a.step(np.full(2, 0.5, dtype=np.float32))
    o_b, *_ = b.step(np.full(2, 0.5, dtype=np.float32))
    np.testing.assert_array_equal(o_a, o_b)


@pytest.mark.parametrize("make", [TwoLinkTrackingVectorEnv, TwoLinkTrackingResidualVectorEnv])
def test_vector_envs_take_numpy_integer_seeds(make: Any) -> None:
    a, b = make(num_envs=3, init_noise=0.2), make(num_envs=3, init_noise=0.2)
    np.testing.assert_array_equal(a.reset(seed=np.int32(5))[0], b.reset(seed=5)[0])
    np.testing.assert_array_equal(a.reset(seed=[np.uint8(1), 2, np.int64(3)])[0], b.reset(seed=[1, 2, 3])[0])


@pytest.mark.parametrize(
    ("seed", "error", "match"),
    [
        (True, TypeError, "integer"),
        (np.bool_(False), TypeError, "integer"),
        (3.0, TypeError, "integer"),
        ("3", TypeError, "integer"),
        (-1, ValueError, ">= 0"),
    ],
)
def test_bad_seeds_name_the_value(seed: Any, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        check_seed(seed)
    with pytest.raises(error, match=match):
        TwoLinkTrackingEnv().reset(seed=seed)
    with pytest.raises(error, match=match):
        TwoLinkTrackingResidualEnv().reset(seed=seed)
    with pytest.raises(error, match=match):
        TwoLinkTrackingVectorEnv(num_envs=2).reset(seed=seed)
    with pytest.raises(error, match=match):
        TwoLinkTrackingVectorEnv(num_envs=2).reset(seed=[0, seed])


@pytest.mark.parametrize("randomised", [False, True])
def test_vector_set_up_makes_a_generator_only_for_envs_that_draw(
    randomised: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Making, seeding, resetting and autoresetting N envs makes no generator per env unless they draw: the set-up
    is linear and small per env (the time is measured in benchmarks/bench_vector_setup.py)."""
    made = []
    real = seeding.np_random

    def counting(seed: Any = None) -> Any:
        made.append(seed)
        return real(seed)

    monkeypatch.setattr(seeding, "np_random", counting)
    n = 500
    kwargs = {"init_noise": 0.1} if randomised else {}
    TwoLinkTrackingVectorEnv(num_envs=5, horizon=0.002, **kwargs)
    few = len(made)  # Gymnasium seeds the batched spaces: a constant number, whatever the batch
    made.clear()
    env = TwoLinkTrackingVectorEnv(num_envs=n, horizon=0.002, **kwargs)
    assert len(made) == few <= 2
    made.clear()
    obs, _ = env.reset(seed=11)
    for _ in range(3):  # past the horizon: every env autoresets
        env.step(np.zeros((n, 2)))
    if randomised:
        # one for the env's own np_random, one per env (seed 11 + i), none again at the autoreset
        assert made == [11, *range(11, 11 + n)]
        single = TwoLinkTrackingEnv(horizon=0.002, init_noise=0.1)
        np.testing.assert_array_equal(obs[n - 1], single.reset(seed=11 + n - 1)[0])
    else:
        assert made == [11]


def test_frames_at_the_render_rate_with_record_video(tmp_path: Path) -> None:
    """A 1 s episode at 1 ms steps gives a frame at t = 0 and at each j / 30 s: 31 frames, not 1001."""
    from gymnasium.wrappers import RecordVideo

    env = gym.make("TwoLinkTracking-v0", render_mode="rgb_array", horizon=1.0)
    fps = env.metadata["render_fps"]
    rec = RecordVideo(env, str(tmp_path), episode_trigger=lambda _: True, disable_logger=True)
    rec.reset(seed=0)
    times = [0.0]
    truncated = False
    while not truncated:
        _, _, _, truncated, info = rec.step(np.zeros(2, dtype=np.float32))
        if len(rec.recorded_frames) > len(times):
            times.append(info["time"])
    assert len(rec.recorded_frames) == 31 == fps * 1 + 1
    assert rec.recorded_frames[0].shape[2] == 3 and rec.recorded_frames[0].dtype == np.uint8
    # each frame at the first step at or after its instant j / fps
    np.testing.assert_allclose(times, np.ceil(np.arange(31) / fps * 1000 - 1e-6) / 1000, rtol=0, atol=1e-12)
    base = env.unwrapped
    assert isinstance(base.frame(), np.ndarray)  # a direct frame whenever asked
    assert base.render() == []  # no new frame is due at the same time
    rec.close()


def test_agents_observation_dtype_is_float32_and_the_plants_float64() -> None:
    """The plant envs (what the controllers see, and the scored numbers) observe float64; every agent-facing env
    (the training env, the scaled scoring env) observes float32, the dtype the committed agents were saved
    with, so each loads there with SB3 alone."""
    from stable_baselines3 import PPO

    from afsmc_gym.wrappers.training import AGENT_OBS_DTYPE, ScaleObservation

    assert AGENT_OBS_DTYPE == np.float32
    plain = gym.make("TwoLinkTracking-v0")
    assert plain.observation_space.dtype == np.float64 and plain.reset(seed=0)[0].dtype == np.float64
    train = gym.make("TwoLinkTrackingTrain-v0")
    assert train.observation_space.dtype == np.float32 and train.reset(seed=0)[0].dtype == np.float32
    residual = ScaleObservation(gym.make("TwoLinkTrackingResidual-v0"), np.ones(12))
    assert residual.observation_space.dtype == np.float32
    model = PPO.load(TRAINED / "ppo-s0" / "best_model.zip", env=train, device="cpu")
    assert model.observation_space == train.observation_space
    res_model = PPO.load(TRAINED / "ppo-residual-s0" / "best_model.zip", device="cpu")
    assert res_model.observation_space == residual.observation_space
