"""Benchmark report: collect trained runs, score them with the evaluation harness, tabulate, plot learning curves
against the controllers, and say how much data RL needs to beat them.

Usage::

    python -m baselines.report [--collect runs/benchmark] [--trained baselines/trained] [--jobs 2]

``--collect DIR`` first copies each finished run of ``DIR`` (``best_model.zip``, ``config.yaml``,
``evaluations.csv``, ``agent.json``, ``status.json``) to ``<trained>/<agent name>/`` (``ppo-s0``, ``sac-residual-s1``
on the published VUFSW, ``sac-residual-fit-s2`` on VUFSW-fit), refusing, with the reason, a run whose training
failed or did not finish and a degenerate one (its indices those of its base controller alone, or of zero torque,
within 1e-6 relative: :func:`degenerate_reason`); an agent under ``--trained`` that would be refused stops the
report with an error naming it. Then every agent under ``--trained`` is scored by
:func:`afsmc_gym.sim.evaluate` on the paper's scenario (20 s and 100 s) beside CSW, FSW, VUFSW and VUFSW-fit,
and the command writes

- ``<trained>/results.json`` (the harness layout);
- ``<trained>/RESULTS.md``: per horizon the mean +- sample standard deviation over seeds of every group, the
  paper's rows, the change against each group's reference controller, the **crossover table** (the env steps and
  wall time at which a group's seed mean first beats each controller's IAE on both joints in the periodic
  paper-scenario evaluation) and the benchmark targets, met or missed;
- ``<trained>/learning_curves.png``: IAE per joint of the periodic 20 s paper-scenario evaluation against env
  steps (log x), seed mean and min-max band per algorithm, plain agents above and residual agents below, the
  controllers as horizontal lines.
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import shutil
import sys
import warnings
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from afsmc_gym.vocabulary import CONTROLLER_NAMES, INDICES, JOINTS

__all__ = [
    "Curve",
    "base_crossover_table",
    "beats_base",
    "collect",
    "crossover",
    "crossover_table",
    "degenerate_reason",
    "divergence_table",
    "group_of",
    "learning_curves",
    "load_curves",
    "main",
    "markdown",
    "refusal",
    "score",
    "tabulated",
    "targets",
]

HORIZONS = ("20", "100")
#: Verification tolerance (relative) of the agents' figures in ``RESULTS.md``, per group: torch's matrix products
#: go through MKL, whose kernels depend on the CPU, and each closed loop carries a last-bit change of an action on
#: as its policy amplifies it. Measured: the committed ``results.json`` against a re-run on another machine (every
#: seed and index at 20 s and 100 s) differ by up to 7.1e-3 for TD3 (TD3-s0's ISV of rod2 at 20 s), 1.5e-3 for
#: PPO-residual-fit, 1.5e-5 for SAC, 3e-6 for SAC-residual-fit and at most 6e-8 for every other group; a re-run
#: with ``MKL_CBWR=COMPATIBLE`` against the default path: 4.9e-3, 2.4e-3, 1.2e-5, 3.3e-6, at most 1.1e-7
#: (``docs/reproducibility.md``). Each tolerance is about three times the largest measured move or more; groups not
#: named take :data:`DEFAULT_AGENT_TOLERANCE`. The controllers' rows are the same bits on every x86-64 machine and
#: are held to 1e-9 (``afsmc_gym.paper.digits.TOLERANCE``).
#: PPO-residual (the 2M-step agents on VUFSW, 5 ms): a re-run with ``MKL_CBWR=COMPATIBLE`` moves them by at most
#: 1.5e-8, within the default tolerance.
#: PPO-residual-fit-robust (the same algorithm, base, network and agent period as PPO-residual-fit) takes
#: PPO-residual-fit's tolerance; its own move across machines was not measured.
#: TD3-residual-fit (1e5 steps, 5 ms, 20-step returns): a re-run with ``MKL_CBWR=COMPATIBLE`` moves it by up to
#: 3.3e-5 (seed 2; seeds 0 and 1 at most 9.6e-7); held to 1e-3, thirty times that.
#: TD3-residual (the 5e4-step agents on VUFSW, 5 ms, 20-step returns): a re-run with ``MKL_CBWR=COMPATIBLE`` moves
#: them by at most 1.3e-8, within the default tolerance.
#: SAC-residual-fit (the 1e5-step agents of ``configs/sac_residual_fit_n20.yaml``, 5 ms, 20-step returns; the figures
#: above for this group are of the 4e4-step agents they replaced): a re-run with ``MKL_CBWR=COMPATIBLE`` moves them
#: by up to 4.2e-5 (seed 1's 100 s ISV of rod2; seeds 0 and 2: 9.5e-6 and 2.8e-5); held to 1e-3, as
#: TD3-residual-fit of the same design.
AGENT_TOLERANCE: dict[str, float] = {
    "TD3": 0.02,
    "PPO-residual-fit": 0.005,
    "PPO-residual-fit-robust": 0.005,
    "SAC-residual-fit": 0.001,
    "TD3-residual-fit": 0.001,
}
#: The tolerance of the agent groups :data:`AGENT_TOLERANCE` does not name (measured moves at most 1.5e-5).
DEFAULT_AGENT_TOLERANCE = 1e-4
Table = dict[str, dict[str, dict[str, dict[str, float]]]]
#: Table order of the agent groups.
GROUP_ORDER = (
    "PPO",
    "SAC",
    "TD3",
    "SAC-residual",
    "TD3-residual",
    "PPO-residual",
    "SAC-residual-fit",
    "TD3-residual-fit",
    "PPO-residual-fit",
    "PPO-residual-fit-robust",
)


#: Relative tolerance under which an agent's indices count as equal to its zero action's (:func:`degenerate_reason`).
DEGENERATE_RTOL = 1e-6
#: Files of a run folder that ``--collect`` copies (those present).
RUN_FILES = ("best_model.zip", "config.yaml", "evaluations.csv", "agent.json", "status.json")


class ZeroAction:
    """The policy that always acts 0 (SB3's ``predict``): in a residual agent's env its base controller alone, in
    a plain agent's env zero torque."""

    def __init__(self, action_shape: tuple[int, ...]) -> None:
        self.action_shape = action_shape

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Zeros of the action's shape (with the batch axis of ``observation`` if it has one)."""
        batch = np.shape(observation)[:-1]
        return np.zeros((*batch, *self.action_shape), dtype=np.float32), state


def degenerate_reason(path: str | Path, horizon: float = 20.0) -> str | None:
    """Why the agent at ``path`` must not be collected or published, or None if it may.

    It may not if its parameters are not finite, or if its indices over ``horizon`` s of the paper's scenario (all
    six: IAE, ITAE, ISV of both joints) equal, within :data:`DEGENERATE_RTOL` relative, those of the zero action
    in its own env: for a residual agent its base controller alone (an untrained or collapsed residual), for a
    plain agent zero torque. A diverged episode (NaN indices) is never equal."""
    from .agents import load_agent
    from .guard import NonFiniteTrainingError, check_model
    from .scoring import rollout_indices

    agent = load_agent(path)
    try:
        check_model(agent.model)
    except NonFiniteTrainingError as exc:
        return str(exc)
    env = agent.make_env(horizon)
    try:
        got, _ = rollout_indices(agent, env, (horizon,), strict=False)
        zero, _ = rollout_indices(ZeroAction(tuple(env.action_space.shape or ())), env, (horizon,), strict=False)
    finally:
        env.close()
    key = f"{horizon:g}"
    a = np.array([got[key][j][i] for j in JOINTS for i in INDICES])
    b = np.array([zero[key][j][i] for j in JOINTS for i in INDICES])
    with np.errstate(invalid="ignore"):
        equal = bool(np.all(np.isfinite(a) & np.isfinite(b) & (np.abs(a - b) <= DEGENERATE_RTOL * np.abs(b))))
    if not equal:
        return None
    base = agent.config.residual.base_controller if agent.config.residual is not None else None
    what = f"its base controller {base} alone" if base is not None else "the zero-torque policy"
    worst = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), np.finfo(float).tiny)))
    return (
        f"degenerate: its {key} s indices equal those of {what} (the zero action in its env) within "
        f"{DEGENERATE_RTOL:g} relative (largest difference {worst:.1e}; rod1 IAE {a[0]:.6g}): an untrained or "
        "collapsed policy"
    )


