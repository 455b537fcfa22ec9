"""The single envs' ``info`` (:class:`afsmc_gym.envs.info.StepInfo`): a dict whose deep copy is ``copy.deepcopy``'s
of the same dict, only faster; SB3's ``DummyVecEnv`` deep-copies it at every step."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from afsmc_gym.envs import TwoLinkTrackingEnv
from afsmc_gym.envs.info import StepInfo
from afsmc_gym.envs.residual import TwoLinkTrackingResidualEnv


def _step_info(env_cls: type) -> dict:
    env = env_cls(horizon=1.0)
    env.reset(seed=0)
    action = np.full(2, 0.5, dtype=np.float32)
    return env.step(action)[4]


@pytest.mark.parametrize("env_cls", [TwoLinkTrackingEnv, TwoLinkTrackingResidualEnv])
def test_deepcopy_equals_the_plain_dicts_and_is_independent(env_cls: type) -> None:
    info = _step_info(env_cls)
    assert type(info) is StepInfo and isinstance(info, dict)
    info["terminal_observation"] = np.arange(3.0)  # what DummyVecEnv adds, and an object it does not know
    info["extra"] = [np.ones(2), {"nested": np.zeros(1)}]
    plain = copy.deepcopy(dict(info))
    fast = copy.deepcopy(info)
    assert type(fast) is StepInfo
    assert list(fast) == list(plain) == list(info)
    for key, value in plain.items():
        got = fast[key]
        assert type(got) is type(value), key
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(got, value)
            assert got.dtype == value.dtype and got.flags.owndata
            assert not np.shares_memory(got, info[key]), key
    assert fast["extra"][1]["nested"] is not info["extra"][1]["nested"]
    before = info["e"].copy()
    fast["e"][:] = 99.0  # the copy is independent of the original
    np.testing.assert_array_equal(info["e"], before)


def test_deepcopy_keeps_aliasing_like_copy_deepcopy() -> None:
    info = _step_info(TwoLinkTrackingEnv)
    info["alias"] = info["u"]
    obj = np.zeros(2, dtype=object)
    info["objects"] = obj
    fast = copy.deepcopy(info)
    assert fast["alias"] is fast["u"]
    assert fast["objects"] is not obj and fast["objects"].dtype == object
    pair = copy.deepcopy([info, info["IAE"]])  # the memo spans the object copied
    assert pair[1] is pair[0]["IAE"]


class _IdentityEffect:
    """An effect at the plant's interface that changes nothing (``inner.add_effect``)."""

    def on_reset(self, obs: np.ndarray) -> np.ndarray:
        return obs

    def on_action(self, action: np.ndarray) -> np.ndarray:
        return action

    def on_obs(self, obs: np.ndarray) -> np.ndarray:
        return obs


@pytest.mark.parametrize("hooked", [False, True])
def test_every_info_of_the_residual_env_is_a_step_info(hooked: bool) -> None:
    """reset's, the compiled agent period's and the Python loop's (an effect on the inner env turns it on)."""
    env = TwoLinkTrackingResidualEnv(horizon=1.0)
    if hooked:
        env.inner.add_effect(_IdentityEffect())
    assert env.compiled is not hooked
    _, info = env.reset(seed=0)
    assert type(info) is StepInfo
    assert type(env.step(np.zeros(2, dtype=np.float32))[4]) is StepInfo


def test_pickles_as_a_plain_dict() -> None:
    info = _step_info(TwoLinkTrackingResidualEnv)
    back = pickle.loads(pickle.dumps(info))
    assert type(back) is dict and list(back) == list(info)
    for key in info:
        np.testing.assert_array_equal(back[key], info[key])


def test_dummy_vec_env_infos_are_independent_copies() -> None:
    """Through SB3's DummyVecEnv (which deep-copies each step's infos): values as the env gave them, and a later
    step does not change an earlier step's info."""
    vec = make_vec_env(lambda: TwoLinkTrackingResidualEnv(horizon=0.05), n_envs=1, seed=0)
    vec.reset()
    first = vec.step(np.full((1, 2), 0.3, dtype=np.float32))[3][0]
    saved = {k: np.array(v) for k, v in first.items() if isinstance(v, np.ndarray)}
    for _ in range(4):  # to the end of the 5-step episode and its reset (terminal_observation added)
        infos = vec.step(np.full((1, 2), -0.3, dtype=np.float32))[3]
    assert "terminal_observation" in infos[0]
    for key, value in saved.items():
        np.testing.assert_array_equal(first[key], value)
    np.testing.assert_array_equal(first["residual"], 5.0 * np.float64(np.float32(0.3)))
