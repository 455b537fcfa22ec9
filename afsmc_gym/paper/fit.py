"""Fitting the readings the paper leaves open: a grid over one per-joint bound, scored against Tables 2-3.

Section 5 prints ``M_1 = M_2 = 2`` for VUFSW's bound on ``|beta_i|`` while ``beta(0) = diag(5, 1)``: beta_1 starts
outside its bound, so the published ``M`` cannot be the bound the paper ran. This module treats a per-joint bound
(``M`` of VUFSW, ``Ms`` of FSW) as an unknown of two dimensions and runs every cell of a grid ``(b1, b2)`` on the
paper's scenario over 100 s, all cells at once: one native vector env with one plant per cell and one batched
controller whose bounds are set env by env (:meth:`~afsmc_gym.controllers.FuzzySMCController.set_env_bounds`).
Each cell is scored by the report's distance to the paper,

    d = exp(mean over the 12 cells (2 horizons x 2 joints x 3 indices) of |log(ours / paper)|),

so d = 1 is the paper exactly and d = 1.3 is on average 30 % off. :func:`bound_grid` returns a
:class:`GridResult` (the indices of every cell, the distance map, the best cell and the region within a tolerance
of it, a heatmap); ``afsmc-gym fit`` runs the VUFSW and FSW studies and writes the fitted preset.

Each cell is the same arithmetic as a single-env run of that controller with that bound (the vector env and the
batched controller equal the single-env paths; ``tests/paper/test_fit.py`` checks a cell against the harness).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.sim.indices import horizon_key
from afsmc_gym.sim.paper_tables import paper_table
from afsmc_gym.typing import FloatArray
from afsmc_gym.vocabulary import INDICES, JOINTS

if TYPE_CHECKING:
    pass

__all__ = ["GridResult", "bound_grid", "grid_distance"]


@dataclass
class GridResult:
    """The indices of every cell of a bound grid, and how far each cell is from the paper.

    ``indices[h][joint][index]`` has shape ``(len(values1), len(values2))`` (NaN where the run diverged before
    ``h``); ``distance`` is :func:`grid_distance` against the paper's row of ``paper_row``.
    """

    controller: str
    bound: str
    values1: FloatArray
    values2: FloatArray
    indices: dict[str, dict[str, dict[str, FloatArray]]]
    diverged_at: FloatArray
    paper_row: str
    overrides: dict[str, Any] = field(default_factory=dict)
    elapsed: float = math.nan
    cpu: float = math.nan

    @property
    def distance(self) -> FloatArray:
        """The distance to the paper of every cell, shape ``(len(values1), len(values2))``; inf if diverged."""
        return grid_distance(self.indices, self.paper_row)

    def best(self) -> tuple[float, float, float]:
        """``(b1, b2, distance)`` of the closest cell (the first in row-major order on a tie)."""
        d = self.distance
        i, j = np.unravel_index(int(np.argmin(d)), d.shape)
        return float(self.values1[i]), float(self.values2[j]), float(d[i, j])

    def region(self, tolerance: float = 0.05) -> NDArray[np.bool_]:
        """The cells within ``tolerance`` (relative) of the best distance: ``d <= (1 + tolerance) d_best``."""
        d = self.distance
        return np.asarray(d <= (1.0 + tolerance) * float(np.min(d)))

    def cell(self, b1: float, b2: float) -> dict[str, dict[str, dict[str, float]]]:
        """The indices of one cell (by its bound values), in the ``results.json`` layout."""
        i = int(np.argmin(np.abs(self.values1 - b1)))
        j = int(np.argmin(np.abs(self.values2 - b2)))
        if not (math.isclose(self.values1[i], b1) and math.isclose(self.values2[j], b2)):
            raise ValueError(f"({b1}, {b2}) is not a cell of this grid")
        return {
            h: {jn: {k: float(v[i, j]) for k, v in joint.items()} for jn, joint in per.items()}
            for h, per in self.indices.items()
        }

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data (strict JSON: ``null`` for a diverged cell)."""

        def clean(a: FloatArray) -> list[list[float | None]]:
            return [[float(v) if math.isfinite(v) else None for v in row] for row in np.asarray(a)]

        b1, b2, d = self.best()
        return {
            "controller": self.controller,
            "bound": self.bound,
            "overrides": self.overrides,
            "paper_row": self.paper_row,
            "values1": self.values1.tolist(),
            "values2": self.values2.tolist(),
            "best": {"values": [b1, b2], "distance": d},
            "distance": clean(self.distance),
            "diverged_at": clean(self.diverged_at),
            "indices": {
                h: {j: {i: clean(a) for i, a in per.items()} for j, per in joints.items()}
                for h, joints in self.indices.items()
            },
            "elapsed_s": self.elapsed if math.isfinite(self.elapsed) else None,
            "cpu_s": self.cpu if math.isfinite(self.cpu) else None,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, allow_nan=False)


