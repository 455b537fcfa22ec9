"""One step of the paper's three controllers (CSW, FSW, VUFSW) as compiled kernels over a batch of envs.

Every law of :mod:`afsmc_gym.controllers` lives here once, for every batch size N >= 1 (N = 1 included): the
controller classes only allocate the state, fill the parameter vector and call :func:`controller_step`. The
dense numpy form of each law is in ``tests/oracle.py``, the oracle these kernels are checked against.

Per env ``i`` and joint ``j``, from the observation ``o = obs[i]`` (layout of :mod:`afsmc_gym.observation`):

- the sliding surface ``s_j = de_j + lambda_j e_j`` (2.5);
- the equivalent control ``u_eq,j = theta_ej' xi(x)`` (4.9) over the 16 active rules of the 81-rule product basis
  (each input on its triangular partition with shoulders: set ``k`` with weight ``1 - f``, ``k + 1`` with ``f``;
  a corner's weight is ``(w_0 w_1)(w_2 w_3)``, corners in :func:`itertools.product` order);
- the switching part: CSW ``eta_j sign(s_j) + k0 s_j``; FSW ``theta_sj' xi_s(z_j)`` with ``z_j = s_j`` (or
  ``s_j / alpha(s_j)``); VUFSW ``beta_j zeta_s(s_j)' theta_s0`` with ``zeta_s(s) = xi_s(s / alpha(s))``;
- ``u_j = u_eq,j + u_sw,j + u_c,j`` with ``u_c,j = omega_hat_j`` (CSW: only with ``csw_omega_hat``);
- one explicit-Euler step of the adaptation laws (4.18)/(4.29), derivatives at ``t_k``: ``theta_ej`` (and FSW's
  ``theta_sj``) by the projected law ``g = gamma s xi``, ``g - theta theta' g / ||theta||^2`` when
  ``||theta|| >= M`` and ``theta' g > 0``, with the norm-keeping rule (a step that starts on or outside the bound
  and would end with a larger norm is scaled back to the norm it started with); ``beta_j`` by
  ``gamma3 s_j phi_j``, set to 0 when ``|beta_j| >= M_j`` and ``sign(beta_j)`` times it is > 0;
  ``omega_hat_j`` by ``gamma s_j``.

The projection of a row touches only its active entries and a common factor: with ``n2 = ||theta||^2`` (before the
step), ``a`` the active entries and ``d = dt g_a`` their raw step, a row on or outside its bound takes
``fac = 1 - dt theta' g / n2`` (1 when ``theta' g <= 0``), the would-be new norm
``fac^2 (n2 - |a|^2) + |fac a + d|^2``, and ``c = sqrt(n2 / new2)`` when that exceeds ``n2`` (else 1): the row is
scaled by ``fac c`` and the active entries become ``fac c a + c d``. That is ``projected_euler_step`` of the
oracle, evaluated on the non-zero entries of ``g`` only.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from afsmc_gym.kernels.jit import jit
from afsmc_gym.kernels.references import REFERENCE_KIND0, reference_env
from afsmc_gym.observation import LAYOUT
from afsmc_gym.typing import ArrayTuple, FloatArray, IntArray

__all__ = [
    "CSW",
    "FSW",
    "KERNEL_OPTIONS",
    "N_ACTIVE",
    "N_PARAMS",
    "N_SCRATCH",
    "P_CONTRACT",
    "P_DT",
    "P_EQ_HI",
    "P_EQ_LO",
    "P_EQ_N",
    "P_EQ_W",
    "P_ETA1",
    "P_ETA2",
    "P_GAMMA",
    "P_GAMMA1",
    "P_GAMMA_SW",
    "P_K0",
    "P_LAM1",
    "P_LAM2",
    "P_OMEGA",
    "P_PROJ",
    "P_SW_HI",
    "P_SW_LO",
    "P_SW_N",
    "P_SW_W",
    "P_TS0",
    "P_VU_K",
    "P_VU_LAM",
    "VUFSW",
    "ControllerState",
    "controller_batch",
    "controller_env",
    "controller_step",
    "first_non_finite",
    "fuzzy_env",
    "reference_law",
]

# The observation's layout (:mod:`afsmc_gym.observation`), as compile-time constants.
_X0, _E0, _DE0 = LAYOUT.state, LAYOUT.e, LAYOUT.de
_NJ = LAYOUT.n_joints
#: The active rules of the product basis (4.9): 2 sets per input, one input per state entry.
N_ACTIVE = 1 << LAYOUT.n_state
#: The scratch the laws need: ``w`` (:data:`N_SCRATCH`,) and ``idx`` (:data:`N_ACTIVE`,).
N_SCRATCH = 2 * N_ACTIVE

#: Controller kinds.
CSW, FSW, VUFSW = 0, 1, 2

# Layout of the parameter vector ``p`` (float64); theta_s0 (VUFSW) follows at P_TS0.
P_LAM1, P_LAM2, P_GAMMA1, P_GAMMA, P_DT, P_PROJ = 0, 1, 2, 3, 4, 5
P_EQ_LO, P_EQ_HI, P_EQ_W, P_EQ_N, P_OMEGA = 6, 7, 8, 9, 10
P_ETA1, P_ETA2, P_K0 = 11, 12, 13
P_GAMMA_SW, P_CONTRACT, P_VU_LAM, P_VU_K = 14, 15, 16, 17
P_SW_LO, P_SW_HI, P_SW_W, P_SW_N = 18, 19, 20, 21
P_TS0 = 22
#: Length of the parameter vector before theta_s0.
N_PARAMS = P_TS0

#: Index of the bounds in the ``bounds`` array (N, 3, 2): Me, Ms (FSW), M (VUFSW).
B_ME, B_MS, B_M = 0, 1, 2


class ControllerState(NamedTuple):
    """A controller's state for N envs as the kernels take it, advanced in place: the parameter vector ``p``
    (layout ``P_*``), ``theta_e`` (N, 2, R), ``omega_hat`` (N, 2), ``theta_s`` (N, 2, n_s) and ``beta`` (N, 2) (a
    zero-length last axis where unused), the ``bounds`` (N, 3, 2) Me, Ms, M and ``parts`` (N, 4, 2), the step's
    ``s, u_eq, u_sw, u_c``. The references (:mod:`afsmc_gym.kernels.references`) use the same record.

    The compiled entry points take ``tuple(state)`` and name it again inside, as
    :class:`~afsmc_gym.kernels.plant.PlantArrays` (numba types a NamedTuple argument in Python at every call)."""

    p: FloatArray
    theta_e: FloatArray
    omega_hat: FloatArray
    theta_s: FloatArray
    beta: FloatArray
    bounds: FloatArray
    parts: FloatArray


#: The options of the batch kernels (here, in :mod:`~afsmc_gym.kernels.plant` and :mod:`~afsmc_gym.kernels.loop`):
#: compiled without reference counting (numba's ``_nrt=False``) since they allocate nothing (the scratch arrays
#: come from the caller): the reference counts of the array views in the per-env loop cost more than the laws
#: (the plant step: 200 ns per env with them, 83 without).
KERNEL_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "_nrt": False}
_jit = jit(**KERNEL_OPTIONS)


@jit(cache=True, inline="always")
def _active(z: float, lo: float, hi: float, width: float, n: int) -> tuple[int, float]:
    """Sparse memberships of ``n`` uniform sets with shoulders on ``[lo, hi]``: the set ``k`` (weight ``1 - f``)
    and ``k + 1`` (weight ``f``), as ``TriangularPartition.active``."""
    kmax = n - 2
    if z <= lo:
        return 0, 0.0
    if z >= hi:
        return kmax, 1.0
    t = (z - lo) / width
    k = int(t)
    if k > kmax:
        k = kmax
    return k, t - k


@jit(cache=True, inline="always")
def _sumsq(row: FloatArray) -> float:
    """``||row||^2`` with four interleaved partial sums (a sequential sum is bound by the adder's latency)."""
    n = row.shape[0]
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    m = 0
    while m + 4 <= n:
        s0 += row[m] * row[m]
        s1 += row[m + 1] * row[m + 1]
        s2 += row[m + 2] * row[m + 2]
        s3 += row[m + 3] * row[m + 3]
        m += 4
    while m < n:
        s0 += row[m] * row[m]
        m += 1
    return (s0 + s1) + (s2 + s3)


@jit(cache=True, inline="always")
def _sign(v: float) -> float:
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return 0.0


@jit(cache=True, inline="always")
def _contracted(s: float, lam: float, k: float) -> float:
    """``s / alpha(s)`` with ``alpha(s) = 1 - lam exp(-k s^2)`` (3.4)-(3.5)."""
    return s / (1.0 - lam * math.exp(-k * s * s))


@jit(cache=True, inline="always")
def fuzzy_env(
    kind: int,
    o: FloatArray,
    p: FloatArray,
    th: FloatArray,
    om: FloatArray,
    ts: FloatArray,
    beta: FloatArray,
    bnd: FloatArray,
    u: FloatArray,
    parts: FloatArray,
    w: FloatArray,
    idx: NDArray[np.int64],
) -> None:
    """One step of one env of the paper's laws (``kind`` :data:`CSW`, :data:`FSW` or :data:`VUFSW`): ``o`` (14,)
    its observation, ``th`` (2, R) ``theta_e``, ``om`` (2,) ``omega_hat``, ``ts`` (2, n_s) FSW's ``theta_s``,
    ``beta`` (2,) VUFSW's ``beta``, ``bnd`` (3, 2) the bounds Me, Ms, M; writes the torque ``u`` (2,) and
    ``parts`` (4, 2) = ``s, u_eq, u_sw, u_c``, and advances the state in place. ``w`` (32,) and ``idx`` (16,) are
    scratch."""
    dt = p[P_DT]
    proj = p[P_PROJ] != 0.0
    # ---- the 16 active rules of the product basis (4.9)
    lo = p[P_EQ_LO]
    hi = p[P_EQ_HI]
    width = p[P_EQ_W]
    n = int(p[P_EQ_N])
    k0, f0 = _active(o[_X0], lo, hi, width, n)
    k1, f1 = _active(o[_X0 + 1], lo, hi, width, n)
    k2, f2 = _active(o[_X0 + 2], lo, hi, width, n)
    k3, f3 = _active(o[_X0 + 3], lo, hi, width, n)
    st2 = n
    st1 = n * n
    st0 = n * st1
    base = k0 * st0 + k1 * st1 + k2 * st2 + k3
    a0 = 1.0 - f0
    a1 = 1.0 - f1
    a2 = 1.0 - f2
    a3 = 1.0 - f3
    for c in range(N_ACTIVE):
        c0 = (c >> 3) & 1
        c1 = (c >> 2) & 1
        c2 = (c >> 1) & 1
        c3 = c & 1
        x01 = (f0 if c0 else a0) * (f1 if c1 else a1)
        x23 = (f2 if c2 else a2) * (f3 if c3 else a3)
        w[c] = x01 * x23
        idx[c] = base + c0 * st0 + c1 * st1 + c2 * st2 + c3
    nr = th.shape[1]
    # ||theta_ej||^2 of both rows before the step, as one loop with two independent sums: the same sequential sum
    # per row (the same bits), but the two adder chains overlap (each is bound by the adder's latency).
    n2_0 = 0.0
    n2_1 = 0.0
    if proj:
        r0 = th[0]
        r1 = th[1]
        for m in range(nr):
            n2_0 += r0[m] * r0[m]
            n2_1 += r1[m] * r1[m]
    for j in range(_NJ):
        s = o[_DE0 + j] + p[P_LAM1 + j] * o[_E0 + j]
        row = th[j]
        # ---- equivalent control and its projected law
        ue = 0.0
        for c in range(N_ACTIVE):
            ue += row[idx[c]] * w[c]
        # ---- switching part (and its adaptation)
        if kind == CSW:
            usw = p[P_ETA1 + j] * _sign(s) + p[P_K0] * s
        elif kind == FSW:
            z = _contracted(s, p[P_VU_LAM], p[P_VU_K]) if p[P_CONTRACT] != 0.0 else s
            k, f = _active(z, p[P_SW_LO], p[P_SW_HI], p[P_SW_W], int(p[P_SW_N]))
            r = ts[j]
            v0 = r[k]
            v1 = r[k + 1]
            usw = v0 * (1.0 - f) + v1 * f
            g2 = p[P_GAMMA_SW] * s
            dg = dt * g2
            d0 = dg * (1.0 - f)
            d1 = dg * f
            full = 1.0
            cs = 1.0
            if proj:
                n2 = 0.0
                for m in range(r.shape[0]):
                    n2 += r[m] * r[m]
                if n2 > 0.0 and math.sqrt(n2) >= bnd[B_MS, j]:
                    tg = g2 * usw
                    fac = 1.0 - dt * (tg / n2) if tg > 0.0 else 1.0
                    e0 = fac * v0 + d0
                    e1 = fac * v1 + d1
                    new2 = fac * fac * (n2 - (v0 * v0 + v1 * v1)) + (e0 * e0 + e1 * e1)
                    cs = math.sqrt(n2 / new2) if new2 > n2 else 1.0
                    full = fac * cs
            if full != 1.0 or cs != 1.0:
                for m in range(r.shape[0]):
                    r[m] = r[m] * full
                r[k] = r[k] + d0 * cs
                r[k + 1] = r[k + 1] + d1 * cs
            else:
                r[k] = v0 + d0
                r[k + 1] = v1 + d1
        else:
            z = _contracted(s, p[P_VU_LAM], p[P_VU_K])
            k, f = _active(z, p[P_SW_LO], p[P_SW_HI], p[P_SW_W], int(p[P_SW_N]))
            phi = p[P_TS0 + k] * (1.0 - f) + p[P_TS0 + k + 1] * f
            b = beta[j]
            usw = b * phi
            raw = p[P_GAMMA_SW] * s * phi
            if proj and abs(b) >= bnd[B_M, j] and _sign(b) * raw > 0.0:
                raw = 0.0
            beta[j] = b + dt * raw
        uc = om[j] if p[P_OMEGA] != 0.0 else 0.0
        u[j] = ue + usw + uc
        parts[0, j] = s
        parts[1, j] = ue
        parts[2, j] = usw
        parts[3, j] = uc
        # theta_e (4.18)/(4.29): g = gamma1 s xi, theta' g = gamma1 s u_eq
        g = p[P_GAMMA1] * s
        dg = dt * g
        n2 = n2_0 if j == 0 else n2_1
        at = proj and n2 > 0.0 and math.sqrt(n2) >= bnd[B_ME, j]
        if at:
            tg = g * ue
            fac = 1.0 - dt * (tg / n2) if tg > 0.0 else 1.0
            act2 = 0.0
            new2 = 0.0
            for c in range(N_ACTIVE):
                v = row[idx[c]]
                e = fac * v + w[c] * dg
                act2 += v * v
                new2 += e * e
            grown = fac * fac * (n2 - act2) + new2
            cs = math.sqrt(n2 / grown) if grown > n2 else 1.0
            full = fac * cs
            for c in range(N_ACTIVE):  # from the active entries' values before the row is scaled
                w[N_ACTIVE + c] = row[idx[c]] * full + w[c] * dg * cs
            if full != 1.0:
                for m in range(nr):
                    row[m] = row[m] * full
            for c in range(N_ACTIVE):
                row[idx[c]] = w[N_ACTIVE + c]
        else:
            for c in range(N_ACTIVE):
                row[idx[c]] = row[idx[c]] + w[c] * dg
        if p[P_OMEGA] != 0.0:
            om[j] = om[j] + (dt * p[P_GAMMA]) * s


@jit(cache=True, inline="always")
def reference_law(
    kind: int,
    o: FloatArray,
    p: FloatArray,
    th: FloatArray,
    om: FloatArray,
    ts: FloatArray,
    beta: FloatArray,
    bnd: FloatArray,
    u: FloatArray,
    parts: FloatArray,
    w: FloatArray,
    idx: NDArray[np.int64],
) -> None:
    """:func:`afsmc_gym.kernels.references.reference_env` (``kind`` >= :data:`REFERENCE_KIND0`) with
    :func:`fuzzy_env`'s arguments: the integral in ``om``'s place, the observer's memory in ``ts``'s."""
    reference_env(kind, o, p, om, ts, u, parts)


@jit(cache=True, inline="always")
def controller_env(
    kind: int,
    o: FloatArray,
    p: FloatArray,
    th: FloatArray,
    om: FloatArray,
    ts: FloatArray,
    beta: FloatArray,
    bnd: FloatArray,
    u: FloatArray,
    parts: FloatArray,
    w: FloatArray,
    idx: NDArray[np.int64],
) -> None:
    """One step of one env of any kind: :func:`reference_law` for the references, else :func:`fuzzy_env`."""
    if kind >= REFERENCE_KIND0:  # the model-based references: afsmc_gym.kernels.references
        reference_law(kind, o, p, th, om, ts, beta, bnd, u, parts, w, idx)
        return
    fuzzy_env(kind, o, p, th, om, ts, beta, bnd, u, parts, w, idx)


@_jit
def first_non_finite(obs: FloatArray) -> int:
    """The flat index of the first non-finite entry of ``obs``, or -1."""
    m = obs.shape[1]
    for i in range(obs.shape[0]):
        for j in range(m):
            if not math.isfinite(obs[i, j]):
                return i * m + j
    return -1


@_jit
def controller_batch(kind: int, obs: FloatArray, state: ArrayTuple, u: FloatArray, w: FloatArray, idx: IntArray) -> int:
    """:func:`controller_step`, compiled: ``state`` is ``tuple(ctrl)`` (:class:`ControllerState`)."""
    bad = first_non_finite(obs)
    if bad >= 0:
        return bad
    ctrl = ControllerState(*state)
    p, theta_e, omega_hat, theta_s = ctrl.p, ctrl.theta_e, ctrl.omega_hat, ctrl.theta_s
    beta, bounds, parts = ctrl.beta, ctrl.bounds, ctrl.parts
    for i in range(obs.shape[0]):
        controller_env(
            kind, obs[i], p, theta_e[i], omega_hat[i], theta_s[i], beta[i], bounds[i], u[i], parts[i], w, idx
        )
    return -1


def controller_step(
    kind: int, obs: FloatArray, ctrl: ControllerState, u: FloatArray, w: FloatArray, idx: IntArray
) -> int:
    """One controller step for the N envs of ``obs`` (N, 14): torques into ``u`` (N, 2), the state ``ctrl``
    (:class:`ControllerState`, or a plain tuple of the same arrays) advanced in place; ``w`` (32,) and ``idx``
    (16,) are scratch.

    Returns -1, or, if an observation is not finite, the flat index of the first such entry (and then nothing
    is changed)."""
    return controller_batch(kind, obs, tuple(ctrl), u, w, idx)  # type: ignore[no-any-return]
