"""Two-link planar manipulator of the paper's section 5, eqs. (5.1)-(5.3).

The plant is

    qdd = M(q)^{-1} (u - C(q, dq) dq) + D(t)                                     (5.1)

with, by (5.2),

    M11 = a1 + 2 a3 cos q2 + 2 a4 sin q2,   M22 = a2,   M12 = M21 = a2 + a3 cos q2 + a4 sin q2,
    h   = a3 sin q2 - a4 cos q2,            C = [[-h dq2, -h (dq1 + dq2)], [h dq1, 0]],

and the coefficients a1..a4 derived from the physical parameters by (5.3). The disturbance D(t) is added to the
joint accelerations directly, as (5.1) writes it.

State layout everywhere: ``x = [q1, dq1, q2, dq2]`` (the paper's order). Every function here is pure and batched
over leading axes: ``x`` has shape ``(..., 4)``, ``u`` and ``d`` shape ``(..., 2)``, and the coefficient array
``a`` shape ``(4,)`` or ``(..., 4)`` (one plant per batch element).

These are the numpy forms of the physics (for analysis and as the reference of the tests); the envs step the plant
with the compiled kernel :mod:`afsmc_gym.kernels.plant`, the same arithmetic on one env at a time, and
``tests/core/test_dynamics.py`` holds the two equal bit for bit. ``sin q2`` and ``cos q2`` come from :func:`sincos`
everywhere here (not libm's): branch-free arithmetic that gives the same bits on numpy arrays, on floats and
compiled, and that LLVM can vectorise over envs (a call to libm stops it).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
from numba.extending import register_jitable
from numpy.typing import ArrayLike

from afsmc_gym.typing import FloatArray
from afsmc_gym.validation import check_number

__all__ = [
    "PlantParams",
    "accelerations",
    "coriolis_matrix",
    "mass_matrix",
    "rk4_components",
    "rk4_step",
    "sincos",
    "state_derivative",
]


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of the two-link arm; the defaults are the paper's (section 5).

    Masses in kg, lengths in m, inertias in kg*m^2, ``delta_e`` in degrees. ``payload`` is a point mass in kg at
    distance ``payload_distance`` (m) from joint 2 along the second link's centre-of-mass line; it is folded into
    the second link's mass, centre of mass and inertia (default: no payload).
    """

    m1: float = 1.0
    me: float = 2.0
    l1: float = 1.0
    lc1: float = 0.5
    lce: float = 0.6
    I1: float = 0.12
    Ie: float = 0.25
    delta_e: float = 30.0
    payload: float = 0.0
    payload_distance: float = 1.2

    def __post_init__(self) -> None:
        for f in fields(self):
            check_number(
                getattr(self, f.name),
                f"PlantParams.{f.name}",
                positive=f.name in ("m1", "me", "l1", "I1", "Ie"),
                nonnegative=f.name in ("lc1", "lce", "payload", "payload_distance"),
                allow_str=False,
            )

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> PlantParams:
        """Build from a mapping, rejecting unknown keys with a ``ValueError`` that names them."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown plant parameter(s) {unknown}; expected a subset of {sorted(known)}")
        return cls(**{k: _as_number(v) for k, v in values.items()})

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}

    def replace(self, **changes: float) -> PlantParams:
        """A copy with some fields changed (validated like the constructor)."""
        return replace(self, **changes)

    def coefficients(self) -> FloatArray:
        """``[a1, a2, a3, a4]`` of eq. (5.3), with the payload folded into link 2."""
        me, lce, ie = self.me, self.lce, self.Ie
        if self.payload > 0.0:
            mp, dp = self.payload, self.payload_distance
            m_tot = me + mp
            lce_new = (me * lce + mp * dp) / m_tot
            # Parallel-axis theorem about the new centre of mass.
            ie = ie + me * (lce - lce_new) ** 2 + mp * (dp - lce_new) ** 2
            me, lce = m_tot, lce_new
        delta = math.radians(self.delta_e)
        a1 = self.I1 + self.m1 * self.lc1**2 + ie + me * lce**2 + me * self.l1**2
        a2 = ie + me * lce**2
        a3 = me * self.l1 * lce * math.cos(delta)
        a4 = me * self.l1 * lce * math.sin(delta)
        return np.array([a1, a2, a3, a4], dtype=np.float64)


# fdlibm's constants (e_rem_pio2.c, k_sin.c, k_cos.c), for sincos
_TWO_OVER_PI = 6.36619772367581382433e-01  # invpio2
_PIO2_1 = 1.57079632673412561417e00  # first 33 bits of pi/2
_PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
_PIO2_3 = 2.02226624871116645580e-21  # next 33 bits
_PIO2_3T = 8.47842766036889956997e-32  # pi/2 - (PIO2_1 + PIO2_2 + PIO2_3)
_SHIFT = 6755399441055744.0  # 1.5 * 2**52: (t + SHIFT) - SHIFT is t rounded to the nearest integer, |t| < 2**51
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


@register_jitable(inline="always", error_model="numpy")
def sincos(x: Any) -> tuple[Any, Any]:
    """``(sin x, cos x)`` by fdlibm's algorithm, without branches or calls: the plant's one sine and cosine.

    fdlibm (Sun, 1993; ``e_rem_pio2.c``, ``k_sin.c``, ``k_cos.c``, as in glibc, musl and FreeBSD):

    - Cody-Waite reduction by ``pi/2``: ``k = rint(x 2/pi)`` (the ``1.5 * 2^52`` rounding trick), ``x - k pi/2``
      with ``pi/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T`` (three 33-bit pieces, so that ``k PIO2_j`` is exact for
      ``|k| < 2^20``, and the tail), kept as a double-double ``y + yl`` with ``|y| <= pi/4``;
    - ``sin y ~ y + y^3 (S1 + y^2 S2 + ... + y^10 S6)`` and ``cos y ~ 1 - y^2/2 + y^4 (C1 + ... + y^10 C6)``,
      fdlibm's minimax polynomials (``__kernel_sin``, ``__kernel_cos``, error below 2^-58 on ``[-pi/4, pi/4]``)
      with the ``yl`` correction;
    - the quadrant ``m = k mod 4`` picks ``(sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s)``, by arithmetic:
      products with 0, 1 and -1 and sums with a zero, which are exact (so the ``sin(-0.0)`` is ``+0.0``).

    Measured against glibc's ``sin``/``cos`` (``np.sin``/``np.cos``): at most 1 ulp apart over 1e7 uniform points
    of ``[-100, 100]`` and 2e6 of ``[-1000, 1000]`` plus points within 1e-6 and within 40 ulps of ``k pi/2``
    (``|k| <= 640``); about 3 % of the values differ from glibc's by 1 ulp (``tests/core/test_dynamics.py`` checks
    this, and against ``math.sin``/``mpmath``). That holds for ``|x| < 2^20 pi/2 ~ 1.6e6``, where ``k PIO2_1`` is
    exact; above, the absolute error grows like ``|x| 2^-53``, about the argument's own ulp (measured: 1e-9 up to
    1e7, 6e-5 up to 1e12, of order 1 above 1e15). The plant's angles stay within ``max_angle`` (100 rad by
    default). ``nan`` and ``+-inf`` give ``nan``.

    The same operations in the same order on numpy arrays (of any shape), on Python floats and compiled
    (``register_jitable``; no ``fastmath``: the rounding trick and the double-double need IEEE order), so every
    form gives the same bits; compiled in a loop over envs, LLVM vectorises it.
    """
    kf = (x * _TWO_OVER_PI + _SHIFT) - _SHIFT
    r = x - kf * _PIO2_1  # exact for |k| < 2^20
    t = kf * _PIO2_2  # exact
    y0 = r - t
    lo = (((r - y0) - t) - kf * _PIO2_3) - kf * _PIO2_3T  # the rounding error of y0, minus the rest of k pi/2
    y = y0 + lo
    yl = (y0 - y) + lo
    z = y * y
    # __kernel_sin(y, yl, 1)
    v = z * y
    rs = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    s = y - ((z * (0.5 * yl - v * rs) - yl) - v * _S1)
    # __kernel_cos(y, yl)
    w2 = z * z
    rc = z * (_C1 + z * (_C2 + z * _C3)) + w2 * w2 * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + (z * rc - y * yl))
    # quadrant m = k mod 4 = 2 hi + odd, exact; c >= cos(pi/4) > 0
    m = kf - 4.0 * np.floor(0.25 * kf)
    hi = np.floor(0.5 * m)
    odd = m - 2.0 * hi
    even = 1.0 - odd
    sign_sin = 1.0 - 2.0 * hi  # - for m = 2, 3
    sign_cos = 1.0 - 2.0 * (odd + hi - 2.0 * odd * hi)  # - for m = 1, 2
    return sign_sin * (s * even + c * odd), sign_cos * (c * even + s * odd)


def _split_coefficients(a: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape[-1:] != (4,):
        raise ValueError(f"plant coefficients must have shape (..., 4) [a1, a2, a3, a4], got {arr.shape}")
    return arr[..., 0], arr[..., 1], arr[..., 2], arr[..., 3]


def mass_matrix(q2: ArrayLike, a: ArrayLike) -> FloatArray:
    """Inertia matrix M(q) of eq. (5.2), shape ``(..., 2, 2)``; it depends on q2 only."""
    a1, a2, a3, a4 = _split_coefficients(a)
    sin_q2, cos_q2 = sincos(np.asarray(q2, dtype=np.float64))
    m12 = a2 + a3 * cos_q2 + a4 * sin_q2
    m11 = a1 + 2.0 * (m12 - a2)
    m22 = np.broadcast_to(a2, m12.shape)
    return np.stack([np.stack([m11, m12], axis=-1), np.stack([m12, m22], axis=-1)], axis=-2)


def coriolis_matrix(x: ArrayLike, a: ArrayLike) -> FloatArray:
    """Coriolis/centrifugal matrix C(q, dq) of eq. (5.1), shape ``(..., 2, 2)``."""
    _, _, a3, a4 = _split_coefficients(a)
    x = np.asarray(x, dtype=np.float64)
    dq1, q2, dq2 = x[..., 1], x[..., 2], x[..., 3]
    sin_q2, cos_q2 = sincos(q2)
    h = a3 * sin_q2 - a4 * cos_q2
    zero = np.zeros_like(h * dq1)
    return np.stack([np.stack([-h * dq2, -h * (dq1 + dq2)], axis=-1), np.stack([h * dq1, zero], axis=-1)], axis=-2)


@register_jitable(inline="always", error_model="numpy")
def _accel(v1: Any, q2: Any, v2: Any, u1: Any, u2: Any, a1: Any, a2: Any, a3: Any, a4: Any) -> Any:
    """``M^{-1}(u - C dq)`` by components; works on arrays (numpy) and, compiled, on floats (the plant kernel).

    With ``p = a3 cos q2 + a4 sin q2``: ``M12 = a2 + p``, ``M11 = a1 + 2p``, ``h = a3 sin q2 - a4 cos q2``,
    ``det M = a2 (a1 - a2) - p^2``,
    ``C dq = [-h dq2 (2 dq1 + dq2), h dq1^2]``, and M is inverted in closed form. ``sin q2``, ``cos q2``:
    :func:`sincos`.
    """
    s, c = sincos(q2)
    p = a3 * c + a4 * s
    m12 = a2 + p
    h = a3 * s - a4 * c
    r1 = u1 + h * v2 * (2.0 * v1 + v2)
    r2 = u2 - h * v1 * v1
    # det M = M11 M22 - M12^2 = (a1 + 2p) a2 - (a2 + p)^2 = a2 (a1 - a2) - p^2
    inv_det = 1.0 / (a2 * (a1 - a2) - p * p)
    return (a2 * r1 - m12 * r2) * inv_det, ((a1 + 2.0 * p) * r2 - m12 * r1) * inv_det


def accelerations(x: ArrayLike, u: ArrayLike, d: ArrayLike, a: ArrayLike) -> FloatArray:
    """Joint accelerations ``qdd = M^{-1}(u - C dq) + d`` of eq. (5.1), shape ``(..., 2)``.

    M is inverted in closed form (it is 2 x 2, symmetric positive definite for physical parameters).
    """
    a1, a2, a3, a4 = _split_coefficients(a)
    x = np.asarray(x, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    f1, f2 = _accel(x[..., 1], x[..., 2], x[..., 3], u[..., 0], u[..., 1], a1, a2, a3, a4)
    return np.stack([f1 + d[..., 0], f2 + d[..., 1]], axis=-1)


def state_derivative(x: ArrayLike, u: ArrayLike, d: ArrayLike, a: ArrayLike) -> FloatArray:
    """``dx/dt`` for ``x = [q1, dq1, q2, dq2]``, shape ``(..., 4)``."""
    x = np.asarray(x, dtype=np.float64)
    qdd = accelerations(x, u, d, a)
    return np.stack([x[..., 1], qdd[..., 0], x[..., 3], qdd[..., 1]], axis=-1)


@register_jitable(inline="always", error_model="numpy")
def rk4_components(
    q1: Any,
    v1: Any,
    q2: Any,
    v2: Any,
    u1: Any,
    u2: Any,
    d01: Any,
    d02: Any,
    dm1: Any,
    dm2: Any,
    de1: Any,
    de2: Any,
    h: float,
    a1: Any,
    a2: Any,
    a3: Any,
    a4: Any,
) -> tuple[Any, Any, Any, Any]:
    """Classical RK4 over one step ``h`` by components ``(q1, dq1, q2, dq2)``, the torque ``(u1, u2)`` held over
    the step, the disturbance ``d0`` at ``t``, ``dm`` at ``t + h/2`` and ``de`` at ``t + h``.

    The one implementation of the plant's step: on numpy arrays of any shape behind :func:`rk4_step`, and compiled
    on floats in the plant kernel (:mod:`afsmc_gym.kernels.plant`; ``register_jitable`` keeps this the same
    Python function for numpy).
    """
    hh = 0.5 * h
    f1, f2 = _accel(v1, q2, v2, u1, u2, a1, a2, a3, a4)
    k1v1, k1v2 = f1 + d01, f2 + d02
    y2, y3, y4 = v1 + hh * k1v1, q2 + hh * v2, v2 + hh * k1v2
    f1, f2 = _accel(y2, y3, y4, u1, u2, a1, a2, a3, a4)
    k2q1, k2v1, k2q2, k2v2 = y2, f1 + dm1, y4, f2 + dm2
    y2, y3, y4 = v1 + hh * k2v1, q2 + hh * k2q2, v2 + hh * k2v2
    f1, f2 = _accel(y2, y3, y4, u1, u2, a1, a2, a3, a4)
    k3q1, k3v1, k3q2, k3v2 = y2, f1 + dm1, y4, f2 + dm2
    y2, y3, y4 = v1 + h * k3v1, q2 + h * k3q2, v2 + h * k3v2
    f1, f2 = _accel(y2, y3, y4, u1, u2, a1, a2, a3, a4)
    k4q1, k4v1, k4q2, k4v2 = y2, f1 + de1, y4, f2 + de2
    w = h / 6.0
    return (
        q1 + w * (v1 + 2.0 * (k2q1 + k3q1) + k4q1),
        v1 + w * (k1v1 + 2.0 * (k2v1 + k3v1) + k4v1),
        q2 + w * (v2 + 2.0 * (k2q2 + k3q2) + k4q2),
        v2 + w * (k1v2 + 2.0 * (k2v2 + k3v2) + k4v2),
    )


def rk4_step(
    x: ArrayLike,
    u: ArrayLike,
    d_stages: tuple[ArrayLike, ArrayLike, ArrayLike],
    h: float,
    a: ArrayLike,
) -> FloatArray:
    """One classical Runge-Kutta step of length ``h`` with the torque ``u`` held over the step.

    Batched over leading axes. ``d_stages`` is the disturbance at ``t``, ``t + h/2`` and ``t + h`` (equal for a
    piecewise-constant signal whose edges fall on step boundaries).
    """
    x = np.asarray(x, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    stages = tuple(np.asarray(d, dtype=np.float64) for d in d_stages)
    a1, a2, a3, a4 = _split_coefficients(a)
    out = rk4_components(
        x[..., 0],
        x[..., 1],
        x[..., 2],
        x[..., 3],
        u[..., 0],
        u[..., 1],
        stages[0][..., 0],
        stages[0][..., 1],
        stages[1][..., 0],
        stages[1][..., 1],
        stages[2][..., 0],
        stages[2][..., 1],
        h,
        a1,
        a2,
        a3,
        a4,
    )
    return np.stack(np.broadcast_arrays(*out), axis=-1)


def _as_number(value: Any) -> Any:
    """A plant parameter from a mapping: a number or a numeric string (PyYAML reads ``1e-3`` as one) as a float;
    anything else unchanged, for :class:`PlantParams` to reject with a ``TypeError`` that names the field."""
    if isinstance(value, (bool, np.bool_)):
        return value
    if isinstance(value, (int, float, np.integer, np.floating)):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value
