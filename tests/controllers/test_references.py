"""Tests of the model-based references (afsmc_gym/controllers/references.py, afsmc_gym/controllers/nmpc.py and the
kernels of afsmc_gym/kernels/references.py): each law against a dense numpy form written here, the analytic error
dynamics of computed torque, the oracle's information and fairness, NMPC's solve and bounds, and the names
resolving everywhere a controller name is accepted."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

import afsmc_gym  # noqa: F401  (registers TwoLinkTracking-v0)
from afsmc_gym.config import (
    NOMINAL_MODEL,
    REFERENCE_CONFIG_CLASSES,
    REFERENCE_PRESETS,
    CTCConfig,
    PDConfig,
    default_config,
    load_configs,
    references_yaml,
)
from afsmc_gym.controllers import CTCController, PDController, make_controller
from afsmc_gym.dynamics import PlantParams, accelerations, coriolis_matrix, mass_matrix
from afsmc_gym.vocabulary import KNOWN_CONTROLLER_NAMES, ORACLE_NAMES, REFERENCE_NAMES, canonical_name

REPO = Path(__file__).resolve().parents[2]
FAIR_REFERENCES = [n for n in REFERENCE_NAMES if n not in ORACLE_NAMES]
KERNEL_REFERENCES = ["PD", "CTC", "CTC-plain"]


# ---------------------------------------------------------------------------- the dense numpy forms of the laws
def dense_mc(x: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M(q2) and C(q, dq) dq from afsmc_gym.dynamics' matrices (an independent path from the kernels')."""
    m = mass_matrix(x[2], a)
    c = coriolis_matrix(x, a)
    return m, c @ x[[1, 3]]


def dense_pd(obs: np.ndarray, cfg: PDConfig) -> np.ndarray:
    """u = wn^2 M_n(q_lin) e + 2 zeta wn M_n(q_lin) de."""
    m0 = mass_matrix(cfg.q2_lin, np.array(cfg.model))
    return cfg.wn**2 * m0 @ obs[4:6] + 2.0 * cfg.zeta * cfg.wn * m0 @ obs[6:8]


class DenseCTC:
    """Computed torque with integral action (anti-windup) and the disturbance observer, one env, in numpy."""

    def __init__(self, cfg: CTCConfig, dt: float) -> None:
        self.cfg, self.dt = cfg, dt
        wn = cfg.wn
        self.kd, self.kp, self.ki = (3 * wn, 3 * wn**2, wn**3) if cfg.integral else (2 * wn, wn**2, 0.0)
        self.alpha = 1.0 - math.exp(-cfg.observer_bandwidth * dt) if cfg.observer_bandwidth > 0 else 0.0
        self.a = np.array(cfg.model)
        self.z = np.zeros(2)
        self.d = np.zeros(2)
        self.prev: tuple[np.ndarray, np.ndarray] | None = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = obs[0:4]
        if self.alpha > 0 and self.prev is not None:
            xp, up = self.prev
            mp, cp = dense_mc(xp, self.a)
            raw = (x[[1, 3]] - xp[[1, 3]]) / self.dt - np.linalg.solve(mp, up - cp)
            self.d = self.d + self.alpha * (raw - self.d)
        m, c = dense_mc(x, self.a)
        v = obs[12:14] + self.kd * obs[6:8] + self.kp * obs[4:6] + self.ki * self.z - self.d
        u = m @ v + c
        lim = self.cfg.torque_limit
        self.prev = (x.copy(), np.clip(u, -lim, lim))
        if np.all(np.abs(u) <= lim):
            self.z = self.z + self.dt * obs[4:6]
        return u


def random_obs(rng: np.random.Generator, n: int) -> np.ndarray:
    obs = rng.normal(size=(n, 14))
    obs[:, 0:4] *= 1.5
    return obs


# ---------------------------------------------------------------------------- laws against the dense forms
@pytest.mark.parametrize("overrides", [{}, {"wn": 4.0, "zeta": 0.7, "q2_lin": 0.8}])
def test_pd_law_matches_the_dense_form(overrides: dict[str, Any]) -> None:
    rng = np.random.default_rng(0)
    ctrl = make_controller("PD", **overrides)
    obs = random_obs(rng, 5)
    u = ctrl.act(obs)
    want = np.array([dense_pd(o, ctrl.config) for o in obs])
    assert_allclose(u, want, rtol=1e-13, atol=1e-12)  # the same sums in another order: rounding only


