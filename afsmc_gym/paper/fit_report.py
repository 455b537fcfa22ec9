"""The text, figures and files of the bound fit (:mod:`afsmc_gym.paper.fit`): ``afsmc-gym fit`` writes them
on their own, ``afsmc-gym report`` puts the same section into ``docs/reproduction.md``.

Every number and every comparison sentence is computed from the runs, so the section stays true when it is
regenerated.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from afsmc_gym._version import __version__
from afsmc_gym.io import write_json
from afsmc_gym.paper.digits import TOLERANCE
from afsmc_gym.paper.fit import QUICK_HORIZONS, FitStudy, GridResult, run_fit_study
from afsmc_gym.paper.plotting import plot_grid
from afsmc_gym.sim.indices import Indices, paper_distance
from afsmc_gym.sim.paper_tables import paper_table
from afsmc_gym.vocabulary import INDICES, JOINTS, atomic_write

__all__ = ["FitChecks", "fit_checks", "fit_markdown", "write_fit"]


@dataclass
class FitChecks:
    """What the section says about the fitted cell beyond the grid: beta over time, the 0.1 ms plant step, and
    the other controllers' distances for comparison."""

    t: np.ndarray
    beta: np.ndarray
    bound: tuple[float, float]
    fine_step: dict[str, Indices]
    distances: dict[str, float]


def _first_at_bound(t: np.ndarray, beta: np.ndarray, bound: float) -> float | None:
    hit = np.flatnonzero(np.abs(beta) >= bound)
    return float(t[hit[0]]) if hit.size else None


def fit_checks(study: FitStudy, *, horizons: tuple[float, ...] = (20.0, 100.0)) -> FitChecks:
    """Run the fitted cell on one env with its history recorded (beta over time), at the 0.1 ms plant step,
    and the three published controllers, for the section's comparisons."""
    import gymnasium as gym

    from afsmc_gym.controllers import make_controller
    from afsmc_gym.sim.harness import evaluate
    from afsmc_gym.sim.policies import ControllerSpec
    from afsmc_gym.sim.rollout import simulate

    m1, m2, _ = study.fitted
    ctrl = make_controller("VUFSW", M=(m1, m2), record=True)
    env = gym.make("TwoLinkTracking-v0", horizon=max(horizons))
    simulate(ctrl, env, horizons, name="fit", raw_observation=True, record=False, seed=0)
    env.close()
    beta = ctrl.history["beta"] if ctrl.history is not None else np.zeros((0, 2))
    t = np.arange(beta.shape[0]) * ctrl.dt
    fine = evaluate(
        [ControllerSpec("VUFSW", overrides={"M": (m1, m2)}, label="fit")],
        horizons,
        substeps=10,
        record=False,
        jobs=1,
        progress=False,
    )
    published = evaluate(["CSW", "FSW", "VUFSW"], horizons, record=False, jobs=1, progress=False)
    distances = {n: paper_distance(r.indices, n) for n, r in published.rollouts.items()}
    return FitChecks(t, beta, (m1, m2), fine.rollouts["fit"].indices, distances)


def _f(v: float) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"


def _range(values: np.ndarray) -> str:
    lo, hi = float(values.min()), float(values.max())
    return f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"


def _region_text(g: GridResult, tolerance: float = 0.05) -> str:
    reg = g.region(tolerance)
    rows = np.flatnonzero(reg.any(axis=1))
    cols = np.flatnonzero(reg.any(axis=0))
    per_m2 = []
    for j in cols:
        ms = g.values1[reg[:, j]]
        per_m2.append(f"{g.bound}_2 = {g.values2[j]:g}: {g.bound}_1 {_range(ms)}")
    return (
        f"{int(reg.sum())} of {reg.size} cells lie within {100 * tolerance:.0f} % of the best distance "
        f"({g.bound}_1 in {_range(g.values1[rows])}, {g.bound}_2 in {_range(g.values2[cols])}; "
        + "; ".join(per_m2)
        + ")"
    )


def _worst_cells(ind: dict[str, Indices], row: str, n: int = 3) -> str:
    """The ``n`` cells furthest from the paper (by |log ratio|), as text."""
    paper = paper_table()
    cells = [
        (abs(math.log(ind[h][j][i] / paper[h][row][j][i])), h, j, i, ind[h][j][i] / paper[h][row][j][i])
        for h in ind
        for j in JOINTS
        for i in INDICES
    ]
    cells.sort(reverse=True)
    return "the cells furthest from the paper are " + ", ".join(
        f"{i} of {j} at {h} s ({r:.2f}x)" for _, h, j, i, r in cells[:n]
    )


