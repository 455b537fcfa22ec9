"""Tests of afsmc_gym.controllers: control laws, adaptation laws, projections, the SB3 protocol, closed loop."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from numpy.testing import assert_allclose
from oracle import dense_step, project_vector, projected_euler_step
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import afsmc_gym  # noqa: F401  (registers TwoLinkTracking-v0)
from afsmc_gym.controllers import (
    CSWController,
    FSWController,
    FuzzySMCController,
    VUFSWController,
    make_controller,
)

NAMES = ["CSW", "FSW", "VUFSW"]


def random_obs(rng: np.random.Generator, n: int | None = None, scale: float = 1.0) -> np.ndarray:
    shape = (14,) if n is None else (n, 14)
    return rng.normal(scale=scale, size=shape)


def rollout(name: str, horizon: float = 20.0, record: bool = False, **overrides: object):
    """The paper scenario (section 5) on the real env: returns (controller, errors (T+1, 2), torques (T, 2))."""
    env = gym.make("TwoLinkTracking-v0", horizon=horizon).unwrapped
    ctrl = make_controller(name, record=record, **overrides)
    obs, _ = env.reset(seed=0)
    errors, torques = [obs[4:6].copy()], []
    done = False
    while not done:
        u = ctrl.act(obs)
        obs, _, term, trunc, _ = env.step(u)
        errors.append(obs[4:6].copy())
        torques.append(u)
        done = term or trunc
    return ctrl, np.array(errors), np.array(torques)


@pytest.fixture(scope="module")
def paper_runs() -> dict[str, tuple]:
    return {name: rollout(name, record=True) for name in NAMES}


# ---------------------------------------------------------------------------- factory
@pytest.mark.parametrize(("name", "cls"), [("csw", CSWController), ("FSW", FSWController), ("vuFSW", VUFSWController)])
def test_make_controller(name: str, cls: type) -> None:
    ctrl = make_controller(name)
    assert type(ctrl) is cls and isinstance(ctrl, FuzzySMCController)


def test_make_controller_errors() -> None:
    with pytest.raises(ValueError, match=r"unknown controller 'SMC'.*\['CSW', 'FSW', 'VUFSW', 'VUFSW-fit'\]"):
        make_controller("SMC")
    with pytest.raises(ValueError, match="'gammma'"):
        make_controller("VUFSW", gammma=1.0)
    with pytest.raises(ValueError, match="needs a VUFSWConfig"):
        make_controller("VUFSW", make_controller("FSW").config)
    assert make_controller("VUFSW", {"M": [3, 3]}, gamma3=4.0).config.M == (3.0, 3.0)


# ---------------------------------------------------------------------------- laws by hand
def hand_law(ctrl: FuzzySMCController, obs: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The control law and one Euler step of the adaptation law, computed densely (tests/oracle.py)."""
    u, new, _ = dense_step(ctrl.config, ctrl.internals(), np.reshape(obs, (-1, 14)), dt=ctrl.dt)
    return u, new


CASES = [
    ("CSW", {}),
    ("CSW", {"k0": 2.0, "csw_omega_hat": True}),
    ("FSW", {}),
    ("FSW", {"fsw_contracted_input": True}),
    ("VUFSW", {}),
    ("FSW", {"Me": (0.05, 0.05), "Ms": (1.0, 1.0)}),  # projections active
    ("VUFSW", {"Me": (0.05, 0.05), "M": (0.5, 0.5)}),
]


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize(("name", "overrides"), CASES)
def test_torque_and_update_equal_the_laws_by_hand(name: str, overrides: dict, n: int) -> None:
    rng = np.random.default_rng(42)
    ctrl = make_controller(name, **overrides)
    for _ in range(300):  # move the estimates away from their initial values
        ctrl.act(random_obs(rng, n, scale=0.8))
    for _ in range(20):
        obs = random_obs(rng, n, scale=0.8)
        u_hand, new = hand_law(ctrl, obs)
        u = ctrl.act(obs if n > 1 else obs[0])
        assert_allclose(np.reshape(u, (n, 2)), u_hand, rtol=1e-12, atol=1e-12)
        after = ctrl.internals()
        for key, value in new.items():
            assert_allclose(after[key], value, rtol=1e-12, atol=1e-13, err_msg=key)