@pytest.mark.parametrize(
    "name, overrides",
    [
        ("CTC", {}),
        ("CTC-plain", {}),
        ("CTC", {"integral": True}),
        ("CTC", {"integral": True, "observer_bandwidth": 50.0, "torque_limit": 30.0, "wn": 7.0}),
    ],
)
def test_ctc_law_matches_the_dense_form_over_steps(name: str, overrides: dict[str, Any]) -> None:
    """A batch of 3 envs over 40 steps of random observations (torques beyond the limit included, so the
    anti-windup and the clipped torque of the observer are exercised), env by env against the dense form."""
    rng = np.random.default_rng(1)
    dt = 2e-3
    ctrl = make_controller(name, dt=dt, **overrides)
    dense = [DenseCTC(ctrl.config, dt) for _ in range(3)]
    saturated = 0
    for _ in range(40):
        obs = random_obs(rng, 3) * rng.choice([0.1, 3.0])
        u = ctrl.act(obs)
        want = np.array([d(o) for d, o in zip(dense, obs, strict=True)])
        saturated += int((np.abs(want) > ctrl.config.torque_limit).any())
        assert_allclose(u, want, rtol=1e-10, atol=1e-10)
    assert_allclose(ctrl.integral, np.array([d.z for d in dense]), rtol=1e-10, atol=1e-12)
    assert_allclose(ctrl.d_hat, np.array([d.d for d in dense]), rtol=1e-10, atol=1e-10)
    assert saturated > 0  # the saturated branch ran


def test_ctc_episode_start_resets_one_env() -> None:
    rng = np.random.default_rng(2)
    ctrl = make_controller("CTC", integral=True)
    for _ in range(5):
        ctrl.predict(random_obs(rng, 2) * 0.1)
    assert np.all(ctrl.integral != 0.0) and np.all(ctrl.d_hat != 0.0)
    ctrl.predict(random_obs(rng, 2) * 0.1, episode_start=np.array([True, False]))
    fresh = DenseCTC(ctrl.config, ctrl.dt)
    obs = random_obs(rng, 2) * 0.1
    ctrl.reset_envs(np.array([True, False]))
    u = ctrl.act(obs)
    assert_allclose(u[0], fresh(obs[0]), rtol=1e-12, atol=1e-12)


def test_gain_rules() -> None:
    """PD: K_P = wn^2 M_n(q_lin), K_D = 2 zeta wn M_n(q_lin); CTC: the coefficients of (s + wn)^2 or (s + wn)^3."""
    a = np.array(NOMINAL_MODEL)
    pd = make_controller("PD", wn=6.0, zeta=0.5, q2_lin=0.3).gains()
    assert_allclose(pd["K_P"], 36.0 * mass_matrix(0.3, a), rtol=1e-12)
    assert_allclose(pd["K_D"], 6.0 * mass_matrix(0.3, a), rtol=1e-12)
    for integral, poly in ((False, np.poly([-5.0] * 2)), (True, np.poly([-5.0] * 3))):
        g = make_controller("CTC", wn=5.0, integral=integral).gains()
        coeffs = [1.0, g["K_D"][0, 0], g["K_P"][0, 0]] + ([g["K_I"][0]] if integral else [])
        assert_allclose(coeffs, poly, rtol=1e-12)
        assert_allclose(np.diag(g["K_P"]), [g["K_P"][0, 0]] * 2) and g["K_P"][0, 1] == 0.0


