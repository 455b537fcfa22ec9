"""The clairvoyant bound: the least IAE (or ITAE) that any controller could reach on the paper's scenario within
per-joint ISV budgets, by open-loop optimal control with the true plant and the known disturbance.

For budgets ``B = (B1, B2)`` and joint weights ``w = (w1, w2)`` the optimal-control problem is

    minimise    w1 J1 + w2 J2,        J_i = IAE_i = int_0^T |e_i| dt   (or ITAE_i = int_0^T t |e_i| dt)
    subject to  x(0) = [1, 0, 1, 0],  x' = f(x, u, D(t))          the plant (5.1)-(5.3), true parameters
                u(t) = u_k on [k P, (k + 1) P)                    the torque held over each control period P
                ISV_i = int_0^T u_i^2 dt <= B_i,   |u_i| <= u_max  (the env's torque limit, 100 N*m)

with ``e = y_d - y``, ``y_d = sin t`` and the square-wave ``D(t)`` of section 5, known in advance. It is written as
a nonlinear programme by direct multiple shooting (CasADi, solved by Ipopt): the decision variables are the state
at every control period's start, the torque of every period, and a slack ``s`` for every plant step's error. Each
shooting interval is ``P / h`` steps of the env's own classical RK4 (``h`` = 1 ms, the disturbance at the step's
midpoint as the env samples a piecewise-constant signal), so the NLP's plant is the env's plant. ``|e|`` is not
smooth; it is replaced exactly by slacks: ``e <= s`` and ``-e <= s`` at every plant step, and the integrals are
the env's trapezoid rule over the slacks, ``IAE_i = h/2 sum_k (s_k + s_(k+1))``; at the optimum ``s = |e|``.
``ISV_i = P sum_k u_ik^2`` is exact for a held torque, as in the env.

Every solution is then checked on the env itself (:func:`score_on_env`): the torque sequence is played, held over
each period, on ``TwoLinkTracking-v0`` at its 1 ms plant step and scored with the project's indices; the reported
bound is that env-scored value, and the budgets are checked on it too. An NLP optimum is local: the bound is the
least IAE the solver found (an achievable trajectory), so it is an upper estimate of the true infimum, and no
causal controller acting every ``P`` can do better than the true infimum. Controllers that act every 1 ms (the
paper's) have a finer torque than the bound's ``P`` = 10 ms; the front says so beside them.

CasADi is the optional extra ``[mpc]``: ``pip install 'afsmc-gym[mpc]'``. Importing this module does not need it.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs.task import PAPER_INITIAL_STATE
from afsmc_gym.signals import paper_disturbance, paper_reference
from afsmc_gym.typing import FloatArray
from afsmc_gym.validation import check_number, whole_steps
from afsmc_gym.vocabulary import JOINTS

__all__ = [
    "BOUND_INDICES",
    "BoundProblem",
    "BoundSolution",
    "BoundTable",
    "HeldTorque",
    "PointFloor",
    "RecedingHorizon",
    "RecedingSolution",
    "require_casadi",
    "score_on_env",
    "score_on_env_at",
    "solve_bound",
    "solve_grid",
]


#: The indices the bound can minimise.
BOUND_INDICES = ("IAE", "ITAE")
#: The env's torque limit (N*m), ``TaskSpec.max_torque``: the bound's input bounds.
MAX_TORQUE = 100.0
#: The Ipopt return statuses that count as converged.
CONVERGED = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})


def require_casadi() -> Any:
    """The ``casadi`` module, or ``ImportError`` saying which extra to install."""
    try:
        import casadi
    except ImportError as exc:
        raise ImportError(
            "the clairvoyant bound needs CasADi, which is not installed: pip install 'afsmc-gym[mpc]' "
            "(or pip install casadi)"
        ) from exc
    return casadi


@dataclass
class BoundSolution:
    """One solve of the bound: the problem, Ipopt's statistics, the optimal torques and their scores.

    ``predicted`` are the NLP's own indices of the solution (the RK4 states of the NLP, ``|e|`` itself, not the
    slacks); ``env`` the indices of the torque sequence played on the env (the reported bound). Both map joint ->
    index -> value.
    """

    horizon: float
    control_period: float
    index: str
    budgets: tuple[float, float]
    weights: tuple[float, float]
    status: str
    success: bool
    iterations: int
    solve_seconds: float
    u: FloatArray
    predicted: dict[str, dict[str, float]]
    env: dict[str, dict[str, float]] = field(default_factory=dict)
    #: RK4 steps per control period inside the NLP (the env's plant is always 1 ms).
    nlp_substeps: int = 1
    #: Why the env could not score the solution (its torques make the plant diverge), or None.
    env_error: str | None = None

    @property
    def converged(self) -> bool:
        """Whether Ipopt reports convergence (:data:`CONVERGED`)."""
        return self.status in CONVERGED

    def within_budgets(self, rtol: float = 1e-6) -> bool:
        """Whether the env-scored ISV of each joint is within its budget (relative tolerance ``rtol``)."""
        return all(self.env[j]["ISV"] <= b * (1.0 + rtol) for j, b in zip(JOINTS, self.budgets, strict=True))

    def to_dict(self, with_torque: bool = False) -> dict[str, Any]:
        """A JSON-ready record (without the torque sequence unless ``with_torque``)."""
        out: dict[str, Any] = {
            "horizon": self.horizon,
            "control_period": self.control_period,
            "index": self.index,
            "budgets": list(self.budgets),
            "weights": list(self.weights),
            "status": self.status,
            "converged": self.converged,
            "iterations": self.iterations,
            "nlp_substeps": self.nlp_substeps,
            "solve_seconds": round(self.solve_seconds, 3),
            "predicted": self.predicted,
            "env": self.env,
            "within_budgets": self.within_budgets() if self.env else None,
            "env_error": self.env_error,
        }
        if with_torque:
            out["u"] = self.u.tolist()
        return out


def _scenario(horizon: float, plant_step: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The paper's reference ``y_d`` at every plant step ``k h`` (n + 1, 2), the disturbance at every step's
    midpoint (n, 2, as the env samples a piecewise-constant signal) and the times (n + 1,)."""
    n = whole_steps(horizon, plant_step, what="horizon", unit="plant steps")
    kf = np.arange(n + 1, dtype=np.float64)
    yd, _, _ = paper_reference().evaluate(kf * plant_step)
    dist = paper_disturbance().value((kf[:-1] + 0.5) * plant_step)
    return np.asarray(yd, dtype=np.float64), np.asarray(dist, dtype=np.float64), kf * plant_step


def _interval_function(ca: Any, a: FloatArray, h: float, substeps: int) -> Any:
    """CasADi function ``(x0, u, d, yd) -> (x_end, e)`` over one control period: ``substeps`` classical RK4
    steps of ``h`` with the torque ``u`` held and the disturbance ``d[2j : 2j + 2]`` over step ``j``; ``e`` the
    errors ``yd - [q1, q2]`` at the end of each step, stacked ``[e1, e2]`` per step (length ``2 substeps``)."""
    a1, a2, a3, a4 = (float(v) for v in a)
    x0 = ca.SX.sym("x0", 4)
    u = ca.SX.sym("u", 2)
    d = ca.SX.sym("d", 2 * substeps)
    yd = ca.SX.sym("yd", 2 * substeps)

    def f(x: Any, dj: Any) -> Any:
        v1, q2, v2 = x[1], x[2], x[3]
        s, c = ca.sin(q2), ca.cos(q2)
        p = a3 * c + a4 * s
        m12 = a2 + p
        hh = a3 * s - a4 * c
        r1 = u[0] + hh * v2 * (2.0 * v1 + v2)
        r2 = u[1] - hh * v1 * v1
        inv_det = 1.0 / (a2 * (a1 - a2) - p * p)
        acc1 = (a2 * r1 - m12 * r2) * inv_det + dj[0]
        acc2 = ((a1 + 2.0 * p) * r2 - m12 * r1) * inv_det + dj[1]
        return ca.vertcat(v1, acc1, v2, acc2)

    x = x0
    errors = []
    for j in range(substeps):
        dj = d[2 * j : 2 * j + 2]
        k1 = f(x, dj)
        k2 = f(x + 0.5 * h * k1, dj)
        k3 = f(x + 0.5 * h * k2, dj)
        k4 = f(x + h * k3, dj)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        errors.append(yd[2 * j] - x[0])
        errors.append(yd[2 * j + 1] - x[2])
    return ca.Function("interval", [x0, u, d, yd], [x, ca.vertcat(*errors)])