def test_single_env_equals_batched_bit_for_bit() -> None:
    """One kernel for every batch size: an env of a batch computes exactly what a single env does."""
    rng = np.random.default_rng(3)
    for name, overrides in CASES:
        single = make_controller(name, **overrides)
        batch = make_controller(name, num_envs=2, **overrides)
        for _ in range(2000):
            obs = random_obs(rng, scale=0.7)
            u1 = single.act(obs)
            u2 = batch.act(np.stack([obs, obs]))
            assert np.array_equal(u2, np.stack([u1, u1]))
        for key, value in single.internals().items():
            assert np.array_equal(batch.internals()[key], np.concatenate([value, value]))


def test_project_vector_inside_bound_and_inward_is_untouched() -> None:
    theta = np.array([0.3, 0.4])  # norm 0.5
    g = np.array([1.0, 1.0])
    assert_allclose(project_vector(theta, g, 1.0), g)  # inside
    assert_allclose(project_vector(theta, -g, 0.5), -g)  # on the bound, pointing inward
    p = project_vector(theta, g, 0.5)  # on the bound, outward: tangential component only
    assert_allclose(p @ theta, 0.0, atol=1e-15)
    assert_allclose(project_vector(theta, g, 0.4), p)  # outside: projected too (>= M, not == M)


# ---------------------------------------------------------------------------- closed loop
def test_projections_keep_estimates_within_bounds(paper_runs: dict) -> None:
    # A norm crosses its bound by at most one Euler step from inside (here < 1e-4 relative) and never grows
    # once on or outside it (projected_euler_step).
    for name in NAMES:
        ctrl = paper_runs[name][0]
        h = ctrl.history.as_arrays()
        assert np.all(h["theta_e_norm"] <= np.array(ctrl.config.Me) * (1 + 1e-3)), name
    h = paper_runs["FSW"][0].history.as_arrays()
    assert np.all(np.linalg.norm(h["theta_s"], axis=-1) <= np.array([50.0, 20.0]) * (1 + 1e-3))
    beta = paper_runs["VUFSW"][0].history.as_arrays()["beta"]
    assert np.all(beta[:, 0] <= 5.0)  # beta_1(0) = 5 > M_1 = 2: it can only shrink
    assert np.all(beta[:, 1] <= 2.0 + 8.0 * 0.001 * 20.0)  # one Euler step beyond M_2 at most
    assert np.all(beta[:, 1] >= 1.0 - 1e-12)


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize(
    ("name", "overrides"), [("CSW", {"Me": (0.05, 0.05)}), ("FSW", {"Me": (0.05, 0.05), "Ms": (1.0, 1.0)})]
)
def test_a_norm_on_its_bound_never_grows(name: str, overrides: dict, n: int) -> None:
    """Large surfaces (observations of scale 5) drive the estimates hard against small bounds: a plain Euler step
    of the projected law would add dt^2 ||d theta/dt||^2 to ||theta||^2 at every step (several times the bound
    over a run). A row on or outside its bound never ends a step with a larger norm, so no norm ever exceeds the
    largest of its initial value, its bound and the value of a single step that crossed the bound from inside."""
    rng = np.random.default_rng(7)
    ctrl = make_controller(name, num_envs=n, **overrides)
    keys = ["theta_e"] + (["theta_s"] if name == "FSW" else [])
    bounds = {"theta_e": np.array(ctrl.config.Me), "theta_s": np.array(getattr(ctrl.config, "Ms", (0.0, 0.0)))}
    before = {k: np.linalg.norm(ctrl.internals()[k], axis=-1) for k in keys}
    ceiling = {k: np.maximum(before[k], bounds[k]) for k in keys}  # the initial norm, or the bound
    at_bound_steps = 0
    for _ in range(3000):
        obs = random_obs(rng, n, scale=5.0)
        ctrl.act(obs if n > 1 else obs[0])
        after = {k: np.linalg.norm(ctrl.internals()[k], axis=-1) for k in keys}
        for k in keys:
            on = before[k] >= bounds[k]
            at_bound_steps += int(on.sum())
            assert np.all(after[k][on] <= before[k][on] * (1 + 1e-12)), k
            crossed = ~on & (after[k] > bounds[k])  # one Euler step from inside may cross the bound
            ceiling[k] = np.where(crossed, np.maximum(ceiling[k], after[k]), ceiling[k])
            assert np.all(after[k] <= ceiling[k] * (1 + 1e-12)), k
        before = after
    assert at_bound_steps > 1000  # the bounds were reached and held