def refusal(run: Path) -> str | None:
    """Why the run folder ``run`` is not collected (failed, unfinished, without model, degenerate), or None."""
    from .agents import run_status

    status = run_status(run)
    if status.get("status") == "failed":
        return f"the training failed: {status.get('error')}"
    doc = yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8")) or {}
    meta = doc.get("run") or {}
    if status.get("status") == "running" or "wall_time_s" not in meta:
        return "the training has not finished"
    if not (run / "best_model.zip").is_file():
        return "no best_model.zip"
    return degenerate_reason(run)


def collect(runs: Path, trained: Path) -> list[Path]:
    """Copy each finished run of ``runs`` into ``trained/<agent name lower-case>/``; returns the folders.

    A run is refused, with its reason printed to stderr, when its training failed (``status.json``), has not
    finished, saved no model, or is degenerate (:func:`degenerate_reason`)."""
    out = []
    for run in sorted(p for p in runs.iterdir() if (p / "config.yaml").is_file()):
        why = refusal(run)
        if why is not None:
            print(f"refusing run {run}: {why}", file=sys.stderr)
            continue
        meta = yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8"))["run"]
        dest = trained / str(meta["name"]).lower()
        dest.mkdir(parents=True, exist_ok=True)
        for name in RUN_FILES:
            if (run / name).is_file():
                shutil.copy2(run / name, dest / name)
        if not (dest / "agent.json").is_file():  # a run of a training command that did not write it yet
            from .agents import load_agent
            from .spec import write_agent_spec

            agent = load_agent(dest)
            write_agent_spec(dest, agent.config, agent.name)
        out.append(dest)
    return out


def group_of(name: str) -> str:
    """``SAC-residual-s2`` -> ``SAC-residual``: the agent without its seed."""
    return re.sub(r"-s\d+$", "", name)


def reference_of(group: str) -> str:
    """The controller a group is compared with: its base controller for residual agents (a robust one's too:
    ``PPO-residual-fit-robust`` against VUFSW-fit), CSW for plain ones."""
    group = group.removesuffix("-robust")
    if group.endswith("-residual-fit"):
        return "VUFSW-fit"
    if group.endswith("-residual"):
        return "VUFSW"
    return "CSW"


