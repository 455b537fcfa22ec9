"""Scoring entries and writing the board: ``docs/leaderboard.{md,csv,json}`` and ``docs/figures/leaderboard.png``.

:func:`run_board` re-runs every entry under a protocol (nothing is copied from earlier results): the
controller entries together, batched in one vector env (:func:`~afsmc_gym.leaderboard.runner.run_controllers`),
each agent entry in its own worker process (:func:`~afsmc_gym.leaderboard.runner.run_agent`, one episode per
point). :func:`write_board` writes the table sorted by overall score, the per-point outcomes (JSON, strict:
``null`` where a number does not exist) and a heatmap of the axis scores.
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from afsmc_gym.leaderboard.entries import Entry
from afsmc_gym.leaderboard.protocol import Point, Protocol, evaluation_points
from afsmc_gym.leaderboard.runner import Outcomes, run_agent, run_controllers
from afsmc_gym.leaderboard.score import Score, score

__all__ = ["BoardRow", "board_markdown", "run_board", "write_board"]


@dataclass
class BoardRow:
    """One scored entry: the entry, its score, its outcomes and the time its runs took (s)."""

    entry: Entry
    score: Score
    outcomes: Outcomes
    meta: dict[str, Any] = field(default_factory=dict)


def _agent_task(args: tuple[str, str, list[Point], Protocol]) -> Outcomes:
    path, name, points, protocol = args
    try:  # one thread per worker: the workers share the cores
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass
    from afsmc_gym.sim.policies import load_agent

    return run_agent(load_agent(path), points, protocol, name=name)


def _controller_task(args: tuple[list[str], list[Point], Protocol]) -> dict[str, Outcomes]:
    names, points, protocol = args
    return run_controllers(names, points, protocol)


def _context() -> Any:
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if sys.platform.startswith("linux") and "fork" in methods else "spawn")


def run_board(
    entries: Sequence[Entry],
    protocol: Protocol,
    *,
    repo: str | Path = ".",
    jobs: int = 1,
    say: Callable[[str], None] | None = None,
) -> tuple[list[BoardRow], float]:
    """Run and score ``entries`` under ``protocol``; returns the rows and the wall time (s).

    Controllers run batched together in one task; each agent (its ``path`` relative to ``repo``) is one task.
    ``jobs > 1`` runs the tasks in that many worker processes.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    if not entries:
        raise ValueError("no entries to score")
    names = [e.name for e in entries]
    if len(set(names)) != len(names):
        raise ValueError(f"entry names repeat: {names}")
    repo = Path(repo)
    agents = [e for e in entries if e.kind == "agent"]
    for e in agents:
        if not (repo / str(e.path)).exists():
            raise FileNotFoundError(f"entry {e.name!r}: agent run folder {str(repo / str(e.path))!r} does not exist")
    controllers = [e for e in entries if e.kind == "controller"]
    presets = list(dict.fromkeys(str(e.preset) for e in controllers))
    points = evaluation_points(protocol)
    t0 = time.perf_counter()
    by_preset: dict[str, Outcomes] = {}
    by_agent: dict[str, Outcomes] = {}
    # One task for all the controllers: the python loop over steps costs about as much as the envs, so splitting
    # the points over two processes doubled the CPU time (measured: 137 s against 27 s on this machine).
    ctask = (presets, points, protocol)
    atasks = {e.name: (str(repo / str(e.path)), e.name, points, protocol) for e in agents}
    if jobs == 1:
        if presets:
            by_preset = _controller_task(ctask)
        for name, task in atasks.items():
            by_agent[name] = _agent_task(task)
            if say:
                say(f"{name}: {by_agent[name].elapsed:.1f} s")
    else:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=_context()) as ex:
            afut: dict[str, Future[Outcomes]] = {n: ex.submit(_agent_task, t) for n, t in atasks.items()}
            cfut = ex.submit(_controller_task, ctask) if presets else None
            if cfut is not None:
                by_preset = cfut.result()
            for name, f in afut.items():
                by_agent[name] = f.result()
                if say:
                    say(f"{name}: {by_agent[name].elapsed:.1f} s")
    if say and presets:
        total = sum(o.elapsed for o in by_preset.values())
        say(f"controllers {', '.join(presets)}: {total:.1f} s (batched, {len(presets) * len(points)} envs)")
    rows = []
    for e in entries:
        out = by_preset[str(e.preset)] if e.kind == "controller" else by_agent[e.name]
        rows.append(BoardRow(e, score(out.points, out.outcomes, protocol), out, meta=dict(out.meta)))
    rows.sort(key=lambda r: (-r.score.overall, r.entry.name))
    return rows, time.perf_counter() - t0


# ---------------------------------------------------------------------- writing
def _num(v: float, digits: int = 3) -> str:
    return "diverged" if not math.isfinite(v) else f"{v:.{digits}f}"


def _header(protocol: Protocol) -> list[str]:
    return [
        "entry",
        "kind",
        "overall",
        *protocol.groups,
        "nominal_IAE_rod1",
        "nominal_IAE_rod2",
        "protocol",
    ]


def _cells(row: BoardRow, protocol: Protocol) -> list[str]:
    s = row.score
    return [
        row.entry.name,
        row.entry.kind,
        f"{s.overall:.3f}",
        *(f"{s.axes[g]:.2f}" for g in protocol.groups),
        _num(s.nominal_iae[0]),
        _num(s.nominal_iae[1]),
        s.version,
    ]