def test_pd_poles_of_the_linearised_nominal_model() -> None:
    """python-control: the nominal model linearised at rest at q2 = q2_lin (qdd = M_n^{-1} u) under the PD has
    its four poles at the roots of s^2 + 2 zeta wn s + wn^2 (a double pole at -wn when critically damped)."""
    control = pytest.importorskip("control", reason="python-control checks the poles of the linearised loop")
    for wn, zeta in ((10.0, 1.0), (4.0, 0.6)):
        cfg = PDConfig(wn=wn, zeta=zeta, q2_lin=0.4)
        gains = PDController(cfg).gains()
        minv = np.linalg.inv(mass_matrix(0.4, np.array(cfg.model)))
        # states [q1, q2, dq1, dq2]; regulation to 0: e = -q, de = -dq, u = -K_P q - K_D dq
        a = np.block([[np.zeros((2, 2)), np.eye(2)], [np.zeros((2, 4))]])
        b = np.vstack([np.zeros((2, 2)), minv])
        k = np.hstack([gains["K_P"], gains["K_D"]])

        def order(z: np.ndarray) -> np.ndarray:
            return np.array(sorted(z, key=lambda v: (round(v.imag, 3), round(v.real, 3))))

        poles = order(control.poles(control.ss(a - b @ k, b, np.eye(4), 0)))
        want = order(np.repeat(np.roots([1.0, 2 * zeta * wn, wn**2]), 2))
        assert_allclose(poles, want, atol=1e-4 * wn)  # a double root: eigenvalues to sqrt(eps) * wn


# ---------------------------------------------------------------------------- CTC's analytic error dynamics
def closed_loop_continuous(ctrl: CTCController, x0: np.ndarray, t_end: float, h: float) -> tuple[np.ndarray, ...]:
    """The closed loop with the exact (nominal) plant, no disturbance and the law evaluated at every RK4 stage
    (no hold), tracking sin t on both joints; the integral of the error is a state of the ODE. Returns the times,
    the errors e(t) and their rates."""
    a = np.array(NOMINAL_MODEL)
    _, _, z_state, _, _, _, _ = ctrl.kernel_state()

    def f(t: float, y: np.ndarray) -> np.ndarray:
        x, z = y[:4], y[4:]
        yd, dyd, ddyd = np.sin(t), np.cos(t), -np.sin(t)
        obs = np.array([*x, yd - x[0], yd - x[2], dyd - x[1], dyd - x[3], yd, yd, dyd, dyd, ddyd, ddyd])
        z_state[0] = z  # the law's integral is the ODE's
        u = ctrl.act(obs)
        qdd = accelerations(x, u, np.zeros(2), a)
        return np.array([x[1], qdd[0], x[3], qdd[1], obs[4], obs[5]])

    n = round(t_end / h)
    y = np.concatenate([x0, np.zeros(2)])
    ts, es, des = [0.0], [np.array([-x0[0], -x0[2]])], [np.array([1.0 - x0[1], 1.0 - x0[3]])]
    for k in range(n):
        t = k * h
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t1 = (k + 1) * h
        ts.append(t1)
        es.append(np.array([np.sin(t1) - y[0], np.sin(t1) - y[2]]))
        des.append(np.array([np.cos(t1) - y[1], np.cos(t1) - y[3]]))
    return np.array(ts), np.array(es), np.array(des)


@pytest.mark.parametrize("integral", [False, True])
def test_ctc_with_the_exact_model_follows_its_analytic_error_dynamics(integral: bool) -> None:
    """Feedback linearisation: with the exact model and no disturbance the error obeys the linear dynamics of the
    gains. Both poles (three with the integral) at -wn: e(t) = (e0 + (de0 + wn e0) t) exp(-wn t), or with the
    integral eps = int e = (e0 t + (de0 + 2 wn e0) t^2 / 2) exp(-wn t) and e = d eps / dt. RK4 at 1 ms has an error
    of order (wn h)^4 ~ 1e-8 here: the tolerance 1e-6 is the target's."""
    wn = 6.0
    ctrl = make_controller("CTC-plain", wn=wn, integral=integral, torque_limit=1.0e6, num_envs=1)
    x0 = np.array([0.7, 0.3, -0.4, -0.2])  # e0 = (-0.7, 0.4), de0 = (0.7, 1.2)
    t, e, _ = closed_loop_continuous(ctrl, x0, 2.0, 1e-3)
    e0, de0 = e[0], np.array([1.0 - x0[1], 1.0 - x0[3]])
    tt = t[:, None]
    if integral:
        c2 = (de0 + 2 * wn * e0) / 2
        want = (e0 + (2 * c2 - wn * e0) * tt - wn * c2 * tt**2) * np.exp(-wn * tt)
    else:
        want = (e0 + (de0 + wn * e0) * tt) * np.exp(-wn * tt)
    assert_allclose(e, want, atol=1e-6, rtol=0)
    assert np.abs(e[-1]).max() < 0.05 * np.abs(e0).max()  # and it did converge


