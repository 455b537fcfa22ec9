"""Summaries of a robustness benchmark: statistics per policy, Markdown tables, plots, and the result files.

Statistics over the Monte-Carlo runs of each policy (:func:`summarize`): per index and joint the median, the
interquartile range (25th and 75th percentiles), the worst case (largest value) over the runs that finished,
and the nominal value; per policy the share of runs that diverged and the share whose applied torque ever
exceeded the config's ``torque_bound``. A diverged run has no index (NaN): it counts in the divergence share
and is left out of the quantiles, and the worst case of a policy with diverged runs is shown as "diverged".

:func:`write_results` writes, each file atomically (:func:`afsmc_gym.vocabulary.atomic_write`):
``scenarios.csv`` (one row per scenario), ``runs.csv`` (one row per scenario and policy), ``results.json``
(config, scenarios, runs and summary), ``summary.md`` and the figures ``robustness_sweeps.png`` and
``robustness_monte_carlo.png``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np
import yaml

from afsmc_gym.evaluation.indices import SCHEMA_VERSION, check_schema_version
from afsmc_gym.evaluation.results import strict, write_json
from afsmc_gym.robustness.config import SWEEP_FACTORS
from afsmc_gym.robustness.runner import DIVERGED, SKIPPED, BenchmarkResult, PolicyRuns
from afsmc_gym.vocabulary import INDICES, JOINTS, atomic_write

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "FIGURES",
    "load_results",
    "monte_carlo_markdown",
    "plot_monte_carlo",
    "plot_sweeps",
    "run_rows",
    "summarize",
    "summary_markdown",
    "sweep_table",
    "write_docs",
    "write_results",
]

#: Figure stems written by :func:`write_results`.
FIGURES: tuple[str, str] = ("robustness_sweeps", "robustness_monte_carlo")


def _position(runs: PolicyRuns) -> dict[int, int]:
    return {int(sid): row for row, sid in enumerate(runs.scenario_ids.tolist())}


def _select(runs: PolicyRuns, ids: Sequence[int]) -> tuple[dict[str, np.ndarray], np.ndarray, list[str]]:
    pos = _position(runs)
    rows = np.array([pos[i] for i in ids], dtype=np.int64)
    return {k: v[rows] for k, v in runs.indices.items()}, runs.peak_torque[rows], [runs.status[r] for r in rows]


def summarize(result: BenchmarkResult, group: str = "monte_carlo") -> dict[str, dict[str, Any]]:
    """Per policy: ``n``, ``diverged`` and ``torque_exceeded`` shares, ``skipped`` count and, per index and
    joint, ``median``, ``q25``, ``q75``, ``worst`` and ``nominal`` over the scenarios of ``group``."""
    ids = [s.id for s in result.scenarios if s.group == group]
    nominal_ids = [s.id for s in result.scenarios if s.group == "nominal"]
    bound = result.config.torque_bound
    out: dict[str, dict[str, Any]] = {}
    for name, runs in result.runs.items():
        if not ids:
            continue
        idx, peak, status = _select(runs, ids)
        nominal = _select(runs, nominal_ids)[0] if nominal_ids else None
        taken = np.array([s != SKIPPED for s in status])
        n = int(taken.sum())
        diverged = np.array([s == DIVERGED for s in status])
        exceeded = (peak.max(axis=1) > bound) & taken
        entry: dict[str, Any] = {
            "n": n,
            "skipped": int((~taken).sum()),
            "diverged": float(diverged.sum() / n) if n else math.nan,
            "torque_exceeded": float(exceeded.sum() / n) if n else math.nan,
            "torque_bound": bound,
            "indices": {},
        }
        for i in INDICES:
            per_joint: dict[str, dict[str, float]] = {}
            for j, joint in enumerate(JOINTS):
                v = idx[i][:, j]
                v = v[np.isfinite(v)]
                stats = {
                    "median": float(np.median(v)) if v.size else math.nan,
                    "q25": float(np.percentile(v, 25)) if v.size else math.nan,
                    "q75": float(np.percentile(v, 75)) if v.size else math.nan,
                    "worst": float(v.max()) if v.size else math.nan,
                    "nominal": float(nominal[i][0, j]) if nominal is not None else math.nan,
                }
                per_joint[joint] = stats
            entry["indices"][i] = per_joint
        out[name] = entry
    return out


def _fmt(v: float, digits: int = 3) -> str:
    if not math.isfinite(v):
        return "NaN"
    if v != 0 and (abs(v) >= 1e4 or abs(v) < 1e-3):
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}" if abs(v) >= 100 else f"{v:.{digits}f}"


def _pct(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{100 * v:.1f} %"


def monte_carlo_markdown(summary: dict[str, dict[str, Any]], indices: Sequence[str] = ("IAE", "ISV")) -> str:
    """The headline table: per policy, each index and joint as ``median [q25, q75]`` and the worst case, then
    the divergence and torque-bound shares."""
    if not summary:
        return "(no Monte-Carlo runs)\n"
    bound = next(iter(summary.values()))["torque_bound"]
    head = ["Policy", "runs"]
    for i in indices:
        for j in JOINTS:
            head += [f"{i} {j}: median [IQR]", "worst"]
    head += ["diverged", f"max abs(u) > {bound:g} N*m"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, e in summary.items():
        row = [name, str(e["n"])]
        for i in indices:
            for j in JOINTS:
                s = e["indices"][i][j]
                row.append(f"{_fmt(s['median'])} [{_fmt(s['q25'])}, {_fmt(s['q75'])}]")
                row.append("diverged" if e["diverged"] > 0 else _fmt(s["worst"]))
        row += [_pct(e["diverged"]), _pct(e["torque_exceeded"])]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def _full_markdown(summary: dict[str, dict[str, Any]]) -> str:
    head = ["Policy", "Index", "Joint", "nominal", "median", "q25", "q75", "worst", "median / nominal"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, e in summary.items():
        for i in INDICES:
            for j in JOINTS:
                s = e["indices"][i][j]
                ratio = s["median"] / s["nominal"] if s["nominal"] else math.nan
                worst = _fmt(s["worst"]) + (" (+ diverged runs)" if e["diverged"] > 0 else "")
                vals = [_fmt(s[k]) for k in ("nominal", "median", "q25", "q75")]
                lines.append("| " + " | ".join([name, i, j, *vals, worst, _fmt(ratio)]) + " |")
    return "\n".join(lines) + "\n"


def _total_iae(runs: PolicyRuns, ids: Sequence[int]) -> tuple[np.ndarray, list[str]]:
    idx, _, status = _select(runs, ids)
    return idx["IAE"].sum(axis=1), status


def sweep_table(result: BenchmarkResult) -> dict[str, dict[str, list[tuple[Any, float, str]]]]:
    """factor -> policy -> ``[(level, IAE rod1 + rod2, status), ...]`` in the config's level order."""
    out: dict[str, dict[str, list[tuple[Any, float, str]]]] = {}
    for factor in result.config.sweeps:
        scen = [s for s in result.scenarios if s.group == "sweep" and s.factor == factor]
        if not scen:
            continue
        ids = [s.id for s in scen]
        out[factor] = {}
        for name, runs in result.runs.items():
            total, status = _total_iae(runs, ids)
            out[factor][name] = [(s.level, float(v), st) for s, v, st in zip(scen, total, status, strict=True)]
    return out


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