def grid_distance(indices: Mapping[str, Mapping[str, Mapping[str, FloatArray]]], paper_row: str) -> FloatArray:
    """``exp(mean |log(ours / paper)|)`` over every cell the paper has (both horizons, both joints, the three
    indices), element-wise over the grid; ``inf`` where a needed value is not finite (a diverged run)."""
    paper = paper_table()
    logs = []
    for h, joints in indices.items():
        ref = paper.get(h, {}).get(paper_row)
        if ref is None:
            continue
        for j in JOINTS:
            for i in INDICES:
                v = np.asarray(joints[j][i], dtype=np.float64)
                with np.errstate(divide="ignore", invalid="ignore"):
                    logs.append(np.where(np.isfinite(v) & (v > 0), np.abs(np.log(v / ref[j][i])), np.inf))
    if not logs:
        raise ValueError(f"the paper has no row {paper_row!r} at the horizons {list(indices)}")
    return np.asarray(np.exp(np.mean(logs, axis=0)))


def _run_cells(
    controller: str,
    field_name: str,
    bounds: FloatArray,
    horizons: Sequence[float],
    overrides: Mapping[str, Any],
    control_period: float,
    substeps: int,
) -> tuple[dict[str, dict[str, dict[str, FloatArray]]], FloatArray]:
    """Run the cells ``bounds`` (n, 2) on the paper's scenario; indices at each horizon and divergence times."""
    from afsmc_gym.controllers import make_controller
    from afsmc_gym.envs.tracking import TwoLinkTrackingVectorEnv

    n = bounds.shape[0]
    keys = [horizon_key(h) for h in horizons]
    steps = [round(float(h) / control_period) for h in horizons]
    env = TwoLinkTrackingVectorEnv(
        num_envs=n, horizon=None, control_period=control_period, substeps=substeps, autoreset_mode="disabled"
    )
    ctrl = make_controller(controller, dict(overrides), num_envs=n, dt=control_period)
    ctrl.set_env_bounds(field_name, bounds)
    obs, info = env.reset(seed=0)
    alive = np.ones(n, dtype=bool)
    diverged_at = np.full(n, math.nan)
    out: dict[str, dict[str, dict[str, FloatArray]]] = {}
    for k in range(1, max(steps) + 1):
        u = ctrl.act(obs)
        bad = alive & ~np.isfinite(u).all(axis=1)
        if bad.any():
            diverged_at[bad] = (k - 1) * control_period
            alive &= ~bad
        obs, _, terminated, _, info = env.step(np.where(alive[:, None], u, 0.0))
        newly = terminated & alive
        if newly.any():
            diverged_at[newly] = k * control_period
            alive &= ~terminated
        if k in steps:
            key = keys[steps.index(k)]
            out[key] = {
                j: {i: np.where(alive, np.asarray(info[i], dtype=np.float64)[:, jn], math.nan) for i in INDICES}
                for jn, j in enumerate(JOINTS)
            }
    env.close()
    return out, diverged_at


def _run_chunk(args: tuple[Any, ...]) -> tuple[dict[str, dict[str, dict[str, FloatArray]]], FloatArray, float]:
    c0 = time.process_time()
    ind, div = _run_cells(*args)
    return ind, div, time.process_time() - c0