def test_ctc_with_the_wrong_model_does_not() -> None:
    """The same loop with a nominal model 20 % off in a1: the error leaves the analytic curve by far more."""
    wn = 6.0
    model = (NOMINAL_MODEL[0] * 1.2, *NOMINAL_MODEL[1:])
    ctrl = make_controller("CTC-plain", wn=wn, torque_limit=1.0e6, model=model, num_envs=1)
    x0 = np.array([0.7, 0.3, -0.4, -0.2])
    t, e, _ = closed_loop_continuous(ctrl, x0, 2.0, 1e-3)
    want = (e[0] + (np.array([0.7, 1.2]) + wn * e[0]) * t[:, None]) * np.exp(-wn * t[:, None])
    assert np.abs(e - want).max() > 1e-3


# ---------------------------------------------------------------------------- the oracle
def test_oracle_needs_the_env_and_reads_it() -> None:
    with pytest.raises(ValueError, match="CTC-oracle needs the env"):
        make_controller("CTC-oracle")
    env = gym.make("TwoLinkTracking-v0", horizon=1.0)
    params = PlantParams(me=2.6, Ie=0.3)
    oracle = make_controller("CTC-oracle", env=env, wn=8.0)
    assert oracle.fair is False
    obs, _ = env.reset(options={"params": params})
    a = params.coefficients()
    for _ in range(700):  # across the disturbance's edge at 0.5 s
        d = oracle.preview()
        u, _ = oracle.predict(obs)
        m, c = dense_mc(obs[0:4], a)
        assert_allclose(u, m @ (obs[12:14] + 16.0 * obs[6:8] + 64.0 * obs[4:6] - d) + c, rtol=1e-12, atol=1e-12)
        obs, _, _, _, info = env.step(u)
        assert_allclose(info["disturbance"], d, rtol=0, atol=0)  # the preview is what the plant got


def test_oracle_cancels_the_disturbance() -> None:
    """On the paper's scenario (true plant, square wave, torque within its bound after the first steps), the oracle's
    error decays as the analytic curve up to the hold of the 1 ms period, far below the error of CTC-plain."""
    env = gym.make("TwoLinkTracking-v0", horizon=3.0, max_torque=1.0e6)
    oracle = make_controller("CTC-oracle", env=env)
    plain = make_controller("CTC-plain", torque_limit=1.0e6)
    errs = {}
    for name, pol in (("oracle", oracle), ("plain", plain)):
        obs, _ = env.reset()
        e = [obs[4:6]]
        for _ in range(3000):
            obs, *_ = env.step(pol.predict(obs)[0])
            e.append(obs[4:6])
        errs[name] = np.array(e)
    t = np.arange(3001)[:, None] * 1e-3
    analytic = (np.array([-1.0, -1.0]) + (np.array([1.0, 1.0]) + 10.0 * np.array([-1.0, -1.0])) * t) * np.exp(-10 * t)
    assert np.abs(errs["oracle"] - analytic).max() < 2.5e-3  # the hold's O(dt) deviation (measured 1.9e-3)
    assert np.abs(errs["plain"][1000:]).max() > 10 * np.abs(errs["oracle"][1000:]).max()


