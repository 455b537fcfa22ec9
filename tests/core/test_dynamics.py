"""Plant of eqs. (5.1)-(5.3): formulas checked against an independent computation."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from afsmc_gym.dynamics import (
    PlantParams,
    accelerations,
    coriolis_matrix,
    mass_matrix,
    rk4_step,
    sincos,
    state_derivative,
)
from afsmc_gym.kernels.plant import rk4


def test_coefficients_follow_eq_5_3() -> None:
    p = PlantParams()
    d = math.radians(30.0)
    expected = [
        0.12 + 1 * 0.5**2 + 0.25 + 2 * 0.6**2 + 2 * 1**2,  # a1
        0.25 + 2 * 0.6**2,  # a2
        2 * 1 * 0.6 * math.cos(d),  # a3
        2 * 1 * 0.6 * math.sin(d),  # a4
    ]
    assert_allclose(p.coefficients(), expected, rtol=1e-15)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mass_matrix_symmetric_positive_definite(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q2 = rng.uniform(-20, 20, size=1000)
    m = mass_matrix(q2, PlantParams().coefficients())
    assert m.shape == (1000, 2, 2)
    assert_allclose(m, np.swapaxes(m, -1, -2), rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(m) > 0)


def test_accelerations_equal_direct_solve() -> None:
    """qdd solves M qdd = u - C dq (then + d), computed here with numpy.linalg.solve per sample."""
    rng = np.random.default_rng(42)
    a = PlantParams().coefficients()
    x = rng.uniform(-3, 3, size=(200, 4))
    u = rng.uniform(-20, 20, size=(200, 2))
    d = rng.uniform(-1, 1, size=(200, 2))
    got = accelerations(x, u, d, a)
    for i in range(200):
        q2, dq1, dq2 = x[i, 2], x[i, 1], x[i, 3]
        a1, a2, a3, a4 = a
        m = np.array(
            [
                [a1 + 2 * a3 * np.cos(q2) + 2 * a4 * np.sin(q2), a2 + a3 * np.cos(q2) + a4 * np.sin(q2)],
                [a2 + a3 * np.cos(q2) + a4 * np.sin(q2), a2],
            ]
        )
        h = a3 * np.sin(q2) - a4 * np.cos(q2)
        c = np.array([[-h * dq2, -h * (dq1 + dq2)], [h * dq1, 0.0]])
        expected = np.linalg.solve(m, u[i] - c @ np.array([dq1, dq2])) + d[i]
        assert_allclose(got[i], expected, rtol=1e-10, atol=1e-12)
    # The matrix helpers agree with the same formulas.
    assert_allclose(coriolis_matrix(x[0], a)[1, 0], (a[2] * np.sin(x[0, 2]) - a[3] * np.cos(x[0, 2])) * x[0, 1])


def test_batched_coefficients_one_plant_per_row() -> None:
    rng = np.random.default_rng(3)
    plants = [PlantParams(), PlantParams(me=3.0), PlantParams(payload=0.5)]
    a = np.stack([p.coefficients() for p in plants])
    x = rng.normal(size=(3, 4))
    u = rng.normal(size=(3, 2))
    d = np.zeros((3, 2))
    batched = accelerations(x, u, d, a)
    for i, p in enumerate(plants):
        assert_allclose(batched[i], accelerations(x[i], u[i], d[i], p.coefficients()), rtol=1e-14)


def test_rk4_error_shrinks_like_h4_on_a_problem_with_a_known_solution() -> None:
    """With a3 = a4 = 0 the inertia is constant and h = 0, so with u = 0 the plant is qdd = d(t).

    For d = (cos t, 0) from rest, q1(t) = 1 - cos t exactly; RK4's global error must shrink like h^4.
    """
    a = PlantParams().coefficients()
    a_free = np.array([a[0], a[1], 0.0, 0.0])
    u = np.zeros(2)

    def integrate(h: float, t_end: float = 1.0) -> float:
        x = np.zeros(4)
        for k in range(round(t_end / h)):
            t = k * h
            stages = tuple(np.array([math.cos(s), 0.0]) for s in (t, t + h / 2, t + h))
            x = rk4_step(x, u, stages, h, a_free)  # type: ignore[arg-type]
        return float(x[0])

    exact = 1.0 - math.cos(1.0)
    errs = [abs(integrate(h) - exact) for h in (0.1, 0.05, 0.025)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.8 < o < 4.2 for o in orders), (errs, orders)


def test_rk4_converges_fourth_order_on_the_arm() -> None:
    """The full nonlinear arm under a constant torque, against a 1e-4 s solution: observed order ~4."""
    a = PlantParams().coefficients()
    x0 = np.array([1.0, 0.0, 1.0, 0.0])
    u = np.array([2.0, -1.0])
    d = np.zeros(2)

    def integrate(h: float, t_end: float = 0.5) -> np.ndarray:
        x = x0.copy()
        for _ in range(round(t_end / h)):
            x = rk4_step(x, u, (d, d, d), h, a)
        return x

    ref = integrate(1e-4)
    errs = [np.max(np.abs(integrate(h) - ref)) for h in (0.05, 0.025, 0.0125)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.7 < o < 4.4 for o in orders), orders


@pytest.mark.parametrize("seed", range(5))
def test_plant_kernel_equals_the_numpy_form(seed: int) -> None:
    """The compiled RK4 of afsmc_gym.kernels.plant against dynamics.rk4_step (numpy, batched): the same
    arithmetic, sincos included, so the same bits."""
    rng = np.random.default_rng(seed)
    a = PlantParams(me=rng.uniform(1, 3)).coefficients()
    x = rng.uniform(-2, 2, size=(64, 4))
    x[0, 2] = 100.0 * rng.uniform(-1, 1)
    u = rng.uniform(-10, 10, size=(64, 2))
    d = [rng.uniform(-1, 1, size=(64, 2)) for _ in range(3)]
    batched = rk4_step(x, u, (d[0], d[1], d[2]), 1e-3, a)
    for i in range(64):
        compiled = rk4(*x[i], *u[i], *np.concatenate([di[i] for di in d]), 1e-3, *a)
        assert_array_equal(np.array(compiled), batched[i])


# ---------------------------------------------------------------------- sincos
def _ulps(got: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``|got - ref|`` in units of the last place of ``ref``."""
    return np.abs(got - ref) / np.spacing(np.abs(ref))


