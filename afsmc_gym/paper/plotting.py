"""Figures 1-4 of the paper from rollouts, and a chart of an index table against the paper's.

matplotlib is imported here only (lazily, by these functions), through its object-oriented API
(:class:`matplotlib.figure.Figure`, no pyplot): figures work on a headless machine without choosing a backend.

=========== ======== ============================================================
quantity    figure   what is drawn (two subplots: joint 1 above, joint 2 below)
=========== ======== ============================================================
tracking    1        ``q_i`` of every policy and the reference ``y_di = sin t``
error       2        tracking errors ``e_i = y_di - q_i``
sliding     3        sliding surfaces ``s_i = de_i + 5 e_i``
torque      4        control torques ``u_i``
=========== ======== ============================================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from afsmc_gym.vocabulary import INDICES, JOINTS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from afsmc_gym.paper.fit import GridResult
    from afsmc_gym.sim.indices import IndexTable
    from afsmc_gym.sim.rollout import Rollout

__all__ = ["FIGURES", "QUANTITIES", "plot_grid", "plot_quantity", "plot_ratios"]

#: quantity -> (paper figure number, title, y label per joint, file stem).
QUANTITIES: dict[str, tuple[int, str, str, str]] = {
    "tracking": (1, "Angular trajectory tracking", "q{j} (rad)", "fig1_tracking"),
    "error": (2, "Tracking errors", "e{j} (rad)", "fig2_tracking_error"),
    "sliding": (3, "Sliding surfaces", "s{j} = de{j} + 5 e{j}", "fig3_sliding_surface"),
    "torque": (4, "Control torques", "u{j} (N m)", "fig4_torque"),
}
#: File stems of Figures 1-4, by quantity.
FIGURES: dict[str, str] = {q: v[3] for q, v in QUANTITIES.items()}

_STYLES: dict[str, dict[str, Any]] = {
    "CSW": {"color": "tab:blue", "linestyle": "-", "alpha": 0.7},
    "FSW": {"color": "tab:green", "linestyle": "--"},
    "VUFSW": {"color": "tab:red", "linestyle": "-."},
    "VUFSW-fit": {"color": "tab:purple", "linestyle": "-"},
}


def _series(r: Rollout, quantity: str) -> tuple[np.ndarray, np.ndarray]:
    if quantity == "tracking":
        return r.t, r.q
    if quantity == "error":
        return r.t, r.e
    if quantity == "sliding":
        return r.t, r.s
    return r.t[:-1], r.u


def plot_quantity(
    rollouts: Sequence[Rollout],
    quantity: str = "tracking",
    *,
    t_max: float | None = None,
    figsize: tuple[float, float] = (7.0, 5.0),
    dpi: float = 100.0,
) -> Figure:
    """One figure with two subplots (joint 1, joint 2) of ``quantity`` for every rollout, over ``[0, t_max]``.

    ``quantity`` is one of :data:`QUANTITIES`; ``t_max=None`` draws whole runs. The legend stands below the
    axes, never over the curves, and the figure grows by its rows; beyond ten policies the curves take the 20
    colours of ``tab20`` and alternate solid and dashed lines, so that every one stays distinguishable.
    """
    if quantity not in QUANTITIES:
        raise ValueError(f"unknown quantity {quantity!r}; valid ones are {list(QUANTITIES)}")
    from matplotlib.figure import Figure

    number, title, ylabel, _ = QUANTITIES[quantity]
    shown = [r for r in rollouts if r.t.size]
    entries = len(shown) + (quantity == "tracking")
    ncol = min(5, max(entries, 1))
    rows = -(-entries // ncol)
    fig = Figure(figsize=(figsize[0], figsize[1] + 0.25 * rows), dpi=dpi, layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    drawn = False
    many = len(shown) > 10
    for k, r in enumerate(shown):
        t, y = _series(r, quantity)
        sel = slice(None) if t_max is None else t <= t_max + 1e-12
        style = _STYLES.get(r.name, {})
        if many:
            import matplotlib

            style = {"color": matplotlib.colormaps["tab20"](k % 20), "linestyle": ("-", "--")[(k // 20 + k) % 2]}
        for j, ax in enumerate(axes):
            ax.plot(t[sel], y[sel, j], label=r.name, linewidth=0.9, **style)
        if quantity == "tracking" and not drawn:
            for j, ax in enumerate(axes):
                ax.plot(r.t[sel], r.yd[sel, j], color="black", linewidth=0.9, linestyle=":", label="reference")
            drawn = True
    for j, ax in enumerate(axes):
        ax.set_ylabel(ylabel.format(j=j + 1))
        ax.grid(True, linewidth=0.3)
        if quantity in ("error", "sliding"):
            ax.axhline(0.0, color="0.5", linewidth=0.5)
    axes[-1].set_xlabel("t (s)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", fontsize="small", ncol=ncol, frameon=False)
    fig.suptitle(f"Figure {number}: {title}")
    return fig


def plot_ratios(table: IndexTable, reference: IndexTable) -> Figure:
    """Bars of ``table / reference`` per index and joint, one panel per horizon (log scale; 1 = the paper)."""
    from matplotlib.figure import Figure

    ratios = table.ratios(reference)
    hs = ratios.horizons
    fig = Figure(figsize=(7.0, 2.6 * max(1, len(hs))), dpi=100, layout="constrained")
    axes = np.atleast_1d(fig.subplots(max(1, len(hs)), 1, sharex=True))
    labels = [f"{j}\n{i}" for j in JOINTS for i in INDICES]
    xs = np.arange(len(labels))
    for ax, h in zip(axes, hs, strict=False):
        pols = list(ratios.values[h])
        width = 0.8 / max(1, len(pols))
        for n, p in enumerate(pols):
            vals = [ratios.values[h][p][j][i] for j in JOINTS for i in INDICES]
            vals = [v if math.isfinite(v) and v > 0 else np.nan for v in vals]
            ax.bar(xs + (n - (len(pols) - 1) / 2) * width, vals, width, label=p, color=_STYLES.get(p, {}).get("color"))
        ax.axhline(1.0, color="black", linewidth=0.7)
        ax.set_yscale("log")
        ax.set_ylabel(f"ours / paper, {h} s")
        ax.grid(True, axis="y", linewidth=0.3)
    axes[-1].set_xticks(xs, labels)
    axes[0].legend(fontsize="small", ncol=3)
    return fig


def plot_grid(grid: GridResult, ax: Any = None, tolerance: float = 0.05) -> Figure:
    """A heatmap of a bound grid's distance to the paper, the best cell marked and the region within ``tolerance``
    outlined (``ax``: draw into it, else a new figure)."""
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(7.0, 5.0))
    else:
        fig = ax.figure
    d = grid.distance
    shown = np.where(np.isfinite(d), d, np.nan)
    vmax = float(np.nanpercentile(shown, 95)) if np.isfinite(shown).any() else 2.0
    im = ax.pcolormesh(
        grid.values2,
        grid.values1,
        shown,
        shading="nearest",
        cmap="viridis_r",
        vmin=float(np.nanmin(shown)),
        vmax=vmax,
    )
    fig.colorbar(im, ax=ax, label="distance to the paper, exp(mean |log(ours/paper)|)")
    reg = grid.region(tolerance).astype(float)
    if reg.any() and len(grid.values1) > 1 and len(grid.values2) > 1:
        ax.contour(grid.values2, grid.values1, reg, levels=[0.5], colors="white", linewidths=1.2)
    b1, b2, best = grid.best()
    ax.plot([b2], [b1], marker="*", color="red", markersize=14, linestyle="none", label=f"best: x{best:.3f}")
    ax.set_xlabel(f"{grid.bound}_2 (joint 2)")
    ax.set_ylabel(f"{grid.bound}_1 (joint 1)")
    extra = ", ".join(f"{k}={v}" for k, v in grid.overrides.items())
    ax.set_title(
        f"{grid.controller}: distance to the paper over ({grid.bound}_1, {grid.bound}_2)"
        + (f", {extra}" if extra else "")
    )
    ax.legend(loc="upper right")
    fig.tight_layout()
    return fig
