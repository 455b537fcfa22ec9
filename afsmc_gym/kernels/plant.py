"""The plant step of ``TwoLinkTracking``: RK4 on (5.1)-(5.3) and the paper's indices, compiled, for N envs.

One entry point, :func:`plant_step`, behind both the single env (N = 1) and the native vector env, so that the two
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

Two kernels, the same bits: :func:`plant_envs` runs :func:`plant_env` (one env: the general path, which the closed
loop :mod:`afsmc_gym.kernels.loop` inlines too) env by env, and :func:`plant_lockstep` covers the common case of one
plant step per period (``substeps = 1``), envs in lockstep (``ofs`` of length 1), shared signals (``R = 1``) and
shared coefficients (``a`` of shape ``(1, 4)``) with C-contiguous arrays and ``N >= 4``, in one branch-free loop
that LLVM vectorises (4 envs per AVX2 instruction). :func:`plant_step` picks one in Python, so each compiles when a
call first needs it: the single env's first step compiles :func:`plant_envs` alone (about 1 s; the one kernel
that held both paths, with the physics inlined as ``register_jitable`` overloads, took 20-25 s). Both inline the
twins of :mod:`afsmc_gym.dynamics`' numpy forms (:func:`afsmc_gym.kernels.jit.twin`) and the helpers below, so
the arithmetic is written once; ``tests/envs/test_vector_env.py`` checks the two paths equal bit for bit.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from afsmc_gym import dynamics
from afsmc_gym.kernels.controllers import KERNEL_OPTIONS
from afsmc_gym.kernels.jit import jit, twin
from afsmc_gym.observation import LAYOUT
from afsmc_gym.typing import ArrayTuple, FloatArray, IntArray

__all__ = [
    "N_LIMITS",
    "PlantArrays",
    "limit_vector",
    "plant_env",
    "plant_envs",
    "plant_limits",
    "plant_lockstep",
    "plant_step",
    "rk4",
]


class PlantArrays(NamedTuple):
    """The plant state of N envs as the kernels take it, advanced in place: the state ``x`` (N, 4), the held torque
    ``u`` (N, 2), the plant step counts ``k`` (N,), the errors ``e`` (N, 2) at ``k h``, the running ``iae``,
    ``itae``, ``isv`` (N, 2), ``dmid`` (N, 2) the midpoint disturbance of the last plant step and the observations
    ``obs`` (N, 14).

    numba takes the record itself, but types a NamedTuple argument in Python at every call (about 5 us), against a
    plain tuple's C fingerprint (well under 1 us): the compiled entry points are called with ``tuple(record)``
    (:func:`plant_step` does it) and name the fields again inside (``PlantArrays(*arrays)``, free once compiled)."""

    x: FloatArray
    u: FloatArray
    k: IntArray
    e: FloatArray
    iae: FloatArray
    itae: FloatArray
    isv: FloatArray
    dmid: FloatArray
    obs: FloatArray


# The observation's layout (:mod:`afsmc_gym.observation`), as the compile-time constants the kernels index with.
_X0, _E0, _DE0, _YD0 = LAYOUT.state, LAYOUT.e, LAYOUT.de, LAYOUT.yd
_N_REF = LAYOUT.dim - _YD0  # y_d, dy_d, ddy_d: the 6 rows of the reference table, in its order

#: The layout of the plant kernels' limit vector ``lim``.
L_H, L_SUBSTEPS, L_MAX_ANGLE, L_MAX_VELOCITY, L_ERROR_WEIGHT, L_TORQUE_WEIGHT, L_PERIOD, L_MAX_TORQUE = range(8)
#: The length of ``lim``.
N_LIMITS = 8

# The compiled twins of the plant's numpy forms (:func:`afsmc_gym.kernels.jit.twin`): RK4 by components, its
# accelerations and their sine and cosine, inlined where they are called.
twin(dynamics.sincos)
twin(dynamics._accel)
#: :func:`afsmc_gym.dynamics.rk4_components`, compiled (from compiled code only).
rk4 = twin(dynamics.rk4_components)


def limit_vector(
    h: float,
    substeps: int,
    max_angle: float,
    max_velocity: float,
    error_weight: float,
    torque_weight: float,
    control_period: float,
    max_torque: float,
) -> FloatArray:
    """The plant kernels' ``lim`` vector (float64, layout ``L_*``): ``[h, substeps, max_angle, max_velocity,
    error_weight, torque_weight, control_period, max_torque]``."""
    return np.array(
        [h, substeps, max_angle, max_velocity, error_weight, torque_weight, control_period, max_torque],
        dtype=np.float64,
    )


class _HasKernelLimits(Protocol):
    def kernel_limits(self) -> FloatArray: ...


def plant_limits(task: _HasKernelLimits) -> FloatArray:
    """``task.kernel_limits()`` (:meth:`afsmc_gym.envs.task.TaskSpec.kernel_limits`): kept for the callers of
    0.5; the task computes its own limit vector."""
    return task.kernel_limits()


@jit(inline="always")
def _within(n1: float, n2: float, n3: float, n4: float, lim_q: float, lim_v: float) -> bool:
    """Whether the state ``(q1, dq1, q2, dq2)`` is within ``|q| <= lim_q``, ``|dq| <= lim_v`` (NaN fails every
    comparison, so a non-finite state is not). Without short-circuits: a select in the vectorised loop."""
    return (abs(n1) <= lim_q) & (abs(n3) <= lim_q) & (abs(n2) <= lim_v) & (abs(n4) <= lim_v)


@jit(inline="always")
def _trapezoid(w: float, t0: float, t1: float, e0: float, e1: float) -> tuple[float, float]:
    """One plant step of the trapezoid rule with ``w = h/2``: ``(w (|e0| + |e1|), w (t0 |e0| + t1 |e1|))``, the
    increments of IAE and ITAE from the error ``e0`` at ``t0`` to ``e1`` at ``t1``."""
    b = abs(e0)
    c = abs(e1)
    return w * (b + c), w * (t0 * b + t1 * c)


@jit(inline="always")
def _reward(we: float, wu: float, period: float, di1: float, di2: float, s1: float, s2: float) -> float:
    """``-(w_e (dIAE_1 + dIAE_2) + w_u (dISV_1 + dISV_2)) / control_period``."""
    return -(we * (di1 + di2) + wu * (s1 + s2)) / period


@jit(inline="always")
def _observe(
    obs: FloatArray, i: int, q1: float, v1: float, q2: float, v2: float, ref: FloatArray, r: int, rcol: int
) -> None:
    """Row ``i`` of the observations from the state and the reference row ``r`` (column ``rcol``):
    ``[x, y_d - y, dy_d - dy, y_d, dy_d, ddy_d]``."""
    obs[i, _X0] = q1
    obs[i, _X0 + 1] = v1
    obs[i, _X0 + 2] = q2
    obs[i, _X0 + 3] = v2
    obs[i, _E0] = ref[r, 0, rcol] - q1
    obs[i, _E0 + 1] = ref[r, 1, rcol] - q2
    obs[i, _DE0] = ref[r, 2, rcol] - v1
    obs[i, _DE0 + 1] = ref[r, 3, rcol] - v2
    for m in range(_N_REF):
        obs[i, _YD0 + m] = ref[r, m, rcol]


@jit(inline="always", error_model="numpy")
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
    x, u, k, e, iae, itae, isv, dmid, obs = (
        plant.x,
        plant.u,
        plant.k,
        plant.e,
        plant.iae,
        plant.itae,
        plant.isv,
        plant.dmid,
        plant.obs,
    )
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
        if not _within(n1, n2, n3, n4, lim_q, lim_v):
            diverged = True
            break
        t0 = kk * h
        kk += 1
        t1 = kk * h
        r = ofs + j + 1
        m1 = ref[r, 0, rcol] - n1
        m2 = ref[r, 1, rcol] - n3
        i1, j1 = _trapezoid(w, t0, t1, e1, m1)
        i2, j2 = _trapezoid(w, t0, t1, e2, m2)
        di1 += i1
        di2 += i2
        dt1 += j1
        dt2 += j2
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
    reward[i] = _reward(lim[4], lim[5], lim[6], di1, di2, s1, s2)
    if kk != k0:
        x[i, 0] = q1
        x[i, 1] = v1
        x[i, 2] = q2
        x[i, 3] = v2
        e[i, 0] = e1
        e[i, 1] = e2
    if not diverged:
        _observe(obs, i, q1, v1, q2, v2, ref, r, rcol)
    return diverged


@jit(**KERNEL_OPTIONS, error_model="numpy")
def plant_lockstep(
    arrays: ArrayTuple,
    a: FloatArray,
    dist: FloatArray,
    ref: FloatArray,
    q: int,
    lim: FloatArray,
    active: NDArray[np.bool_],
    diverged: NDArray[np.bool_],
    reward: FloatArray,
) -> int:
    """:func:`plant_step` when one plant step makes the period (``substeps = 1``), every env reads row ``q`` of
    ``dist`` and row ``q + 1`` of ``ref`` (lockstep), the signals and the coefficients are shared and the arrays
    C-contiguous: :func:`plant_env`'s arithmetic for every env, in one loop that LLVM vectorises.

    What makes it vectorise: no branch (an env that is inactive or diverges keeps its values by selects; its
    increments are 0, as :func:`plant_env` adds them), no call (:func:`~afsmc_gym.dynamics.sincos`, not libm),
    flat indexing of the (N, 4) and (N, 2) arrays (constant strides; numba's 2-D indexing uses the runtime
    strides, which stops the vectoriser) and the observation rows (stride 14, more than LLVM interleaves) written
    in a second, scalar loop. ``arrays`` is ``tuple(plant)`` (:class:`PlantArrays`). Returns the number of envs that
    diverged."""
    plant = PlantArrays(*arrays)
    x, k, obs = plant.x, plant.k, plant.obs
    xf = x.reshape(-1)
    uf = plant.u.reshape(-1)
    ef = plant.e.reshape(-1)
    iaef = plant.iae.reshape(-1)
    itaef = plant.itae.reshape(-1)
    isvf = plant.isv.reshape(-1)
    dmf = plant.dmid.reshape(-1)
    h = lim[0]
    lim_q = lim[2]
    lim_v = lim[3]
    we = lim[4]
    wu = lim[5]
    period = lim[6]
    w = 0.5 * h
    a1, a2, a3, a4 = a[0, 0], a[0, 1], a[0, 2], a[0, 3]
    d01, d02, dm1, dm2, de1, de2 = (
        dist[q, 0, 0],
        dist[q, 1, 0],
        dist[q, 2, 0],
        dist[q, 3, 0],
        dist[q, 4, 0],
        dist[q, 5, 0],
    )
    yd1 = ref[q + 1, 0, 0]
    yd2 = ref[q + 1, 1, 0]
    n_div = 0
    for i in range(x.shape[0]):
        act = active[i]
        q1, v1, q2, v2 = xf[4 * i], xf[4 * i + 1], xf[4 * i + 2], xf[4 * i + 3]
        u1, u2 = uf[2 * i], uf[2 * i + 1]
        n1, n2, n3, n4 = rk4(q1, v1, q2, v2, u1, u2, d01, d02, dm1, dm2, de1, de2, h, a1, a2, a3, a4)
        ok = _within(n1, n2, n3, n4, lim_q, lim_v)
        adv = act & ok
        kk = k[i]
        e1, e2 = ef[2 * i], ef[2 * i + 1]
        m1 = yd1 - n1
        m2 = yd2 - n3
        i1, j1 = _trapezoid(w, kk * h, (kk + 1) * h, e1, m1)
        i2, j2 = _trapezoid(w, kk * h, (kk + 1) * h, e2, m2)
        di1 = i1 if adv else 0.0
        di2 = i2 if adv else 0.0
        dt1 = j1 if adv else 0.0
        dt2 = j2 if adv else 0.0
        held = h if adv else 0.0  # (steps done) h
        s1 = u1 * u1 * held
        s2 = u2 * u2 * held
        # an inactive env keeps its sums (selects, not an if: masked stores of stride 2 do not vectorise)
        iaef[2 * i] = iaef[2 * i] + di1 if act else iaef[2 * i]
        iaef[2 * i + 1] = iaef[2 * i + 1] + di2 if act else iaef[2 * i + 1]
        itaef[2 * i] = itaef[2 * i] + dt1 if act else itaef[2 * i]
        itaef[2 * i + 1] = itaef[2 * i + 1] + dt2 if act else itaef[2 * i + 1]
        isvf[2 * i] = isvf[2 * i] + s1 if act else isvf[2 * i]
        isvf[2 * i + 1] = isvf[2 * i + 1] + s2 if act else isvf[2 * i + 1]
        reward[i] = _reward(we, wu, period, di1, di2, s1, s2) if act else 0.0
        div = act & (not ok)
        diverged[i] = div
        n_div += div
        k[i] = kk + 1 if adv else kk
        xf[4 * i] = n1 if adv else q1
        xf[4 * i + 1] = n2 if adv else v1
        xf[4 * i + 2] = n3 if adv else q2
        xf[4 * i + 3] = n4 if adv else v2
        ef[2 * i] = m1 if adv else e1
        ef[2 * i + 1] = m2 if adv else e2
        dmf[2 * i] = dm1 if adv else dmf[2 * i]
        dmf[2 * i + 1] = dm2 if adv else dmf[2 * i + 1]
    for i in range(x.shape[0]):
        if active[i] and not diverged[i]:
            _observe(obs, i, x[i, 0], x[i, 1], x[i, 2], x[i, 3], ref, q + 1, 0)
    return n_div


@jit(**KERNEL_OPTIONS, error_model="numpy")
def plant_envs(
    arrays: ArrayTuple,
    a: FloatArray,
    dist: FloatArray,
    ref: FloatArray,
    ofs: NDArray[np.int64],
    lim: FloatArray,
    active: NDArray[np.bool_],
    diverged: NDArray[np.bool_],
    reward: FloatArray,
) -> int:
    """:func:`plant_step` by :func:`plant_env`, env after env: every case (any ``substeps``, per-env offsets,
    signals and plants, any layout). ``arrays`` is ``tuple(plant)`` (:class:`PlantArrays`). Returns the number of
    envs that diverged."""
    plant = PlantArrays(*arrays)
    x = plant.x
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
    """One control period of the envs ``active`` (N,) of ``plant`` (:class:`PlantArrays`, advanced in place; the
    observation rows of the envs that advanced without diverging are written); ``diverged`` (N,) and ``reward``
    (N,) are written. The layout of the signal tables, ``ofs`` and ``lim``: module docstring and
    :func:`plant_env`. Returns the number of envs that diverged.

    ``N >= 4``, ``substeps = 1``, lockstep, shared signals and coefficients and C-contiguous plant arrays: the
    vectorised :func:`plant_lockstep`; anything else (fewer envs than one AVX2 vector: the single env, where the
    fast path's set-up costs more than it saves, measured 1050 against 930 ns a call at N = 1): :func:`plant_envs`.
    The two give the same bits. The choice is made here, in Python, so that each kernel compiles only when a
    call needs it (the single env never compiles :func:`plant_lockstep`). ``plant`` may be a plain tuple of the
    same arrays, in the same order."""
    arrays = tuple(plant)  # a plain tuple: numba types it in C (a NamedTuple costs a Python typeof per call)
    if (
        arrays[0].shape[0] >= 4
        and lim[1] == 1.0
        and ofs.shape[0] == 1
        and dist.shape[2] == 1
        and ref.shape[2] == 1
        and a.shape[0] == 1
        and all(arr.flags.c_contiguous for arr in arrays)
    ):
        return plant_lockstep(arrays, a, dist, ref, int(ofs[0]), lim, active, diverged, reward)  # type: ignore[no-any-return]
    return plant_envs(arrays, a, dist, ref, ofs, lim, active, diverged, reward)  # type: ignore[no-any-return]