def findings(result: BenchmarkResult) -> list[str]:
    """Plain statements read off the results: per policy, the Monte-Carlo divergence share and median IAE
    against the nominal one, and the sweep factors that make it diverge or raise its IAE the most."""
    out = []
    summary = summarize(result)
    sweeps = sweep_table(result)
    for name in result.policies:
        parts = []
        e = summary.get(name)
        if e is not None and e["n"]:
            iae = e["indices"]["IAE"]
            ratios = [iae[j]["median"] / iae[j]["nominal"] for j in JOINTS if iae[j]["nominal"]]
            text = (
                f"diverges in {100 * e['diverged']:.1f} % of the {e['n']} Monte-Carlo runs and exceeds "
                f"{e['torque_bound']:g} N*m in {100 * e['torque_exceeded']:.1f} %"
            )
            if len(ratios) == 2 and all(math.isfinite(r) for r in ratios):
                text += "; its median IAE is " + " and ".join(f"{r:.2g}x" for r in ratios) + " the nominal one"
            elif not all(math.isfinite(iae[j]["nominal"]) for j in JOINTS):
                text += "; it diverges in the nominal scenario"
            parts.append(text)
        nominal_total = None
        nominal = [s.id for s in result.scenarios if s.group == "nominal"]
        if nominal:
            nominal_total = float(_total_iae(result.runs[name], nominal)[0][0])
        div_factors = []
        worst: tuple[float, str, Any] | None = None
        for factor, per_policy in sweeps.items():
            pts = per_policy.get(name, [])
            dv = [lv for lv, _, st in pts if st == DIVERGED]
            if dv:
                div_factors.append(f"{factor} = {', '.join(str(v) for v in dv)}")
            for lv, v, st in pts:
                if st != DIVERGED and math.isfinite(v) and (worst is None or v > worst[0]):
                    worst = (v, factor, lv)
        if div_factors:
            shown = div_factors if len(div_factors) <= 4 else [*div_factors[:4], f"{len(div_factors) - 4} more factors"]
            parts.append("in the sweeps it diverges at " + "; ".join(shown))
        if worst is not None and nominal_total:
            parts.append(
                f"its largest finished sweep IAE (rod1 + rod2) is {worst[0] / nominal_total:.2g}x the nominal one, "
                f"at {worst[1]} = {worst[2]}"
            )
        if parts:
            out.append(f"- **{name}** " + "; ".join(parts) + ".")
    return out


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
            "Median [interquartile range] and worst case over the runs that finished; a diverged run counts in "
            "'diverged' and not in the quantiles.",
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


