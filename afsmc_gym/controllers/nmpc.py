"""Nonlinear MPC on the nominal model (CasADi): ``NMPC``, offset-free by an estimated disturbance, and the plain
form ``NMPC-plain``. Needs the optional extra ``[mpc]`` (``pip install -e '.[mpc]'``); the package imports without
it, and building an NMPC without CasADi raises ``ImportError`` naming the extra.

Every ``period`` seconds (10 ms by default, ten periods of the 1 ms env: it acts like the agents) the controller
solves, from the observed state ``x_0`` (single shooting, decision variables the torques ``u_0 .. u_{N-1}``)::

    min  T sum_{k=1..N} w_k [ sum_i q_i e_i(k)^2 + qd_i de_i(k)^2 ] + T r sum_{k=0..N-1} |u_k|^2
    s.t. x_{k+1} = RK4^m(x_k, u_k, d_hat; T)    (the nominal model (5.1)-(5.2), m RK4 steps per period T)
         |u_k,i| <= u_max

with ``e(k) = y_d(t_0 + k T) - y(k)``, ``de(k)`` likewise, ``w_k = 1`` except ``w_N = terminal``. The reference
ahead is not in the observation: it is extrapolated from the observed ``y_d``, ``dy_d``, ``ddy_d`` to second
order (``y_d(t_0 + tau) ~ y_d + dy_d tau + ddy_d tau^2 / 2``), which a fair policy can do. The first torque is
applied and held for the period; the next solve is warm-started from the previous solution shifted by one period.

Offset-free (``observer = True``): the acceleration disturbance ``d`` is an augmented state, constant over the
horizon (``d_{k+1} = d_k``), estimated at every env step (every ``dt``, not only every period) by the disturbance
observer of :mod:`afsmc_gym.controllers.references`' CTC: ``d_raw = (dq - dq_prev) / dt - M_n^{-1}(u_prev - C_n
dq_prev)`` filtered by ``d_hat <- d_hat + alpha (d_raw - d_hat)``, ``alpha = 1 - exp(-L dt)``. ``NMPC-plain``
predicts with ``d = 0``.

Solver set-ups (``solver``):

- ``"gn-active"`` (the default): Gauss-Newton SQP on the least-squares form of the cost: the residuals and their
  Jacobian from one CasADi function, the box-constrained QP ``min 1/2 dU' J'J dU + (J'r)' dU`` by the block
  principal pivoting of :func:`box_qp` in numpy, at most ``max_iter`` iterations per solve (1: the real-time
  iteration);
- ``"gn-qrqp"``, ``"gn-osqp"``: the same QPs by CasADi's ``qrqp`` or OSQP (``conic``);
- ``"sqp-qrqp"``, ``"sqp-osqp"``: CasADi's ``sqpmethod`` with the exact, regularised Hessian;
- ``"ipopt"``: Ipopt, at most ``max_iter`` iterations, warm-started with the shifted primal and bound multipliers.

``codegen = True`` compiles the functions to C with gcc first (``Function.generate`` or ``generate_dependencies``;
cached by content under the user cache folder). Every solve's wall time, status and iteration count are kept
(:attr:`NMPCController.solve_log`); ``benchmarks/bench_policies.py`` measures them, ``docs/references.md`` gives
the set-up chosen and why.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.config import NMPCConfig
from afsmc_gym.controllers.base import PolicyBase
from afsmc_gym.typing import FloatArray
from afsmc_gym.validation import check_number

__all__ = ["MPC_EXTRA_HINT", "NMPCController", "SolveRecord", "box_qp", "casadi_available"]


#: What to install for NMPC.
MPC_EXTRA_HINT = "NMPC needs CasADi, the optional extra [mpc]: pip install -e '.[mpc]' (or pip install casadi)"


def casadi_available() -> bool:
    """True when CasADi can be imported (checked without importing it)."""
    import importlib.util

    return importlib.util.find_spec("casadi") is not None


def _casadi() -> Any:
    try:
        import casadi
    except ImportError as exc:
        raise ImportError(MPC_EXTRA_HINT) from exc
    return casadi


class SolveRecord:
    """Per-solve statistics of an NMPC: wall time (s), whether the solver reported success, its iterations and
    return status, as parallel lists."""

    def __init__(self) -> None:
        self.seconds: list[float] = []
        self.success: list[bool] = []
        self.iterations: list[int] = []
        self.status: list[str] = []

    def add(self, seconds: float, stats: dict[str, Any]) -> None:
        self.seconds.append(seconds)
        self.success.append(bool(stats.get("success", False)))
        self.iterations.append(int(stats.get("iter_count", -1)))
        self.status.append(str(stats.get("return_status", "")))

    def __len__(self) -> int:
        return len(self.seconds)

    def clear(self) -> None:
        for v in (self.seconds, self.success, self.iterations, self.status):
            v.clear()


def _rk4_model(ca: Any, a: tuple[float, ...]) -> Any:
    """The continuous nominal dynamics ``xdot = f(x, u, d)`` of (5.1)-(5.2) as CasADi SX expressions."""
    a1, a2, a3, a4 = a

    def f(x: Any, u: Any, d: Any) -> Any:
        s, c = ca.sin(x[2]), ca.cos(x[2])
        m11 = a1 + 2 * a3 * c + 2 * a4 * s
        m12 = a2 + a3 * c + a4 * s
        m22 = a2
        h = a3 * s - a4 * c
        r1 = u[0] - (-h * x[3] * x[1] - h * (x[1] + x[3]) * x[3])
        r2 = u[1] - h * x[1] * x[1]
        det = m11 * m22 - m12 * m12
        qdd1 = (m22 * r1 - m12 * r2) / det + d[0]
        qdd2 = (m11 * r2 - m12 * r1) / det + d[1]
        return ca.vertcat(x[1], qdd1, x[3], qdd2)

    return f


def box_qp(
    h: FloatArray, g: FloatArray, lo: FloatArray, hi: FloatArray, max_iter: int = 200
) -> tuple[FloatArray, bool]:
    """``argmin 1/2 x' h x + g' x`` subject to ``lo <= x <= hi`` for a positive definite ``h``, by block principal
    pivoting (Judice and Pires, 1994, for the box): the free entries solve the reduced system with the others on
    their bounds; every free entry beyond a bound and every bound entry whose multiplier has the wrong sign
    swaps, until none does (the KKT conditions hold). When three block swaps in a row fail to lower the number
    of infeasible entries, only the last infeasible entry swaps (Murty's rule, which terminates) until the count
    drops below its best. Returns ``(x, converged)``; without convergence within ``max_iter`` swaps, the last
    iterate clipped to the box."""
    n = g.shape[0]
    at_lo = np.zeros(n, dtype=bool)
    at_hi = np.zeros(n, dtype=bool)
    x = np.empty(n)
    best, stalls = n + 1, 0
    for _ in range(max_iter):
        free = ~(at_lo | at_hi)
        x[at_lo] = lo[at_lo]
        x[at_hi] = hi[at_hi]
        if free.any():
            rhs = -g[free]
            if not free.all():
                rhs = rhs - h[np.ix_(free, ~free)] @ x[~free]
            x[free] = np.linalg.solve(h[np.ix_(free, free)], rhs)
        grad = h @ x + g
        below = free & (x < lo)
        above = free & (x > hi)
        wrong_lo = at_lo & (grad < 0.0)  # the bound pushes the wrong way: release it
        wrong_hi = at_hi & (grad > 0.0)
        bad = below | above | wrong_lo | wrong_hi
        count = int(bad.sum())
        if count == 0:
            return x, True
        if count < best:
            best, stalls = count, 0
        else:
            stalls += 1
        if stalls >= 3:  # Murty's single swap of the last infeasible entry
            k = int(np.flatnonzero(bad)[-1])
            one = np.zeros(n, dtype=bool)
            one[k] = True
            below, above, wrong_lo, wrong_hi = below & one, above & one, wrong_lo & one, wrong_hi & one
        at_lo = (at_lo & ~wrong_lo) | below
        at_hi = (at_hi & ~wrong_hi) | above
    return np.clip(x, lo, hi), False


class _GaussNewton:
    """Gauss-Newton SQP on ``min |r(U; p)|^2, |U| <= u_max``: per iteration the QP
    ``min 1/2 dU' (J'J) dU + (J'r)' dU`` within the bounds, solved by ``qp``, and ``U <- U + dU``; at most
    ``max_iter`` iterations (1: the real-time iteration), fewer when the step's largest entry is below 1e-6 N*m.
    Called like an ``nlpsol`` (``x0``, ``p``, ``lbx``, ``ubx`` -> ``x``, ``lam_x``), with :meth:`stats`."""

    def __init__(self, fn: Any, qp: Any, max_iter: int, u_max: float) -> None:
        self.fn, self.qp, self.max_iter, self.u_max = fn, qp, max_iter, u_max
        self._stats: dict[str, Any] = {}

    def __call__(self, *, x0: FloatArray, p: FloatArray, lbx: float, ubx: float, **_: Any) -> dict[str, Any]:
        u = np.clip(np.asarray(x0, dtype=np.float64), lbx, ubx)
        ok = True
        it = 0
        lam = np.zeros_like(u)
        for it in range(1, self.max_iter + 1):  # noqa: B007  (the count is reported)
            r, j = self.fn(u, p)
            r = np.asarray(r).ravel()
            j = np.asarray(j)
            hess, grad = j.T @ j, j.T @ r
            if self.qp is None:
                du, converged = box_qp(hess, grad, lbx - u, ubx - u)
                ok = ok and converged
                lam = hess @ du + grad
            else:
                sol = self.qp(h=hess, g=grad, lbx=lbx - u, ubx=ubx - u, x0=np.zeros_like(u))
                ok = ok and bool(self.qp.stats().get("success", False))
                du = np.asarray(sol["x"]).ravel()
                lam = np.asarray(sol["lam_x"]).ravel()
            u = np.clip(u + du, lbx, ubx)
            if np.abs(du).max() < 1e-6:
                break
        self._stats = {"success": ok, "iter_count": it, "return_status": "ok" if ok else "qp failed"}
        return {"x": u, "lam_x": lam}

    def stats(self) -> dict[str, Any]:
        return self._stats


def _cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / "afsmc_gym" / "nmpc"


class NMPCController(PolicyBase):
    """Nonlinear MPC (see the module docstring); knob ``r`` (the torque weight). SB3's predict protocol on
    ``(14,)`` or ``(N, 14)`` observations, one warm start, observer and held torque per env; ``fair = True``.

    Built with ``dt``, the env's control period; ``config.period`` must be a whole number of them.
    """

    config_class: ClassVar[type[NMPCConfig]] = NMPCConfig
    config: NMPCConfig
    name: ClassVar[str] = "NMPC"

    def _setup(self) -> None:
        ca = _casadi()  # without CasADi: the ImportError naming the extra
        config, dt = self.config, self.dt
        ratio = config.period / dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(
                f"NMPCConfig.period ({config.period} s) must be a whole number of the env's control period ({dt} s)"
            )
        #: Env steps per solve: the torque is held over them.
        self.hold = round(ratio)
        self._alpha = 1.0 - math.exp(-config.observer_bandwidth * dt) if config.observer else 0.0
        self._a = np.array(config.model)
        self.solve_log = SolveRecord()
        self._solver = self._build_solver(ca)

    # ------------------------------------------------------------------ the optimal control problem
    def _problem(self, ca: Any) -> dict[str, Any]:
        c = self.config
        n, m, period = c.horizon, c.model_substeps, c.period
        f = _rk4_model(ca, c.model)
        x0 = ca.SX.sym("x0", 4)
        ref = ca.SX.sym("ref", 6)
        d = ca.SX.sym("d", 2)
        u_all = ca.SX.sym("U", 2 * n)
        h = period / m
        x = x0
        res = []
        for k in range(n):
            u = u_all[2 * k : 2 * k + 2]
            for _ in range(m):
                k1 = f(x, u, d)
                k2 = f(x + h / 2 * k1, u, d)
                k3 = f(x + h / 2 * k2, u, d)
                k4 = f(x + h * k3, u, d)
                x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            tau = (k + 1) * period
            yd = ref[0:2] + ref[2:4] * tau + 0.5 * ref[4:6] * tau**2
            dyd = ref[2:4] + ref[4:6] * tau
            e = yd - ca.vertcat(x[0], x[2])
            de = dyd - ca.vertcat(x[1], x[3])
            w = c.terminal if k == n - 1 else 1.0
            res += [
                math.sqrt(w * c.q[0]) * e[0],
                math.sqrt(w * c.q[1]) * e[1],
                math.sqrt(w * c.qd[0]) * de[0],
                math.sqrt(w * c.qd[1]) * de[1],
                math.sqrt(c.r) * u[0],
                math.sqrt(c.r) * u[1],
            ]
        r = math.sqrt(period) * ca.vertcat(*res)
        return {"x": u_all, "p": ca.vertcat(x0, ref, d), "f": ca.sumsqr(r), "r": r}

    def _options(self) -> tuple[str, dict[str, Any]]:
        c = self.config
        if c.solver == "ipopt":
            return "ipopt", {
                "print_time": False,
                "ipopt.print_level": 0,
                "ipopt.sb": "yes",
                "ipopt.max_iter": c.max_iter,
                "ipopt.warm_start_init_point": "yes",
                "ipopt.tol": 1e-6,
                "ipopt.bound_relax_factor": 0.0,  # the torque bounds hold exactly, not relaxed by 1e-8
            }
        qp = c.solver.split("-", 1)[1]
        qp_options: dict[str, Any] = (
            {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}
            if qp == "qrqp"
            else {"osqp": {"verbose": False}, "error_on_fail": False}
        )
        return "sqpmethod", {
            "qpsol": qp,
            "qpsol_options": qp_options,
            "max_iter": c.max_iter,
            "print_time": False,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "hessian_approximation": "exact",
            "convexify_strategy": "regularize",
            "error_on_fail": False,
        }

    def _build_solver(self, ca: Any) -> Any:
        nlp = self._problem(ca)
        if self.config.solver.startswith("gn-"):
            return self._gauss_newton(ca, nlp)
        plugin, opts = self._options()
        problem = {k: nlp[k] for k in ("x", "p", "f")}
        if not self.config.codegen:
            return ca.nlpsol("nmpc", plugin, problem, opts)
        probe = ca.nlpsol("nmpc", plugin, problem, opts)
        lib = self._compiled(probe.generate_dependencies)
        return probe if lib is None else ca.nlpsol("nmpc", plugin, lib, opts)

    def _gauss_newton(self, ca: Any, nlp: dict[str, Any]) -> _GaussNewton:
        """The Gauss-Newton SQP: the residuals and their Jacobian as one CasADi function (compiled to C with
        ``codegen``), the box-constrained QP by ``conic``."""
        c = self.config
        nu = nlp["x"].shape[0]
        fn = ca.Function("nmpc_rj", [nlp["x"], nlp["p"]], [nlp["r"], ca.jacobian(nlp["r"], nlp["x"])])
        if c.codegen:
            lib = self._compiled(lambda name: fn.generate(name))
            if lib is not None:
                fn = ca.external("nmpc_rj", lib)
        qp_name = c.solver.split("-", 1)[1]
        if qp_name == "active":
            return _GaussNewton(fn, None, c.max_iter, c.u_max)
        qp_opts: dict[str, Any] = (
            {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}
            if qp_name == "qrqp"
            else {"osqp": {"verbose": False, "eps_abs": 1e-8, "eps_rel": 1e-8}, "error_on_fail": False}
        )
        qp = ca.conic("nmpc_qp", qp_name, {"h": ca.Sparsity.dense(nu, nu), "a": ca.Sparsity(0, nu)}, qp_opts)
        return _GaussNewton(fn, qp, c.max_iter, c.u_max)

    def _compiled(self, generate: Any) -> str | None:
        """C code from ``generate(file_name)`` (CasADi writes it into the working directory) compiled with gcc
        into a shared library, cached by the source's content (a first build takes minutes: the Jacobian of the
        single-shooting residuals is a large expression); returns its path, or None (with a warning) when there is
        no gcc, and the caller uses CasADi's virtual machine instead."""
        import tempfile
        import warnings

        gcc = shutil.which("gcc")
        if gcc is None:
            warnings.warn(
                "NMPCConfig.codegen: no gcc on the PATH; the NMPC runs its functions in CasADi's virtual machine "
                "(slower, the same numbers to rounding)",
                RuntimeWarning,
                stacklevel=3,
            )
            return None
        folder = _cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            cwd = os.getcwd()
            os.chdir(tmp)
            try:
                generate("nmpc_gen.c")
            finally:
                os.chdir(cwd)
            src = Path(tmp) / "nmpc_gen.c"
            digest = hashlib.sha256(src.read_bytes()).hexdigest()[:16]
            lib = folder / f"nmpc_{digest}.so"
            if not lib.exists():
                out = Path(tmp) / "nmpc_gen.so"
                subprocess.run([gcc, "-fPIC", "-shared", "-O2", str(src), "-o", str(out)], check=True)
                os.replace(out, lib)
        return str(lib)

    # ------------------------------------------------------------------ state
    @property
    def num_envs(self) -> int | None:
        """Batch size the state is allocated for (None until the first call after a reset without num_envs)."""
        return self._num_envs

    def reset(self, num_envs: int | None = None) -> None:
        """Every env back to its initial state (no warm start, no estimate); clears the history."""
        if num_envs is not None:
            check_number(num_envs, "num_envs", integer=True, minimum=1, allow_str=False, type_error=ValueError)
            self._allocate(int(num_envs))
        else:
            self._num_envs = None
        if self.history is not None:
            self.history.clear()

    def _allocate(self, n: int) -> None:
        h = self.config.horizon
        self._num_envs = n
        self._count = np.zeros(n, dtype=np.int64)
        self._u = np.zeros((n, 2))
        self._warm = np.zeros((n, 2 * h))
        self._lam = np.zeros((n, 2 * h))
        self._prev = np.zeros((n, 4))
        self._primed = np.zeros(n, dtype=bool)
        self._d = np.zeros((n, 2))

    def reset_envs(self, envs: ArrayLike) -> None:
        """Reset some envs: a boolean mask of shape ``(N,)`` or integer indices."""
        if self._num_envs is None:
            return
        sel = np.asarray(envs)
        idx = np.flatnonzero(sel) if sel.dtype == bool else np.atleast_1d(sel).astype(np.intp)
        for arr in (self._count, self._u, self._warm, self._lam, self._prev, self._d):
            arr[idx] = 0
        self._primed[idx] = False

    @property
    def d_hat(self) -> FloatArray:
        """The disturbance estimate per env, (N, 2) (a copy)."""
        return self._d.copy()

    # ------------------------------------------------------------------ protocol
    def _control(self, obs: FloatArray, starts: NDArray[np.bool_] | None) -> FloatArray:
        """One control step (``predict``/``act`` of :class:`PolicyBase`) on ``(N, 14)`` observations: a solve every
        ``hold`` calls per env, the held torque in between."""
        n = obs.shape[0]
        self._batch(n, starts)
        if not np.isfinite(obs).all():
            raise ValueError(
                f"the observation must be finite; non-finite entries at {np.argwhere(~np.isfinite(obs)).tolist()[:10]}"
            )
        for i in range(n):
            self._step(i, obs[i])
        u = self._u.copy()
        if self.history is not None:
            self.history.append({"u": u, "d_hat": self._d.copy()})
        return u

    def _observe(self, i: int, o: FloatArray) -> None:
        """The disturbance observer's step: the law of :mod:`afsmc_gym.kernels.references`' CTC, in Python floats
        (with libm's sine and cosine) since it runs at every env step, between the solves."""
        x = o[0:4]
        if self._alpha > 0.0 and self._primed[i]:
            xp = self._prev[i]
            a1, a2, a3, a4 = self.config.model
            sn, cs = math.sin(float(xp[2])), math.cos(float(xp[2]))
            m12 = a2 + a3 * cs + a4 * sn
            m11 = a1 + 2.0 * a3 * cs + 2.0 * a4 * sn
            h = a3 * sn - a4 * cs
            v1, v2 = float(xp[1]), float(xp[3])
            u = self._u[i]
            r1 = float(u[0]) + h * v2 * v1 + h * (v1 + v2) * v2
            r2 = float(u[1]) - h * v1 * v1
            det = m11 * a2 - m12 * m12
            d = self._d[i]
            alpha = self._alpha
            d[0] += alpha * ((float(o[1]) - v1) / self.dt - (a2 * r1 - m12 * r2) / det - d[0])
            d[1] += alpha * ((float(o[3]) - v2) / self.dt - (m11 * r2 - m12 * r1) / det - d[1])
        self._prev[i] = x
        self._primed[i] = True

    def _step(self, i: int, o: FloatArray) -> None:
        self._observe(i, o)
        if self._count[i] % self.hold == 0:
            self._solve(i, o)
        self._count[i] += 1

    def _solve(self, i: int, o: FloatArray) -> None:
        c = self.config
        p = np.concatenate([o[0:4], o[8:14], self._d[i]])
        w = self._warm[i]
        shifted = np.concatenate([w[2:], w[-2:]])
        args: dict[str, Any] = {"x0": shifted, "p": p, "lbx": -c.u_max, "ubx": c.u_max}
        if c.solver == "ipopt":
            args["lam_x0"] = np.concatenate([self._lam[i][2:], self._lam[i][-2:]])
        t0 = time.perf_counter()
        try:
            sol = self._solver(**args)
        except np.linalg.LinAlgError:  # the box QP met a singular system: the same failure as a non-finite one
            sol = None
        seconds = time.perf_counter() - t0
        self.solve_log.add(seconds, self._solver.stats())
        u_opt = np.full(2, np.nan) if sol is None else np.asarray(sol["x"], dtype=np.float64).ravel()
        if not np.isfinite(u_opt).all():
            # the solve failed on this env (e.g. an overflow on a perturbed plant): hand on a non-finite torque,
            # which the runners record as the run's divergence, as the compiled loop does for the other
            # controllers; the warm start stays the last finite solution
            self._u[i] = np.full(2, np.nan)
            return
        self._warm[i] = u_opt
        self._lam[i] = np.asarray(sol["lam_x"], dtype=np.float64).ravel()
        self._u[i] = np.clip(u_opt[0:2], -c.u_max, c.u_max)

    def __repr__(self) -> str:
        return f"NMPCController(config={self.config!r}, num_envs={self._num_envs})"