def board_markdown(rows: Sequence[BoardRow], protocol: Protocol) -> str:
    """The leaderboard table (Markdown), sorted by overall score."""
    head = ["entry", "kind", "overall", *(f"`{g}`" for g in protocol.groups), "nominal IAE rod1", "rod2", "protocol"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        c = _cells(r, protocol)
        c[0] = f"**{c[0]}**" if r is rows[0] else c[0]
        lines.append("| " + " | ".join(c) + " |")
    return "\n".join(lines)


def _page(rows: Sequence[BoardRow], protocol: Protocol, command: str, elapsed: float) -> str:
    table = board_markdown(rows, protocol)
    c = protocol.criterion
    n = len(evaluation_points(protocol))
    timing = (
        "; ".join(f"{r.entry.name} {r.outcomes.elapsed:.1f} s" for r in rows if r.entry.kind == "agent")
        or "no agent entries"
    )
    ctrl = [r for r in rows if r.entry.kind == "controller"]
    ctrl_time = sum(r.outcomes.elapsed for r in ctrl)
    lines = [
        "# Robustness leaderboard",
        "",
        f"Protocol version {protocol.version} ([protocol.md](protocol.md)): {n} points of {c.horizon:g} s (the "
        "nominal one, each axis swept alone, random perturbations of every axis at once); a point succeeds when "
        f"the run does not diverge and its mean |e_i| over the last {c.window:g} s is below {c.threshold:g} rad on "
        "both joints. Each axis's score is the share of its points that succeed; overall is their mean. Every "
        "entry was re-run to produce this page; its folder in `leaderboard/entries/` says what it is.",
        "",
        table,
        "",
        "![per-axis scores](figures/leaderboard.png)",
        "",
        f"Generated by `{command}` in {elapsed:.1f} s of wall time on {os.cpu_count()} cores (worker time: the "
        f"controllers, batched, {ctrl_time:.1f} s; agents: {timing}). Per-point outcomes: `leaderboard.json`.",
    ]
    return "\n".join(lines) + "\n"


def _json(rows: Sequence[BoardRow], protocol: Protocol, command: str, elapsed: float) -> str:
    entries = []
    for r in rows:
        pts = []
        for p, o in zip(r.outcomes.points, r.outcomes.outcomes, strict=True):
            pts.append(
                {
                    "group": p.group,
                    "index": p.index,
                    "value": None if math.isnan(p.value) else p.value,
                    "seed": p.seed,
                    "success": o.success(protocol.criterion.threshold),
                    **o.to_dict(),
                }
            )
        entries.append(
            {
                "name": r.entry.name,
                **r.entry.to_dict(),
                "score": r.score.to_dict(),
                "elapsed": r.outcomes.elapsed,
                "cpu": r.outcomes.cpu,
                "points": pts,
            }
        )
    doc = {
        "schema_version": 1,
        "protocol_version": protocol.version,
        "protocol": protocol.to_dict(),
        "command": command,
        "elapsed": elapsed,
        "cpu_count": os.cpu_count(),
        "entries": entries,
    }
    return json.dumps(doc, indent=1, allow_nan=False) + "\n"


def _csv(rows: Sequence[BoardRow], protocol: Protocol) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_header(protocol))
    for r in rows:
        c = _cells(r, protocol)
        c[-3:-1] = ["" if v == "diverged" else v for v in c[-3:-1]]
        w.writerow(c)
    return buf.getvalue()


def _figure(rows: Sequence[BoardRow], protocol: Protocol, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    groups = [*protocol.groups, "overall"]
    data = np.array([[r.score.axes[g] for g in protocol.groups] + [r.score.overall] for r in rows])
    fig, ax = plt.subplots(figsize=(1.0 + 0.9 * len(groups), 0.9 + 0.42 * len(rows)))
    im = ax.imshow(data, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    ax.set_xticks(range(len(groups)), [g.replace("_", "\n") for g in groups], fontsize=8)
    ax.set_yticks(range(len(rows)), [r.entry.name for r in rows], fontsize=8)
    for i in range(data.shape[0]):
        for j in range(data.shape[1]):
            ax.text(j, i, f"{data[i, j]:.2f}", ha="center", va="center", fontsize=7)
    ax.axvline(len(groups) - 1.5, color="k", lw=1)
    ax.set_title(f"Robustness leaderboard (protocol {protocol.version}): share of points that succeed", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.03)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_board(
    rows: Sequence[BoardRow],
    protocol: Protocol,
    out: str | Path,
    *,
    command: str = "afsmc-gym leaderboard",
    elapsed: float = math.nan,
    figure: bool = True,
) -> dict[str, Path]:
    """Write ``leaderboard.md``, ``.csv``, ``.json`` and ``figures/leaderboard.png`` into ``out`` (atomically)."""
    out = Path(out)
    paths = {
        "md": out / "leaderboard.md",
        "csv": out / "leaderboard.csv",
        "json": out / "leaderboard.json",
    }
    _write(paths["md"], _page(rows, protocol, command, elapsed))
    _write(paths["csv"], _csv(rows, protocol))
    _write(paths["json"], _json(rows, protocol, command, elapsed))
    if figure:
        paths["png"] = out / "figures" / "leaderboard.png"
        _figure(rows, protocol, paths["png"])
    return paths