def test_projected_euler_step_reference() -> None:
    theta = np.array([0.3, 0.4])  # norm 0.5, on the bound
    g = np.array([1.0, 1.0])
    dt = 0.1
    plain = theta + dt * project_vector(theta, g, 0.5)
    assert np.linalg.norm(plain) > 0.5  # the tangential Euler step alone grows the norm
    step = projected_euler_step(theta, g, 0.5, dt)
    assert_allclose(np.linalg.norm(step), 0.5, rtol=1e-15)
    assert_allclose(step / np.linalg.norm(step), plain / np.linalg.norm(plain), rtol=1e-15)
    assert_allclose(projected_euler_step(theta, g, 1.0, dt), theta + dt * g)  # inside: plain Euler
    assert_allclose(projected_euler_step(theta, -g, 0.5, dt), theta - dt * g)  # inward: plain Euler


def test_projection_off_switch_lets_estimates_leave_their_bound() -> None:
    ctrl, _, _ = rollout("VUFSW", horizon=5.0, projection=False)
    assert ctrl.beta[0, 0] > 5.0


@pytest.mark.parametrize("name", NAMES)
def test_closed_loop_paper_scenario_is_bounded(paper_runs: dict, name: str) -> None:
    ctrl, e, u = paper_runs[name]
    assert np.all(np.isfinite(e)) and np.all(np.isfinite(u))
    assert np.max(np.abs(e)) < 3.0
    assert np.max(np.abs(u)) < 100.0


def test_vufsw_tracks_the_reference(paper_runs: dict) -> None:
    _, e, _ = paper_runs["VUFSW"]
    assert np.max(np.abs(e[-1000:])) < 0.02  # last second of 20 s


def test_history_records_the_three_parts_of_u(paper_runs: dict) -> None:
    for name in NAMES:
        ctrl, _, u = paper_runs[name]
        h = ctrl.history.as_arrays()
        assert len(ctrl.history) == 20000
        assert_allclose(h["u_eq"] + h["u_sw"] + h["u_c"], h["u"], atol=1e-12)
        assert_allclose(h["u"], u)
        assert h["s"].shape == (20000, 2)
    assert paper_runs["FSW"][0].history.as_arrays()["theta_s"].shape == (20000, 2, 7)
    assert "beta" in paper_runs["VUFSW"][0].history.keys()
    assert make_controller("CSW").history is None


def test_seeded_runs_are_deterministic() -> None:
    a = rollout("VUFSW", horizon=2.0)
    b = rollout("VUFSW", horizon=2.0)
    assert_allclose(a[1], b[1], rtol=0, atol=0)
    assert_allclose(a[2], b[2], rtol=0, atol=0)


# ---------------------------------------------------------------------------- SB3 protocol
@pytest.mark.parametrize("name", NAMES)
def test_evaluate_policy_runs(name: str) -> None:
    venv = make_vec_env("TwoLinkTracking-v0", n_envs=2, env_kwargs={"horizon": 0.5})
    ctrl = make_controller(name)
    mean, std = evaluate_policy(ctrl, venv, n_eval_episodes=4, warn=False)
    assert np.isfinite(mean) and np.isfinite(std)
    assert ctrl.num_envs == 2


