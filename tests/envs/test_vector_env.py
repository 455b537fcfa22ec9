"""The native vector env: same trajectories as N single envs, NEXT_STEP autoreset, isolation of divergence."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import afsmc_gym  # noqa: F401
from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs import TwoLinkTrackingEnv, TwoLinkTrackingVectorEnv
from afsmc_gym.envs.task import TaskSpec
from afsmc_gym.kernels.plant import plant_limits, plant_step
from afsmc_gym.signals import SquareWave


def make_vec(n: int, **kwargs: object) -> gym.vector.VectorEnv:
    return gym.make_vec("TwoLinkTracking-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


@pytest.mark.parametrize(
    "kwargs", [{}, {"init_noise": 0.3, "param_noise": 0.2}, {"control_period": 1e-2, "substeps": 10}]
)
def test_vector_env_equals_n_single_envs(kwargs: dict[str, object]) -> None:
    n = 4
    venv = make_vec(n, horizon=0.3, **kwargs)
    singles = [TwoLinkTrackingEnv(horizon=0.3, **kwargs) for _ in range(n)]  # type: ignore[arg-type]
    obs_v, _ = venv.reset(seed=10)
    obs_s = [env.reset(seed=10 + i)[0] for i, env in enumerate(singles)]
    assert_allclose(obs_v, np.stack(obs_s), rtol=0, atol=0)
    rng = np.random.default_rng(0)
    steps = round(0.3 / singles[0].control_period)
    for t in range(steps + 3):  # past the horizon: autoreset
        u = rng.uniform(-10, 10, size=(n, 2))
        obs_v, r_v, te_v, tr_v, info_v = venv.step(u)
        for i, env in enumerate(singles):
            if t == steps:  # NEXT_STEP autoreset: the step after truncation is a reset
                o, _ = env.reset()
                assert_allclose(obs_v[i], o, rtol=1e-12, atol=1e-13)
                assert r_v[i] == 0.0 and not tr_v[i]
                continue
            o, r, te, tr, info = env.step(u[i])
            # one plant kernel behind both envs: bit for bit
            assert_allclose(obs_v[i], o, rtol=0, atol=0)
            assert r_v[i] == r
            assert (te_v[i], tr_v[i]) == (te, tr)
            for key in ("IAE", "ITAE", "ISV", "e", "u", "disturbance"):
                assert_allclose(info_v[key][i], info[key], rtol=0, atol=0)
    venv.close()


def test_per_env_plants_and_signals() -> None:
    plants = [PlantParams(), PlantParams(me=3.0)]
    dist = SquareWave(amplitude=np.array([[1.0, 1.0], [0.5, 0.5]]))
    venv = TwoLinkTrackingVectorEnv(num_envs=2, params=plants, disturbance=dist, horizon=0.2)
    venv.reset(seed=0)
    singles = [
        TwoLinkTrackingEnv(params=plants[0], horizon=0.2),
        TwoLinkTrackingEnv(params=plants[1], disturbance=SquareWave(amplitude=0.5), horizon=0.2),
    ]
    for env in singles:
        env.reset(seed=0)
    for _ in range(150):
        obs_v, *_ = venv.step(np.ones((2, 2)))
        for i, env in enumerate(singles):
            o, *_ = env.step(np.ones(2))
            assert_allclose(obs_v[i], o, rtol=0, atol=0)


def test_divergence_is_isolated_and_flagged() -> None:
    venv = TwoLinkTrackingVectorEnv(num_envs=3, max_velocity=50.0, disturbance=None)
    ref = TwoLinkTrackingEnv(max_velocity=50.0, disturbance=None)
    venv.reset(seed=0)
    ref.reset(seed=0)
    u = np.zeros((3, 2))
    u[1] = [100.0, -100.0]
    ended = False
    for _ in range(3000):
        obs, reward, term, trunc, info = venv.step(u)
        o_ref, *_ = ref.step(u[0])
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        assert_allclose(obs[0], o_ref, rtol=1e-10, atol=1e-12)
        if term[1]:
            assert info["diverged"][1] and not info["diverged"][0] and not term[0] and not term[2]
            assert reward[1] < -1000
            ended = True
            break
    assert ended
    obs, reward, term, trunc, info = venv.step(np.zeros((3, 2)))  # env 1 autoresets, the others go on
    assert_allclose(obs[1, :4], [1.0, 0.0, 1.0, 0.0])
    assert reward[1] == 0.0


@pytest.mark.parametrize(
    ("actions", "match"),
    [
        (np.zeros((2, 2)), "shape"),
        (np.zeros(6), "shape"),
        (np.array([[0.0, 1.0], [np.nan, 0.0], [0, 0]]), "envs \\[1\\]"),
    ],
)
def test_bad_actions(actions: np.ndarray, match: str) -> None:
    venv = TwoLinkTrackingVectorEnv(num_envs=3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        venv.step(actions)


def test_bad_construction() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        TwoLinkTrackingVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="one entry per env"):
        TwoLinkTrackingVectorEnv(num_envs=3, params=[PlantParams()])
    with pytest.raises(RuntimeError, match="reset"):
        TwoLinkTrackingVectorEnv(num_envs=2).step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="one parameter row per env \\(2\\); got 1 and 3 rows"):
        TwoLinkTrackingVectorEnv(num_envs=2, disturbance=SquareWave(amplitude=np.ones((3, 2))))


def test_reset_state_option_per_env() -> None:
    venv = TwoLinkTrackingVectorEnv(num_envs=2)
    states = np.array([[0.1, 0.0, 0.2, 0.0], [0.3, 0.1, -0.2, 0.0]])
    obs, _ = venv.reset(options={"state": states})
    assert_allclose(obs[:, :4], states)
    assert_allclose(venv.state, states)
    with pytest.raises(ValueError, match="shape"):
        venv.reset(options={"state": np.zeros((3, 4))})


def test_partial_autoreset_with_per_env_signals() -> None:
    """One env of a batch with per-env signal parameters ends (diverges) and restarts alone."""
    dist = SquareWave(amplitude=np.array([[1.0, 1.0], [0.5, 0.5], [2.0, 2.0]]))
    venv = TwoLinkTrackingVectorEnv(num_envs=3, max_velocity=50.0, disturbance=dist)
    single = TwoLinkTrackingEnv(max_velocity=50.0, disturbance=SquareWave(amplitude=2.0))
    venv.reset(seed=0)
    single.reset(seed=0)
    u = np.zeros((3, 2))
    u[1] = [100.0, -100.0]
    for _ in range(3000):
        _, _, term, _, _ = venv.step(u)
        single.step(u[2])
        if term[1]:
            break
    assert term[1] and not term[0] and not term[2]
    obs, reward, term, trunc, info = venv.step(u)  # env 1 restarts, envs 0 and 2 go on
    o2, *_ = single.step(u[2])
    assert_allclose(obs[1, :4], [1.0, 0.0, 1.0, 0.0])
    assert_allclose(obs[1, 8:], [0.0, 0.0, 1.0, 1.0, 0.0, 0.0])  # the reference at t = 0
    assert_allclose(obs[2], o2, rtol=1e-10, atol=1e-12)


def _diverge_env1(venv: TwoLinkTrackingVectorEnv, steps: int = 3000) -> np.ndarray:
    """Drive env 1 of a 3-env batch out of bounds (max_velocity=50); return the torques used."""
    u = np.zeros((3, 2))
    u[1] = [100.0, -100.0]
    for _ in range(steps):
        _, _, term, _, _ = venv.step(u)
        if term[1]:
            assert not term[0] and not term[2]
            return u
    raise AssertionError("env 1 did not diverge")


@pytest.mark.parametrize(("per_env", "substeps"), [(True, 1), (False, 1), (True, 10)])
def test_disabled_autoreset_holds_an_ended_env(per_env: bool, substeps: int) -> None:
    """AutoresetMode.DISABLED: an env that ended stays as it ended (state, time, indices, flags, observation,
    reward 0) while the others go on exactly as in a NEXT_STEP batch; reset_mask restarts it alone."""
    dist = SquareWave(amplitude=np.array([[1.0, 1.0], [0.5, 0.5], [2.0, 2.0]]) if per_env else 1.5)
    kwargs = {
        "num_envs": 3,
        "max_velocity": 50.0,
        "disturbance": dist,
        "control_period": 1e-3 * substeps,
        "substeps": substeps,
    }
    held = TwoLinkTrackingVectorEnv(autoreset_mode=gym.vector.AutoresetMode.DISABLED, **kwargs)
    nxt = TwoLinkTrackingVectorEnv(**kwargs)
    assert held.metadata["autoreset_mode"] is gym.vector.AutoresetMode.DISABLED
    assert nxt.metadata["autoreset_mode"] is gym.vector.AutoresetMode.NEXT_STEP
    held.reset(seed=0)
    nxt.reset(seed=0)
    u = _diverge_env1(held)
    _diverge_env1(nxt)
    state1, time1 = held.state[1], held.time[1]
    obs_end, _, _, _, info_end = held.step(np.zeros((3, 2)))  # first step after the end
    nxt.step(np.zeros((3, 2)))
    for _ in range(200):
        obs, reward, term, trunc, info = held.step(u)
        obs_n, _, term_n, _, info_n = nxt.step(u)
        assert term[1] and not trunc[1] and reward[1] == 0.0 and not info["diverged"][1]
        assert_allclose(held.state[1], state1, rtol=0, atol=0)
        assert held.time[1] == time1
        assert_allclose(obs[1], obs_end[1], rtol=0, atol=0)
        for key in ("IAE", "ITAE", "ISV"):
            assert_allclose(info[key][1], info_end[key][1], rtol=0, atol=0)
        # the envs that go on are those of the NEXT_STEP batch, bit for bit
        assert_allclose(obs[[0, 2]], obs_n[[0, 2]], rtol=0, atol=0)
        assert not term[[0, 2]].any() and not term_n[[0, 2]].any()
    obs, _ = held.reset(seed=5, options={"reset_mask": np.array([False, True, False])})
    assert_allclose(obs[1, :4], [1.0, 0.0, 1.0, 0.0])
    assert_allclose(obs[1, 8:], [0.0, 0.0, 1.0, 1.0, 0.0, 0.0])  # the reference at t = 0
    assert held.time[1] == 0.0 and held.time[0] > 0.0
    assert_allclose(obs[[0, 2]], obs_n[[0, 2]], rtol=0, atol=0)  # untouched
    obs, reward, term, _, _ = held.step(np.zeros((3, 2)))
    obs_n, *_ = nxt.step(np.zeros((3, 2)))
    assert not term.any() and reward[1] != 0.0
    assert_allclose(obs[[0, 2]], obs_n[[0, 2]], rtol=0, atol=0)


def test_reset_mask_options_and_errors() -> None:
    venv = TwoLinkTrackingVectorEnv(num_envs=3, autoreset_mode="disabled")
    mask = np.array([True, False, True])
    with pytest.raises(RuntimeError, match="without a reset_mask"):
        venv.reset(options={"reset_mask": mask})
    venv.reset(seed=0)
    for _ in range(10):
        venv.step(np.ones((3, 2)))
    before = venv.state
    states = np.arange(12, dtype=np.float64).reshape(3, 4) / 10
    obs, _ = venv.reset(options={"reset_mask": mask, "state": states, "params": [PlantParams(me=3.0)] * 3})
    assert_allclose(obs[[0, 2], :4], states[[0, 2]])
    assert_allclose(venv.state[1], before[1])
    assert venv._episode_params[0].me == 3.0 and venv._episode_params[1].me == 2.0
    with pytest.raises(TypeError, match="numpy array"):
        venv.reset(options={"reset_mask": [True, False, True]})
    with pytest.raises(ValueError, match="shape \\(3,\\)"):
        venv.reset(options={"reset_mask": np.array([True, False])})
    with pytest.raises(ValueError, match="dtype int64"):
        venv.reset(options={"reset_mask": np.array([1, 0, 1])})
    with pytest.raises(ValueError, match="at least one env"):
        venv.reset(options={"reset_mask": np.zeros(3, dtype=bool)})
    with pytest.raises(ValueError, match="whole batch"):
        venv.reset(options={"reset_mask": mask, "disturbance": None})
    with pytest.raises(ValueError, match="unknown reset option"):
        venv.reset(options={"reset_mask": mask, "bogus": 1})


@pytest.mark.parametrize("mode", ["same_step", gym.vector.AutoresetMode.SAME_STEP, "sometimes", 3])
def test_bad_autoreset_mode(mode: object) -> None:
    with pytest.raises(ValueError, match="autoreset_mode"):
        TwoLinkTrackingVectorEnv(num_envs=2, autoreset_mode=mode)  # type: ignore[arg-type]


def test_disabled_mode_through_make_vec() -> None:
    venv = make_vec(2, horizon=0.01, autoreset_mode=gym.vector.AutoresetMode.DISABLED)
    venv.reset(seed=0)
    for _ in range(10):
        *_, trunc, _ = venv.step(np.zeros((2, 2)))
    assert trunc.all()
    t_end = venv.unwrapped.time.copy()
    *_, trunc, _ = venv.step(np.zeros((2, 2)))
    assert trunc.all()  # held, not reset
    assert_allclose(venv.unwrapped.time, t_end)


# ---------------------------------------------------------------------- the plant kernel's two paths
def _plant_case(n: int, seed: int, lim_q: float, lim_v: float) -> dict[str, object]:
    """Inputs of ``plant_step`` that its vectorised path takes (substeps 1, lockstep, shared signals and
    coefficients): random states, some inactive envs, some that leave the bounds (through ``|q|`` and ``|dq|``)
    and some with a NaN, random step counts, sums and signal tables (read-only, as the envs pass them)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-3, 3, (n, 4))
    x[rng.random(n) < 0.2, 2] = lim_q * (1 - 1e-7)
    x[rng.random(n) < 0.2, 1] = lim_v * (1 - 1e-7)
    x[rng.random(n) < 0.1, rng.integers(0, 4)] = np.nan
    plant = (
        x,
        rng.uniform(-100, 100, (n, 2)),
        rng.integers(0, 100_000, n),
        rng.uniform(-1, 1, (n, 2)),
        *(rng.uniform(0, 10, (n, 2)) for _ in range(3)),
        rng.uniform(-1, 1, (n, 2)),
        rng.uniform(-1, 1, (n, 14)),
    )
    m = 5
    dist = rng.uniform(-2, 2, (m, 6, 1))
    ref = rng.uniform(-2, 2, (m + 1, 6, 1))
    lim = plant_limits(TaskSpec.build(max_angle=lim_q, max_velocity=lim_v, reward_weights=(1.0, 0.01)))
    return {
        "plant": plant,
        "a": PlantParams(me=rng.uniform(1, 3)).coefficients()[None, :],
        "dist": dist,
        "ref": ref,
        "ofs": np.array([rng.integers(0, m)]),
        "lim": lim,
        "active": rng.random(n) < 0.8,
    }


