"""The result files of a robustness benchmark, written and read back.

:func:`write_results` writes, each file atomically (:func:`afsmc_gym.vocabulary.atomic_write`):
``scenarios.csv`` (one row per scenario), ``runs.csv`` (one row per scenario and policy), ``results.json``
(config, scenarios, runs and summary), ``summary.md`` and the figures ``robustness_sweeps.png`` and
``robustness_monte_carlo.png``. :func:`load_results` reads ``results.json`` back; :func:`write_docs` writes the
documentation page ``robustness.md`` and its figures.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np
import yaml

from afsmc_gym._version import __version__
from afsmc_gym.io import strict, write_json
from afsmc_gym.robustness.plots import plot_monte_carlo, plot_sweeps
from afsmc_gym.robustness.runner import BenchmarkResult, PolicyRuns
from afsmc_gym.robustness.stats import summarize
from afsmc_gym.robustness.tables import summary_markdown
from afsmc_gym.sim.indices import SCHEMA_VERSION, check_schema_version
from afsmc_gym.vocabulary import INDICES, JOINTS, atomic_write

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FIGURES", "load_results", "run_rows", "write_docs", "write_results"]

#: Figure stems written by :func:`write_results`.
FIGURES: tuple[str, str] = ("robustness_sweeps", "robustness_monte_carlo")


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


def load_results(path: str | Path) -> BenchmarkResult:
    """A :class:`BenchmarkResult` back from a ``results.json`` (or the folder holding it) written by
    :func:`write_results`: to summarise or plot again without running anything. Reads schema version 2
    (strict JSON, ``null`` for a number that does not exist) and version 1 (bare ``NaN``)."""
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
        scenarios = [Scenario.from_row(r) for r in data["scenarios"]]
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
        else f"Generated by `{command}` (afsmc-gym {__version__}; {result.elapsed:.0f} s wall-clock, "
        f"{cpu:.0f} s CPU in the runs, "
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
