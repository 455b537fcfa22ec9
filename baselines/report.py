"""Benchmark report: collect trained runs, score them with the evaluation harness, tabulate, plot learning curves.

Usage::

    python -m baselines.report [--collect runs/benchmark] [--trained baselines/trained] [--jobs 2]

``--collect DIR`` first copies each run of ``DIR`` (``best_model.zip``, ``config.yaml``, ``evaluations.csv``)
to ``<trained>/<agent name>/``. Then every agent under ``--trained`` is scored by
:func:`afsmc_gym.evaluation.evaluate` on the paper's scenario (20 s and 100 s) beside CSW, FSW and VUFSW, and
``<trained>/results.json`` (harness layout), ``<trained>/RESULTS.md`` (tables: mean +- sample standard
deviation over seeds, the change against VUFSW, the paper's Tables 2-3) and ``<trained>/learning_curves.png``
(residual agents) and ``<trained>/learning_curves_plain.png`` (plain agents): the indices of the periodic 20 s
evaluation against training steps.
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import shutil
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = ["collect", "group_of", "learning_curves", "main", "markdown", "score"]

JOINTS = ("rod1", "rod2")
INDICES = ("IAE", "ITAE", "ISV")
HORIZONS = ("20", "100")
CONTROLLERS = ("CSW", "FSW", "VUFSW", "VUFSW-fit")
Table = dict[str, dict[str, dict[str, dict[str, float]]]]


def collect(runs: Path, trained: Path) -> list[Path]:
    """Copy each finished run of ``runs`` into ``trained/<agent name lower-case>/``; returns the folders."""
    out = []
    for run in sorted(p for p in runs.iterdir() if (p / "config.yaml").is_file() and (p / "best_model.zip").is_file()):
        doc = yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8"))
        meta = doc.get("run") or {}
        if "wall_time_s" not in meta:
            print(f"skipping unfinished run {run}", file=sys.stderr)
            continue
        dest = trained / str(meta["name"]).lower()
        dest.mkdir(parents=True, exist_ok=True)
        for name in ("best_model.zip", "config.yaml", "evaluations.csv"):
            shutil.copy2(run / name, dest / name)
        out.append(dest)
    return out


def group_of(name: str) -> str:
    """``SAC-residual-s2`` -> ``SAC-residual``: the agent without its seed."""
    return re.sub(r"-s\d+$", "", name)


def score(trained: Path, jobs: int = 1) -> Table:
    """The harness's table for CSW, FSW, VUFSW and every agent under ``trained``."""
    from afsmc_gym.evaluation import evaluate
    from afsmc_gym.evaluation.policies import AgentSpec

    agents = [AgentSpec(str(p)) for p in sorted(trained.iterdir()) if (p / "config.yaml").is_file()]
    ev = evaluate([*CONTROLLERS, *agents], horizons=(20.0, 100.0), record=False, jobs=jobs)
    return ev.to_dict()


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "diverged"
    a = abs(v)
    if a >= 1000:
        return f"{v:.0f}"
    if a >= 100:
        return f"{v:.1f}"
    return f"{v:.2f}" if a >= 10 else f"{v:.3f}"


def _stats(table: Table, horizon: str) -> dict[str, tuple[dict[tuple[str, str], list[float]], int]]:
    groups: dict[str, dict[tuple[str, str], list[float]]] = defaultdict(lambda: defaultdict(list))
    counts: dict[str, int] = defaultdict(int)
    for policy, joints in table[horizon].items():
        g = group_of(policy)
        counts[g] += 1
        for j in JOINTS:
            for i in INDICES:
                groups[g][(j, i)].append(float(joints[j][i]))
    order = [*CONTROLLERS, "SAC-residual", "TD3-residual", "PPO-residual", "PPO", "SAC", "TD3"]
    keys = sorted(groups, key=lambda g: (order.index(g) if g in order else len(order), g))
    return {g: (groups[g], counts[g]) for g in keys}


