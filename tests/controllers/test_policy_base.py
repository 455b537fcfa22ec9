"""One base class for every controller's constructor and contract (afsmc_gym/controllers/base.py, PolicyBase): the
paper's controllers, the references and the NMPC check their config, ``dt``, batch size and inputs alike."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import afsmc_gym  # noqa: F401  (registers the env)
from afsmc_gym.config import CSWConfig, PDConfig
from afsmc_gym.controllers import make_controller
from afsmc_gym.controllers.base import ControllerHistory, FuzzySMCController, PolicyBase
from afsmc_gym.controllers.nmpc import NMPCController, casadi_available
from afsmc_gym.controllers.references import CTCController, CTCOracleController, KernelReference
from afsmc_gym.controllers.vufsw import VUFSWController

BATCHED = ("CSW", "FSW", "VUFSW", "VUFSW-fit", "PD", "CTC", "CTC-plain")


def _obs(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(n, 14))


@pytest.mark.parametrize("name", BATCHED)
def test_every_batched_controller_has_the_one_contract(name: str) -> None:
    ctrl = make_controller(name, dt=1e-3)
    assert isinstance(ctrl, PolicyBase) and isinstance(ctrl, (FuzzySMCController, KernelReference))
    assert ctrl.num_envs is None and ctrl.history is None and ctrl.dt == 1e-3
    obs = _obs(3)
    u, state = ctrl.predict(obs, episode_start=np.ones(3, dtype=bool))
    assert state is None and u.shape == (3, 2) and ctrl.num_envs == 3
    # act, __call__ and predict are one step: the same torques from the same state
    twin = make_controller(name, dt=1e-3, num_envs=3)
    twin.act(obs)
    nxt = _obs(3, 1)
    assert np.array_equal(ctrl.act(nxt), twin(nxt))
    assert np.array_equal(ctrl.predict(nxt[0:3])[0], twin.predict(nxt[0:3])[0])
    # a reset brings the first torque back, bit for bit
    ctrl.reset(num_envs=3)
    assert np.array_equal(ctrl.act(obs), u)
    # one row's reset is that row's first step again
    ctrl.reset_envs(np.array([False, True, False]))
    again = ctrl.act(obs)
    assert np.array_equal(again[1], u[1])
    # the same refusals, worded the same
    with pytest.raises(ValueError, match=r"holds state for 3 env\(s\) but got 2"):
        ctrl.act(obs[:2])
    with pytest.raises(ValueError, match=r"an env mask must have shape \(3,\)"):
        ctrl.reset_envs(np.ones(2, dtype=bool))
    with pytest.raises(ValueError, match=r"env indices must be in \[0, 3\)"):
        ctrl.reset_envs([3])
    with pytest.raises(ValueError, match=r"episode_start must have shape \(3,\)"):
        ctrl.predict(obs, episode_start=np.ones(2, dtype=bool))
    with pytest.raises(ValueError, match=r"the observation must have shape \(14,\) or \(N, 14\)"):
        ctrl.act(np.zeros(13))
    with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
        ctrl.reset(num_envs=0)
    # every env starting: the batch size may change
    u5, _ = ctrl.predict(_obs(5), episode_start=np.ones(5, dtype=bool))
    assert u5.shape == (5, 2) and ctrl.num_envs == 5


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda: make_controller("CSW", dt=0.0), r"dt \(the control period, s\) must be > 0"),
        (lambda: make_controller("PD", dt=-1e-3), r"dt \(the control period, s\) must be > 0"),
        (lambda: make_controller("CTC", dt="1e-3"), r"dt \(the control period, s\)"),
        (lambda: VUFSWController(CSWConfig()), "VUFSWController needs a VUFSWConfig, got CSWConfig"),
        (lambda: CTCController(PDConfig()), "CTCController needs a CTCConfig, got PDConfig"),
        (lambda: make_controller("PD", num_envs=0), "num_envs must be an integer >= 1"),
        (lambda: make_controller("FSW", num_envs=True), "num_envs must be an integer"),
    ],
)
def test_the_constructor_checks_alike(make: Any, needle: str) -> None:
    with pytest.raises(ValueError, match=needle):
        make()


def test_history_is_the_one_given_or_one_made_by_record() -> None:
    given = ControllerHistory()
    for name in ("VUFSW", "CTC"):
        assert make_controller(name, history=given).history is given
        made = make_controller(name, record=True)
        assert isinstance(made.history, ControllerHistory) and made.history is not given
        made.act(_obs(1)[0])
        assert len(made.history) == 1
        made.reset()
        assert len(made.history) == 0


def test_the_oracle_is_a_policy_of_one_env() -> None:
    env = gym.make("TwoLinkTracking-v0", horizon=0.01)
    env.reset(seed=0)
    oracle = make_controller("CTC-oracle", env=env)
    assert isinstance(oracle, CTCOracleController) and isinstance(oracle, PolicyBase) and not oracle.fair
    assert oracle.dt == 1e-3 and oracle.history is None
    with pytest.raises(ValueError, match=r"dt \(the control period, s\) must be > 0"):
        CTCOracleController(env=env, dt=0.0)
    with pytest.raises(ValueError, match="CTCOracleController needs a CTCOracleConfig, got PDConfig"):
        CTCOracleController(PDConfig(), env=env)
    with pytest.raises(ValueError, match="runs one env"):
        CTCOracleController(env=env, num_envs=2)
    u = oracle.act(_obs(1)[0])
    assert u.shape == (2,) and np.array_equal(u, oracle(_obs(1)[0]))


@pytest.mark.skipif(not casadi_available(), reason="NMPC needs CasADi (the [mpc] extra)")
def test_nmpc_builds_on_the_base() -> None:
    from afsmc_gym.config import NMPCConfig

    assert issubclass(NMPCController, PolicyBase)
    with pytest.raises(ValueError, match="NMPCController needs an NMPCConfig, got PDConfig"):
        NMPCController(PDConfig())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"dt \(the control period, s\) must be > 0"):
        NMPCController(dt=0.0)
    with pytest.raises(ValueError, match="must be a whole number of the env's control period"):
        NMPCController(NMPCConfig(), dt=3e-3)