def bound_grid(
    controller: str,
    field_name: str,
    values1: ArrayLike,
    values2: ArrayLike,
    *,
    horizons: Sequence[float] = (20.0, 100.0),
    overrides: Mapping[str, Any] | None = None,
    paper_row: str | None = None,
    control_period: float = 1e-3,
    substeps: int = 1,
    jobs: int = 1,
    progress: Callable[[str], None] | None = None,
) -> GridResult:
    """Run ``controller`` (its section 5 parameters, plus ``overrides``) on the paper's scenario for every cell
    ``(values1[i], values2[j])`` of the per-joint bound ``field_name`` ("M" for VUFSW, "Ms" for FSW), batched,
    in ``jobs`` worker processes; scored against the paper's row ``paper_row`` (default: the controller's)."""
    from afsmc_gym.config import base_controller_name

    base = base_controller_name(controller)
    v1 = np.asarray(values1, dtype=np.float64).reshape(-1)
    v2 = np.asarray(values2, dtype=np.float64).reshape(-1)
    if not v1.size or not v2.size:
        raise ValueError("bound_grid needs at least one value on each axis")
    if not (np.isfinite(v1).all() and np.isfinite(v2).all()) or (v1 < 0).any() or (v2 < 0).any():
        raise ValueError(f"bound values must be finite and >= 0, got {v1.tolist()} and {v2.tolist()}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    if field_name in dict(overrides or {}):
        raise ValueError(f"{field_name!r} is the grid's axis; it cannot also be an override")
    grid = np.stack(np.meshgrid(v1, v2, indexing="ij"), axis=-1).reshape(-1, 2)
    parts = [c for c in np.array_split(grid, min(jobs, grid.shape[0])) if c.shape[0]]
    args = [
        (controller, field_name, c, tuple(horizons), dict(overrides or {}), control_period, substeps) for c in parts
    ]
    t0 = time.perf_counter()
    if progress is not None:
        progress(f"{controller}: {grid.shape[0]} cells of ({field_name}_1, {field_name}_2) x {max(horizons):g} s")
    if len(args) == 1:
        results = [_run_chunk(args[0])]
    else:
        from afsmc_gym.parallel import mp_context

        with ProcessPoolExecutor(max_workers=len(args), mp_context=mp_context()) as pool:
            results = list(pool.map(_run_chunk, args))
    elapsed = time.perf_counter() - t0
    shape = (v1.size, v2.size)
    indices = {
        h: {j: {i: np.concatenate([r[0][h][j][i] for r in results]).reshape(shape) for i in INDICES} for j in JOINTS}
        for h in results[0][0]
    }
    diverged = np.concatenate([r[1] for r in results]).reshape(shape)
    return GridResult(
        controller=controller,
        bound=field_name,
        values1=v1,
        values2=v2,
        indices=indices,
        diverged_at=diverged,
        paper_row=paper_row or base,
        overrides=dict(overrides or {}),
        elapsed=elapsed,
        cpu=sum(r[2] for r in results),
    )


# ---------------------------------------------------------------------- the study behind the VUFSW-fit preset
#: The coarse grid of VUFSW's bound (issue: M_1 in 2..30, M_2 in 2..20, step 1) and the refinement around its
#: best cell (M_1 +- 6 in steps of 0.5, M_2 +- 1 in steps of 0.1).
VUFSW_COARSE = (np.arange(2.0, 30.01, 1.0), np.arange(2.0, 20.01, 1.0))
VUFSW_FINE_HALF_WIDTH = ((6.0, 0.5), (1.0, 0.1))
#: FSW's bound on ||theta_si||: Ms_1 in 5..100 (step 5), Ms_2 in 2..40 (step 2), each input reading.
FSW_GRID = (np.arange(5.0, 100.01, 5.0), np.arange(2.0, 40.01, 2.0))
#: ``quick`` mode: the paper's 20 s table only.
QUICK_HORIZONS = (20.0,)


def _axis(lo: float, hi: float, step: float) -> FloatArray:
    n = round((hi - lo) / step)
    values: FloatArray = lo + step * np.arange(n + 1, dtype=np.float64)
    return np.round(values, 6)


def refine_around(
    coarse: GridResult, half_width: tuple[tuple[float, float], tuple[float, float]]
) -> tuple[FloatArray, FloatArray]:
    """The axes of a finer grid around the best cell of ``coarse``: ``((w1, step1), (w2, step2))`` gives
    ``b1 +- w1`` in steps of ``step1`` (clipped to the coarse grid's range), and the same for the second axis."""
    b1, b2, _ = coarse.best()
    (w1, s1), (w2, s2) = half_width
    lo1, hi1 = max(b1 - w1, float(coarse.values1.min())), min(b1 + w1, float(coarse.values1.max()))
    lo2, hi2 = max(b2 - w2, float(coarse.values2.min())), min(b2 + w2, float(coarse.values2.max()))
    return _axis(lo1, hi1, s1), _axis(lo2, hi2, s2)


@dataclass
class FitStudy:
    """The grids behind the VUFSW-fit preset and the FSW comparison: VUFSW coarse and fine, FSW per input."""

    vufsw_coarse: GridResult
    vufsw_fine: GridResult
    fsw: dict[str, GridResult]

    @property
    def fitted(self) -> tuple[float, float, float]:
        """``(M_1, M_2, distance)`` of the best cell of the fine grid (the VUFSW-fit preset)."""
        return self.vufsw_fine.best()

    @property
    def elapsed(self) -> float:
        return self.vufsw_coarse.elapsed + self.vufsw_fine.elapsed + sum(g.elapsed for g in self.fsw.values())


def run_fit_study(*, jobs: int = 1, quick: bool = False, progress: Callable[[str], None] | None = None) -> FitStudy:
    """Run the VUFSW bound grid (coarse, then fine around its best cell) and FSW's ``Ms`` grid for both input
    readings, over 100 s (``quick``: 20 s only, 2 x 2 grids, to test the machinery)."""
    horizons = QUICK_HORIZONS if quick else (20.0, 100.0)
    c1, c2 = (np.array([2.0, 20.0]), np.array([2.0, 7.0])) if quick else VUFSW_COARSE
    kw: dict[str, Any] = {"horizons": horizons, "jobs": jobs, "progress": progress}
    coarse = bound_grid("VUFSW", "M", c1, c2, **kw)
    f1, f2 = refine_around(coarse, ((2.0, 1.0), (1.0, 0.5)) if quick else VUFSW_FINE_HALF_WIDTH)
    fine = bound_grid("VUFSW", "M", f1, f2, **kw)
    s1, s2 = (np.array([50.0, 90.0]), np.array([20.0, 36.0])) if quick else FSW_GRID
    fsw = {
        reading: bound_grid("FSW", "Ms", s1, s2, overrides={"fsw_contracted_input": contracted}, **kw)
        for reading, contracted in (("fixed", False), ("contracted", True))
    }
    return FitStudy(coarse, fine, fsw)