def markdown(table: Table, paper: Table, meta: dict[str, dict[str, Any]]) -> str:
    """The report's Markdown: per horizon, a table of every group (mean +- sd over seeds) and the paper."""
    lines: list[str] = [
        "Indices on the paper's scenario (section 5), integrated on the 1 ms plant grid by the evaluation harness; "
        "IAE in rad*s, ITAE in rad*s^2, ISV in N^2*m^2*s. Agents: mean ± sample standard deviation over n seeds "
        "(one deterministic episode each). 'diverged': the episode ended early (|q| > 100 rad or |dq| > 1000 rad/s).",
        "",
    ]
    header = "| policy | n | " + " | ".join(f"{j} {i}" for j in JOINTS for i in INDICES) + " |"
    rule = "|---|---|" + "---|" * (len(JOINTS) * len(INDICES))
    for h in HORIZONS:
        stats = _stats(table, h)
        lines += [f"### {h} s", "", header, rule]
        for g, (vals, n) in stats.items():
            cells = []
            for j in JOINTS:
                for i in INDICES:
                    v = np.asarray(vals[(j, i)])
                    if n == 1:
                        cells.append(_fmt(float(v[0])))
                    elif not np.all(np.isfinite(v)):
                        cells.append(f"{_fmt(float(np.nanmean(v)))} ({int(np.sum(~np.isfinite(v)))} diverged)")
                    else:
                        cells.append(f"{_fmt(float(v.mean()))} ± {_fmt(float(v.std(ddof=1)))}")
            lines.append(f"| {g} | {n} | " + " | ".join(cells) + " |")
        for c in CONTROLLERS:
            row = [_fmt(paper[h][c][j][i]) for j in JOINTS for i in INDICES]
            lines.append(f"| paper {c} (Table {2 if h == '20' else 3}) | | " + " | ".join(row) + " |")
        lines.append("")
        lines += [f"Change against VUFSW at {h} s (mean over seeds; negative is better):", "", header, rule]
        ref = table[h]["VUFSW"]
        for g, (vals, n) in stats.items():
            if g in CONTROLLERS:
                continue
            cells = []
            for j in JOINTS:
                for i in INDICES:
                    v = np.asarray(vals[(j, i)])
                    cells.append(
                        f"{100 * (float(np.mean(v)) / ref[j][i] - 1):+.0f} %" if np.all(np.isfinite(v)) else "—"
                    )
            lines.append(f"| {g} | {n} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += [
        "Per agent (seed):",
        "",
        "| agent | steps | wall time | "
        + " | ".join(f"{h} s {j} {i}" for h in HORIZONS for j in JOINTS for i in ("IAE", "ITAE", "ISV"))
        + " |",
        "|---|---|---|" + "---|" * (len(HORIZONS) * len(JOINTS) * 3),
    ]
    for name, m in meta.items():
        row = [_fmt(table[h][name][j][i]) for h in HORIZONS for j in JOINTS for i in INDICES]
        lines.append(f"| {name} | {m.get('timesteps')} | {m.get('wall_time_s')} s | " + " | ".join(row) + " |")
    lines.append("")
    return "\n".join(lines)


def target_check(table: Table, group: str, gain: float = 0.30) -> dict[str, bool]:
    """Per horizon: does ``group``'s mean (or one agent's value, given its name with the seed) improve VUFSW's IAE
    and ITAE on both joints by ``gain`` with ISV no higher?"""
    out = {}
    for h in HORIZONS:
        stats = _stats(table, h)
        if group in table[h] and group_of(group) != group:  # one seed
            vals = {(j, i): [table[h][group][j][i]] for j in JOINTS for i in INDICES}
        elif group in stats:
            vals = stats[group][0]
        else:
            continue
        ref = table[h]["VUFSW"]
        ok = True
        for j in JOINTS:
            for i in ("IAE", "ITAE"):
                ok &= bool(np.mean(vals[(j, i)]) <= (1 - gain) * ref[j][i])
            ok &= bool(np.mean(vals[(j, "ISV")]) <= ref[j]["ISV"])
        out[h] = ok
    return out


