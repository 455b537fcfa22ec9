"""Scoring entries and writing the board: ``docs/leaderboard.{md,csv,json}`` and ``docs/figures/leaderboard.png``.

:func:`run_board` re-runs every entry under a protocol (nothing is copied from earlier results): the
controller entries together, batched in one vector env (:func:`~.runner.run_controllers`), each agent entry in
its own worker process (:func:`~.runner.run_agent`, one episode per point). :func:`write_board` writes the table
sorted by overall score (the entries marked ``reference`` after the ranked ones, labelled and not ranked), the
tail risk of each entry (failure rate, median and CVaR at 90 % of the IAE, the compute time per control step),
the per-point outcomes (JSON, strict: ``null`` where a number does
not exist) and a heatmap of the axis scores.

:func:`load_board` reads a written board back into rows, and :func:`merge_rows` puts re-run rows into it: this
is how ``afsmc-gym leaderboard --entry NAME`` re-verifies one entry without dropping the others.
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

from afsmc_gym._version import __version__
from afsmc_gym.robustness.leaderboard.entries import Entry
from afsmc_gym.robustness.leaderboard.protocol import Point, Protocol, evaluation_points
from afsmc_gym.robustness.leaderboard.runner import Outcome, Outcomes, run_agent, run_controllers
from afsmc_gym.robustness.leaderboard.score import Score, score
from afsmc_gym.vocabulary import ORACLE_NAMES, atomic_write

__all__ = [
    "BoardRow",
    "board_header",
    "board_markdown",
    "errors_markdown",
    "load_board",
    "merge_rows",
    "run_board",
    "sort_rows",
    "write_board",
]

#: Version of ``leaderboard.json``: 2 adds each entry's ``command``, ``meta`` (compute cost) and the score's
#: ``risk``; :func:`load_board` reads version 1 too.
BOARD_SCHEMA_VERSION = 2


@dataclass
class BoardRow:
    """One scored entry: the entry, its score, its outcomes, what its runs measured besides (``meta``: the compute
    cost per control step) and the ``command`` that scored it."""

    entry: Entry
    score: Score
    outcomes: Outcomes
    meta: dict[str, Any] = field(default_factory=dict)
    command: str = ""


def sort_rows(rows: Sequence[BoardRow]) -> list[BoardRow]:
    """The ranked entries by overall score (ties by name), then the reference entries by score (not ranked)."""
    return sorted(rows, key=lambda r: (r.entry.reference, -r.score.overall, r.entry.name))


class _ControllerOnItsEnv:
    """A controller that reads the env it runs in (an oracle such as CTC-oracle: it knows the plant and previews
    the disturbance) behind the agent interface: :meth:`make_env` builds the paper's env and the controller on
    it, so :func:`~.runner.run_agent` runs it one point at a time with the effects wrapped around that env."""

    def __init__(self, preset: str, period: float) -> None:
        self.name, self.period = preset, period
        self.controller: Any = None

    def make_env(self, horizon: float) -> Any:
        import gymnasium as gym

        from afsmc_gym.controllers import make_controller

        env = gym.make("TwoLinkTracking-v0", horizon=horizon, control_period=self.period)
        self.controller = make_controller(self.name, dt=self.period, env=env)
        return env

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> Any:
        return self.controller.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def _oracle_task(args: tuple[str, list[Point], Protocol]) -> Outcomes:
    preset, points, protocol = args
    return run_agent(_ControllerOnItsEnv(preset, protocol.controller_period), points, protocol, name=preset)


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
    return run_controllers(names, points, protocol, cost=True)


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
    command: str = "",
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
    # the oracles read the env they run in: one env per point, like an agent; the others run batched
    oracles = [e for e in entries if e.kind == "controller" and str(e.preset) in ORACLE_NAMES]
    controllers = [e for e in entries if e.kind == "controller" and str(e.preset) not in ORACLE_NAMES]
    presets = list(dict.fromkeys(str(e.preset) for e in controllers))
    points = evaluation_points(protocol)
    t0 = time.perf_counter()
    by_preset: dict[str, Outcomes] = {}
    by_agent: dict[str, Outcomes] = {}
    # One task for all the controllers: the python loop over steps costs about as much as the envs, so splitting
    # the points over two processes doubled the CPU time (measured: 137 s against 27 s on this machine).
    ctask = (presets, points, protocol)
    atasks = {e.name: (str(repo / str(e.path)), e.name, points, protocol) for e in agents}
    otasks = {e.name: (str(e.preset), points, protocol) for e in oracles}
    if jobs == 1:
        if presets:
            by_preset = _controller_task(ctask)
        for name, otask in otasks.items():
            by_agent[name] = _oracle_task(otask)
        for name, task in atasks.items():
            by_agent[name] = _agent_task(task)
            if say:
                say(f"{name}: {by_agent[name].elapsed:.1f} s")
    else:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=_context()) as ex:
            afut: dict[str, Future[Outcomes]] = {n: ex.submit(_agent_task, t) for n, t in atasks.items()}
            afut.update({n: ex.submit(_oracle_task, t) for n, t in otasks.items()})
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
        out = by_preset[str(e.preset)] if e.kind == "controller" and e in controllers else by_agent[e.name]
        rows.append(BoardRow(e, score(out.points, out.outcomes, protocol), out, meta=dict(out.meta), command=command))
    return sort_rows(rows), time.perf_counter() - t0


def load_board(out: str | Path, protocol: Protocol) -> list[BoardRow]:
    """The rows of the board written in ``out`` (its ``leaderboard.json``), scored again under ``protocol`` from
    their stored outcomes; ``[]`` when ``out`` holds no board.

    The board must have been scored under ``protocol`` (the same version and numbers): a board of another
    protocol raises ``ValueError`` saying so (its points differ, so its rows cannot sit beside new ones), as does
    a file that is not a board."""
    f = Path(out) / "leaderboard.json"
    if not f.is_file():
        return []
    try:
        doc = json.loads(f.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{f}: not a leaderboard file ({exc})") from None
    if not isinstance(doc, dict) or "entries" not in doc or "protocol" not in doc:
        raise ValueError(f"{f}: not a leaderboard file (no 'entries' and 'protocol')")
    if doc.get("schema_version", 1) not in (1, BOARD_SCHEMA_VERSION):
        raise ValueError(f"{f}: schema_version {doc.get('schema_version')!r}; this version reads 1 and 2")
    if Protocol.from_dict(doc["protocol"]) != protocol:
        raise ValueError(
            f"the board in {f} was scored under protocol {doc.get('protocol_version')!r}, not {protocol.version!r}: "
            "re-run every entry (afsmc-gym leaderboard without --entry), or write this entry's board elsewhere "
            "with --out"
        )
    points = evaluation_points(protocol)
    rows = []
    for e in doc["entries"]:
        name = e["name"]
        keys = {k: e[k] for k in ("kind", "preset", "path", "description", "reference") if k in e}
        entry = Entry.from_dict(name, keys)
        stored = e["points"]
        if [(p["group"], p["index"], p["seed"]) for p in stored] != [(p.group, p.index, p.seed) for p in points]:
            raise ValueError(f"{f}: entry {name!r} has points other than protocol {protocol.version}'s")
        outs = Outcomes(
            list(points),
            [Outcome.from_dict(p) for p in stored],
            elapsed=float(e.get("elapsed", math.nan)),
            cpu=float(e.get("cpu", math.nan)),
            meta=dict(e.get("meta") or {}),
        )
        command = str(e.get("command") or doc.get("command") or "")
        rows.append(BoardRow(entry, score(outs.points, outs.outcomes, protocol), outs, dict(outs.meta), command))
    return sort_rows(rows)


def board_header(out: str | Path) -> tuple[str, float]:
    """The command and the wall time (s) of the run that wrote the board in ``out`` (``("", nan)`` if none)."""
    f = Path(out) / "leaderboard.json"
    if not f.is_file():
        return "", math.nan
    doc = json.loads(f.read_text(encoding="utf-8"))
    elapsed = doc.get("elapsed")
    return str(doc.get("command") or ""), math.nan if elapsed is None else float(elapsed)


def merge_rows(old: Sequence[BoardRow], new: Sequence[BoardRow]) -> list[BoardRow]:
    """``old`` with every row of the same entry name replaced by the one of ``new``, and the other rows of
    ``new`` added: no row of ``old`` is dropped unless ``new`` has its entry."""
    fresh = {r.entry.name: r for r in new}
    kept = [r for r in old if r.entry.name not in fresh]
    return sort_rows([*kept, *new])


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
        "reference",
        "failure_rate",
        "diverged_rate",
        "IAE_median_rod1",
        "IAE_median_rod2",
        "IAE_cvar90_rod1",
        "IAE_cvar90_rod2",
        "cost_us_median",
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


def _risk_cells(row: BoardRow) -> list[str]:
    r = row.score.risk
    cost = (row.meta.get("cost") or {}).get("median_us", math.nan)
    return [
        f"{r['failure_rate']:.3f}",
        f"{r['diverged_rate']:.3f}",
        *(_num(v) for v in r["IAE_median"]),
        *(_num(v) for v in r["IAE_cvar"]),
        "" if cost is None or not math.isfinite(cost) else f"{cost:.1f}",
    ]


def board_markdown(rows: Sequence[BoardRow], protocol: Protocol) -> str:
    """The leaderboard table (Markdown): the ranked entries by overall score (the first in bold), then the
    reference entries, labelled and not ranked."""
    head = ["#", "entry", "kind", "overall", *(f"`{g}`" for g in protocol.groups), "nominal IAE rod1", "rod2"]
    head.append("protocol")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    rank = 0
    for r in sort_rows(rows):
        c = _cells(r, protocol)
        if r.entry.reference:
            c[1] = f"{c[1]} (reference, not ranked)"
            lines.append("| - | " + " | ".join(c) + " |")
            continue
        rank += 1
        c[0] = f"**{c[0]}**" if rank == 1 else c[0]
        lines.append(f"| {rank} | " + " | ".join(c) + " |")
    return "\n".join(lines)


def risk_markdown(rows: Sequence[BoardRow], protocol: Protocol) -> str:
    """The tail-risk table (Markdown): per entry, in board order, the share of scored points that fail and that
    diverge, the median and the CVaR at 90 % of the IAE per joint over the scored points that finished, and the
    median compute time of one control step."""
    head = ["entry", "failure rate", "diverged", "median IAE rod1", "rod2", "CVaR90 IAE rod1", "rod2"]
    head.append("cost per step (us)")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in sort_rows(rows):
        name = f"{r.entry.name} (reference)" if r.entry.reference else r.entry.name
        lines.append("| " + " | ".join([name, *_risk_cells(r)]) + " |")
    return "\n".join(lines)


def errors_markdown(rows: Sequence[BoardRow]) -> str:
    """The points that a policy's exception ended (:attr:`~.runner.Outcome.error`), in board order: entry, point,
    time and the exception; ``""`` when there are none."""
    found = [
        (r.entry.name, pt, o)
        for r in sort_rows(rows)
        for pt, o in zip(r.outcomes.points, r.outcomes.outcomes, strict=True)
        if o.error
    ]
    if not found:
        return ""
    lines = ["| entry | point | at (s) | exception |", "|---|---|---|---|"]
    for name, pt, o in found:
        message = o.error.replace("|", "\\|").replace("\n", " ")
        lines.append(f"| {name} | `{pt.group}` {pt.index} | {o.diverged_at:.3f} | {message} |")
    return "\n".join(lines)


def _page(rows: Sequence[BoardRow], protocol: Protocol, command: str, elapsed: float) -> str:
    rows = sort_rows(rows)
    table = board_markdown(rows, protocol)
    c = protocol.criterion
    n = len(evaluation_points(protocol))
    timing = (
        "; ".join(f"{r.entry.name} {r.outcomes.elapsed:.1f} s" for r in rows if r.entry.kind == "agent")
        or "no agent entries"
    )
    ctrl = [r for r in rows if r.entry.kind == "controller"]
    ctrl_time = sum(r.outcomes.elapsed for r in ctrl)
    if c.margin:
        lo, hi = c.band
        rule = (
            f"a point earns full credit when the run does not diverge and its mean |e_i| over the last {c.window:g} s "
            f"is below {lo:g} rad on both joints, none above {hi:g} rad, and a linear share in between (a band of "
            f"{100 * c.margin:g} % around the {c.threshold:g} rad threshold, so that differences far below the "
            "protocol's resolution cannot flip a point). Each axis's score is the mean credit of its points"
        )
    else:
        rule = (
            "a point succeeds when the run does not diverge and its mean |e_i| over the last "
            f"{c.window:g} s is below {c.threshold:g} rad on both joints. Each axis's score is the share of its "
            "points that succeed"
        )
    refs = [r for r in rows if r.entry.reference]
    lines = [
        "# Robustness leaderboard",
        "",
        f"Protocol version {protocol.version} ([protocol.md](protocol.md)): {n} points of {c.horizon:g} s (the "
        "nominal one, each axis swept alone, random perturbations of every axis at once); "
        f"{rule}; overall is their mean. Every entry was re-run to produce this page; its folder in "
        "`leaderboard/entries/` says what it is.",
        "",
        table,
        "",
    ]
    if refs:
        lines += [
            f"Rows marked *reference, not ranked* ({', '.join(r.entry.name for r in refs)}) are model-based "
            "references scored under the same protocol for comparison; they are not ranked (a reference may know "
            "what no fair entry may know).",
            "",
        ]
    lines += [
        "![per-axis scores](figures/leaderboard.png)",
        "",
        "## Tail risk",
        "",
        f"Over the {n - 1} scored points of each entry: the share that fail (diverge, or end above "
        f"{c.threshold:g} rad) and that diverge; the median and the CVaR at 90 % (the mean of the worst 10 %) of "
        f"the {c.horizon:g} s IAE per joint over the points that finished; and the median compute time of one "
        "control step (the policy's `predict` on one observation, acting alone; for a residual agent its base "
        "controller runs inside its env and is not counted), measured on the machine that wrote this page.",
        "",
        risk_markdown(rows, protocol),
        "",
    ]
    failures = errors_markdown(rows)
    if failures:
        lines += [
            "## Points ended by an exception",
            "",
            "A policy that raised an exception on a point failed that point alone (no credit, counted as diverged); "
            "the other points and entries ran on.",
            "",
            failures,
            "",
        ]
    lines += [
        "## Re-verifying",
        "",
        "`afsmc-gym leaderboard --jobs 2` re-runs every entry and rewrites this board; `afsmc-gym leaderboard "
        "--entry NAME` re-runs one entry and merges its row into it (the other rows stay as they are); `--out "
        "FOLDER` writes a board elsewhere (of the named entries alone in a new folder).",
        "",
    ]
    if c.margin:
        lo, hi = c.band
        lines += [
            "On another x86-64 machine the agents' indices differ in their last digits, and at some points with "
            "delays and noise the closed loop amplifies such differences into the tail error (measured: up to "
            "1.4e-2 rad for a 1e-10 rad change of the initial state). A change of `d` rad in one tail error "
            f"moves that point's credit by at most `d / {hi - lo:g}` and the overall score by at most "
            f"`d / {hi - lo:g} / (points of its axis) / {len(protocol.groups)}`; nothing flips a point from 1 "
            "to 0. Verification tolerance of this board: 0.01 on an overall score, 0.05 on an axis score.",
            "",
        ]
    commands = list(dict.fromkeys(r.command for r in rows if r.command and r.command != command))
    rerun = ""
    if commands:
        rerun = (
            " Entries re-run since, and merged into this board: "
            + "; ".join(f"{', '.join(r.entry.name for r in rows if r.command == cmd)} by `{cmd}`" for cmd in commands)
            + "."
        )
    lines += [
        f"Generated by `{command}` (afsmc-gym {__version__}) in {elapsed:.1f} s of wall time on {os.cpu_count()} cores "
        "(worker time: the "
        f"controllers, batched, {ctrl_time:.1f} s; agents: {timing}).{rerun} Per-point outcomes: "
        "`leaderboard.json`.",
    ]
    return "\n".join(lines) + "\n"


def _strict(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _strict(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_strict(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _json(rows: Sequence[BoardRow], protocol: Protocol, command: str, elapsed: float) -> str:
    entries = []
    crit = protocol.criterion
    for r in sort_rows(rows):
        pts = []
        for p, o in zip(r.outcomes.points, r.outcomes.outcomes, strict=True):
            pts.append(
                {
                    "group": p.group,
                    "index": p.index,
                    "value": None if math.isnan(p.value) else p.value,
                    "seed": p.seed,
                    "success": o.success(crit.threshold),
                    **({"credit": crit.credit(o.diverged, o.tail_error)} if crit.margin else {}),
                    **o.to_dict(),
                }
            )
        entries.append(
            {
                "name": r.entry.name,
                **r.entry.to_dict(),
                "score": r.score.to_dict(),
                "elapsed": _strict(r.outcomes.elapsed),
                "cpu": _strict(r.outcomes.cpu),
                "command": r.command or command,
                "meta": _strict({k: v for k, v in r.meta.items() if k == "cost"}),
                "points": pts,
            }
        )
    doc = {
        "schema_version": BOARD_SCHEMA_VERSION,
        "protocol_version": protocol.version,
        "protocol": protocol.to_dict(),
        "command": command,
        "elapsed": _strict(elapsed),
        "cpu_count": os.cpu_count(),
        "entries": entries,
    }
    return json.dumps(doc, indent=1, allow_nan=False) + "\n"


def _csv(rows: Sequence[BoardRow], protocol: Protocol) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_header(protocol))
    for r in sort_rows(rows):
        c = _cells(r, protocol)
        c[-3:-1] = ["" if v == "diverged" else v for v in c[-3:-1]]
        risk = ["" if v == "diverged" else v for v in _risk_cells(r)]
        w.writerow([*c, "true" if r.entry.reference else "false", *risk])
    return buf.getvalue()


def _figure(rows: Sequence[BoardRow], protocol: Protocol, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = sort_rows(rows)
    groups = [*protocol.groups, "overall"]
    data = np.array([[r.score.axes[g] for g in protocol.groups] + [r.score.overall] for r in rows])
    fig, ax = plt.subplots(figsize=(1.0 + 0.9 * len(groups), 0.9 + 0.42 * len(rows)))
    im = ax.imshow(data, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    ax.set_xticks(range(len(groups)), [g.replace("_", "\n") for g in groups], fontsize=8)
    labels = [f"{r.entry.name} (ref.)" if r.entry.reference else r.entry.name for r in rows]
    ax.set_yticks(range(len(rows)), labels, fontsize=8)
    for i in range(data.shape[0]):
        for j in range(data.shape[1]):
            ax.text(j, i, f"{data[i, j]:.2f}", ha="center", va="center", fontsize=7)
    ax.axvline(len(groups) - 1.5, color="k", lw=1)
    n_ranked = sum(not r.entry.reference for r in rows)
    if 0 < n_ranked < len(rows):
        ax.axhline(n_ranked - 0.5, color="k", lw=1, ls="--")
    what = "mean point credit" if protocol.criterion.margin else "share of points that succeed"
    ax.set_title(f"Robustness leaderboard (protocol {protocol.version}): {what} per axis", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.03)
    fig.tight_layout()
    atomic_write(path, lambda fh: fig.savefig(fh, dpi=110, format="png"), binary=True)
    plt.close(fig)


def _write(path: Path, text: str) -> None:
    atomic_write(path, lambda fh: fh.write(text))


def write_board(
    rows: Sequence[BoardRow],
    protocol: Protocol,
    out: str | Path,
    *,
    command: str = "afsmc-gym leaderboard",
    elapsed: float = math.nan,
    figure: bool = True,
) -> dict[str, Path]:
    """Write ``leaderboard.md``, ``.csv``, ``.json`` and ``figures/leaderboard.png`` into ``out`` (each file
    atomically), the rows in board order (:func:`sort_rows`). A row's own ``command`` (the run that scored it,
    when it was merged into an earlier board) is kept; rows without one were scored by ``command``."""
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
