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
``tests/test_dynamics.py`` holds the two equal.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
from numba.extending import register_jitable
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "PlantParams",
    "accelerations",
    "coriolis_matrix",
    "mass_matrix",
    "rk4_components",
    "rk4_step",
    "state_derivative",
]

FloatArray = NDArray[np.float64]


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
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise TypeError(f"PlantParams.{f.name} must be a real number, got {value!r}")
            if not math.isfinite(float(value)):
                raise ValueError(f"PlantParams.{f.name} must be finite, got {value!r}")
            if f.name in ("m1", "me", "l1", "I1", "Ie") and value <= 0:
                raise ValueError(f"PlantParams.{f.name} must be > 0, got {value!r}")
            if f.name in ("lc1", "lce", "payload", "payload_distance") and value < 0:
                raise ValueError(f"PlantParams.{f.name} must be >= 0, got {value!r}")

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


def _split_coefficients(a: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape[-1:] != (4,):
        raise ValueError(f"plant coefficients must have shape (..., 4) [a1, a2, a3, a4], got {arr.shape}")
    return arr[..., 0], arr[..., 1], arr[..., 2], arr[..., 3]


def mass_matrix(q2: ArrayLike, a: ArrayLike) -> FloatArray:
    """Inertia matrix M(q) of eq. (5.2), shape ``(..., 2, 2)``; it depends on q2 only."""
    a1, a2, a3, a4 = _split_coefficients(a)
    q2 = np.asarray(q2, dtype=np.float64)
    m12 = a2 + a3 * np.cos(q2) + a4 * np.sin(q2)
    m11 = a1 + 2.0 * (m12 - a2)
    m22 = np.broadcast_to(a2, m12.shape)
    return np.stack([np.stack([m11, m12], axis=-1), np.stack([m12, m22], axis=-1)], axis=-2)


def coriolis_matrix(x: ArrayLike, a: ArrayLike) -> FloatArray:
    """Coriolis/centrifugal matrix C(q, dq) of eq. (5.1), shape ``(..., 2, 2)``."""
    _, _, a3, a4 = _split_coefficients(a)
    x = np.asarray(x, dtype=np.float64)
    dq1, q2, dq2 = x[..., 1], x[..., 2], x[..., 3]
    h = a3 * np.sin(q2) - a4 * np.cos(q2)
    zero = np.zeros_like(h * dq1)
    return np.stack([np.stack([-h * dq2, -h * (dq1 + dq2)], axis=-1), np.stack([h * dq1, zero], axis=-1)], axis=-2)


@register_jitable(error_model="numpy")
def _accel(v1: Any, q2: Any, v2: Any, u1: Any, u2: Any, a1: Any, a2: Any, a3: Any, a4: Any) -> Any:
    """``M^{-1}(u - C dq)`` by components; works on arrays (numpy) and, compiled, on floats (the plant kernel).

    With ``p = a3 cos q2 + a4 sin q2``: ``M12 = a2 + p``, ``M11 = a1 + 2p``, ``h = a3 sin q2 - a4 cos q2``,
    ``det M = a2 (a1 - a2) - p^2``,
    ``C dq = [-h dq2 (2 dq1 + dq2), h dq1^2]``, and M is inverted in closed form.
    """
    c = np.cos(q2)
    s = np.sin(q2)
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


@register_jitable(error_model="numpy")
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