def learning_curves(trained: Path, table: Table, path: Path, residual: bool | None = None) -> Path:
    """Plot each group's periodic-evaluation indices (20 s) against training steps: mean over seeds, min-max.

    ``residual``: only residual agents (True), only plain ones (False), or all (None).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves: dict[str, list[dict[str, np.ndarray]]] = defaultdict(list)
    for run in sorted(trained.iterdir()):
        f = run / "evaluations.csv"
        if not f.is_file():
            continue
        name = yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8"))["run"]["name"]
        if residual is not None and ("-residual" in name) != residual:
            continue
        with open(f, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        curves[group_of(name)].append({k: np.array([float(r[k]) for r in rows]) for k in rows[0]})
    fig, axes = plt.subplots(len(INDICES), len(JOINTS), figsize=(11, 10), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for gi, (g, runs) in enumerate(sorted(curves.items())):
        n = min(len(r["timesteps"]) for r in runs)
        steps = runs[0]["timesteps"][:n]
        for a, i in enumerate(INDICES):
            for b, j in enumerate(JOINTS):
                ax = axes[a, b]
                y = np.stack([r[f"{i}_{j}"][:n] for r in runs])
                with np.errstate(all="ignore"), __import__("warnings").catch_warnings():
                    __import__("warnings").simplefilter("ignore")
                    mean = np.nanmean(y, axis=0)
                    lo, hi = np.nanmin(y, axis=0), np.nanmax(y, axis=0)
                label = f"{g} (n={len(runs)})"
                ax.plot(steps, mean, color=colors[gi % len(colors)], label=label)
                if len(runs) > 1:
                    ax.fill_between(steps, lo, hi, color=colors[gi % len(colors)], alpha=0.2)
    for a, i in enumerate(INDICES):
        for b, j in enumerate(JOINTS):
            ax = axes[a, b]
            v = table["20"]["VUFSW"][j][i]
            ax.axhline(v, color="k", ls="--", lw=1, label="VUFSW")
            ax.axhline(0.7 * v if i != "ISV" else v, color="k", ls=":", lw=1, label="target" if i != "ISV" else None)
            ax.set_yscale("log")
            ax.set_title(f"{i} {j}, 20 s episode")
            if a == len(INDICES) - 1:
                ax.set_xlabel("training steps (10 ms agent steps)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(
        "Learning curves: indices of the periodic deterministic 20 s evaluation (mean over seeds, min-max band;\n"
        "gaps: every seed diverged at that evaluation; dashed: VUFSW; dotted: the 30 % target)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m baselines.report``."""
    p = argparse.ArgumentParser(prog="python -m baselines.report", description=__doc__.split("\n\n")[0])
    p.add_argument("--collect", default=None, help="copy the finished runs of this folder first")
    p.add_argument("--trained", default="baselines/trained", help="folder of committed agents")
    p.add_argument("--jobs", type=int, default=1, help="worker processes for the harness")
    args = p.parse_args(argv)
    trained = Path(args.trained)
    trained.mkdir(parents=True, exist_ok=True)
    if args.collect:
        for d in collect(Path(args.collect), trained):
            print(f"collected {d}")
    from afsmc_gym.evaluation.indices import IndexTable
    from afsmc_gym.evaluation.paper import paper_table
    from afsmc_gym.evaluation.results import write_json

    table = score(trained, jobs=args.jobs)
    write_json(trained / "results.json", IndexTable.from_dict(table).to_json())  # schema 2: strict JSON
    meta = {}
    for run in sorted(trained.iterdir()):
        if (run / "config.yaml").is_file():
            m = yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8"))["run"]
            meta[m["name"]] = m
    text = markdown(table, paper_table(), meta)
    checks = {g: target_check(table, g) for g in sorted({group_of(n) for n in meta})}
    text += "\nTarget (IAE and ITAE -30 % on both joints, ISV no higher than VUFSW), on the seed mean:\n\n"
    text += "\n".join(
        f"- {g}: " + ", ".join(f"{h} s {'met' if ok else 'not met'}" for h, ok in c.items()) for g, c in checks.items()
    )
    text += "\n\nand per seed:\n\n"
    text += "\n".join(
        f"- {n}: " + ", ".join(f"{h} s {'met' if ok else 'not met'}" for h, ok in target_check(table, n).items())
        for n in meta
    )
    (trained / "RESULTS.md").write_text(text + "\n", encoding="utf-8")
    learning_curves(trained, table, trained / "learning_curves.png", residual=True)
    learning_curves(trained, table, trained / "learning_curves_plain.png", residual=False)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
