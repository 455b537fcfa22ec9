"""Figures of a robustness benchmark: :func:`plot_sweeps` and :func:`plot_monte_carlo` (matplotlib, imported
lazily with the Agg backend)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from afsmc_gym.robustness.runner import DIVERGED, SKIPPED, BenchmarkResult
from afsmc_gym.robustness.stats import _select, sweep_table
from afsmc_gym.vocabulary import JOINTS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_monte_carlo", "plot_sweeps"]


def _log_axis(ax: Any) -> None:
    """A log y axis when the data span a decade or more, else a linear one; plain number labels."""
    from matplotlib.ticker import FormatStrFormatter, NullFormatter

    data = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
    vals = np.concatenate([d[np.isfinite(d) & (d > 0)] for d in data]) if data else np.empty(0)
    if vals.size and vals.max() >= 10 * vals.min():
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(NullFormatter())
    ax.tick_params(labelsize=7)


def plot_sweeps(result: BenchmarkResult) -> Figure:
    """One panel per swept factor: IAE rod1 + rod2 against the level, a curve per policy; a diverged run is a
    cross at the top of its panel."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    table = sweep_table(result)
    n = max(len(table), 1)
    cols = min(5, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.5 * rows), squeeze=False)
    names = list(result.runs)
    cmap = plt.get_cmap("tab10" if len(names) <= 10 else "tab20")
    colors = [cmap(i % cmap.N) for i in range(len(names))]
    controllers = set(result.config.policies)
    for ax in axes.ravel()[len(table) :]:
        ax.set_visible(False)
    for ax, (factor, per_policy) in zip(axes.ravel(), table.items(), strict=False):
        finite = [v for pts in per_policy.values() for _, v, st in pts if math.isfinite(v) and v > 0]
        top = max(finite) * 2.0 if finite else 1.0
        for c, (name, pts) in enumerate(per_policy.items()):
            levels = [lv for lv, _, _ in pts]
            categorical = any(isinstance(lv, str) for lv in levels)
            x = np.arange(len(levels)) if categorical else np.array(levels, dtype=float)
            y = np.array([v if st != DIVERGED else np.nan for _, v, st in pts])
            color = colors[c % len(colors)]
            style = "-" if name in controllers else "--"
            lw = 1.6 if name in controllers else 0.9
            ax.plot(x, y, style, marker="o", ms=3, lw=lw, color=color, label=name)
            dv = np.array([st == DIVERGED for _, _, st in pts])
            if dv.any():
                ax.plot(x[dv], np.full(dv.sum(), top), "x", color=color, ms=6)
            if categorical:
                ax.set_xticks(x, [str(lv) for lv in levels], fontsize=7)
        _log_axis(ax)
        ax.set_title(factor, fontsize=9)
    axes.ravel()[0].set_ylabel("IAE rod1 + rod2", fontsize=8)
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6), fontsize=8, frameon=False)
    fig.suptitle("One factor at a time: IAE rod1 + rod2 against the level (x: diverged)", fontsize=10)
    fig.tight_layout(rect=(0, 0.03 * math.ceil(len(labels) / 6) + 0.01, 1, 1))
    return fig


def plot_monte_carlo(result: BenchmarkResult) -> Figure:
    """Box plots of IAE and ISV per joint over the Monte-Carlo runs, one box per policy; the nominal value is
    a star; the share of diverged runs is written under each box."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    ids = [s.id for s in result.scenarios if s.group == "monte_carlo"]
    nominal_ids = [s.id for s in result.scenarios if s.group == "nominal"]
    panels = [(i, j) for i in ("IAE", "ISV") for j in range(2)]
    names = list(result.runs)
    wide = len(names) > 4
    rows, cols = (2, 2) if wide else (1, 4)
    width = max(3.2, 0.5 * len(names))
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, 3.4 * rows), squeeze=False)
    for ax, (i, j) in zip(axes.ravel(), panels, strict=True):
        data, nominal, labels = [], [], []
        for name in names:
            idx, _, status = _select(result.runs[name], ids)
            v = idx[i][:, j]
            data.append(v[np.isfinite(v)])
            nominal.append(_select(result.runs[name], nominal_ids)[0][i][0, j] if nominal_ids else np.nan)
            share = sum(s == DIVERGED for s in status) / max(sum(s != SKIPPED for s in status), 1)
            n_run = sum(s != SKIPPED for s in status)
            sep = " " if wide else "\n"
            labels.append(f"{name}{sep}({n_run}, {100 * share:.0f}% div.)" if share or n_run != len(status) else name)
        ax.boxplot(data, whis=(0, 100), widths=0.6)
        ax.plot(np.arange(1, len(names) + 1), nominal, "*", color="tab:red", ms=9, label="nominal")
        ax.set_xticks(
            np.arange(1, len(names) + 1),
            labels,
            fontsize=7,
            rotation=45 if wide else 0,
            ha="right" if wide else "center",
        )
        _log_axis(ax)
        ax.set_title(f"{i} {JOINTS[j]}", fontsize=9)
    axes.ravel()[0].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Monte Carlo: {len(ids)} perturbed scenarios (box: IQR, whiskers: min-max)", fontsize=10)
    fig.tight_layout()
    return fig