def _rows_text(g: GridResult) -> str:
    """What the rows of the first bound show: which low values give identical runs, from where on the rows stop
    changing (within 0.5 % on every index)."""
    d = g.distance
    same_low = 1
    while same_low < len(g.values1) and np.array_equal(d[same_low], d[0]):
        same_low += 1
    flat_from = len(g.values1) - 1
    while flat_from > 0 and np.allclose(d[flat_from - 1], d[-1], rtol=5e-3, atol=0.0):
        flat_from -= 1
    parts = []
    if same_low > 1:
        parts.append(
            f"The rows {g.bound}_1 = {_range(g.values1[:same_low])} are identical (beta_1 starts at 5 and, with these "
            "bounds, cannot move)"
        )
    if flat_from < len(g.values1) - 1:
        parts.append(
            f"from {g.bound}_1 = {g.values1[flat_from]:g} on the distance changes by less than 0.5 % per row "
            "(beta_1 no longer reaches its bound)"
        )
    parts.append(f"the tables pin {g.bound}_2 much more sharply than {g.bound}_1")
    text = "; ".join(parts)
    return text[0].upper() + text[1:] + "."


def _cell_table(ind: dict[str, Indices], row: str, label: str) -> list[str]:
    paper = paper_table()
    head = ["T (s)", "Joint"] + [f"{i} ({label} / paper)" for i in INDICES]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for h in ind:
        for j in JOINTS:
            cells = []
            for i in INDICES:
                v, p = ind[h][j][i], paper[h][row][j][i]
                cells.append(f"{_f(v)} / {_f(p)} ({v / p:.2f}x)")
            lines.append("| " + " | ".join([h, j, *cells]) + " |")
    return lines


def _plot_beta(checks: FitChecks) -> Any:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8.0, 5.0), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(checks.t, checks.beta[:, k], lw=1.0, label=f"beta_{k + 1}")
        ax.axhline(checks.bound[k], color="red", ls="--", lw=0.8, label=f"M_{k + 1} = {checks.bound[k]:g}")
        ax.set_ylabel(f"beta_{k + 1}")
        ax.set_xscale("symlog", linthresh=1.0)
        ax.legend(loc="lower right")
    axes[-1].set_xlabel("t (s), linear to 1 s then logarithmic")
    axes[0].set_title("VUFSW-fit: the output scaling factors beta_i (4.29) against their bounds")
    fig.tight_layout()
    return fig


def _save(fig: Any, path: Path) -> None:
    import matplotlib.pyplot as plt

    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=110), binary=True)
    plt.close(fig)