def _compiled(ca: Any, fn: Any) -> Any:
    """``fn`` compiled to C by CasADi's just-in-time compiler (its derivatives too, on demand), or ``fn`` itself
    when no C compiler works (the same numbers, about twice the solve time: measured side by side on a 4 s
    problem, 4.0 s against 7.1 s)."""
    try:
        out = ca.Function(
            "interval_jit",
            fn.sx_in(),
            fn.call(fn.sx_in()),
            fn.name_in(),
            fn.name_out(),
            {
                "jit": True,
                "jit_cleanup": True,
                "compiler": "shell",
                # the generated C goes to the temporary folder, not the current one
                "jit_options": {"flags": ["-O1"], "verbose": False, "directory": tempfile.gettempdir() + os.sep},
            },
        )
        out(*[np.zeros(fn.size_in(i)) for i in range(fn.n_in())])  # compile now, fail here if it cannot
        return out
    except RuntimeError:
        return fn


def _indices_from_errors(err: FloatArray, u: FloatArray, times: FloatArray, plant_step: float, period: float) -> dict:
    """IAE, ITAE (trapezoid on the plant grid, as the env) and ISV (exact for held torques) per joint from the
    errors at every plant step (n + 1, 2) and the held torques (N, 2)."""
    h = plant_step
    absd = np.abs(err)
    iae = 0.5 * h * (absd[:-1] + absd[1:]).sum(axis=0)
    itae = 0.5 * h * (times[:-1, None] * absd[:-1] + times[1:, None] * absd[1:]).sum(axis=0)
    isv = period * (u**2).sum(axis=0)
    return {j: {"IAE": float(iae[c]), "ITAE": float(itae[c]), "ISV": float(isv[c])} for c, j in enumerate(JOINTS)}


def _check_pair(value: Any, name: str, *, positive: bool) -> tuple[float, float]:
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) or len(value) != 2:
        raise ValueError(f"{name} must be two numbers, one per joint (rod1, rod2), got {value!r}")
    out = tuple(
        float(check_number(v, f"{name}[{i}]", positive=positive, nonnegative=not positive, allow_str=False))
        for i, v in enumerate(value)
    )
    return out[0], out[1]


class BoundProblem:
    """The bound's NLP for one horizon and index, built once; :meth:`solve` solves it for any budgets and weights
    (parameters of the NLP, so the solver and its derivatives are made once).

    ``nlp_substeps`` RK4 steps per control period integrate the plant inside the NLP, and the slacks sample the
    error at the end of each of them (1 by default: one RK4 step of 10 ms and the error every 10 ms, which keeps
    a 20 s solve to tens of seconds; 10 reproduces the env's 1 ms grid in the NLP, ten times the cost). Whatever
    the NLP's grid, every solution is scored on the env's 1 ms plant (:func:`score_on_env`), and that is the bound.
    """

    def __init__(
        self,
        horizon: float = 20.0,
        index: str = "IAE",
        *,
        control_period: float = 0.01,
        nlp_substeps: int = 1,
        plant_step: float = 1e-3,
        params: PlantParams | None = None,
        max_iter: int = 3000,
        tol: float = 1e-8,
        jit: bool = False,
    ) -> None:
        ca = require_casadi()
        if index not in BOUND_INDICES:
            raise ValueError(f"index must be one of {list(BOUND_INDICES)}, got {index!r}")
        self.horizon = float(check_number(horizon, "horizon", positive=True))
        self.index = index
        self.control_period = float(check_number(control_period, "control_period", positive=True))
        self.plant_step = float(check_number(plant_step, "plant_step", positive=True))
        whole_steps(self.control_period, self.plant_step, what="control_period", unit="plant steps")
        check_number(nlp_substeps, "nlp_substeps", integer=True, minimum=1, allow_str=False)
        self.nlp_substeps = substeps = int(nlp_substeps)
        self.n_int = n_int = whole_steps(self.horizon, self.control_period, what="horizon")
        self.params = params or PlantParams()
        a = self.params.coefficients()
        h = self.control_period / substeps
        yd, _, times = _scenario(self.horizon, h)
        # the disturbance as the env sees it: at the midpoint of each of the env's plant steps; every edge of
        # the paper's square wave falls on a 10 ms boundary, so it is constant over each NLP step
        _, dist_env, _ = _scenario(self.horizon, self.plant_step)
        ratio = round(h / self.plant_step) if h >= self.plant_step else 1
        dist = dist_env[::ratio] if ratio > 1 else _scenario(self.horizon, h)[1]
        x0 = np.asarray(PAPER_INITIAL_STATE, dtype=np.float64)
        self._x0 = x0
        self._a = a
        self._dist_env = dist_env
        self.interval = _interval_function(ca, a, h, substeps)
        self.jit = False
        if jit:
            self.interval = _compiled(ca, self.interval)
            self.jit = self.interval.name() == "interval_jit"
        fmap = self.interval.map(n_int)
        self._d_mat = d_mat = dist.reshape(n_int, 2 * substeps).T  # column k: [d1, d2] of each step of period k
        self._y_mat = y_mat = yd[1:].reshape(n_int, 2 * substeps).T  # column k: y_d at each step's end
        self._fmap = fmap
        self._yd0 = yd[0]
        self._times = times
        self._h = h

        opti = ca.Opti()
        self._opti = opti
        self._xs = xs = opti.variable(4, n_int + 1)
        self._us = us = opti.variable(2, n_int)
        self._ss = ss = opti.variable(2 * substeps, n_int)
        self._budgets = budgets = opti.parameter(2)
        self._weights = weights = opti.parameter(2)
        x_end, errs = fmap(xs[:, :-1], us, ca.DM(d_mat), ca.DM(y_mat))
        opti.subject_to(xs[:, 0] == ca.DM(x0))
        opti.subject_to(xs[:, 1:] == x_end)
        opti.subject_to(ca.vec(ss - errs) >= 0)  # e <= s
        opti.subject_to(ca.vec(ss + errs) >= 0)  # -e <= s
        opti.subject_to(opti.bounded(-MAX_TORQUE, ca.vec(us), MAX_TORQUE))
        for c in range(2):
            # ISV_c / B_c <= 1: the budget scaled to order 1
            opti.subject_to(self.control_period * ca.sumsqr(us[c, :]) / budgets[c] <= 1.0)
        # trapezoid weights of the samples 1..n (sample 0 is the fixed initial error); the last one counts half
        n = n_int * substeps
        tw = np.full(n, h)
        tw[-1] = 0.5 * h
        if index == "ITAE":
            tw = tw * times[1:]
        w_mat = ca.DM(tw.reshape(n_int, substeps).T)  # (substeps, N)
        cost = 0
        for c in range(2):
            cost = cost + weights[c] * ca.sum1(ca.sum2(w_mat * ss[c::2, :]))
        opti.minimize(cost)
        opti.solver(
            "ipopt",
            {"print_time": False},
            {"print_level": 0, "max_iter": int(max_iter), "tol": float(tol), "sb": "yes"},
        )

    def initial_guess(self) -> tuple[FloatArray, FloatArray]:
        """States at the interval starts (4, N + 1) and torques (2, N) to start from without a warm start: the
        reference and its inverse dynamics with the disturbance cancelled (infeasible for small budgets; Ipopt
        moves it into them)."""
        from afsmc_gym.dynamics import coriolis_matrix, mass_matrix

        t = np.arange(self.n_int + 1, dtype=np.float64) * self.control_period
        yd, dyd, ddyd = paper_reference().evaluate(t)
        xs = np.stack([yd[:, 0], dyd[:, 0], yd[:, 1], dyd[:, 1]], axis=-1)
        xs[0] = self._x0
        d = self._d_mat[:2].T
        m = mass_matrix(xs[:-1, 2], self._a)
        c = coriolis_matrix(xs[:-1], self._a)
        u = np.einsum("nij,nj->ni", m, ddyd[:-1] - d) + np.einsum("nij,nj->ni", c, xs[:-1][:, 1::2])
        return xs.T.copy(), np.clip(u, -MAX_TORQUE, MAX_TORQUE).T.copy()

    def solve(
        self,
        budgets: Sequence[float],
        weights: Sequence[float] = (1.0, 1.0),
        *,
        warm: BoundSolution | RecedingSolution | None = None,
        check: bool = True,
    ) -> BoundSolution:
        """Solve for per-joint ISV ``budgets`` (N^2 m^2 s over the horizon) and joint ``weights`` of the index;
        ``warm`` is a previous solution of this problem, or a receding-horizon run over the same horizon, to start
        from (its torques and the states they give);
        ``check`` plays the optimal torques on the env and fills :attr:`BoundSolution.env`. A solve that does not
        converge is returned with Ipopt's status, not raised."""
        b = _check_pair(budgets, "budgets", positive=True)
        w = _check_pair(weights, "weights", positive=False)
        if w[0] + w[1] <= 0.0:
            raise ValueError(f"weights must not both be 0, got {weights!r}")
        opti = self._opti
        opti.set_value(self._budgets, b)
        opti.set_value(self._weights, w)
        if warm is not None:
            if warm.u.shape != (self.n_int, 2):
                raise ValueError(f"warm start has {warm.u.shape[0]} periods, this problem {self.n_int}")
            u0 = warm.u.T
            x_init = _rollout_states(self.interval, self._x0, warm.u, self._d_mat, self._y_mat)
        else:
            x_init, u0 = self.initial_guess()
        opti.set_initial(self._xs, x_init)
        opti.set_initial(self._us, u0)
        e_init = np.asarray(self._fmap(x_init[:, :-1], u0, self._d_mat, self._y_mat)[1])
        opti.set_initial(self._ss, np.abs(e_init) + 1e-3)
        t0 = time.perf_counter()
        sol = opti.solve_limited()  # returns on any status; the status is reported, not raised
        elapsed = time.perf_counter() - t0
        stats = opti.stats()
        n_int = self.n_int
        u_opt = np.asarray(sol.value(self._us), dtype=np.float64).reshape(2, n_int).T.copy()
        x_opt = np.asarray(sol.value(self._xs), dtype=np.float64).reshape(4, n_int + 1)
        e_opt = np.asarray(self._fmap(x_opt[:, :-1], u_opt.T, self._d_mat, self._y_mat)[1])  # (2 substeps, N)
        n = n_int * self.nlp_substeps
        err = np.concatenate([(self._yd0 - self._x0[0::2])[None], e_opt.T.reshape(n, 2)])
        out = BoundSolution(
            horizon=self.horizon,
            control_period=self.control_period,
            index=self.index,
            budgets=b,
            weights=w,
            status=str(stats.get("return_status", "unknown")),
            success=bool(stats.get("success", False)),
            iterations=int(stats.get("iter_count", -1)),
            solve_seconds=elapsed,
            u=u_opt,
            predicted=_indices_from_errors(err, u_opt, self._times, self._h, self.control_period),
            nlp_substeps=self.nlp_substeps,
        )
        if check:
            try:
                out.env = score_on_env(u_opt, self.control_period, self.horizon, plant_step=self.plant_step)
            except ValueError as exc:  # the torques of a failed solve can make the env diverge: say so, keep going
                out.env_error = str(exc)
        return out


