"""One step of the model-based references PD and CTC (computed torque) as compiled kernels, one env at a time.

:func:`reference_env` is what :func:`afsmc_gym.kernels.controllers.controller_env` runs for the kinds :data:`PD` and
:data:`CTC`, so the references go through the same compiled closed loop (:mod:`afsmc_gym.kernels.loop`) and the
same batch step (:func:`~afsmc_gym.kernels.controllers.controller_step`) as the paper's controllers, over the same
state tuple (:data:`~afsmc_gym.kernels.controllers.ControllerState`): the parameter vector ``p`` (layout ``R_*``
below), ``omega_hat`` (N, 2) holds the integral of the error, ``theta_s`` (N, 2, 5) the observer's memory
(per joint ``[q_prev, dq_prev, u_prev, d_hat, primed]``), ``parts`` (N, 4, 2) the step's
``e, u_feedback, u_model, u_disturbance``; ``theta_e``, ``beta`` and ``bounds`` are unused. The dense numpy form
of both laws is in ``tests/controllers/test_references.py``.

With ``x = [q1, dq1, q2, dq2]``, the nominal model ``M_n(q2)``, ``C_n(q, dq) dq`` of (5.2) with coefficients
``a = p[R_A:R_A + 4]`` and the observation's ``e``, ``de``, ``ddy_d``:

- PD: ``u = K_P e + K_D de`` (2 x 2 gain matrices in ``p``);
- CTC: ``u = M_n(q2) v + C_n(q, dq) dq`` with ``v = ddy_d + K_D de + K_P e + K_I z - d_hat``, ``z`` the integral
  of ``e`` (explicit Euler, ``z <- z + dt e`` after the torque, as the paper's laws; not while a torque exceeds
  ``p[R_UMAX]``: the env clips it, and integrating then winds the integral up), and the disturbance
  observer (``alpha = p[R_ALPHA] > 0``): from the second step on,
  ``d_raw = (dq - dq_prev) / dt - M_n(q2_prev)^{-1} (u_prev - C_n(q_prev, dq_prev) dq_prev)`` (the acceleration
  of the last period minus the nominal model's) and ``d_hat <- d_hat + alpha (d_raw - d_hat)``, a first-order
  filter with ``alpha = 1 - exp(-L dt)``; ``u_prev`` is the torque clipped at ``p[R_UMAX]``, what the env applies.
"""

from __future__ import annotations

import math

from afsmc_gym import dynamics
from afsmc_gym.kernels.jit import jit, twin
from afsmc_gym.observation import LAYOUT
from afsmc_gym.typing import FloatArray

__all__ = [
    "CTC",
    "N_REF_PARAMS",
    "PD",
    "REFERENCE_KIND0",
    "R_A",
    "R_ALPHA",
    "R_DT",
    "R_KD",
    "R_KI",
    "R_KP",
    "R_UMAX",
    "reference_env",
]

#: The kernel kinds of the references; every kind from :data:`REFERENCE_KIND0` on is one of them.
PD, CTC = 10, 11
REFERENCE_KIND0 = PD

#: Layout of the parameter vector: the period, the model a1..a4, K_P and K_D row-major (2 x 2), K_I per joint,
#: the observer's filter gain alpha (0: none), the torque bound.
R_DT, R_A, R_KP, R_KD, R_KI, R_ALPHA, R_UMAX = 0, 1, 5, 9, 13, 15, 16
#: Length of the parameter vector.
N_REF_PARAMS = 17
#: Entries per joint of the observer's memory ``theta_s``: q_prev, dq_prev, u_prev, d_hat, primed.
N_MEMORY = 5

# The observation's layout (:mod:`afsmc_gym.observation`), as compile-time constants.
_X0, _E0, _DE0, _DDYD0 = LAYOUT.state, LAYOUT.e, LAYOUT.de, LAYOUT.ddyd
_NJ = LAYOUT.n_joints

# ``sin q2``, ``cos q2`` of the nominal model: the compiled twin of :func:`afsmc_gym.dynamics.sincos` (the plant's,
# :mod:`afsmc_gym.kernels.plant`), inlined before typing; its ``register_jitable`` overload, inlined, is retyped at
# every copy (the slow route of :mod:`afsmc_gym.kernels.jit`).
_sincos = twin(dynamics.sincos)


@jit(cache=True, inline="always")
def _model(q2: float, dq1: float, dq2: float, p: FloatArray) -> tuple[float, float, float, float, float]:
    """``(M11, M12, M22, (C dq)_1, (C dq)_2)`` of the nominal model (5.2) at ``q2``, ``dq``."""
    s, c = _sincos(q2)
    a1 = p[R_A]
    a2 = p[R_A + 1]
    a3 = p[R_A + 2]
    a4 = p[R_A + 3]
    m12 = a2 + a3 * c + a4 * s
    m11 = a1 + 2.0 * a3 * c + 2.0 * a4 * s
    h = a3 * s - a4 * c
    return m11, m12, a2, -h * dq2 * dq1 - h * (dq1 + dq2) * dq2, h * dq1 * dq1