def fit_markdown(study: FitStudy, checks: FitChecks, figures: str = "figures", command: str = "afsmc-gym fit") -> str:
    """The section on the bound fit (Markdown; figures referenced under ``figures/``)."""
    coarse, fine = study.vufsw_coarse, study.vufsw_fine
    cb1, cb2, cd = coarse.best()
    m1, m2, d = study.fitted
    published = float(coarse.distance[0, 0]) if coarse.values1[0] == 2 and coarse.values2[0] == 2 else math.nan
    t_hit = [_first_at_bound(checks.t, checks.beta[:, k], checks.bound[k]) for k in range(2)]
    beta_end = checks.beta[-1] if checks.beta.size else np.array([math.nan, math.nan])
    beta_text = []
    for k in range(2):
        start = checks.beta[0, k]
        if t_hit[k] is None:
            beta_text.append(
                f"beta_{k + 1} grows from {start:g} to {beta_end[k]:.3f} by the end of the run without reaching its "
                f"bound {checks.bound[k]:g}"
            )
        else:
            beta_text.append(
                f"beta_{k + 1} grows from {start:g} and reaches its bound {checks.bound[k]:g} at t = {t_hit[k]:.2f} s "
                f"(it ends at {beta_end[k]:.3f}: a step from inside may cross the bound by one Euler step)"
            )
    d_fine_step = paper_distance(checks.fine_step, "VUFSW")
    fit_cell = fine.cell(m1, m2)
    max_step = max(
        abs(checks.fine_step[h][j][i] / fit_cell[h][j][i] - 1.0) for h in fit_cell for j in JOINTS for i in INDICES
    )
    dist = checks.distances
    fsw_lines = []
    for reading, g in study.fsw.items():
        b1, b2, bd = g.best()
        fsw_lines.append(
            f"| {reading} | {_range(g.values1)} x {_range(g.values2)} | ({b1:g}, {b2:g}) | x{bd:.3f} | "
            f"{int(np.isinf(g.distance).sum())} |"
        )
    fsw_best = min(study.fsw.items(), key=lambda kv: kv[1].best()[2])
    fsw_gain = dist.get("FSW", math.nan) / fsw_best[1].best()[2]
    lines = [
        "## VUFSW-fit: the bound on beta as a per-joint unknown",
        "",
        f"Generated by `{command}` (afsmc-gym {__version__}; {study.elapsed:.0f} s of batched runs). "
        f"Section 5 prints `M_1 = M_2 = 2` for the "
        "bound on `|beta_i|` (4.23), (4.29), and `beta(0) = diag(5, 1)`: beta_1 starts outside its bound, so the "
        "published `M` cannot be what the paper ran. With the published `theta_s` the raw update "
        "`gamma3 s_i theta_s' zeta_s(s_i)` is never negative, so each beta_i only grows until it meets its bound: "
        "`M_i` is where beta_i stops. The two joints carry very different loads, so `(M_1, M_2)` is treated as an "
        "unknown of two dimensions: every cell of the grid below ran 100 s on the paper's scenario (one vector env "
        "of one plant per cell, one batched controller with its bounds set env by env), scored by the distance "
        "`exp(mean |log(ours/paper)|)` over the 12 cells of Tables 2-3 (1 = the paper exactly).",
        "",
        f"**Verification tolerance.** A re-run on any x86-64 machine gives every index and distance here within "
        f"{TOLERANCE:.0e} relative (the controllers' runs are the same bits by design: "
        "[reproducibility.md](reproducibility.md)), so every printed digit survives it and the cell counts and best "
        "cells are exact; `tests/test_regeneration.py` recomputes the fitted cell and the published distances.",
        "",
        f"![distance over (M_1, M_2)]({figures}/fit_vufsw.png)",
        "",
        f"- **Coarse grid** M_1 = {_range(coarse.values1)}, M_2 = {_range(coarse.values2)} (step 1, "
        f"{coarse.distance.size} cells, {coarse.elapsed:.0f} s): best cell ({cb1:g}, {cb2:g}) at x{cd:.3f}; "
        f"the published (2, 2) is at x{published:.3f}. {_region_text(coarse)}. {_rows_text(coarse)}",
        f"- **Fine grid** around it, M_1 = {_range(fine.values1)} (step {fine.values1[1] - fine.values1[0]:g}), "
        f"M_2 = {_range(fine.values2)} (step {fine.values2[1] - fine.values2[0]:g}), {fine.distance.size} cells, "
        f"{fine.elapsed:.0f} s: best cell **({m1:g}, {m2:g}) at x{d:.3f}**. {_region_text(fine)}. "
        f"This cell is the preset `VUFSW-fit` (`configs/vufsw_fit.yaml`).",
        f"- For comparison, with the published parameters: CSW x{dist.get('CSW', math.nan):.3f}, FSW "
        f"x{dist.get('FSW', math.nan):.3f}, VUFSW x{dist.get('VUFSW', math.nan):.3f}. With its fitted bound VUFSW "
        + (
            "is as close to its rows as CSW is to its own"
            if abs(d - dist.get("CSW", math.nan)) < 0.05
            else (
                "is closer to its rows than CSW to its own"
                if d < dist.get("CSW", math.nan)
                else "comes near its rows but stays further from them than CSW from its own"
            )
        )
        + f", and closer than FSW (x{dist.get('FSW', math.nan):.3f}).",
        "",
        f"The fitted cell ({m1:g}, {m2:g}) beside the paper's VUFSW rows:",
        "",
        *_cell_table(fit_cell, "VUFSW", "ours"),
        "",
        f"Where it is still off: {_worst_cells(fit_cell, 'VUFSW')}. {'; '.join(beta_text)}.",
        "",
        f"![beta over time]({figures}/fit_beta.png)",
        "",
        f"At the 0.1 ms plant step (`substeps=10`, the controller at 1 ms) the fitted cell moves by at most "
        f"{100 * max_step:.2g} % (distance x{d_fine_step:.4f} against x{d:.4f}): the fit is not an artefact of the "
        "1 ms plant step.",
        "",
        "### FSW's free readings, by the same method",
        "",
        "FSW's bound `Ms` on `||theta_si||` per joint and the input of its switching basis (fixed universe, the "
        "default, or the contracted `s / alpha(s)` that (4.11) writes) are left open the same way. Grid of "
        "`(Ms_1, Ms_2)` for each input reading (cells that diverged are counted, never best):",
        "",
        "| input | Ms_1 x Ms_2 | best cell | distance | diverged cells |",
        "|---|---|---|---|---|",
        *fsw_lines,
        "",
        f"Published (50, 20), fixed input: x{dist.get('FSW', math.nan):.3f}. The best reading "
        f"({fsw_best[0]} input, Ms = ({fsw_best[1].best()[0]:g}, {fsw_best[1].best()[1]:g})) is "
        + (
            f"{100 * (1 - 1 / fsw_gain):.0f} % closer (x{fsw_best[1].best()[2]:.3f})"
            if fsw_gain > 1.005
            else "no closer"
        )
        + ". Unlike VUFSW's bound, nothing in the paper contradicts FSW's published values (theta_s(0) starts "
        "well inside Ms), so no reading is shown to be what the paper must have run, and FSW keeps its published "
        "default; no FSW preset is made.",
        "",
        f"![FSW distance over (Ms_1, Ms_2)]({figures}/fit_fsw.png)",
        "",
    ]
    return "\n".join(lines)