def solve_bound(
    budgets: Sequence[float],
    weights: Sequence[float] = (1.0, 1.0),
    *,
    horizon: float = 20.0,
    index: str = "IAE",
    warm: BoundSolution | None = None,
    check: bool = True,
    **problem: Any,
) -> BoundSolution:
    """One solve of the bound (:class:`BoundProblem` built for it, then :meth:`BoundProblem.solve`): the least
    weighted ``index`` within the per-joint ISV ``budgets`` over ``horizon`` s. ``problem`` goes to
    :class:`BoundProblem` (``control_period``, ``nlp_substeps``, ...). Raises ``ImportError`` without CasADi."""
    return BoundProblem(horizon, index, **problem).solve(budgets, weights, warm=warm, check=check)


def _rollout_states(interval: Any, x0: FloatArray, u: FloatArray, d_mat: FloatArray, y_mat: FloatArray) -> FloatArray:
    """The NLP's states at the interval starts (4, N + 1) under the torques ``u`` (N, 2), by single shooting."""
    xs = np.empty((4, u.shape[0] + 1))
    xs[:, 0] = x0
    x = x0
    for k in range(u.shape[0]):
        x = np.asarray(interval(x, u[k], d_mat[:, k], y_mat[:, k])[0]).ravel()
        if not np.all(np.isfinite(x)):
            raise ValueError(f"the warm-start torques diverge at period {k}")
        xs[:, k + 1] = x
    return xs