# ---------------------------------------------------------------------- plots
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


# ---------------------------------------------------------------------- files
def run_rows(result: BenchmarkResult) -> list[dict[str, Any]]:
    """One record per (scenario, policy): scenario id, group, factor, level, policy, status, diverged_at,
    peak torques, torque_exceeded and every index per joint."""
    scen = {s.id: s for s in result.scenarios}
    bound = result.config.torque_bound
    rows = []
    for name, runs in result.runs.items():
        for r, sid in enumerate(runs.scenario_ids.tolist()):
            s = scen[sid]
            row: dict[str, Any] = {
                "scenario": sid,
                "group": s.group,
                "factor": s.factor,
                "level": s.level,
                "policy": name,
                "status": runs.status[r],
                "diverged_at": float(runs.diverged_at[r]),
                "peak_u1": float(runs.peak_torque[r, 0]),
                "peak_u2": float(runs.peak_torque[r, 1]),
                "torque_exceeded": bool(runs.peak_torque[r].max() > bound),
            }
            for i in INDICES:
                for j, joint in enumerate(JOINTS):
                    row[f"{i}_{joint}"] = float(runs.indices[i][r, j])
            if sid in runs.notes:
                row["note"] = runs.notes[sid]
            rows.append(row)
    return rows


def _csv(rows: Sequence[dict[str, Any]]) -> str:
    if not rows:
        return ""
    keys: dict[str, None] = {}
    for r in rows:
        keys.update(dict.fromkeys(r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(keys), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def write_results(result: BenchmarkResult, out: str | Path, *, figures: bool = True) -> dict[str, Path]:
    """Write every result file into the folder ``out`` (each atomically); returns the paths by name."""
    out = Path(out)
    rows = run_rows(result)
    scenarios = [s.to_row() for s in result.scenarios]
    summary = summarize(result)
    meta = {
        "config": result.config.to_dict(),
        "elapsed_s": result.elapsed,
        "cpu_s": {name: r.cpu for name, r in result.runs.items()},
        "settings": result.settings,
        "policies": result.policies,
    }
    paths = {
        "config": atomic_write(
            out / "config.yaml", lambda fh: yaml.safe_dump(result.config.to_dict(), fh, sort_keys=False)
        ),
        "scenarios": atomic_write(out / "scenarios.csv", lambda fh: fh.write(_csv(scenarios))),
        "runs": atomic_write(out / "runs.csv", lambda fh: fh.write(_csv(rows))),
        "json": write_json(
            out / "results.json",
            strict(
                {
                    "schema_version": SCHEMA_VERSION,
                    "meta": meta,
                    "summary": summary,
                    "scenarios": scenarios,
                    "runs": rows,
                }
            ),
        ),
        "md": atomic_write(out / "summary.md", lambda fh: fh.write(summary_markdown(result))),
    }
    if figures:
        import matplotlib.pyplot as plt

        for stem, make in zip(FIGURES, (plot_sweeps, plot_monte_carlo), strict=True):
            if stem == "robustness_sweeps" and not any(s.group == "sweep" for s in result.scenarios):
                continue
            if stem == "robustness_monte_carlo" and not any(s.group == "monte_carlo" for s in result.scenarios):
                continue
            fig = make(result)

            def save(fh: IO[Any], fig: Figure = fig) -> None:
                fig.savefig(fh, format="png", dpi=80)

            paths[stem] = atomic_write(out / f"{stem}.png", save, binary=True)
            plt.close(fig)
    return paths


def _num(v: Any) -> float:
    """A number of a results file: ``null`` (schema 2) and ``NaN`` (schema 1) are both NaN."""
    return math.nan if v is None else float(v)


def load_results(path: str | Path) -> BenchmarkResult:
    """A :class:`BenchmarkResult` back from a ``results.json`` (or the folder holding it) written by
    :func:`write_results`: to summarise or plot again without running anything. Reads schema version 2
    (strict JSON, ``null`` for a number that does not exist) and version 1 (bare ``NaN``)."""
    from afsmc_gym.dynamics import PlantParams
    from afsmc_gym.robustness.config import RobustnessConfig
    from afsmc_gym.robustness.scenarios import Scenario

    p = Path(path)
    if p.is_dir():
        p = p / "results.json"
    if not p.is_file():
        raise FileNotFoundError(f"robustness results not found: {p} (a results.json, or the folder holding it)")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{p}: not a robustness results file (the top level is not a mapping)")
    check_schema_version(data, str(p))  # 1 (NaN for a missing number) or 2 (null)
    try:
        meta = data["meta"]
        config = RobustnessConfig.from_dict(meta["config"])
        scenarios = [
            Scenario(
                id=int(r["id"]),
                group=r["group"],
                factor=r["factor"],
                level=r["level"],
                params=PlantParams.from_dict({k[6:]: v for k, v in r.items() if k.startswith("plant_")}),
                disturbance_shape=r["disturbance_shape"],
                disturbance_amplitude=_num(r["disturbance_amplitude"]),
                disturbance_period=_num(r["disturbance_period"]),
                step_time=_num(r["step_time"]),
                disturbance_seed=int(r["disturbance_seed"]),
                reference_amplitude=_num(r["reference_amplitude"]),
                reference_frequency=_num(r["reference_frequency"]),
                initial_state=(_num(r["q1_0"]), _num(r["dq1_0"]), _num(r["q2_0"]), _num(r["dq2_0"])),
                noise_q=_num(r["noise_q"]),
                noise_dq=_num(r["noise_dq"]),
                noise_seed=int(r["noise_seed"]),
            )
            for r in data["scenarios"]
        ]
        rows: dict[str, list[dict[str, Any]]] = {name: [] for name in meta["policies"]}
        for r in data["runs"]:
            rows[r["policy"]].append(r)
        runs: dict[str, PolicyRuns] = {}
        for name, rs in rows.items():
            pr = PolicyRuns.empty(name, [int(r["scenario"]) for r in rs])
            for i in INDICES:
                pr.indices[i] = np.array([[r[f"{i}_{j}"] for j in JOINTS] for r in rs], dtype=np.float64).reshape(-1, 2)
            pr.peak_torque = np.array([[r["peak_u1"], r["peak_u2"]] for r in rs], dtype=np.float64).reshape(-1, 2)
            pr.diverged_at = np.array([r["diverged_at"] for r in rs], dtype=np.float64)
            pr.status = [str(r["status"]) for r in rs]
            pr.notes = {int(r["scenario"]): r["note"] for r in rs if "note" in r}
            pr.cpu = float(meta.get("cpu_s", {}).get(name, 0.0))
            runs[name] = pr
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{p}: not a robustness results file ({type(exc).__name__}: {exc})") from None
    return BenchmarkResult(config, scenarios, runs, float(meta.get("elapsed_s", 0.0)), dict(meta.get("settings", {})))


def write_docs(result: BenchmarkResult, folder: str | Path, *, command: str, notes: str = "") -> dict[str, Path]:
    """``robustness.md`` in ``folder`` (the summary, the command that made it, ``notes`` and the figures) and
    the figures in ``folder/figures/robustness_*.png``; every file atomically."""
    import matplotlib.pyplot as plt

    folder = Path(folder)
    paths: dict[str, Path] = {}
    links = []
    for stem, make in zip(FIGURES, (plot_sweeps, plot_monte_carlo), strict=True):
        group = "sweep" if stem == "robustness_sweeps" else "monte_carlo"
        if not any(s.group == group for s in result.scenarios):
            continue
        fig = make(result)

        def save(fh: IO[Any], fig: Figure = fig) -> None:
            fig.savefig(fh, format="png", dpi=64)

        paths[stem] = atomic_write(folder / "figures" / f"{stem}.png", save, binary=True)
        plt.close(fig)
        links.append(f"![{stem}](figures/{stem}.png)")
    cpu = sum(r.cpu for r in result.runs.values())
    run_command = result.settings.get("command")
    made = (
        f"Numbers from the run `{run_command}` ({result.elapsed:.0f} s wall-clock, {cpu:.0f} s CPU in the runs, "
        f"{result.settings.get('jobs', 1)} worker process(es)); this page and its figures written by `{command}`."
        if run_command and run_command != command
        else f"Generated by `{command}` ({result.elapsed:.0f} s wall-clock, {cpu:.0f} s CPU in the runs, "
        f"{result.settings.get('jobs', 1)} worker process(es))."
    )
    text = "\n".join(
        [
            summary_markdown(result),
            "## How this page was made",
            "",
            made,
            "",
            notes,
            "",
            *links,
            "",
        ]
    )
    paths["md"] = atomic_write(folder / "robustness.md", lambda fh: fh.write(text))
    return paths