def _run_plant(case: dict[str, object], n: int, **changes: object) -> tuple[list[np.ndarray], int]:
    args = {**case, **changes}
    plant = tuple(np.array(v) for v in args["plant"])  # type: ignore[attr-defined]
    dist, ref = np.array(args["dist"]), np.array(args["ref"])
    dist.flags.writeable = ref.flags.writeable = False
    diverged, reward = np.ones(n, dtype=bool), np.full(n, 7.0)
    n_div = plant_step(plant, args["a"], dist, ref, args["ofs"], args["lim"], args["active"], diverged, reward)
    return [*plant, diverged, reward], n_div


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(1, 11),
    seed=st.integers(0, 2**31 - 1),
    lim_q=st.sampled_from([3.5, 100.0]),
    lim_v=st.sampled_from([5.0, 1000.0]),
)
def test_plant_step_fast_path_equals_the_per_env_path(n: int, seed: int, lim_q: float, lim_v: float) -> None:
    """plant_step's vectorised lockstep loop (N >= 4) against its env-by-env path (plant_env, which the closed
    loop runs), bit for bit in every output: the same inputs, with the coefficients, the offsets or the signal
    tables given per env (equal columns), which sends plant_step down the per-env path."""
    case = _plant_case(n, seed, lim_q, lim_v)
    fast, n_fast = _run_plant(case, n)
    assert n_fast == int(fast[-2].sum())
    dist, ref = case["dist"], case["ref"]
    for changes in (
        {"a": np.repeat(case["a"], n, axis=0)},  # type: ignore[call-overload]
        {"ofs": np.repeat(case["ofs"], n)},  # type: ignore[call-overload]
        {"dist": np.repeat(dist, n, axis=2), "ref": np.repeat(ref, n, axis=2)},  # type: ignore[call-overload]
    ):
        slow, n_slow = _run_plant(case, n, **changes)
        assert n_slow == n_fast
        for got, want in zip(fast, slow, strict=True):
            assert got.tobytes() == want.tobytes()


def test_plant_step_takes_arrays_of_any_layout() -> None:
    """Non-contiguous plant arrays (which the vectorised path's flat indexing cannot take) go down the per-env
    path, with the same numbers."""
    n = 6
    case = _plant_case(n, 3, 100.0, 1000.0)
    fast, _ = _run_plant(case, n)
    wide = np.zeros((n, 8))
    wide[:, ::2] = case["plant"][0]  # type: ignore[index]
    plant = list(case["plant"])  # type: ignore[call-overload]
    plant[0] = wide[:, ::2]
    strided, _ = _run_plant({**case, "plant": tuple(plant)}, n)
    for got, want in zip(fast, strided, strict=True):
        assert got.tobytes() == want.tobytes()