@jit(cache=True, inline="always")
def reference_env(
    kind: int, o: FloatArray, p: FloatArray, z: FloatArray, mem: FloatArray, u: FloatArray, parts: FloatArray
) -> None:
    """One step of one env: ``o`` (14,) its observation, ``z`` (2,) the integral of the error, ``mem`` (2, 5) the
    observer's memory; writes the torque ``u`` (2,) and ``parts`` (4, 2), and advances ``z`` and ``mem``."""
    e1 = o[_E0]
    e2 = o[_E0 + 1]
    de1 = o[_DE0]
    de2 = o[_DE0 + 1]
    if kind == PD:
        fb1 = p[R_KP] * e1 + p[R_KP + 1] * e2 + p[R_KD] * de1 + p[R_KD + 1] * de2
        fb2 = p[R_KP + 2] * e1 + p[R_KP + 3] * e2 + p[R_KD + 2] * de1 + p[R_KD + 3] * de2
        u[0] = fb1
        u[1] = fb2
        parts[0, 0] = e1
        parts[0, 1] = e2
        parts[1, 0] = fb1
        parts[1, 1] = fb2
        for m in range(_NJ):
            parts[2, m] = 0.0
            parts[3, m] = 0.0
        return
    dt = p[R_DT]
    dq1 = o[_X0 + 1]
    q2 = o[_X0 + 2]
    dq2 = o[_X0 + 3]
    alpha = p[R_ALPHA]
    if alpha > 0.0 and mem[0, 4] != 0.0:
        n11, n12, n22, nc1, nc2 = _model(mem[1, 0], mem[0, 1], mem[1, 1], p)
        r1 = mem[0, 2] - nc1
        r2 = mem[1, 2] - nc2
        det = n11 * n22 - n12 * n12
        f1 = (n22 * r1 - n12 * r2) / det
        f2 = (n11 * r2 - n12 * r1) / det
        raw1 = (dq1 - mem[0, 1]) / dt - f1
        raw2 = (dq2 - mem[1, 1]) / dt - f2
        mem[0, 3] = mem[0, 3] + alpha * (raw1 - mem[0, 3])
        mem[1, 3] = mem[1, 3] + alpha * (raw2 - mem[1, 3])
    d1 = mem[0, 3] if alpha > 0.0 else 0.0
    d2 = mem[1, 3] if alpha > 0.0 else 0.0
    m11, m12, m22, c1, c2 = _model(q2, dq1, dq2, p)
    w1 = p[R_KP] * e1 + p[R_KP + 1] * e2 + p[R_KD] * de1 + p[R_KD + 1] * de2 + p[R_KI] * z[0]
    w2 = p[R_KP + 2] * e1 + p[R_KP + 3] * e2 + p[R_KD + 2] * de1 + p[R_KD + 3] * de2 + p[R_KI + 1] * z[1]
    dd1 = o[_DDYD0]
    dd2 = o[_DDYD0 + 1]
    v1 = dd1 + w1 - d1
    v2 = dd2 + w2 - d2
    u1 = m11 * v1 + m12 * v2 + c1
    u2 = m12 * v1 + m22 * v2 + c2
    u[0] = u1
    u[1] = u2
    parts[0, 0] = e1
    parts[0, 1] = e2
    parts[1, 0] = m11 * w1 + m12 * w2
    parts[1, 1] = m12 * w1 + m22 * w2
    parts[2, 0] = m11 * dd1 + m12 * dd2 + c1
    parts[2, 1] = m12 * dd1 + m22 * dd2 + c2
    parts[3, 0] = -(m11 * d1 + m12 * d2)
    parts[3, 1] = -(m12 * d1 + m22 * d2)
    umax = p[R_UMAX]
    mem[0, 0] = o[_X0]
    mem[0, 1] = dq1
    mem[1, 0] = q2
    mem[1, 1] = dq2
    mem[0, 2] = min(max(u1, -umax), umax) if math.isfinite(u1) else u1
    mem[1, 2] = min(max(u2, -umax), umax) if math.isfinite(u2) else u2
    mem[0, 4] = 1.0
    mem[1, 4] = 1.0
    if abs(u1) <= umax and abs(u2) <= umax:  # anti-windup: no integration while a torque saturates
        z[0] = z[0] + dt * e1
        z[1] = z[1] + dt * e2