def _publishable(trained: Path) -> list[Path]:
    """The agent folders under ``trained``; ``ValueError`` naming each one :func:`refusal` refuses."""
    folders = [p for p in sorted(trained.iterdir()) if (p / "config.yaml").is_file()]
    refused = [f"{p.name}: {why}" for p in folders if (why := refusal(p)) is not None]
    if refused:
        raise ValueError(f"{trained} holds agents that must not be published; remove them: " + "; ".join(refused))
    return folders


def tabulated(results: Path, trained: Path) -> Table:
    """The table of a ``results.json`` (the harness layout) restricted to the controllers and the agents under
    ``trained`` (refused ones raise as in :func:`score`): re-tabulating committed numbers without re-scoring. An
    agent under ``trained`` missing from ``results`` raises ``ValueError`` naming it."""
    import json

    from afsmc_gym.sim.indices import IndexTable

    data = IndexTable.from_dict(json.loads(results.read_text(encoding="utf-8"))).to_dict()
    names = [
        str(yaml.safe_load((p / "config.yaml").read_text(encoding="utf-8"))["run"]["name"])
        for p in _publishable(trained)
    ]
    keep = [*CONTROLLER_NAMES, *names]
    for h in HORIZONS:
        missing = [n for n in keep if n not in data.get(h, {})]
        if missing:
            raise ValueError(f"{results} has no {h} s indices of {missing}: score them (without --table)")
    return {h: {n: data[h][n] for n in keep} for h in HORIZONS}


def score(trained: Path, jobs: int = 1) -> Table:
    """The harness's table for the controllers and every agent under ``trained``; ``ValueError`` naming each agent
    that :func:`refusal` refuses (failed, unfinished, degenerate) instead of scoring it."""
    from afsmc_gym.sim import evaluate
    from afsmc_gym.sim.policies import AgentSpec

    agents = [AgentSpec(str(p)) for p in _publishable(trained)]
    ev = evaluate([*CONTROLLER_NAMES, *agents], horizons=(20.0, 100.0), record=False, jobs=jobs)
    return ev.to_dict()


def agent_tolerance(group: str) -> float:
    """The verification tolerance of an agent group's figures (:data:`AGENT_TOLERANCE`); 1e-9 for a controller."""
    if group in CONTROLLER_NAMES:
        return 1e-9
    return AGENT_TOLERANCE.get(group, DEFAULT_AGENT_TOLERANCE)


def _fmt(v: float, rtol: float = 0.0) -> str:
    """About 4 significant digits, and none below the tolerance ``|v| rtol`` (see :data:`AGENT_TOLERANCE`)."""
    if not math.isfinite(v):
        return "diverged"
    a = abs(v)
    decimals = 0 if a >= 1000 else 1 if a >= 100 else 2 if a >= 10 else 3
    if rtol > 0 and a > 0 and 10.0**-decimals <= a * rtol:
        from afsmc_gym.paper.digits import surviving

        return surviving(v, rtol, 4)
    return f"{v:.{decimals}f}"


def _change(mean: float, ref: float, rtol: float) -> str:
    """``mean / ref - 1`` in whole per cent, or to the digits that survive ``mean``'s tolerance ``rtol``."""
    change = 100 * (mean / ref - 1)
    err = 100 * abs(mean / ref) * rtol
    if err < 0.5:
        return f"{change:+.0f} %"
    from afsmc_gym.paper.digits import surviving

    return f"{surviving(change, err / abs(change) if change else 1.0, sign=True)} %"


def _order(g: str) -> tuple[int, str]:
    order = [*CONTROLLER_NAMES, *GROUP_ORDER]
    return (order.index(g) if g in order else len(order), g)


def _stats(table: Table, horizon: str) -> dict[str, tuple[dict[tuple[str, str], list[float]], int]]:
    groups: dict[str, dict[tuple[str, str], list[float]]] = defaultdict(lambda: defaultdict(list))
    counts: dict[str, int] = defaultdict(int)
    for policy, joints in table[horizon].items():
        g = policy if policy in CONTROLLER_NAMES else group_of(policy)
        counts[g] += 1
        for j in JOINTS:
            for i in INDICES:
                v = joints[j][i]
                groups[g][(j, i)].append(math.nan if v is None else float(v))
    return {g: (groups[g], counts[g]) for g in sorted(groups, key=_order)}


def _cell(v: np.ndarray, n: int, rtol: float = 0.0) -> str:
    if n == 1:
        return _fmt(float(v[0]), rtol)
    if not np.all(np.isfinite(v)):
        ok = v[np.isfinite(v)]
        return f"{_fmt(float(ok.mean()), rtol) if ok.size else '-'} ({int(np.sum(~np.isfinite(v)))} diverged)"
    sd = float(v.std(ddof=1))
    # each seed within rtol moves the sample sd by up to about 2 rtol of the largest seed
    sd_rtol = 2 * rtol * float(np.max(np.abs(v))) / sd if rtol and sd else 0.0
    return f"{_fmt(float(v.mean()), rtol)} ± {_fmt(sd, sd_rtol)}"