def test_predict_shapes_and_state() -> None:
    rng = np.random.default_rng(0)
    ctrl = make_controller("VUFSW")
    a, state = ctrl.predict(random_obs(rng))
    assert a.shape == (2,) and state is None
    ctrl.reset()
    a, _ = ctrl.predict(random_obs(rng, 5), episode_start=np.ones(5, dtype=bool))
    assert a.shape == (5, 2)


@pytest.mark.parametrize("name", NAMES)
def test_batched_predict_equals_n_single_controllers(name: str) -> None:
    rng = np.random.default_rng(7)
    n = 4
    batch = make_controller(name)
    singles = [make_controller(name) for _ in range(n)]
    for _ in range(500):
        obs = random_obs(rng, n, scale=0.7)
        a, _ = batch.predict(obs)
        for i in range(n):
            assert_allclose(a[i], singles[i].predict(obs[i])[0], rtol=1e-11, atol=1e-11)


def test_episode_start_resets_only_that_env() -> None:
    rng = np.random.default_rng(8)
    ctrl = make_controller("FSW")
    for _ in range(200):
        ctrl.predict(random_obs(rng, 3), episode_start=np.zeros(3, dtype=bool))
    before = ctrl.internals()
    fresh = make_controller("FSW", num_envs=3).internals()
    obs = random_obs(rng, 3)
    ref = make_controller("FSW", num_envs=3)
    ref._theta_e[:] = before["theta_e"]
    ref._theta_s[:] = before["theta_s"]
    ref._omega_hat[:] = before["omega_hat"]
    ref.reset_envs([1])
    a_ref = ref.act(obs)
    a, _ = ctrl.predict(obs, episode_start=np.array([False, True, False]))
    assert_allclose(a, a_ref)
    # env 1 restarted from the initial estimates, envs 0 and 2 kept theirs (then one step each)
    assert not np.allclose(ctrl.internals()["theta_s"][0], fresh["theta_s"][0])
    assert_allclose(ref.internals()["theta_s"], ctrl.internals()["theta_s"])


def test_batch_size_rules() -> None:
    rng = np.random.default_rng(9)
    ctrl = make_controller("CSW")
    ctrl.act(random_obs(rng, 3))
    with pytest.raises(ValueError, match="holds state for 3 env"):
        ctrl.act(random_obs(rng, 2))
    with pytest.raises(ValueError, match="holds state for 3 env"):
        ctrl.predict(random_obs(rng, 2), episode_start=np.array([True, False]))
    ctrl.predict(random_obs(rng, 2), episode_start=np.array([True, True]))  # every env restarts: re-init
    assert ctrl.num_envs == 2
    ctrl.reset(num_envs=5)
    assert ctrl.theta_e.shape == (5, 2, 81)


@pytest.mark.parametrize(
    ("obs", "match"),
    [
        (np.zeros(13), r"shape \(14,\) or \(N, 14\).*got \(13,\)"),
        (np.zeros((2, 3, 14)), r"got \(2, 3, 14\)"),
        (np.zeros((0, 14)), "N >= 1"),
        (np.full(14, np.nan), "must be finite"),
        (np.array([[0.0] * 14, [np.inf] + [0.0] * 13]), r"non-finite entries at \(env, index\) \[\[1, 0\]\]"),
        ("hello", "must be numeric"),
    ],
)
def test_bad_observations_raise(obs: object, match: str) -> None:
    ctrl = make_controller("VUFSW")
    with pytest.raises(ValueError, match=match):
        ctrl.act(obs)  # type: ignore[arg-type]


def test_bad_observation_on_fast_path_raises() -> None:
    ctrl = make_controller("FSW")
    ctrl.act(np.zeros(14))
    with pytest.raises(ValueError, match="must be finite"):
        ctrl.act(np.full(14, np.nan))
    with pytest.raises(ValueError, match="episode_start must have shape"):
        ctrl.predict(np.zeros(14), episode_start=np.ones(3, dtype=bool))


def test_read_only_views() -> None:
    ctrl = make_controller("VUFSW", num_envs=1)
    with pytest.raises(ValueError):
        ctrl.beta[0, 0] = 1.0
