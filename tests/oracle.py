"""Dense numpy forms of the controllers' laws: the oracle the compiled kernels (afsmc_gym.kernels) are checked
against. Slow and obvious on purpose: the full 81-rule basis, the full switching memberships, the projection as
the paper writes it."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.config import ControllerConfig, CSWConfig, FSWConfig
from afsmc_gym.fuzzy import contracted_input, equivalent_control_basis, switching_partition

FloatArray = NDArray[np.float64]


def project_vector(theta: ArrayLike, g: ArrayLike, bound: ArrayLike) -> FloatArray:
    """Projected update of (4.18)/(4.29) for a vector estimate.

    ``theta`` and the raw update ``g`` have shape ``(..., n)``, ``bound`` broadcasts against ``(...)``.
    Returns ``g - theta theta' g / ||theta||^2`` where ``||theta|| >= bound`` and ``theta' g > 0``, else ``g``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    g = np.asarray(g, dtype=np.float64)
    tg = np.einsum("...j,...j->...", theta, g)
    nrm2 = np.einsum("...j,...j->...", theta, theta)
    active = (np.sqrt(nrm2) >= bound) & (tg > 0) & (nrm2 > 0)
    c = np.where(active, tg / np.where(nrm2 > 0, nrm2, 1.0), 0.0)
    return g - c[..., None] * theta


def projected_euler_step(theta: ArrayLike, g: ArrayLike, bound: ArrayLike, dt: float) -> FloatArray:
    """One explicit-Euler step of the projected law (4.18)/(4.29).

    ``theta + dt * project_vector(theta, g, bound)``, except that a row starting on or outside its bound
    (``||theta|| >= bound``) never ends with a larger norm: it is then scaled back to ``||theta||``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    new = theta + dt * project_vector(theta, g, bound)
    nrm2 = np.einsum("...j,...j->...", theta, theta)
    new2 = np.einsum("...j,...j->...", new, new)
    at = (np.sqrt(nrm2) >= bound) & (nrm2 > 0) & (new2 > nrm2)
    scale = np.sqrt(np.where(at, nrm2, 1.0) / np.where(at, new2, 1.0))
    return np.where(at[..., None], new * scale[..., None], new)


def dense_step(
    config: ControllerConfig,
    state: dict[str, FloatArray],
    obs: FloatArray,
    bounds: dict[str, FloatArray] | None = None,
    *,
    dt: float,
) -> tuple[FloatArray, dict[str, FloatArray], dict[str, FloatArray]]:
    """The control law and one Euler step of the adaptation laws for observations ``obs`` (N, 14) from the
    estimates ``state`` (``internals()``): ``(u (N, 2), new state, parts)`` with parts ``s``, ``u_eq``, ``u_sw``,
    ``u_c``. ``bounds`` may give per-env bounds (N, 2) for "Me", "Ms", "M"."""
    c = config
    b = {"Me": np.array(c.Me), **({"Ms": np.array(c.Ms)} if isinstance(c, FSWConfig) else {})}
    if hasattr(c, "M"):
        b["M"] = np.array(c.M)  # type: ignore[attr-defined]
    b.update(bounds or {})
    xi_basis = equivalent_control_basis(c.eq_universe, c.eq_sets)
    s = obs[:, 6:8] + np.array(c.lam) * obs[:, 4:6]
    xi = xi_basis(obs[:, 0:4])  # (N, 81)
    th = state["theta_e"]
    u_eq = np.einsum("nij,nj->ni", th, xi)
    new = {"theta_e": projected_euler_step(th, c.gamma1 * s[..., None] * xi[:, None, :], b["Me"], dt)}
    om = state["omega_hat"]
    if isinstance(c, CSWConfig):
        u_sw = np.array(c.eta) * np.sign(s) + c.k0 * s
        u_c = om if c.csw_omega_hat else np.zeros_like(s)
        new["omega_hat"] = om + dt * c.gamma * s if c.csw_omega_hat else om
    elif isinstance(c, FSWConfig):
        sw = switching_partition(c.sw_universe, len(c.theta_s0))
        z = contracted_input(s, c.vu_lambda, c.vu_k) if c.fsw_contracted_input else s
        mu = sw.membership(z)  # (N, 2, 7)
        ts = state["theta_s"]
        u_sw = np.einsum("nij,nij->ni", ts, mu)
        u_c = om
        new["theta_s"] = projected_euler_step(ts, c.gamma2 * s[..., None] * mu, b["Ms"], dt)
        new["omega_hat"] = om + dt * c.gamma * s
    else:
        sw = switching_partition(c.sw_universe, len(c.theta_s0))  # type: ignore[attr-defined]
        mu = sw.membership(contracted_input(s, c.vu_lambda, c.vu_k))  # type: ignore[attr-defined]
        phi = mu @ np.array(c.theta_s0)  # type: ignore[attr-defined]
        beta = state["beta"]
        u_sw = beta * phi
        u_c = om
        raw = c.gamma3 * s * phi  # type: ignore[attr-defined]
        if c.projection:
            raw = np.where((np.abs(beta) >= b["M"]) & (np.sign(beta) * raw > 0), 0.0, raw)
        new["beta"] = beta + dt * raw
        new["omega_hat"] = om + dt * c.gamma * s
    if not c.projection:
        new["theta_e"] = th + dt * c.gamma1 * s[..., None] * xi[:, None, :]
        if "theta_s" in new:
            new["theta_s"] = state["theta_s"] + dt * c.gamma2 * s[..., None] * mu  # type: ignore[attr-defined]
    u = u_eq + u_sw + u_c
    return u, new, {"s": s, "u_eq": u_eq, "u_sw": u_sw, "u_c": u_c}


class NoCacheLocator:
    """A numba cache locator that never finds a place: a process without any writable cache location."""

    @classmethod
    def from_function(cls, py_func: object, py_file: str) -> None:
        return None