def test_no_ranked_entry_uses_the_oracle() -> None:
    """Every leaderboard controller entry that is ranked (no ``reference: true``) builds a fair policy, which
    refuses the env (the only way to the scenario's information); every oracle name is an entry marked reference."""
    entries = {
        p.parent.name: yaml.safe_load(p.read_text()) for p in (REPO / "leaderboard" / "entries").glob("*/entry.yaml")
    }
    env = gym.make("TwoLinkTracking-v0", horizon=1.0)
    ranked = {n: e for n, e in entries.items() if e.get("kind") == "controller" and not e.get("reference", False)}
    assert {"PD", "CTC", "NMPC"} <= set(ranked)
    for entry in ranked.values():
        preset = canonical_name(entry["preset"])
        assert preset not in ORACLE_NAMES
        fast: dict[str, Any] = {}
        if preset.startswith("NMPC"):
            pytest.importorskip("casadi", reason="NMPC needs the optional extra [mpc] (CasADi)")
            fast = {"codegen": False, "horizon": 3}  # the same class, without the compile of the default's C code
        assert make_controller(preset, **fast).fair is True
        with pytest.raises(ValueError, match="takes no env"):
            make_controller(preset, env=env, **fast)
    for name in ORACLE_NAMES:
        assert entries[name]["reference"] is True and canonical_name(entries[name]["preset"]) == name
        assert make_controller(name, env=env).fair is False
    for name in FAIR_REFERENCES:
        if name.startswith("NMPC"):
            continue
        assert make_controller(name).fair is True


# ---------------------------------------------------------------------------- names resolve everywhere
@pytest.mark.parametrize("name", REFERENCE_NAMES)
def test_names_resolve(name: str) -> None:
    from afsmc_gym.robustness.config import RobustnessConfig
    from afsmc_gym.sim.policies import ControllerSpec, resolve_specs

    assert canonical_name(name.lower()) == name and name in KNOWN_CONTROLLER_NAMES
    assert ControllerSpec(name.upper()).name == name
    assert [s.name for s in resolve_specs([name])] == [name]  # type: ignore[union-attr]
    assert RobustnessConfig(policies=(name,)).policies == (name,)
    base = REFERENCE_PRESETS[name].controller if name in REFERENCE_PRESETS else name
    assert isinstance(default_config(name), REFERENCE_CONFIG_CLASSES[base])


def test_the_yaml_file_equals_the_dataclasses() -> None:
    path = REPO / "afsmc_gym" / "data" / "configs" / "references.yaml"
    assert path.read_text(encoding="utf-8") == references_yaml()
    loaded = load_configs(path)
    assert set(loaded) == set(REFERENCE_NAMES)
    for name, cfg in loaded.items():
        assert cfg == default_config(name)