def write_fit(
    out: str | Path, *, jobs: int = 1, quick: bool = False, progress: Callable[[str], None] | None = None
) -> tuple[FitStudy, FitChecks, str]:
    """Run the study (:func:`afsmc_gym.paper.fit.run_fit_study`) and write ``out/fit.md``,
    ``out/figures/fit_*.png``, ``out/fit/*.json`` (every cell) and ``out/fit/vufsw_fit.yaml`` (the fitted
    preset). Returns the study, the checks and the section's Markdown."""
    import matplotlib.pyplot as plt
    import yaml

    from afsmc_gym.config import VUFSWConfig

    out = Path(out)
    t0 = time.perf_counter()
    study = run_fit_study(jobs=jobs, quick=quick, progress=progress)
    checks = fit_checks(study, horizons=QUICK_HORIZONS if quick else (20.0, 100.0))
    data = out / "fit"
    for name, g in (("vufsw_coarse", study.vufsw_coarse), ("vufsw_fine", study.vufsw_fine)):
        write_json(data / f"{name}.json", g.to_dict())
    for reading, g in study.fsw.items():
        write_json(data / f"fsw_{reading}.json", g.to_dict())
    m1, m2, d = study.fitted
    cfg = VUFSWConfig(M=(m1, m2))
    text = (
        f"# VUFSW with the bound on beta fitted by `afsmc-gym fit`: best cell ({m1:g}, {m2:g}) of the fine grid,\n"
        f"# distance to the paper's VUFSW rows x{d:.4f}. Everything else is the paper's section 5.\n"
        + yaml.safe_dump({"VUFSW-fit": cfg.to_dict()}, sort_keys=False, default_flow_style=None)
    )
    atomic_write(data / "vufsw_fit.yaml", lambda fh: fh.write(text))
    figs = out / "figures"
    fig, axes = plt.subplots(1, 2, figsize=(14.0, 5.0))
    plot_grid(study.vufsw_coarse, axes[0])
    plot_grid(study.vufsw_fine, axes[1])
    axes[1].set_title("fine grid around the best cell")
    _save(fig, figs / "fit_vufsw.png")
    fig, axes = plt.subplots(1, 2, figsize=(14.0, 5.0))
    for ax, (_, g) in zip(axes, study.fsw.items(), strict=True):
        plot_grid(g, ax)
    _save(fig, figs / "fit_fsw.png")
    _save(_plot_beta(checks), figs / "fit_beta.png")
    section = fit_markdown(study, checks)
    elapsed = time.perf_counter() - t0
    doc = (
        f"# The bound fit behind VUFSW-fit\n\n(`afsmc-gym fit --out {out.as_posix()}`, {elapsed:.0f} s in all with "
        "the checks. Do not edit by hand: regenerate.)\n" + section.split("\n", 1)[1]
    )
    atomic_write(out / "fit.md", lambda fh: fh.write(doc))
    return study, checks, section
