"""The plant step of ``TwoLinkTracking``: RK4 on (5.1)-(5.3) and the paper's indices, compiled, for N envs.

One kernel, :func:`plant_step`, behind both the single env (N = 1) and the native vector env, so that the two
compute the same numbers because they run the same code. Per env ``i`` that is integrated (``active[i]``), for
each of the ``substeps`` plant steps of length ``h`` (plant step ``k``, the torque ``u`` held):

- ``x <- RK4(x, u, d)`` with the disturbance ``d`` at the step's start, midpoint and end read from the signal
  table (``dist``, rows ``[d0_1, d0_2, dm_1, dm_2, de_1, de_2]``); ``qdd = M^{-1}(u - C dq) + D`` with ``M``
  inverted in closed form (:func:`afsmc_gym.dynamics.accelerations` is the numpy form);
- if the new state is not finite or leaves ``|q| <= max_angle``, ``|dq| <= max_velocity``, the env diverges: it
  stops there (the state, step count and indices stay those of the last finite step);
- otherwise ``k <- k + 1``, the error ``e = y_d - y`` at ``k h`` from the reference table (``ref``, rows
  ``[yd1, yd2, dyd1, dyd2, ddyd1, ddyd2]``), and the trapezoid rule on the plant grid:
  ``IAE += h/2 (|e_k| + |e_k+1|)``, ``ITAE += h/2 (t_k |e_k| + t_k+1 |e_k+1|)``.

After the substeps ``ISV += u^2 (steps done) h`` (exact for the held torque), the observation of the envs that
advanced is written, and the reward ``-(w_e dIAE + w_u dISV) / control_period`` (the step's increments summed
over both joints).

Signals: ``dist`` and ``ref`` have shape ``(M, 6, R)``, with ``R = 1`` (shared by every env) or ``R = N``; env
``i`` reads its plant step ``k_i + j`` (substep ``j``) at row ``ofs + j`` of ``dist`` and the reference at
``k_i + j + 1`` at row ``ofs + j + 1`` of ``ref``, where ``ofs`` is ``ofs[0]`` (``ofs`` of length 1, every env
in lockstep) or ``ofs[i]``. Plant coefficients ``a`` have shape ``(1, 4)`` (shared) or ``(N, 4)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from afsmc_gym.dynamics import rk4_components as rk4
from afsmc_gym.kernels.controllers import KERNEL_OPTIONS
from afsmc_gym.kernels.jit import jit

if TYPE_CHECKING:
    from afsmc_gym.envs.task import TaskSpec

__all__ = ["PlantArrays", "plant_env", "plant_limits", "plant_step", "rk4"]

FloatArray = NDArray[np.float64]

#: The plant state of N envs as the kernels take it: ``(x, u, k, e, iae, itae, isv, dmid, obs)`` with the state
#: ``x`` (N, 4), the held torque ``u`` (N, 2), the plant step counts ``k`` (N,), the errors ``e`` (N, 2) at ``k h``,
#: the running ``IAE``, ``ITAE``, ``ISV`` (N, 2), ``dmid`` (N, 2) the midpoint disturbance of the last plant step
#: and the observations ``obs`` (N, 14).
PlantArrays = tuple[
    FloatArray, FloatArray, NDArray[np.int64], FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray
]


def plant_limits(task: TaskSpec) -> FloatArray:
    """The ``lim`` vector of the plant kernel for a task: ``[h, substeps, max_angle, max_velocity, error_weight,
    torque_weight, control_period, max_torque]``."""
    return np.array(
        [
            task.plant_step,
            task.substeps,
            task.max_angle,
            task.max_velocity,
            task.error_weight,
            task.torque_weight,
            task.control_period,
            task.max_torque,
        ]
    )


@jit(cache=True, inline="always", error_model="numpy")
def plant_env(
    i: int,
    plant: PlantArrays,
    a: FloatArray,
    dist: FloatArray,
    ref: FloatArray,
    ofs: int,
    lim: FloatArray,
    reward: FloatArray,
) -> bool:
    """:func:`plant_step` for env ``i``, whose plant step ``k[i]`` is row ``ofs`` of the signal tables. Returns
    whether it diverged. ``lim`` is ``[h, substeps, max_angle, max_velocity, error_weight, torque_weight,
    control_period, max_torque]``. (Scalars and indices only, no array views: a view costs reference counting.)"""
    x, u, k, e, iae, itae, isv, dmid, obs = plant
    h = lim[0]
    substeps = int(lim[1])
    lim_q = lim[2]
    lim_v = lim[3]
    col = 0 if dist.shape[2] == 1 else i
    rcol = 0 if ref.shape[2] == 1 else i
    arow = 0 if a.shape[0] == 1 else i
    a1, a2, a3, a4 = a[arow, 0], a[arow, 1], a[arow, 2], a[arow, 3]
    q1, v1, q2, v2 = x[i, 0], x[i, 1], x[i, 2], x[i, 3]
    u1, u2 = u[i, 0], u[i, 1]
    e1, e2 = e[i, 0], e[i, 1]
    kk = k[i]
    k0 = kk
    di1 = 0.0
    di2 = 0.0
    dt1 = 0.0
    dt2 = 0.0
    diverged = False
    w = 0.5 * h
    r = ofs
    for j in range(substeps):
        q = ofs + j
        dm1 = dist[q, 2, col]
        dm2 = dist[q, 3, col]
        n1, n2, n3, n4 = rk4(
            q1,
            v1,
            q2,
            v2,
            u1,
            u2,
            dist[q, 0, col],
            dist[q, 1, col],
            dm1,
            dm2,
            dist[q, 4, col],
            dist[q, 5, col],
            h,
            a1,
            a2,
            a3,
            a4,
        )
        # NaN fails every comparison, so a non-finite state counts as out of bounds
        if not (abs(n1) <= lim_q and abs(n3) <= lim_q and abs(n2) <= lim_v and abs(n4) <= lim_v):
            diverged = True
            break
        t0 = kk * h
        kk += 1
        t1 = kk * h
        r = ofs + j + 1
        m1 = ref[r, 0, rcol] - n1
        m2 = ref[r, 1, rcol] - n3
        b1 = abs(e1)
        b2 = abs(e2)
        c1 = abs(m1)
        c2 = abs(m2)
        di1 += w * (b1 + c1)
        di2 += w * (b2 + c2)
        dt1 += w * (t0 * b1 + t1 * c1)
        dt2 += w * (t0 * b2 + t1 * c2)
        e1 = m1
        e2 = m2
        q1, v1, q2, v2 = n1, n2, n3, n4
        dmid[i, 0] = dm1
        dmid[i, 1] = dm2
    held = (kk - k0) * h
    s1 = u1 * u1 * held
    s2 = u2 * u2 * held
    iae[i, 0] += di1
    iae[i, 1] += di2
    itae[i, 0] += dt1
    itae[i, 1] += dt2
    isv[i, 0] += s1
    isv[i, 1] += s2
    k[i] = kk
    reward[i] = -(lim[4] * (di1 + di2) + lim[5] * (s1 + s2)) / lim[6]
    if kk != k0:
        x[i, 0] = q1
        x[i, 1] = v1
        x[i, 2] = q2
        x[i, 3] = v2
        e[i, 0] = e1
        e[i, 1] = e2
    if not diverged:
        obs[i, 0] = q1
        obs[i, 1] = v1
        obs[i, 2] = q2
        obs[i, 3] = v2
        obs[i, 4] = ref[r, 0, rcol] - q1
        obs[i, 5] = ref[r, 1, rcol] - q2
        obs[i, 6] = ref[r, 2, rcol] - v1
        obs[i, 7] = ref[r, 3, rcol] - v2
        for m in range(6):
            obs[i, 8 + m] = ref[r, m, rcol]
    return diverged


@jit(**KERNEL_OPTIONS, error_model="numpy")
def plant_step(
    plant: PlantArrays,
    a: FloatArray,
    dist: FloatArray,
    ref: FloatArray,
    ofs: NDArray[np.int64],
    lim: FloatArray,
    active: NDArray[np.bool_],
    diverged: NDArray[np.bool_],
    reward: FloatArray,
) -> int:
    """One control period of the envs ``active`` (N,) of ``plant`` (:data:`PlantArrays`, advanced in place; the
    observation rows of the envs that advanced without diverging are written); ``diverged`` (N,) and ``reward``
    (N,) are written. The layout of the signal tables, ``ofs`` and ``lim``: module docstring and
    :func:`plant_env`. Returns the number of envs that diverged. Compiled without reference counting (it
    allocates nothing; see :mod:`afsmc_gym.kernels.controllers`)."""
    x = plant[0]
    n_div = 0
    single = ofs.shape[0] == 1
    for i in range(x.shape[0]):
        if not active[i]:
            diverged[i] = False
            reward[i] = 0.0
            continue
        div = plant_env(i, plant, a, dist, ref, ofs[0] if single else ofs[i], lim, reward)
        diverged[i] = div
        n_div += div
    return n_div