def _sincos_points() -> np.ndarray:
    """Uniform points of the plant's range and beyond, and points at, a few ulps from and within 1e-6 of
    ``k pi/2`` (``|k| <= 640``, ``|x| <= ~1e3``), where the reduction cancels most."""
    rng = np.random.default_rng(7)
    base = np.arange(-640, 641) * (np.pi / 2)
    near, up, down = [base], base, base
    for _ in range(20):
        up, down = np.nextafter(up, np.inf), np.nextafter(down, -np.inf)
        near += [up, down]
    tiny = np.array([0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e-20, 1e-8, -1e-8, 1e-4])
    return np.concatenate(
        [
            rng.uniform(-100, 100, 1_000_000),
            rng.uniform(-1e3, 1e3, 200_000),
            rng.uniform(-1.6e6, 1.6e6, 100_000),
            *near,
            (base + rng.uniform(-1e-6, 1e-6, (50, base.size))).ravel(),
            tiny,
        ]
    )


@numba.njit(error_model="numpy")
def _sincos_compiled(x: np.ndarray, s: np.ndarray, c: np.ndarray) -> None:
    for i in range(x.shape[0]):
        s[i], c[i] = sincos(x[i])


def test_sincos_numpy_floats_and_compiled_give_the_same_bits() -> None:
    x = _sincos_points()
    s, c = sincos(x)
    s_jit, c_jit = np.empty_like(x), np.empty_like(x)
    _sincos_compiled(x, s_jit, c_jit)
    assert_array_equal(s.view(np.int64), s_jit.view(np.int64))
    assert_array_equal(c.view(np.int64), c_jit.view(np.int64))
    for v in x[::50_000]:
        sv, cv = sincos(float(v))
        assert (sv, cv) == (s[x == v][0], c[x == v][0])
    with np.errstate(invalid="ignore"):
        assert np.isnan(sincos(np.array([np.nan, np.inf, -np.inf]))).all()


def test_sincos_within_one_ulp_of_libm() -> None:
    """At most 1 ulp from numpy's sin and cos (glibc's here) over the points of :func:`_sincos_points`; most
    values equal (about 3 % differ by 1 ulp)."""
    x = _sincos_points()
    s, c = sincos(x)
    assert _ulps(s, np.sin(x)).max() <= 1.0
    assert _ulps(c, np.cos(x)).max() <= 1.0
    assert np.mean(s == np.sin(x)) > 0.9 and np.mean(c == np.cos(x)) > 0.9


def test_sincos_against_an_independent_reference() -> None:
    """Within 1 ulp of sin and cos computed with 50 digits (mpmath; ``math.sin``/``math.cos`` without it), on
    uniform points and the points nearest ``k pi/2``."""
    rng = np.random.default_rng(11)
    base = np.arange(-640, 641, 7) * (np.pi / 2)
    x = np.concatenate([rng.uniform(-100, 100, 2000), base, np.nextafter(base, np.inf), rng.uniform(-1e5, 1e5, 500)])
    s, c = sincos(x)
    try:
        import mpmath
    except ImportError:  # pragma: no cover - mpmath comes with sympy (torch)
        ref_s = np.array([math.sin(v) for v in x])
        ref_c = np.array([math.cos(v) for v in x])
    else:
        with mpmath.workdps(50):
            ref_s = np.array([float(mpmath.sin(mpmath.mpf(float(v)))) for v in x])
            ref_c = np.array([float(mpmath.cos(mpmath.mpf(float(v)))) for v in x])
    assert _ulps(s, ref_s).max() <= 1.0
    assert _ulps(c, ref_c).max() <= 1.0


def test_state_derivative_layout() -> None:
    a = PlantParams().coefficients()
    x = np.array([0.1, 0.2, 0.3, 0.4])
    dx = state_derivative(x, np.zeros(2), np.zeros(2), a)
    assert dx[0] == 0.2 and dx[2] == 0.4


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"m1": -1.0}, "m1"),
        ({"Ie": 0.0}, "Ie"),
        ({"lce": float("nan")}, "lce"),
        ({"payload": -0.1}, "payload"),
    ],
)
def test_bad_params_raise(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PlantParams(**kwargs)


def test_params_from_dict_rejects_unknown_keys() -> None:
    with pytest.raises(ValueError, match="mass"):
        PlantParams.from_dict({"mass": 1.0})
    assert PlantParams.from_dict({"me": 2.5}).me == 2.5


def test_payload_increases_inertia() -> None:
    base = PlantParams().coefficients()
    loaded = PlantParams(payload=0.5).coefficients()
    assert loaded[0] > base[0] and loaded[1] > base[1]