class HeldTorque:
    """A policy that plays a torque sequence, each torque held for ``hold`` env steps (SB3's predict protocol;
    it ignores the observation). After the sequence it holds the last torque."""

    def __init__(self, u: FloatArray, hold: int) -> None:
        self.u = np.asarray(u, dtype=np.float64)
        if self.u.ndim != 2 or self.u.shape[1] != 2:
            raise ValueError(f"torques must have shape (N, 2), got {self.u.shape}")
        self.hold = int(hold)
        self.k = 0

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[FloatArray, Any]:
        """The torque of the current period (SB3's predict protocol)."""
        if episode_start is not None and bool(np.asarray(episode_start).ravel()[0]):
            self.k = 0
        i = min(self.k // self.hold, len(self.u) - 1)
        self.k += 1
        return self.u[i].copy(), state


def score_on_env(
    u: FloatArray, control_period: float, horizon: float, *, plant_step: float = 1e-3
) -> dict[str, dict[str, float]]:
    """Play the torques ``u`` (N, 2), each held over ``control_period``, on ``TwoLinkTracking-v0`` (the paper's
    scenario, control period ``plant_step``, true plant and disturbance) and score them with the env's indices
    at ``horizon`` s: joint -> index -> value."""
    (ind,) = score_on_env_at(u, control_period, [horizon], plant_step=plant_step).values()
    return ind


def score_on_env_at(
    u: FloatArray, control_period: float, horizons: Sequence[float], *, plant_step: float = 1e-3
) -> dict[str, dict[str, dict[str, float]]]:
    """:func:`score_on_env` at several ``horizons`` from one episode: horizon key (``"20"``) -> joint -> index."""
    import gymnasium as gym

    from afsmc_gym.sim.rollout import simulate

    hold = whole_steps(control_period, plant_step, what="control_period", unit="plant steps")
    env = gym.make("TwoLinkTracking-v0", control_period=plant_step, horizon=max(horizons))
    try:
        roll = simulate(HeldTorque(u, hold), env, list(horizons), raw_observation=True, record=False, seed=0)
    finally:
        env.close()
    if roll.diverged_at is not None:
        raise ValueError(f"the torque sequence diverges on the env at t = {roll.diverged_at:g} s")
    return {h: {j: dict(ind[j]) for j in JOINTS} for h, ind in roll.indices.items()}


def solve_grid(
    budgets1: Iterable[float],
    budgets2: Iterable[float],
    weights: Iterable[Sequence[float]],
    *,
    horizon: float = 20.0,
    index: str = "IAE",
    progress: Callable[[str], None] | None = None,
    **problem: Any,
) -> list[BoundSolution]:
    """Solve the bound (one :class:`BoundProblem`, ``problem`` its options) on every budget pair of the grid
    ``budgets1 x budgets2`` for each of the ``weights``, each solve warm-started from its neighbour on the grid (a
    snake through it), and return every solution, converged or not. ``progress`` gets a line per solve."""
    b1 = [float(v) for v in budgets1]
    b2 = [float(v) for v in budgets2]
    out: list[BoundSolution] = []
    nlp = BoundProblem(horizon, index, **problem)
    for w in weights:
        prev: BoundSolution | None = None
        for i, x1 in enumerate(b1):
            row = b2 if i % 2 == 0 else b2[::-1]
            for x2 in row:
                sol = nlp.solve((x1, x2), w, warm=prev)
                if not sol.converged and prev is not None:
                    # a warm start from a far neighbour can stall: retry from the reference's inverse dynamics
                    sol = nlp.solve((x1, x2), w)
                out.append(sol)
                if sol.converged:
                    prev = sol
                if progress is not None:
                    e = sol.env or sol.predicted
                    progress(
                        f"{index} w={tuple(w)} B=({x1:g}, {x2:g}): {sol.status} in {sol.iterations} it, "
                        f"{sol.solve_seconds:.1f} s; {index} = ({e['rod1'][index]:.4f}, {e['rod2'][index]:.4f}), "
                        f"ISV = ({e['rod1']['ISV']:.1f}, {e['rod2']['ISV']:.1f})"
                    )
    return out


# ---------------------------------------------------------------------- the clairvoyant receding horizon (100 s)
@dataclass
class RecedingSolution:
    """One clairvoyant receding-horizon run (:class:`RecedingHorizon`): its energy prices and weights, every
    window's Ipopt status, the torques played and the env's indices at each scored horizon."""

    horizon: float
    window: float
    apply: float
    prices: tuple[float, float]
    weights: tuple[float, float]
    statuses: list[str]
    iterations: list[int]
    solve_seconds: float
    u: FloatArray
    #: horizon key -> joint -> index, the torques played on the env (the run itself is on the env).
    env: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    #: The env's own running indices at the end of the run (joint -> index), as the env's info reported them
    #: while the receding horizon played: the replay in :attr:`env` must give the same at the horizon.
    played: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        """Whether every window's solve converged (:data:`CONVERGED`)."""
        return bool(self.statuses) and all(st in CONVERGED for st in self.statuses)

    def status_counts(self) -> dict[str, int]:
        """How many windows ended with each Ipopt status."""
        out: dict[str, int] = {}
        for st in self.statuses:
            out[st] = out.get(st, 0) + 1
        return out

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready record (without the torques)."""
        return {
            "horizon": self.horizon,
            "window": self.window,
            "apply": self.apply,
            "prices": list(self.prices),
            "weights": list(self.weights),
            "windows": len(self.statuses),
            "statuses": self.status_counts(),
            "converged": self.converged,
            "iterations": int(sum(self.iterations)),
            "solve_seconds": round(self.solve_seconds, 3),
            "env": self.env,
        }


class RecedingHorizon:
    """A clairvoyant receding-horizon controller: the bound's problem (true plant, known disturbance and reference,
    torque held over each 10 ms period, ``|u| <= 100``) over a window of ``window`` s from the env's actual state,
    with the energy priced instead of budgeted,

        minimise  sum_i  w_i IAE_i(window) + rho_i ISV_i(window),

    re-planned every ``apply`` s and played on the env (the first ``apply`` s of each plan, then a new plan from
    the state the env reached). It knows what no causal controller may (the plant, the disturbance ahead), so
    its run is a clairvoyant *achievable* point: an upper estimate of the least IAE at its energy, not a proof
    that nothing does better. Over 100 s it replaces the full-horizon NLP, whose 10 ms open-loop torque does not
    reproduce on the env's 1 ms plant (the re-planning from the env's state removes that drift). The windows are
    multiple shooting as in :class:`BoundProblem` (``nlp_substeps`` RK4 steps per period, |e| by slacks, the
    trapezoid rule), each warm-started from the previous plan shifted by ``apply``.
    """

    def __init__(
        self,
        horizon: float = 100.0,
        *,
        window: float = 3.0,
        apply: float = 1.0,
        control_period: float = 0.01,
        nlp_substeps: int = 1,
        plant_step: float = 1e-3,
        params: PlantParams | None = None,
        max_iter: int = 500,
        tol: float = 1e-8,
        jit: bool = True,
    ) -> None:
        ca = require_casadi()
        self.horizon = float(check_number(horizon, "horizon", positive=True))
        self.window = float(check_number(window, "window", positive=True))
        self.apply = float(check_number(apply, "apply", positive=True))
        if self.apply > self.window:
            raise ValueError(f"apply ({apply!r} s) must not exceed the window ({window!r} s)")
        self.control_period = float(check_number(control_period, "control_period", positive=True))
        self.plant_step = float(check_number(plant_step, "plant_step", positive=True))
        self.hold = whole_steps(self.control_period, self.plant_step, what="control_period", unit="plant steps")
        check_number(nlp_substeps, "nlp_substeps", integer=True, minimum=1, allow_str=False)
        self.nlp_substeps = m = int(nlp_substeps)
        self.n_total = whole_steps(self.horizon, self.control_period, what="horizon")
        self.n_w = n_w = whole_steps(self.window, self.control_period, what="window")
        self.n_apply = whole_steps(self.apply, self.control_period, what="apply")
        self.params = params or PlantParams()
        self._a = a = self.params.coefficients()
        h = self.control_period / m
        # the scenario over the horizon and one window beyond it (the last plans look ahead of the horizon)
        span = (self.n_total + n_w) * self.control_period
        yd, _, _ = _scenario(span, h)
        _, dist_env, _ = _scenario(span, self.plant_step)
        ratio = round(h / self.plant_step) if h >= self.plant_step else 1
        dist = dist_env[::ratio] if ratio > 1 else _scenario(span, h)[1]
        n_all = self.n_total + n_w
        self._d_all = dist.reshape(n_all, 2 * m).T
        self._y_all = yd[1:].reshape(n_all, 2 * m).T
        self.interval = _interval_function(ca, a, h, m)
        if jit:
            self.interval = _compiled(ca, self.interval)
        self._fmap = fmap = self.interval.map(n_w)

        opti = ca.Opti()
        self._opti = opti
        self._xs = xs = opti.variable(4, n_w + 1)
        self._us = us = opti.variable(2, n_w)
        self._ss = ss = opti.variable(2 * m, n_w)
        self._x0 = x0 = opti.parameter(4)
        self._d = d = opti.parameter(2 * m, n_w)
        self._y = y = opti.parameter(2 * m, n_w)
        self._prices = prices = opti.parameter(2)
        self._weights = weights = opti.parameter(2)
        x_end, errs = fmap(xs[:, :-1], us, d, y)
        opti.subject_to(xs[:, 0] == x0)
        opti.subject_to(xs[:, 1:] == x_end)
        opti.subject_to(ca.vec(ss - errs) >= 0)
        opti.subject_to(ca.vec(ss + errs) >= 0)
        opti.subject_to(opti.bounded(-MAX_TORQUE, ca.vec(us), MAX_TORQUE))
        tw = np.full(n_w * m, h)
        tw[-1] = 0.5 * h
        w_mat = ca.DM(tw.reshape(n_w, m).T)
        cost = 0
        for c in range(2):
            cost = cost + weights[c] * ca.sum1(ca.sum2(w_mat * ss[c::2, :]))
            cost = cost + prices[c] * self.control_period * ca.sumsqr(us[c, :])
        opti.minimize(cost)
        opti.solver(
            "ipopt",
            {"print_time": False},
            {"print_level": 0, "max_iter": int(max_iter), "tol": float(tol), "sb": "yes"},
        )

    def _inverse_dynamics(self, k0: int, x0: FloatArray) -> tuple[FloatArray, FloatArray]:
        """A first guess for the window starting at period ``k0``: the reference and its inverse dynamics with the
        disturbance cancelled, from ``x0``."""
        from afsmc_gym.dynamics import coriolis_matrix, mass_matrix

        t = (k0 + np.arange(self.n_w + 1, dtype=np.float64)) * self.control_period
        yd, dyd, ddyd = paper_reference().evaluate(t)
        xs = np.stack([yd[:, 0], dyd[:, 0], yd[:, 1], dyd[:, 1]], axis=-1)
        xs[0] = x0
        dd = self._d_all[:2, k0 : k0 + self.n_w].T
        mm = mass_matrix(xs[:-1, 2], self._a)
        cc = coriolis_matrix(xs[:-1], self._a)
        u = np.einsum("nij,nj->ni", mm, ddyd[:-1] - dd) + np.einsum("nij,nj->ni", cc, xs[:-1][:, 1::2])
        return xs.T.copy(), np.clip(u, -MAX_TORQUE, MAX_TORQUE).T.copy()

    def run(
        self,
        prices: Sequence[float],
        weights: Sequence[float] = (1.0, 1.0),
        *,
        score_horizons: Sequence[float] | None = None,
        progress: Callable[[str], None] | None = None,
    ) -> RecedingSolution:
        """Play the receding horizon with energy ``prices`` (rho_1, rho_2; IAE per N^2 m^2 s) and joint ``weights``
        on ``TwoLinkTracking-v0`` for :attr:`horizon` s, and score the torques played at ``score_horizons``
        (default: the horizon) with the env's indices. A window that does not converge is played as Ipopt left it
        and its status is kept; torques that make the env diverge raise ``ValueError``."""
        import gymnasium as gym

        rho = _check_pair(prices, "prices", positive=False)
        w = _check_pair(weights, "weights", positive=False)
        if w[0] + w[1] <= 0.0:
            raise ValueError(f"weights must not both be 0, got {weights!r}")
        opti = self._opti
        opti.set_value(self._prices, rho)
        opti.set_value(self._weights, w)
        env = gym.make("TwoLinkTracking-v0", control_period=self.plant_step, horizon=self.horizon)
        statuses: list[str] = []
        iters: list[int] = []
        u_played = np.zeros((self.n_total, 2))
        elapsed = 0.0
        try:
            env.reset(seed=0)
            base: Any = env.unwrapped  # TwoLinkTrackingEnv: its state and time
            x = np.asarray(base.state, dtype=np.float64).copy()
            k = 0
            plan: tuple[FloatArray, FloatArray] | None = None
            while k < self.n_total:
                if plan is None:
                    x_init, u_init = self._inverse_dynamics(k, x)
                else:
                    xp, up = plan
                    s = self.n_apply
                    x_init = np.concatenate([xp[:, s:], np.repeat(xp[:, -1:], s, axis=1)], axis=1)
                    u_init = np.concatenate([up[:, s:], np.repeat(up[:, -1:], s, axis=1)], axis=1)
                    x_init[:, 0] = x
                d_k = self._d_all[:, k : k + self.n_w]
                y_k = self._y_all[:, k : k + self.n_w]
                opti.set_value(self._x0, x)
                opti.set_value(self._d, d_k)
                opti.set_value(self._y, y_k)
                opti.set_initial(self._xs, x_init)
                opti.set_initial(self._us, u_init)
                e_init = np.asarray(self._fmap(x_init[:, :-1], u_init, d_k, y_k)[1])
                opti.set_initial(self._ss, np.abs(e_init) + 1e-3)
                t0 = time.perf_counter()
                sol = opti.solve_limited()
                elapsed += time.perf_counter() - t0
                stats = opti.stats()
                statuses.append(str(stats.get("return_status", "unknown")))
                iters.append(int(stats.get("iter_count", -1)))
                xp = np.asarray(sol.value(self._xs), dtype=np.float64).reshape(4, self.n_w + 1)
                up = np.asarray(sol.value(self._us), dtype=np.float64).reshape(2, self.n_w)
                plan = (xp, up)
                n = min(self.n_apply, self.n_total - k)
                for j in range(n):
                    torque = up[:, j].copy()
                    u_played[k + j] = torque
                    for _ in range(self.hold):
                        _, _, _, _, info = env.step(torque)
                x = np.asarray(base.state, dtype=np.float64).copy()
                if not np.all(np.isfinite(x)):
                    raise ValueError(f"the receding horizon diverges on the env at t = {base.time:g} s")
                k += n
                if progress is not None:
                    progress(f"t = {k * self.control_period:g} s: {statuses[-1]} in {iters[-1]} it")
        finally:
            env.close()
        out = RecedingSolution(
            horizon=self.horizon,
            window=self.window,
            apply=self.apply,
            prices=rho,
            weights=w,
            statuses=statuses,
            iterations=iters,
            solve_seconds=elapsed,
            u=u_played,
            played={
                j: {i: float(np.asarray(info[i])[c]) for i in ("IAE", "ITAE", "ISV")} for c, j in enumerate(JOINTS)
            },
        )
        horizons = list(score_horizons) if score_horizons is not None else [self.horizon]
        out.env = score_on_env_at(u_played, self.control_period, horizons, plant_step=self.plant_step)
        return out


# ---------------------------------------------------------------------- the committed table and its interpolation
@dataclass
class BoundTable:
    """The bound's solutions on a budget grid, as committed (docs/front/bound.json), with the least index per
    joint (and of the sum of the joints) at any budget pair.

    :meth:`least` answers "the least ``index`` of ``what`` ("rod1", "rod2" or "sum") that a solution reached
    within the budgets ``(B1, B2)``": for every grid node, the minimum of the env-scored value over the
    :meth:`usable` solutions whose env-scored ISV lies within that node's budgets (so the node's value is
    non-increasing in each budget, as the true bound is); between nodes, bilinear interpolation of its logarithm in
    ``(log B1, log B2)``; and never above the least value of a solution within ``(B1, B2)`` itself
    (:meth:`within`), which is the only value outside the grid. None when there is neither.
    """

    horizon: float
    index: str
    budgets1: list[float]
    budgets2: list[float]
    solutions: list[dict[str, Any]]

    def usable(self, what: str) -> list[dict[str, Any]]:
        """The solutions that count for ``what``: converged, scored on the env, and not a poor local optimum (beaten
        on both joints' index by another solution of the same budgets); for a joint, only the solutions that weight
        it at least as much as the other joint (equal weights, or that joint alone), so that a joint's bound is
        never the by-product of a weighting that favours the other joint; for "sum", every weighting."""
        if what not in (*JOINTS, "sum"):
            raise ValueError(f"what must be one of {[*JOINTS, 'sum']}, got {what!r}")
        ok = [s for s in self.solutions if s.get("converged") and s.get("env")]
        idx = self.index

        def beaten(s: Mapping[str, Any]) -> bool:
            e = s["env"]
            return any(
                o is not s
                and tuple(o["budgets"]) == tuple(s["budgets"])
                and o["env"]["rod1"][idx] < e["rod1"][idx]
                and o["env"]["rod2"][idx] < e["rod2"][idx]
                for o in ok
            )

        ok = [s for s in ok if not beaten(s)]
        if what == "sum":
            return ok
        c = JOINTS.index(what)
        return [s for s in ok if s["weights"][1 - c] <= s["weights"][c]]

    def node_values(self, what: str) -> FloatArray:
        """The least value of ``what`` at every grid node, shape ``(len(budgets1), len(budgets2))``, over the
        :meth:`usable` solutions whose env-scored ISV lies within the node's budgets (NaN where there is none)."""
        grid = np.full((len(self.budgets1), len(self.budgets2)), np.nan)
        for s in self.usable(what):
            env = s["env"]
            v = env["rod1"][self.index] + env["rod2"][self.index] if what == "sum" else env[what][self.index]
            isv1, isv2 = env["rod1"]["ISV"], env["rod2"]["ISV"]
            for i, b1 in enumerate(self.budgets1):
                if isv1 > b1 * (1.0 + 1e-6):
                    continue
                for j, b2 in enumerate(self.budgets2):
                    if isv2 <= b2 * (1.0 + 1e-6) and not v >= grid[i, j]:
                        grid[i, j] = v
        return grid

    def within(self, what: str, isv1: float, isv2: float) -> float | None:
        """The least value of ``what`` ("rod1", "rod2", "sum") over the :meth:`usable` solutions whose env-scored
        ISV is within ``(isv1, isv2)`` on both joints (each one an achievable clairvoyant trajectory at no more
        energy), or None when there is none."""
        best: float | None = None
        for s in self.usable(what):
            e = s["env"]
            if e["rod1"]["ISV"] > isv1 * (1.0 + 1e-6) or e["rod2"]["ISV"] > isv2 * (1.0 + 1e-6):
                continue
            v = e["rod1"][self.index] + e["rod2"][self.index] if what == "sum" else e[what][self.index]
            best = v if best is None or v < best else best
        return best

    def least(self, what: str, isv1: float, isv2: float) -> float | None:
        """The bound of ``what`` ("rod1", "rod2", "sum") at the budgets ``(isv1, isv2)``: the grid's interpolation
        (None outside the grid or next to a node without a solution), and never above :meth:`within` (a solution
        found within those budgets), which also gives the value outside the grid; None when neither exists."""
        direct = self.within(what, isv1, isv2)
        interp = self._interpolated(what, isv1, isv2)
        values = [v for v in (interp, direct) if v is not None]
        return min(values) if values else None

    def _interpolated(self, what: str, isv1: float, isv2: float) -> float | None:
        """The bilinear interpolation of log node values in (log B1, log B2), or None outside the grid or where a
        node around it has no solution."""
        g1, g2 = np.log(self.budgets1), np.log(self.budgets2)
        if not (isv1 > 0 and isv2 > 0):
            return None
        x, y = math.log(isv1), math.log(isv2)
        if not (g1[0] <= x <= g1[-1] and g2[0] <= y <= g2[-1]):
            return None
        grid = np.log(self.node_values(what))
        i = min(int(np.searchsorted(g1, x, side="right")) - 1, len(g1) - 2)
        j = min(int(np.searchsorted(g2, y, side="right")) - 1, len(g2) - 2)
        i, j = max(i, 0), max(j, 0)
        tx = (x - g1[i]) / (g1[i + 1] - g1[i]) if len(g1) > 1 else 0.0
        ty = (y - g2[j]) / (g2[j + 1] - g2[j]) if len(g2) > 1 else 0.0
        c = grid[i : i + 2, j : j + 2]
        if not np.all(np.isfinite(c)):
            return None
        v = (1 - tx) * (1 - ty) * c[0, 0] + tx * (1 - ty) * c[1, 0] + (1 - tx) * ty * c[0, 1] + tx * ty * c[1, 1]
        return float(math.exp(v))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (one entry of docs/front/bound.json's ``"tables"``)."""
        return {
            "horizon": self.horizon,
            "index": self.index,
            "budgets1": self.budgets1,
            "budgets2": self.budgets2,
            "solutions": self.solutions,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> BoundTable:
        """Read one entry of docs/front/bound.json's ``"tables"``; a wrong layout raises ``ValueError``."""
        try:
            return cls(
                horizon=float(data["horizon"]),
                index=str(data["index"]),
                budgets1=[float(v) for v in data["budgets1"]],
                budgets2=[float(v) for v in data["budgets2"]],
                solutions=list(data["solutions"]),
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"a bound table needs horizon, index, budgets1, budgets2, solutions: {exc}") from exc


class PointFloor(BoundTable):
    """A floor made of achievable points rather than of a budget grid (the 100 s clairvoyant receding horizon,
    :class:`RecedingHorizon`): :meth:`least` is the least env-scored value of ``what`` over the points whose ISV
    is within ``(B1, B2)`` on both joints, a step floor with no interpolation (None when no point is within).
    Every point is an env trajectory of a clairvoyant controller, so the floor is an upper estimate of the least
    IAE at that energy. ``budgets1``/``budgets2`` are the points' own ISVs (sorted)."""

    def usable(self, what: str) -> list[dict[str, Any]]:
        """The points scored on the env (whatever their windows' statuses: each is a trajectory the env ran), for
        a joint only those whose weights favour it at least as much as the other joint."""
        if what not in (*JOINTS, "sum"):
            raise ValueError(f"what must be one of {[*JOINTS, 'sum']}, got {what!r}")
        ok = [s for s in self.solutions if s.get("env")]
        if what == "sum":
            return ok
        c = JOINTS.index(what)
        return [s for s in ok if s["weights"][1 - c] <= s["weights"][c]]

    def least(self, what: str, isv1: float, isv2: float) -> float | None:
        """The least ``what`` ("rod1", "rod2", "sum") over the points within the ISV ``(isv1, isv2)``, or None."""
        if what not in (*JOINTS, "sum"):
            raise ValueError(f"what must be one of {[*JOINTS, 'sum']}, got {what!r}")
        return self.within(what, isv1, isv2)

    @classmethod
    def from_receding(cls, data: Mapping[str, Any], horizon_key: str) -> PointFloor:
        """The floor at ``horizon_key`` (IAE) from bound.json's ``"receding"`` entry (its runs' env indices at that
        horizon; the runs that were not scored there are left out)."""
        sols = []
        for run in data.get("solutions", []):
            env = run.get("env", {}).get(horizon_key)
            if env:
                sols.append({**run, "env": env, "budgets": [env["rod1"]["ISV"], env["rod2"]["ISV"]]})
        return cls(
            horizon=float(horizon_key),
            index="IAE",
            budgets1=sorted(s["budgets"][0] for s in sols),
            budgets2=sorted(s["budgets"][1] for s in sols),
            solutions=sols,
        )


def load_bound(path: str | Path) -> dict[tuple[str, str], BoundTable]:
    """The bound tables of a bound JSON by (horizon key, index): ``{("20", "IAE"): BoundTable, ...}``; the 20 s
    tables hold the trade's solutions too (by their index), the 100 s IAE floor is the :class:`PointFloor` of the
    clairvoyant receding horizon's runs (``"receding"``), and those runs' first 20 s count in the 20 s IAE table
    (``"source": "receding"``)."""
    from afsmc_gym.sim.indices import horizon_key

    data = json.loads(Path(path).read_text(encoding="utf-8"))
    tables = {(horizon_key(float(t["horizon"])), t["index"]): BoundTable.from_dict(t) for t in data.get("tables", [])}
    trade = data.get("trade")
    if trade:
        # the trade's solutions are solutions of the same problem: they count at every node whose budgets hold them
        for sol in trade["solutions"]:
            key = (horizon_key(float(trade["horizon"])), str(sol.get("index", "IAE")))
            if key in tables:
                tables[key].solutions = [*tables[key].solutions, sol]
    receding = data.get("receding")
    if receding:
        # the 100 s floor: the clairvoyant receding horizon's runs, scored at 100 s
        key = (horizon_key(float(receding["horizon"])), "IAE")
        if key not in tables:
            tables[key] = PointFloor.from_receding(receding, key[0])
        # their first 20 s are clairvoyant env trajectories too: they count at every 20 s node whose budgets hold
        # them, like the NLP's solutions (marked "source": "receding")
        t20 = tables.get(("20", "IAE"))
        if t20 is not None:
            for run in receding.get("solutions", []):
                env = run.get("env", {}).get("20")
                if env:
                    t20.solutions = [
                        *t20.solutions,
                        {
                            "source": "receding",
                            "prices": run["prices"],
                            "weights": run["weights"],
                            "converged": bool(run.get("converged")),
                            "status": "receding horizon: " + ", ".join(f"{k} {v}" for k, v in run["statuses"].items()),
                            "env": env,
                            "budgets": [env["rod1"]["ISV"], env["rod2"]["ISV"]],
                        },
                    ]
    return tables


# ---------------------------------------------------------------------- the committed JSON
#: The budget grids (N^2 m^2 s per joint) and weights of docs/front/bound.json, per (horizon key, index). The IAE
#: grid spans the ISV of the paper's rows and most controllers and agents (by factors of 2 to 3); the ITAE grid is
#: 3 x 3 with equal weights only (its trade between the joints is traced at VUFSW-fit's ISV).
DEFAULT_GRIDS: dict[tuple[str, str], dict[str, Any]] = {
    ("20", "IAE"): {
        "budgets1": [1000.0, 2000.0, 4000.0, 8000.0],
        "budgets2": [150.0, 400.0, 1000.0, 2500.0],
        "weights": [[1.0, 1.0], [1.0, 0.001], [0.001, 1.0]],
    },
    ("20", "ITAE"): {
        "budgets1": [1000.0, 3000.0, 8000.0],
        "budgets2": [150.0, 500.0, 2500.0],
        "weights": [[1.0, 1.0]],
    },
}
#: Weights traced at VUFSW-fit's 20 s ISV to show the trade between the joints.
TRADE_WEIGHTS: list[list[float]] = [[1.0, 1.0], [1.0, 0.3], [1.0, 0.001], [0.3, 1.0], [0.001, 1.0]]
#: The command that makes docs/front/bound.json.
BOUND_COMMAND = "python -m afsmc_gym.paper.bound --out docs/front/bound.json"


def _key(sol: Mapping[str, Any]) -> tuple[Any, ...]:
    return (float(sol["horizon"]), sol["index"], tuple(sol["budgets"]), tuple(sol["weights"]))


def write_bound(
    path: str | Path,
    horizons: Sequence[str] = ("20",),
    *,
    indices: Sequence[str] = ("IAE",),
    trade_budgets: tuple[float, float] | None = None,
    cold: bool = False,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Solve the grids of :data:`DEFAULT_GRIDS` for ``horizons`` and ``indices`` and the :data:`TRADE_WEIGHTS` at
    ``trade_budgets`` (20 s, each index), writing ``path`` after every solve; solves already in ``path`` (same horizon,
    index, budgets, weights) are kept, not redone (the file is the cache). ``cold``: every grid solve starts from
    the reference's inverse dynamics instead of its neighbour's solution. Returns the file's content."""
    from afsmc_gym.io import atomic_write

    p = Path(path)
    data: dict[str, Any] = json.loads(p.read_text(encoding="utf-8")) if p.exists() else {}
    done = {_key(s): s for t in data.get("tables", []) for s in t["solutions"]}
    done.update({_key(s): s for s in data.get("trade", {}).get("solutions", [])})
    data.setdefault("command", BOUND_COMMAND)
    data["about"] = (
        "The clairvoyant bound (afsmc_gym.paper.bound): least IAE within per-joint ISV budgets by open-loop optimal "
        "control with the true plant and the known disturbance; torque held over 10 ms; every value under 'env' is "
        "the solution's torque sequence played on TwoLinkTracking-v0 at 1 ms and scored by the env."
    )

    def save() -> None:
        atomic_write(p, lambda f: f.write(json.dumps(data, indent=1)))

    def run(nlp: BoundProblem, budgets: tuple[float, float], w: Sequence[float], warm: BoundSolution | None) -> Any:
        key = (nlp.horizon, nlp.index, tuple(budgets), tuple(float(v) for v in w))
        if key in done:
            return done[key], None
        sol = nlp.solve(budgets, w, warm=warm)
        if (not sol.converged or not sol.env) and warm is not None:
            sol = nlp.solve(budgets, w)  # a warm start that stalls: retry from the inverse dynamics
        rec = sol.to_dict()
        done[key] = rec
        if progress is not None and not sol.env:
            progress(f"{nlp.horizon:g} s w={tuple(w)} B={budgets}: {sol.status}; not scored: {sol.env_error}")
        elif progress is not None:
            e = sol.env
            progress(
                f"{nlp.horizon:g} s {nlp.index} w={tuple(w)} B={budgets}: {sol.status} in {sol.iterations} it, "
                f"{sol.solve_seconds:.1f} s; IAE = ({e['rod1']['IAE']:.4f}, {e['rod2']['IAE']:.4f}), "
                f"ITAE = ({e['rod1']['ITAE']:.4f}, {e['rod2']['ITAE']:.4f}), "
                f"ISV = ({e['rod1']['ISV']:.1f}, {e['rod2']['ISV']:.1f})"
            )
        return rec, sol

    tables = {(horizon_key_str(t["horizon"]), t["index"]): t for t in data.get("tables", [])}
    for index in indices:
        if trade_budgets is None:
            break
        nlp = BoundProblem(20.0, index, jit=True)
        trade = data.setdefault("trade", {"horizon": 20.0, "budgets": list(trade_budgets), "solutions": []})
        first = None  # every weighting starts from the equal weights' solution (a chain can strand in a poor optimum)
        for w in TRADE_WEIGHTS:
            rec, sol = run(nlp, (trade_budgets[0], trade_budgets[1]), w, first)
            if sol is not None:
                trade["solutions"].append(rec)
                save()
                if first is None and sol.converged and sol.env:
                    first = sol
    for hk in horizons:
        for index in indices:
            grid = DEFAULT_GRIDS.get((hk, index))
            if grid is None:
                raise ValueError(f"no grid for horizon {hk!r} and index {index!r}; grids: {sorted(DEFAULT_GRIDS)}")
            nlp = BoundProblem(float(hk), index, jit=True)
            table = tables.setdefault(
                (hk, index),
                {
                    "horizon": float(hk),
                    "index": index,
                    "budgets1": grid["budgets1"],
                    "budgets2": grid["budgets2"],
                    "solutions": [],
                },
            )
            data["tables"] = list(tables.values())
            for w in grid["weights"]:
                prev = None
                for i, b1 in enumerate(grid["budgets1"]):
                    row = grid["budgets2"] if i % 2 == 0 else grid["budgets2"][::-1]
                    for b2 in row:
                        rec, sol = run(nlp, (b1, b2), w, None if cold else prev)
                        if sol is not None:
                            table["solutions"].append(rec)
                            save()
                            prev = sol if sol.converged and sol.env else prev
    save()
    return data


#: The clairvoyant receding horizon of docs/front/bound.json: 100 s, windows of 3 s re-planned every 1 s, equal
#: joint weights, and the energy prices (rho_1, rho_2) in IAE per N^2 m^2 s that trace its trade with ISV (the
#: floor is a step over these points, so they are dense where the policies' energies are).
RECEDING: dict[str, Any] = {
    "horizon": 100.0,
    "window": 3.0,
    "apply": 1.0,
    "weights": [1.0, 1.0],
    "prices": [
        [1e-4, 1e-4],
        [3e-4, 3e-4],
        [3e-5, 3e-5],
        [1e-3, 1e-3],
        # a second pass, denser where the policies' 100 s energies are (ISV_1 7000-14000, ISV_2 1000-2500)
        [1e-4, 3e-4],
        [5e-5, 1e-4],
        [1e-5, 3e-5],
        [2e-4, 3e-4],
        [5e-5, 3e-4],
        [1e-4, 1e-3],
        [3e-5, 1e-4],
        [2e-4, 1e-3],
        [3e-6, 1e-5],
    ],
    "score_horizons": [20.0, 100.0],
}


def write_receding(
    path: str | Path,
    *,
    prices: Sequence[Sequence[float]] | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the clairvoyant receding horizon of :data:`RECEDING` (``prices``: its energy prices instead) and store
    each run in ``path``'s ``"receding"`` entry, writing the file after every run; a run already there (same
    horizon, window, apply, prices, weights) is kept, not redone. Returns the file's content."""
    from afsmc_gym.io import atomic_write

    p = Path(path)
    data: dict[str, Any] = json.loads(p.read_text(encoding="utf-8")) if p.exists() else {}
    cfg = RECEDING
    entry = data.setdefault(
        "receding",
        {
            "horizon": cfg["horizon"],
            "window": cfg["window"],
            "apply": cfg["apply"],
            "about": (
                "The 100 s floor: a clairvoyant receding horizon (afsmc_gym.paper.bound.RecedingHorizon), the "
                "bound's true-plant, known-disturbance problem over 3 s windows with the energy priced, re-planned "
                "every 1 s from the env's actual state and played on TwoLinkTracking-v0 at 1 ms; each run is an "
                "achievable clairvoyant point (an upper estimate of the least IAE at its energy), scored by the env."
            ),
            "solutions": [],
        },
    )

    def key(r: Mapping[str, Any]) -> tuple[Any, ...]:
        return (
            float(r["horizon"]),
            float(r["window"]),
            float(r["apply"]),
            tuple(float(v) for v in r["prices"]),
            tuple(float(v) for v in r["weights"]),
        )

    done = {key(r) for r in entry["solutions"]}
    rh = RecedingHorizon(cfg["horizon"], window=cfg["window"], apply=cfg["apply"])
    for rho in prices if prices is not None else cfg["prices"]:
        k = (cfg["horizon"], cfg["window"], cfg["apply"], tuple(float(v) for v in rho), tuple(cfg["weights"]))
        if k in done:
            continue
        sol = rh.run(rho, cfg["weights"], score_horizons=cfg["score_horizons"])
        entry["solutions"].append(sol.to_dict())
        done.add(k)
        atomic_write(p, lambda f: f.write(json.dumps(data, indent=1)))
        if progress is not None:
            e = sol.env[horizon_key_str(cfg["horizon"])]
            progress(
                f"receding {cfg['horizon']:g} s rho={tuple(rho)}: {sol.status_counts()} over {len(sol.statuses)} "
                f"windows, {sol.solve_seconds:.1f} s; IAE = ({e['rod1']['IAE']:.4f}, {e['rod2']['IAE']:.4f}), "
                f"ISV = ({e['rod1']['ISV']:.1f}, {e['rod2']['ISV']:.1f})"
            )
    return data


def write_polish(
    path: str | Path,
    indices: Sequence[str] = ("IAE", "ITAE"),
    *,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Re-solve every node of the 20 s grids (equal weights) warm-started from a clairvoyant receding-horizon run
    over 20 s (:data:`RECEDING`'s window, re-planning and prices): at each node, the run within the node's budgets
    with the least sum of the index. The solutions go into the same table with ``"warm_start"`` naming the run
    (a solution beaten on both joints by another of the same budgets is then left out as a poor local optimum,
    :meth:`BoundTable.usable`); a node with such a solution already is skipped (the file is the cache)."""
    from afsmc_gym.io import atomic_write

    p = Path(path)
    data: dict[str, Any] = json.loads(p.read_text(encoding="utf-8"))
    cfg = RECEDING
    rh = RecedingHorizon(20.0, window=cfg["window"], apply=cfg["apply"])
    starts: list[RecedingSolution] = []
    for rho in cfg["prices"]:
        run = rh.run(rho, cfg["weights"])
        starts.append(run)
        if progress is not None:
            e = run.env["20"]
            progress(
                f"receding 20 s rho={tuple(rho)}: {run.status_counts()}; IAE = ({e['rod1']['IAE']:.4f}, "
                f"{e['rod2']['IAE']:.4f}), ISV = ({e['rod1']['ISV']:.1f}, {e['rod2']['ISV']:.1f})"
            )
    for index in indices:
        table = next((t for t in data.get("tables", []) if float(t["horizon"]) == 20.0 and t["index"] == index), None)
        if table is None:
            continue
        nlp = BoundProblem(20.0, index, jit=True)
        for b1 in table["budgets1"]:
            for b2 in table["budgets2"]:
                done = any(
                    tuple(s["budgets"]) == (b1, b2) and s.get("warm_start") and s["weights"] == [1.0, 1.0]
                    for s in table["solutions"]
                )
                within = [r for r in starts if r.env["20"]["rod1"]["ISV"] <= b1 and r.env["20"]["rod2"]["ISV"] <= b2]
                if done or not within:
                    continue
                best = min(within, key=lambda r: r.env["20"]["rod1"][index] + r.env["20"]["rod2"][index])
                sol = nlp.solve((b1, b2), (1.0, 1.0), warm=best)
                rec = sol.to_dict()
                rec["warm_start"] = f"receding horizon over 20 s, prices {list(best.prices)}"
                table["solutions"].append(rec)
                atomic_write(p, lambda f: f.write(json.dumps(data, indent=1)))
                if progress is not None:
                    e = sol.env or sol.predicted
                    progress(
                        f"polish 20 s {index} B=({b1:g}, {b2:g}) from rho={list(best.prices)}: {sol.status} in "
                        f"{sol.iterations} it, {sol.solve_seconds:.1f} s; {index} = ({e['rod1'][index]:.4f}, "
                        f"{e['rod2'][index]:.4f}), ISV = ({e['rod1']['ISV']:.1f}, {e['rod2']['ISV']:.1f})"
                    )
    return data


def horizon_key_str(h: Any) -> str:
    """``20.0 -> "20"`` (the results.json key of a horizon)."""
    from afsmc_gym.sim.indices import horizon_key

    return horizon_key(float(h))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m afsmc_gym.paper.bound``: solve the bound's grids into a JSON (resuming from it)."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(prog="python -m afsmc_gym.paper.bound", description=main.__doc__)
    parser.add_argument("--out", default="docs/front/bound.json", help="the JSON (read first: the cache)")
    parser.add_argument("--horizons", nargs="+", default=["20"], choices=sorted({h for h, _ in DEFAULT_GRIDS}))
    parser.add_argument("--indices", nargs="+", default=["IAE"], choices=list(BOUND_INDICES), help="the objectives")
    parser.add_argument(
        "--trade-budgets",
        nargs=2,
        type=float,
        default=None,
        metavar=("B1", "B2"),
        help="20 s budgets at which to trace the joints' trade (default: VUFSW-fit's 20 s ISV, by a 20 s run)",
    )
    parser.add_argument("--no-trade", action="store_true", help="skip the trade between the joints")
    parser.add_argument("--cold", action="store_true", help="no warm starts on the grids")
    parser.add_argument(
        "--receding",
        action="store_true",
        help="run the 100 s clairvoyant receding horizon (RECEDING) instead of the grids",
    )
    parser.add_argument(
        "--polish",
        action="store_true",
        help="re-solve the 20 s grids' nodes (equal weights, --indices) warm-started from receding-horizon runs",
    )
    args = parser.parse_args(argv)
    if args.polish:
        write_polish(args.out, args.indices, progress=lambda m: print(m, file=sys.stderr, flush=True))
        print(f"wrote {args.out}")
        return 0
    if args.receding:
        write_receding(args.out, progress=lambda m: print(m, file=sys.stderr, flush=True))
        print(f"wrote {args.out}")
        return 0
    trade = None
    if not args.no_trade:
        if args.trade_budgets is not None:
            trade = (float(args.trade_budgets[0]), float(args.trade_budgets[1]))
        else:
            from afsmc_gym.sim import evaluate

            ev = evaluate(["VUFSW-fit"], horizons=(20.0,), record=False)
            ind = ev.table.to_dict()["20"]["VUFSW-fit"]
            trade = (round(ind["rod1"]["ISV"], 1), round(ind["rod2"]["ISV"], 1))
    write_bound(
        args.out,
        args.horizons,
        indices=args.indices,
        trade_budgets=trade,
        cold=args.cold,
        progress=lambda m: print(m, file=sys.stderr, flush=True),
    )
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