def test_knobs_by_name() -> None:
    """The front sweeps make_controller(name, **{knob: value}): wn for PD and CTC, r for NMPC."""
    assert make_controller("PD", wn=3.0).config.wn == 3.0
    assert make_controller("CTC-plain", wn=25.0).config.wn == 25.0
    assert default_config("NMPC").replace(r=0.5).r == 0.5


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"wn": -1.0}, r"CTCConfig.wn"),
        ({"observer_bandwidth": float("nan")}, r"CTCConfig.observer_bandwidth"),
        ({"integral": 1}, r"CTCConfig.integral must be true or false"),
        ({"model": (1.0, 2.0)}, r"CTCConfig.model must have length 4"),
        ({"gain": 2.0}, r"unknown CTCConfig key\(s\) \['gain'\]"),
    ],
)
def test_bad_config_values(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        make_controller("CTC", **kwargs)


def test_bad_observations() -> None:
    ctrl = make_controller("CTC")
    with pytest.raises(ValueError, match=r"shape \(14,\) or \(N, 14\)"):
        ctrl.act(np.zeros(13))
    with pytest.raises(ValueError, match="must be finite"):
        ctrl.act(np.full(14, np.nan))


@pytest.mark.parametrize("name", KERNEL_REFERENCES)
def test_compiled_loop_equals_the_python_loop(name: str) -> None:
    """simulate() runs PD and CTC in the compiled closed loop: the same numbers as the Python loop, bit for bit."""
    from afsmc_gym.sim.rollout import simulate

    env = gym.make("TwoLinkTracking-v0", horizon=2.0)
    compiled = simulate(make_controller(name), env, (1.0, 2.0), record=True)
    ctrl = make_controller(name)
    obs, _ = env.reset()
    us = []
    for _ in range(2000):
        u, _ = ctrl.predict(obs)
        obs, _, _, _, info = env.step(u)
        us.append(info["u"])
    assert_allclose(compiled.u, np.array(us), rtol=0, atol=0)
    assert compiled.indices["2"]["rod1"]["IAE"] == float(info["IAE"][0])


def test_sb3_evaluate_policy_runs_a_reference() -> None:
    sb3 = pytest.importorskip("stable_baselines3", reason="SB3's evaluate_policy is the protocol's reference user")
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("TwoLinkTracking-v0", n_envs=2, env_kwargs={"horizon": 0.5})
    mean, _ = sb3.common.evaluation.evaluate_policy(make_controller("CTC"), venv, n_eval_episodes=2)
    assert np.isfinite(mean)


# ---------------------------------------------------------------------------- NMPC (the optional extra [mpc])
def test_nmpc_without_casadi_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi now raises ImportError
    with pytest.raises(ImportError, match=r"pip install -e '\.\[mpc\]'"):
        make_controller("NMPC")
    assert make_controller("CTC").fair  # the rest of the package works without it


def test_box_qp_meets_the_kkt_conditions() -> None:
    from afsmc_gym.controllers.nmpc import box_qp

    rng = np.random.default_rng(3)
    active = 0
    for _ in range(30):
        n = int(rng.integers(2, 30))
        j = rng.normal(size=(n + 5, n))
        h = j.T @ j + 1e-3 * np.eye(n)
        g = rng.normal(size=n) * 10
        lo, hi = -rng.uniform(0.1, 2, n), rng.uniform(0.1, 2, n)
        x, ok = box_qp(h, g, lo, hi)
        assert ok
        grad = h @ x + g
        at_lo, at_hi = np.isclose(x, lo, atol=1e-12), np.isclose(x, hi, atol=1e-12)
        free = ~(at_lo | at_hi)
        active += int((~free).sum())
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
        assert_allclose(grad[free], 0.0, atol=1e-8 * (1 + np.abs(g).max()))
        assert np.all(grad[at_lo] >= -1e-8) and np.all(grad[at_hi] <= 1e-8)
    assert active > 0  # bounds were active in some problems


def dense_nmpc_cost(u_seq: np.ndarray, x0: np.ndarray, ref: np.ndarray, d: np.ndarray, cfg: Any) -> float:
    """The NMPC's cost in numpy: the nominal model by afsmc_gym.dynamics.rk4_step, the reference extrapolated to
    second order, the stage and terminal weights of the config."""
    from afsmc_gym.dynamics import rk4_step

    a, period, n = np.array(cfg.model), cfg.period, cfg.horizon
    x, cost = x0.copy(), 0.0
    for k in range(n):
        u = u_seq[2 * k : 2 * k + 2]
        for _ in range(cfg.model_substeps):
            x = rk4_step(x, u, (d, d, d), period / cfg.model_substeps, a)
        tau = (k + 1) * period
        e = ref[0:2] + ref[2:4] * tau + 0.5 * ref[4:6] * tau**2 - x[[0, 2]]
        de = ref[2:4] + ref[4:6] * tau - x[[1, 3]]
        w = cfg.terminal if k == n - 1 else 1.0
        cost += w * (np.dot(cfg.q, e**2) + np.dot(cfg.qd, de**2)) + cfg.r * np.dot(u, u)
    return period * cost


def test_nmpc_cost_matches_the_dense_form() -> None:
    pytest.importorskip("casadi", reason="NMPC needs the optional extra [mpc] (CasADi)")
    import casadi as ca

    ctrl = make_controller("NMPC", horizon=6, model_substeps=2, codegen=False)
    nlp = ctrl._problem(ca)
    cost = ca.Function("f", [nlp["x"], nlp["p"]], [nlp["f"]])
    rng = np.random.default_rng(4)
    for _ in range(5):
        u = rng.normal(scale=20, size=12)
        x0, ref, d = rng.normal(size=4), rng.normal(size=6), rng.normal(size=2)
        got = float(cost(u, np.concatenate([x0, ref, d])))
        assert_allclose(got, dense_nmpc_cost(u, x0, ref, d, ctrl.config), rtol=1e-10)


@pytest.mark.parametrize("solver", ["gn-active", "gn-qrqp", "ipopt"])
def test_nmpc_solves_a_short_horizon_within_its_bounds(solver: str) -> None:
    """From the paper's initial state (errors of 1 rad) with a bound of 20 N*m the optimal torques saturate: every
    solver set-up, iterated to convergence, gives the same torques (to 1e-4 N*m), within the bounds."""
    pytest.importorskip("casadi", reason="NMPC needs the optional extra [mpc] (CasADi)")
    env = gym.make("TwoLinkTracking-v0", horizon=1.0)
    obs, _ = env.reset()
    sols = {}
    for name in ("gn-active", solver):
        ctrl = make_controller("NMPC", horizon=8, u_max=20.0, solver=name, max_iter=50, codegen=False)
        u = ctrl.act(obs)
        sols[name] = ctrl._warm[0].copy()
        assert np.all(np.abs(sols[name]) <= 20.0 + 1e-9)
        assert_allclose(u, sols[name][:2])
        assert ctrl.solve_log.success == [True]
    assert np.isclose(np.abs(sols["gn-active"]), 20.0).sum() >= 2  # the bounds bind
    assert_allclose(sols[solver], sols["gn-active"], atol=1e-4)


def test_nmpc_acts_every_period_and_holds() -> None:
    pytest.importorskip("casadi", reason="NMPC needs the optional extra [mpc] (CasADi)")
    env = gym.make("TwoLinkTracking-v0", horizon=1.0)
    ctrl = make_controller("NMPC", horizon=5, codegen=False)
    assert ctrl.hold == 10
    obs, _ = env.reset()
    us = []
    for _ in range(25):
        u, _ = ctrl.predict(obs)
        us.append(u)
        obs, *_ = env.step(u)
    us = np.array(us)
    assert len(ctrl.solve_log) == 3  # at steps 0, 10, 20
    assert np.all(us[1:10] == us[0]) and np.all(us[11:20] == us[10]) and not np.all(us[10] == us[0])
    with pytest.raises(ValueError, match="whole number of the env's control period"):
        make_controller("NMPC", dt=3e-3, codegen=False)


def test_nmpc_observer_estimates_a_constant_disturbance() -> None:
    """On the nominal plant with a constant disturbance D = (0.7, -0.4), started on the reference, the estimate
    converges to D, up to the bias of its first-order form (the period's mean acceleration against the model's at
    the period's start: about dt/2 times the jerk, measured 8e-3 here); the plain form keeps none."""
    pytest.importorskip("casadi", reason="NMPC needs the optional extra [mpc] (CasADi)")
    dist = {"kind": "step", "amplitude": [0.7, -0.4], "time": 0.0}
    env = gym.make("TwoLinkTracking-v0", horizon=1.0, disturbance=dist)
    for name, want in (("NMPC", [0.7, -0.4]), ("NMPC-plain", [0.0, 0.0])):
        ctrl = make_controller(name, horizon=5, codegen=False)
        obs, _ = env.reset(options={"state": [0.0, 1.0, 0.0, 1.0]})
        for _ in range(300):
            obs, *_ = env.step(ctrl.predict(obs)[0])
        assert_allclose(ctrl.d_hat[0], want, atol=1e-2)


def test_robustness_runs_the_kernel_references() -> None:
    """The robustness runner takes PD and CTC by name in its compiled closed loop: on the nominal scenario they give
    the harness's numbers."""
    from afsmc_gym.robustness.config import RobustnessConfig
    from afsmc_gym.robustness.runner import run_controllers
    from afsmc_gym.robustness.scenarios import nominal_scenario
    from afsmc_gym.sim.rollout import simulate

    cfg = RobustnessConfig(horizon=1.0, policies=("PD", "CTC"), monte_carlo=None, sweeps={})
    for name in ("PD", "CTC"):
        # one controller per call: with several, every controller after the first gets other numbers, the paper's
        # controllers too (CSW after VUFSW-fit: IAE 0.560 against 0.497 alone), a matter of the runner
        runs = run_controllers([name], [nominal_scenario(cfg)], cfg)
        ref = simulate(make_controller(name), gym.make("TwoLinkTracking-v0", horizon=1.0), (1.0,), record=False)
        for j, joint in enumerate(("rod1", "rod2")):
            assert_allclose(runs[name].indices["IAE"][0, j], ref.indices["1"][joint]["IAE"], rtol=1e-12)
            assert_allclose(runs[name].indices["ISV"][0, j], ref.indices["1"][joint]["ISV"], rtol=1e-12)


def test_cli_evaluates_references_by_name(tmp_path: Path) -> None:
    """``afsmc-gym evaluate --no-discover --policy PD --policy CTC --policy CTC-oracle`` scores them (the oracle built
    by the harness from its env) with the harness's indices."""
    import json

    from afsmc_gym.cli.main import main
    from afsmc_gym.sim.rollout import simulate

    argv = ["evaluate", "--out", str(tmp_path), "--horizons", "0.5", "--no-discover", "--no-figures", "--no-progress"]
    assert main([*argv, "--policy", "PD", "--policy", "ctc", "--policy", "CTC-oracle", "--jobs", "1"]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert set(results["0.5"]) == {"PD", "CTC", "CTC-oracle"}
    ref = simulate(make_controller("CTC"), gym.make("TwoLinkTracking-v0", horizon=0.5), (0.5,), record=False)
    assert results["0.5"]["CTC"]["rod1"]["IAE"] == ref.indices["0.5"]["rod1"]["IAE"]


def test_leaderboard_entries_of_the_references() -> None:
    from afsmc_gym.robustness.leaderboard.entries import load_entries

    entries = {e.name: e for e in load_entries(REPO / "leaderboard" / "entries")}
    for name in ("PD", "CTC", "NMPC", "CTC-oracle"):
        assert entries[name].kind == "controller" and entries[name].preset == name
        assert entries[name].reference is (name in ORACLE_NAMES)
        assert (REPO / "leaderboard" / "entries" / name / "README.md").is_file()


@pytest.mark.parametrize("failure", ["non-finite", "singular"])
def test_nmpc_hands_on_a_failed_solve_as_a_non_finite_torque(monkeypatch: pytest.MonkeyPatch, failure: str) -> None:
    """A solve that returns a non-finite solution (an overflow on a perturbed plant) is the run's failure, not an
    exception that ends a whole leaderboard: the torque handed on is non-finite, which the runners record as a
    divergence of that run."""
    pytest.importorskip("casadi", reason="NMPC needs the optional extra [mpc] (CasADi)")
    env = gym.make("TwoLinkTracking-v0", horizon=1.0)
    ctrl = make_controller("NMPC", horizon=5, codegen=False)
    obs, _ = env.reset()
    u, _ = ctrl.predict(obs)
    assert np.isfinite(u).all()
    solver = ctrl._solver

    def failing(**args: Any) -> dict[str, Any]:
        if failure == "singular":
            raise np.linalg.LinAlgError("Singular matrix")
        sol = solver(**args)
        return {**sol, "x": np.full(np.asarray(sol["x"]).shape, np.nan)}

    failing.stats = solver.stats  # type: ignore[attr-defined]
    monkeypatch.setattr(ctrl, "_solver", failing)
    for _ in range(10):  # the next solve is at step 10
        obs, *_ = env.step(u)
        u, _ = ctrl.predict(obs)
    assert not np.isfinite(u).any()


def test_warmup_mpc_builds_both_nmpc_solvers(monkeypatch: pytest.MonkeyPatch) -> None:
    """``afsmc-gym warmup --mpc`` builds NMPC and NMPC-plain (their generated C) after the numba kernels; plain
    ``warmup`` builds no NMPC. The kernels' warmup and the builds are replaced by recorders here."""
    import afsmc_gym.controllers as controllers
    import afsmc_gym.kernels.warmup as kernel_warmup
    from afsmc_gym.cli.main import main

    built: list[str] = []
    monkeypatch.setattr(kernel_warmup, "warmup", lambda verbose=True: {})
    monkeypatch.setattr(controllers, "make_controller", lambda name, **kw: built.append(name))
    assert main(["warmup", "--quiet"]) == 0
    assert built == []
    assert main(["warmup", "--mpc", "--quiet"]) == 0
    assert built == ["NMPC", "NMPC-plain"]