def markdown(table: Table, paper: Table, meta: Mapping[str, Mapping[str, Any]]) -> str:
    """The tables: per horizon every group (mean +- sd over seeds), the paper's rows, and the change of each
    group against its reference controller (CSW for plain agents, the base controller for residual ones)."""
    lines: list[str] = [
        "Indices on the paper's scenario (section 5), integrated on the 1 ms plant grid by the evaluation harness; "
        "IAE in rad*s, ITAE in rad*s^2, ISV in N^2*m^2*s. Agents: mean ± sample standard deviation over n seeds "
        "(one deterministic episode each). 'diverged': the episode ended early (|q| > 100 rad or |dq| > 1000 rad/s).",
        "",
        "Verification tolerance: a re-run on another x86-64 machine gives the controllers' figures within 1e-9 "
        "relative (the same bits by design) and the agents' within "
        + ", ".join(f"{t:.1%} ({g})" for g, t in AGENT_TOLERANCE.items())
        + f" and {DEFAULT_AGENT_TOLERANCE:.0e} (the other groups): torch's matrix products depend on the CPU "
        "through MKL. Agents' figures are printed only to the digits that survive their tolerance "
        "(docs/reproducibility.md; checked by tests/test_regeneration.py).",
        "",
    ]
    header = "| policy | n | " + " | ".join(f"{j} {i}" for j in JOINTS for i in INDICES) + " |"
    rule = "|---|---|" + "---|" * (len(JOINTS) * len(INDICES))
    for h in HORIZONS:
        stats = _stats(table, h)
        lines += [f"### {h} s", "", header, rule]
        for g, (vals, n) in stats.items():
            rtol = 0.0 if g in CONTROLLER_NAMES else agent_tolerance(g)
            cells = [_cell(np.asarray(vals[(j, i)]), n, rtol) for j in JOINTS for i in INDICES]
            lines.append(f"| {g} | {n} | " + " | ".join(cells) + " |")
        for c in CONTROLLER_NAMES:
            if c in paper.get(h, {}):
                row = [_fmt(paper[h][c][j][i]) for j in JOINTS for i in INDICES]
                lines.append(f"| paper {c} (Table {2 if h == '20' else 3}) | | " + " | ".join(row) + " |")
        lines.append("")
        lines += [
            f"Change against the reference controller at {h} s (mean over seeds; negative is better; plain agents "
            "against CSW, residual agents against their base):",
            "",
            "| policy | against | " + " | ".join(f"{j} {i}" for j in JOINTS for i in INDICES) + " |",
            rule,
        ]
        for g, (vals, _) in stats.items():
            if g in CONTROLLER_NAMES:
                continue
            ref = table[h][reference_of(g)]
            cells = []
            for j in JOINTS:
                for i in INDICES:
                    v = np.asarray(vals[(j, i)])
                    cells.append(
                        _change(float(np.mean(v)), ref[j][i], agent_tolerance(g)) if np.all(np.isfinite(v)) else "—"
                    )
            lines.append(f"| {g} | {reference_of(g)} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += [
        "Per agent (seed):",
        "",
        "| agent | steps | wall time | "
        + " | ".join(f"{h} s {j} {i}" for h in HORIZONS for j in JOINTS for i in INDICES)
        + " |",
        "|---|---|---|" + "---|" * (len(HORIZONS) * len(JOINTS) * len(INDICES)),
    ]
    for name, m in meta.items():
        rtol = agent_tolerance(group_of(name))
        row = [_fmt(table[h][name][j][i], rtol) for h in HORIZONS for j in JOINTS for i in INDICES]
        lines.append(f"| {name} | {m.get('timesteps')} | {m.get('wall_time_s')} s | " + " | ".join(row) + " |")
    lines.append("")
    return "\n".join(lines)


# ---------------------------------------------------------------------- learning curves and crossover
@dataclass
class Curve:
    """The periodic paper-scenario evaluations of one run: ``steps`` (env steps), ``wall`` (s since training
    started; NaN if not recorded) and ``values[f"{index}_{joint}"]``."""

    name: str
    steps: np.ndarray
    wall: np.ndarray
    values: dict[str, np.ndarray]


