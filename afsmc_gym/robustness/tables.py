"""Markdown tables of a robustness benchmark: the Monte-Carlo table, every index, the sweeps and ``summary.md``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from afsmc_gym.robustness.config import SWEEP_FACTORS
from afsmc_gym.robustness.runner import DIVERGED, SKIPPED, BenchmarkResult
from afsmc_gym.robustness.stats import findings, summarize, sweep_table
from afsmc_gym.vocabulary import INDICES, JOINTS

__all__ = ["monte_carlo_markdown", "summary_markdown"]


def _fmt(v: float, digits: int = 3) -> str:
    if not math.isfinite(v):
        return "NaN"
    if v != 0 and (abs(v) >= 1e4 or abs(v) < 1e-3):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}" if abs(v) >= 100 else f"{v:.{digits}f}"


def _pct(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{100 * v:.1f} %"


def monte_carlo_markdown(summary: dict[str, dict[str, Any]], indices: Sequence[str] = ("IAE", "ISV")) -> str:
    """The headline table: per policy, each index and joint as ``median [q25, q75]``, the CVaR at 90 % (the mean
    of the worst 10 % of the runs that finished) and the worst case, then the failure (divergence) and
    torque-bound shares."""
    if not summary:
        return "(no Monte-Carlo runs)\n"
    bound = next(iter(summary.values()))["torque_bound"]
    head = ["Policy", "runs"]
    for i in indices:
        for j in JOINTS:
            head += [f"{i} {j}: median [IQR]", "CVaR90", "worst"]
    head += ["diverged (failure rate)", f"max abs(u) > {bound:g} N*m"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, e in summary.items():
        row = [name, str(e["n"])]
        for i in indices:
            for j in JOINTS:
                s = e["indices"][i][j]
                row.append(f"{_fmt(s['median'])} [{_fmt(s['q25'])}, {_fmt(s['q75'])}]")
                row.append(_fmt(s.get("cvar90", math.nan)))
                row.append("diverged" if e["diverged"] > 0 else _fmt(s["worst"]))
        row += [_pct(e["diverged"]), _pct(e["torque_exceeded"])]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def _full_markdown(summary: dict[str, dict[str, Any]]) -> str:
    head = ["Policy", "Index", "Joint", "nominal", "median", "q25", "q75", "CVaR90", "worst", "median / nominal"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, e in summary.items():
        for i in INDICES:
            for j in JOINTS:
                s = e["indices"][i][j]
                ratio = s["median"] / s["nominal"] if s["nominal"] else math.nan
                worst = _fmt(s["worst"]) + (" (+ diverged runs)" if e["diverged"] > 0 else "")
                vals = [_fmt(s.get(k, math.nan)) for k in ("nominal", "median", "q25", "q75", "cvar90")]
                lines.append("| " + " | ".join([name, i, j, *vals, worst, _fmt(ratio)]) + " |")
    return "\n".join(lines) + "\n"


def _sweeps_markdown(result: BenchmarkResult) -> str:
    parts = []
    for factor, per_policy in sweep_table(result).items():
        names = list(per_policy)
        levels = [lv for lv, _, _ in per_policy[names[0]]]
        lines = [
            f"**{factor}**: {SWEEP_FACTORS[factor][0]}",
            "",
            "| level | " + " | ".join(names) + " |",
            "|---|" + "---|" * len(names),
        ]
        for r, lv in enumerate(levels):
            cells = []
            for n in names:
                _, v, st = per_policy[n][r]
                cells.append("diverged" if st == DIVERGED else ("skipped" if st == SKIPPED else _fmt(v)))
            lines.append(f"| {lv} | " + " | ".join(cells) + " |")
        parts.append("\n".join(lines))
    return "\n\n".join(parts) + "\n" if parts else "(no sweeps)\n"


def summary_markdown(result: BenchmarkResult) -> str:
    """``summary.md``: the settings, the Monte-Carlo tables and the sweep tables."""
    cfg = result.config
    mc = cfg.monte_carlo
    summary = summarize(result)
    n_mc = sum(s.group == "monte_carlo" for s in result.scenarios)
    n_sw = sum(s.group == "sweep" for s in result.scenarios)
    head = [
        "# Robustness benchmark",
        "",
        f"Seed {cfg.seed}; {cfg.horizon:g} s per run at a {cfg.control_period:g} s control period "
        f"({cfg.substeps} RK4 plant step(s) per period); {n_mc} Monte-Carlo scenarios, {n_sw} sweep scenarios "
        f"and the nominal one; policies {', '.join(result.policies)}. Indices over the whole run, per joint "
        "(IAE = int |e| dt, ITAE = int t |e| dt, ISV = int u^2 dt, on the plant grid).",
        "",
    ]
    found = findings(result)
    if found:
        head += ["## Findings (read off the tables below)", "", *found, ""]
    if mc is not None and n_mc:
        head += [
            "## Monte Carlo (all factors at once)",
            "",
            f"Each of m1, me, l1, lc1, lce, I1, Ie, delta_e times U(1 -+ {mc.plant_relative:g}); payload "
            f"U{list(mc.payload)} kg; disturbance shape from {list(mc.disturbance_shapes)}, amplitude "
            f"U{list(mc.disturbance_amplitude)}, period U{list(mc.disturbance_period)} s, step time "
            f"U{list(mc.step_time)} s; reference amplitude U{list(mc.reference_amplitude)} rad, frequency "
            f"U{list(mc.reference_frequency)} rad/s; initial angles 1 + U(-+{mc.initial_angle_offset:g}) rad, "
            f"rates U(-+{mc.initial_velocity_offset:g}) rad/s; measurement noise std "
            f"U{list(mc.measurement_noise_q)} rad on angles and U{list(mc.measurement_noise_dq)} rad/s on rates.",
            "",
            "Median [interquartile range], CVaR90 (the mean of the worst 10 %) and worst case over the runs that "
            "finished; a diverged run counts in 'diverged' (the failure rate) and not in the quantiles.",
            "",
            monte_carlo_markdown(summary),
            "### Every index",
            "",
            _full_markdown(summary),
        ]
    head += [
        "## One factor at a time",
        "",
        "IAE rod1 + rod2 at each level, every other factor nominal.",
        "",
        _sweeps_markdown(result),
    ]
    return "\n".join(head)