def load_curves(trained: Path) -> dict[str, list[Curve]]:
    """Every run's ``evaluations.csv`` under ``trained``, by group (``PPO``, ``SAC-residual-fit``, ...)."""
    curves: dict[str, list[Curve]] = defaultdict(list)
    for run in sorted(trained.iterdir()):
        f = run / "evaluations.csv"
        if not f.is_file() or not (run / "config.yaml").is_file():
            continue
        name = yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8"))["run"]["name"]
        with open(f, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        if not rows:
            continue

        def col(key: str, rows: list[dict[str, str]] = rows) -> np.ndarray:
            return np.array([float(r[key]) if r.get(key) not in (None, "") else math.nan for r in rows])

        values = {f"{i}_{j}": col(f"{i}_{j}") for j in JOINTS for i in INDICES}
        curves[group_of(name)].append(Curve(name, col("timesteps"), col("wall_s"), values))
    return dict(sorted(curves.items(), key=lambda kv: _order(kv[0])))


def seed_mean(runs: Sequence[Curve]) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """``(steps, wall, values)``: the seed mean at the evaluation steps all runs share (their common prefix). A
    diverged evaluation (NaN) makes the mean NaN there: a mean that beats a controller must hold for every seed."""
    n = min(len(r.steps) for r in runs)
    steps = runs[0].steps[:n]
    for r in runs[1:]:
        if not np.array_equal(r.steps[:n], steps):
            raise ValueError(f"runs {runs[0].name} and {r.name} were evaluated at different steps")
    wall = np.mean(np.stack([r.wall[:n] for r in runs]), axis=0)
    values = {k: np.mean(np.stack([r.values[k][:n] for r in runs]), axis=0) for k in runs[0].values}
    return steps, wall, values


#: How much lower (relative) an IAE must be to count as beating a controller's: above floating-point noise. A
#: residual agent at its zero initialisation reproduces its base controller, and the periodic evaluations of a
#: training and the controllers' lines can come from builds of the same arithmetic that differ in the last bits
#: (the plant's sine and cosine moved indices by up to 2e-13 relative at 20 s).
BEATS_RTOL = 1e-9


def crossover(
    steps: np.ndarray, iae: Mapping[str, np.ndarray], target: Mapping[str, float], wall: np.ndarray | None = None
) -> tuple[float, float] | None:
    """The first evaluation at which the IAE of every joint is below ``target[joint]`` by more than
    :data:`BEATS_RTOL` relative: ``(steps, wall)`` there, or None if it never is (NaN counts as not below)."""
    ok = np.ones(len(steps), dtype=bool)
    for j in JOINTS:
        v = np.asarray(iae[j], dtype=np.float64)
        with np.errstate(invalid="ignore"):
            ok &= np.isfinite(v) & (v < target[j] * (1.0 - BEATS_RTOL))
    hit = np.flatnonzero(ok)
    if not hit.size:
        return None
    k = int(hit[0])
    return float(steps[k]), (float(wall[k]) if wall is not None else math.nan)


def crossover_table(curves: Mapping[str, Sequence[Curve]], table: Table, horizon: str = "20") -> str:
    """Markdown: per group, where its seed mean first beats each controller's IAE on both joints."""
    head = "| group | n | budget (steps) | " + " | ".join(f"beats {c}" for c in CONTROLLER_NAMES) + " |"
    lines = [head, "|---|---|---|" + "---|" * len(CONTROLLER_NAMES)]
    for g, runs in curves.items():
        steps, wall, values = seed_mean(runs)
        cells = []
        for c in CONTROLLER_NAMES:
            target = {j: table[horizon][c][j]["IAE"] for j in JOINTS}
            hit = crossover(steps, {j: values[f"IAE_{j}"] for j in JOINTS}, target, wall)
            if hit is None:
                cells.append("not within budget")
            elif hit[0] == 0:
                cells.append("from the start")
            else:
                w = f", {hit[1] / 60:.1f} min" if math.isfinite(hit[1]) else ""
                cells.append(f"{hit[0]:,.0f} steps{w}")
        lines.append(f"| {g} | {len(runs)} | {steps[-1]:,.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: The ISV allowance of "beats its base" and of the residual target: at most this much more energy (relative)
#: per joint.
ISV_ALLOWANCE = 0.05
#: The residual target on VUFSW-fit (issue 23): the seed mean's IAE and ITAE at least this much (relative) below
#: VUFSW-fit's on both joints at both horizons, at most :data:`ISV_ALLOWANCE` more ISV.
RESIDUAL_TARGET = {"IAE": 0.20, "ITAE": 0.50}


def beats_base(
    steps: np.ndarray,
    values: Mapping[str, np.ndarray],
    base: Mapping[str, Mapping[str, float]],
    wall: np.ndarray | None = None,
    isv_allowance: float = ISV_ALLOWANCE,
) -> tuple[float, float] | None:
    """The first evaluation at which every IAE and ITAE cell (``values[f"{index}_{joint}"]``) is below the base's
    (``base[joint][index]``) by more than :data:`BEATS_RTOL` relative and each joint's ISV at most
    ``1 + isv_allowance`` times the base's: ``(steps, wall)`` there, or None if none is (NaN counts as not)."""
    if not (isinstance(isv_allowance, (int, float)) and math.isfinite(isv_allowance) and isv_allowance >= 0):
        raise ValueError(f"isv_allowance must be a finite number >= 0, got {isv_allowance!r}")
    ok = np.ones(len(steps), dtype=bool)
    with np.errstate(invalid="ignore"):
        for j in JOINTS:
            for i in ("IAE", "ITAE"):
                v = np.asarray(values[f"{i}_{j}"], dtype=np.float64)
                ok &= np.isfinite(v) & (v < base[j][i] * (1.0 - BEATS_RTOL))
            v = np.asarray(values[f"ISV_{j}"], dtype=np.float64)
            ok &= np.isfinite(v) & (v <= base[j]["ISV"] * (1.0 + isv_allowance))
    hit = np.flatnonzero(ok)
    if not hit.size:
        return None
    k = int(hit[0])
    return float(steps[k]), (float(wall[k]) if wall is not None else math.nan)


def base_crossover_table(curves: Mapping[str, Sequence[Curve]], table: Table, horizon: str = "20") -> str:
    """Markdown: per residual group (algorithm and base), where its seed mean first beats its base on every IAE
    and ITAE cell of the periodic ``horizon`` s evaluation at no more than +5 % ISV per joint (:func:`beats_base`)."""
    lines = [
        "| group | n | base | budget (steps) | beats its base (every IAE and ITAE cell, ISV at most +5 % per joint) |",
        "|---|---|---|---|---|",
    ]
    for g, runs in curves.items():
        if "-residual" not in g:
            continue
        steps, wall, values = seed_mean(runs)
        base = reference_of(g)
        hit = beats_base(steps, values, table[horizon][base], wall)
        if hit is None:
            cell = "not within budget"
        elif hit[0] == 0:
            cell = "from the start"
        else:
            cell = f"{hit[0]:,.0f} steps" + (f", {hit[1] / 60:.1f} min" if math.isfinite(hit[1]) else "")
        lines.append(f"| {g} | {len(runs)} | {base} | {steps[-1]:,.0f} | {cell} |")
    return "\n".join(lines)


def divergence_table(runs_csv: Sequence[Path], group: str = "monte_carlo") -> tuple[str, bool]:
    """Markdown and verdict: per residual agent in the ``runs.csv`` files of ``afsmc-gym robustness`` (one row per
    scenario and policy), on the scenarios of ``group`` that it ran (not those ``skipped``), how many diverged,
    how many its base controller diverged on, and how many it diverged on where its base did not. The verdict is
    whether that last count is 0 for every agent. An agent whose base is missing from the same file raises
    ``ValueError``."""
    status: dict[str, dict[str, str]] = defaultdict(dict)
    for path in runs_csv:
        with open(path, newline="", encoding="utf-8") as fh:
            for r in csv.DictReader(fh):
                if r["group"] == group:
                    status[r["policy"]][r["scenario"]] = r["status"]
    lines = [
        "| agent | base | scenarios | diverged | base diverged | diverged where the base did not |",
        "|---|---|---|---|---|---|",
    ]
    ok = True
    for name in sorted(status, key=lambda n: (_order(group_of(n)), n)):
        if name in CONTROLLER_NAMES or "-residual" not in name:
            continue
        base = reference_of(group_of(name))
        if base not in status:
            raise ValueError(f"{name}: its base {base} has no {group!r} runs in {[str(p) for p in runs_csv]}")
        mine = status[name]
        ref = status[base]
        ids = [sid for sid in mine if sid in ref and mine[sid] != "skipped"]  # only the scenarios it ran
        div = sum(mine[sid] == "diverged" for sid in ids)
        bdiv = sum(ref[sid] == "diverged" for sid in ids)
        worse = sum(mine[sid] == "diverged" and ref[sid] != "diverged" for sid in ids)
        ok &= worse == 0
        lines.append(f"| {name} | {base} | {len(ids)} | {div} | {bdiv} | {worse} |")
    return "\n".join(lines), ok


_CONTROLLER_STYLE = {
    "CSW": ("tab:blue", "--"),
    "FSW": ("tab:green", "--"),
    "VUFSW": ("tab:red", "--"),
    "VUFSW-fit": ("tab:purple", "-."),
}


def learning_curves(curves: Mapping[str, Sequence[Curve]], table: Table, path: Path) -> Path:
    """IAE per joint of the periodic 20 s evaluation against env steps (log x): seed mean and min-max band per
    group, plain agents in the top row and residual agents in the bottom row, the controllers as lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [
        ("plain agents", [g for g in curves if "-residual" not in g]),
        ("residual agents", [g for g in curves if "-residual" in g]),
    ]
    rows = [r for r in rows if r[1]]
    fig, axes = plt.subplots(len(rows), 2, figsize=(12, 4.2 * len(rows)), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for a, (title, groups) in enumerate(rows):
        for b, j in enumerate(JOINTS):
            ax = axes[a, b]
            for gi, g in enumerate(groups):
                runs = curves[g]
                n = min(len(r.steps) for r in runs)
                x = runs[0].steps[:n]
                y = np.stack([r.values[f"IAE_{j}"][:n] for r in runs])
                keep = x > 0
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    mean = np.mean(y, axis=0)
                    lo, hi = np.nanmin(y, axis=0), np.nanmax(y, axis=0)
                color = colors[gi % len(colors)]
                ax.plot(x[keep], mean[keep], color=color, label=f"{g} (n={len(runs)})")
                if len(runs) > 1:
                    ax.fill_between(x[keep], lo[keep], hi[keep], color=color, alpha=0.2)
            for c in CONTROLLER_NAMES:
                color, ls = _CONTROLLER_STYLE[c]
                ax.axhline(table["20"][c][j]["IAE"], color=color, ls=ls, lw=1.0, label=c)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_title(f"{title}: IAE {j}, 20 s paper scenario")
            ax.set_xlabel("env steps (10 ms agent steps)")
            ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(
        "Learning curves: IAE of the periodic deterministic 20 s evaluation on the paper's scenario (seed mean, "
        "min-max band;\ngaps: a seed diverged at that evaluation); the controllers as horizontal lines"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------- targets
def _mean(table: Table, h: str, names: Sequence[str], j: str, i: str) -> float:
    vals = [table[h][n][j][i] for n in names]
    return float(np.mean(vals)) if all(v is not None and math.isfinite(v) for v in vals) else math.nan


def targets(table: Table) -> list[tuple[str, bool, str]]:
    """The benchmark's targets: ``(statement, met, detail)`` each."""
    names = [n for n in table["20"] if n not in CONTROLLER_NAMES]
    by_group: dict[str, list[str]] = defaultdict(list)
    for n in names:
        by_group[group_of(n)].append(n)
    out: list[tuple[str, bool, str]] = []
    csw = table["20"]["CSW"]
    ppo = by_group.get("PPO", [])
    if ppo:
        cells = []
        ok = True
        for j in JOINTS:
            for i in INDICES:
                m = _mean(table, "20", ppo, j, i)
                good = m < csw[j][i] if i != "ISV" else m <= csw[j][i]
                ok &= good
                cells.append(f"{j} {i} {_fmt(m)} vs {_fmt(csw[j][i])}")
        finite = all(
            table["100"][n][j][i] is not None and math.isfinite(table["100"][n][j][i])
            for n in ppo
            for j in JOINTS
            for i in INDICES
        )
        out.append(("Plain PPO: the seed mean beats CSW on all six 20 s indices", ok, "; ".join(cells)))
        out.append(("Plain PPO: no seed diverges over 100 s", finite, f"{len(ppo)} seeds"))
    for algo in ("SAC", "TD3"):
        runs = by_group.get(algo, [])
        if not runs:
            continue
        detail = []
        ok = True
        for n in runs:
            v = [table["20"][n][j]["IAE"] for j in JOINTS]
            good = all(x is not None and math.isfinite(x) and x < csw[j]["IAE"] for x, j in zip(v, JOINTS, strict=True))
            ok &= good
            detail.append(f"{n}: IAE {_fmt(v[0])} / {_fmt(v[1])}")
        out.append(
            (
                f"Plain {algo}: every seed beats CSW's 20 s IAE on both joints ({_fmt(csw['rod1']['IAE'])} / "
                f"{_fmt(csw['rod2']['IAE'])})",
                ok,
                "; ".join(detail),
            )
        )
    fit_groups = [g for g in by_group if g.endswith("-residual-fit")]
    # the target is for "the best algorithm", the one given several seeds: every such group gets its line
    seeded = [g for g in fit_groups if len(by_group[g]) > 1]
    best: tuple[str, bool, str] | None = None
    for g in seeded or fit_groups:
        ok = True
        cells = []
        for h in HORIZONS:
            ref = table[h]["VUFSW-fit"]
            for j in JOINTS:
                for i, cut in (("IAE", RESIDUAL_TARGET["IAE"]), ("ITAE", RESIDUAL_TARGET["ITAE"])):
                    m = _mean(table, h, by_group[g], j, i)
                    change = m / ref[j][i] - 1.0
                    ok &= bool(change <= -cut)
                    cells.append(f"{h} s {j} {i} {100 * change:+.0f} %")
                m = _mean(table, h, by_group[g], j, "ISV")
                ok &= bool(m <= ref[j]["ISV"] * (1.0 + ISV_ALLOWANCE))
                cells.append(f"{h} s {j} ISV {100 * (m / ref[j]['ISV'] - 1):+.0f} %")
        entry = (
            f"Residual on VUFSW-fit ({g}, n={len(by_group[g])}): IAE at least 20 % and ITAE at least 50 % below "
            "VUFSW-fit's on both joints at 20 s and 100 s, ISV at most +5 % on each joint",
            ok,
            "; ".join(cells),
        )
        if seeded:
            out.append(entry)
        elif best is None or (ok and not best[1]):
            best = entry
    if best is not None:
        out.append(best)
    plain = [g for g in by_group if "-residual" not in g]
    for g in seeded or fit_groups:
        winners = [p for p in plain if _dominates(table, by_group[p], by_group[g])]
        out.append(
            (
                f"No plain agent dominates {g} (a seed mean at least as good on every index of both joints at both "
                "horizons)",
                not winners,
                f"dominated by {', '.join(winners)}" if winners else f"checked against {', '.join(plain) or 'none'}",
            )
        )
    fit_ref = {h: table[h]["VUFSW-fit"] for h in HORIZONS}
    for g in [g for g in by_group if g.endswith("-residual")]:
        cells, ok = [], True
        for h in HORIZONS:
            for j in JOINTS:
                for i in ("IAE", "ITAE"):
                    m = _mean(table, h, by_group[g], j, i)
                    ok &= bool(m < fit_ref[h][j][i])
                    cells.append(f"{h} s {j} {i} {_fmt(m)} vs {_fmt(fit_ref[h][j][i])}")
        out.append(
            (
                f"Residual on the published VUFSW ({g}, n={len(by_group[g])}): below VUFSW-fit on every IAE and ITAE "
                "cell",
                ok,
                "; ".join(cells),
            )
        )
    paper = _paper_vufsw()
    stretch_ok, stretch_name = False, "none"
    for n in names:
        good = True
        for h in HORIZONS:
            for j in JOINTS:
                for i in ("IAE", "ITAE"):
                    v = table[h][n][j][i]
                    good &= v is not None and math.isfinite(v) and v < paper[h][j][i]
                v = table[h][n][j]["ISV"]
                good &= v is not None and math.isfinite(v) and v <= paper[h][j]["ISV"]
        if good:
            stretch_ok, stretch_name = True, n
            break
    out.append(
        (
            "Stretch: an agent beats the paper's VUFSW row (Tables 2-3) on every IAE and ITAE cell at no more ISV",
            stretch_ok,
            stretch_name,
        )
    )
    return out


def _dominates(table: Table, winners: Sequence[str], losers: Sequence[str]) -> bool:
    """Whether the seed mean of ``winners`` is at least as good (no higher) as that of ``losers`` on every index of
    both joints at both horizons (a NaN mean, a diverged seed, is never at least as good)."""
    for h in HORIZONS:
        for j in JOINTS:
            for i in INDICES:
                a, b = _mean(table, h, winners, j, i), _mean(table, h, losers, j, i)
                if not (math.isfinite(a) and (a <= b or not math.isfinite(b))):
                    return False
    return True


def _paper_vufsw() -> dict[str, dict[str, dict[str, float]]]:
    from afsmc_gym.sim.paper_tables import paper_table

    p = paper_table()
    return {h: p[h]["VUFSW"] for h in HORIZONS}


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m baselines.report``."""
    p = argparse.ArgumentParser(prog="python -m baselines.report", description=__doc__.split("\n\n")[0])
    p.add_argument("--collect", default=None, help="copy the finished runs of this folder first")
    p.add_argument("--trained", default="baselines/trained", help="folder of committed agents")
    p.add_argument("--jobs", type=int, default=1, help="worker processes for the harness")
    p.add_argument(
        "--table",
        default=None,
        help="take the indices from this results.json instead of scoring (re-tabulate committed numbers; the "
        "agents under --trained must be in it)",
    )
    p.add_argument(
        "--robustness",
        action="append",
        default=[],
        metavar="FOLDER",
        help="an output folder of afsmc-gym robustness (its runs.csv) with residual agents and their bases: adds "
        "the Monte-Carlo divergence check to RESULTS.md (repeatable)",
    )
    args = p.parse_args(argv)
    runs_csv = [Path(f) / "runs.csv" for f in args.robustness]
    for f in runs_csv:
        if not f.is_file():
            print(f"python -m baselines.report: error: --robustness: no runs.csv in {f.parent}", file=sys.stderr)
            return 2
    trained = Path(args.trained)
    trained.mkdir(parents=True, exist_ok=True)
    if args.collect:
        for d in collect(Path(args.collect), trained):
            print(f"collected {d}")
    try:
        table = tabulated(Path(args.table), trained) if args.table else score(trained, jobs=args.jobs)
    except ValueError as exc:
        print(f"python -m baselines.report: error: {exc}", file=sys.stderr)
        return 2
    from afsmc_gym.io import write_json
    from afsmc_gym.sim.indices import IndexTable
    from afsmc_gym.sim.paper_tables import paper_table

    write_json(trained / "results.json", IndexTable.from_dict(table).to_json())  # schema 2: strict JSON
    meta = {}
    for run in sorted(trained.iterdir()):
        if (run / "config.yaml").is_file():
            m = yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8"))["run"]
            meta[m["name"]] = m
    curves = load_curves(trained)
    text = markdown(table, paper_table(), meta)
    text += (
        "\n### Crossover: how much data RL needs to beat the controllers\n\n"
        "The env steps (agent steps at the config's agent period, 10 ms, or 5 ms for the residual PPO agents "
        "on both bases; summed over parallel envs) and the wall time of training on this "
        "machine (two trainings at a time on 2 cores, one torch thread each) at which the seed mean of the periodic "
        "20 s paper-scenario evaluation first has a lower IAE than the controller on both joints. The periodic "
        "evaluation scores the policy of that moment, not the selected best model.\n\n"
        + crossover_table(curves, table)
        + "\n"
        "\n### Time to beat the base\n\n"
        "Per residual algorithm and base: the env steps and the wall time of training on this machine at which the "
        "seed mean of the periodic 20 s paper-scenario evaluation first beats the base controller on every IAE and "
        "ITAE cell (both joints) at no more than +5 % ISV on each joint. The periodic evaluation scores the policy "
        "of that moment (the 100 s figures of the selected best models are in the tables above); the wall times "
        "come from trainings that shared the machine's 2 cores with other work.\n\n"
        + base_crossover_table(curves, table)
        + "\n"
    )
    if runs_csv:
        try:
            div, div_ok = divergence_table(runs_csv)
        except ValueError as exc:
            print(f"python -m baselines.report: error: {exc}", file=sys.stderr)
            return 2
        sets = set()
        for f in runs_csv:
            mc = (
                yaml.safe_load((f.parent / "config.yaml").read_text(encoding="utf-8"))
                if (f.parent / "config.yaml").is_file()
                else {}
            )
            sets.add(
                f"seed {mc.get('seed')}, n = {(mc.get('monte_carlo') or {}).get('n')}"
                + (f", agents on the first {mc['agent_monte_carlo']}" if mc.get("agent_monte_carlo") else "")
            )
        text += (
            "\n### Monte Carlo: no residual agent diverges where its base does not\n\n"
            "The Monte-Carlo scenarios of `afsmc-gym robustness` (configs/robustness.yaml: perturbed plants, "
            "payloads, disturbances, references, initial states and measurement noise, 20 s each; here "
            + "; ".join(sorted(sets))
            + ": the scenarios are drawn for their n, so only those of n = 1000 are the default's) that "
            "each agent ran, with its base controller on the same scenarios: "
            + (
                "no agent diverges where its base does not."
                if div_ok
                else "**an agent diverges where its base does not.**"
            )
            + "\n\n"
            + div
            + "\n"
        )
    text += "\n### Targets\n\n" + "\n".join(
        f"- **{'met' if ok else 'missed'}**: {s}. {d}" for s, ok, d in targets(table)
    )
    (trained / "RESULTS.md").write_text(text + "\n", encoding="utf-8")
    learning_curves(curves, table, trained / "learning_curves.png")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
