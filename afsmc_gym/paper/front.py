"""``afsmc-gym front``: the IAE-ISV front of every policy on the paper's scenario, with the clairvoyant bound as its
floor (docs/front.md, docs/front/front.json, docs/figures/front_*.png).

Each controller family is swept along its natural trade-off (:data:`SWEEPS`: name -> knob -> values, each point
made by ``make_controller(name, **{knob: value})``); every controller at its default, the paper's Tables 2-3 and,
with ``--agents``, the committed agents (found as ``afsmc-gym evaluate`` finds them) are placed beside them. Every
point is scored by the harness at 20 s and 100 s. Then:

- dominance (:mod:`afsmc_gym.paper.pareto`): per joint on (IAE_i, ISV_i), and on the four indices (IAE_1, IAE_2,
  ISV_1, ISV_2) together, among the points of the same horizon;
- the distance to the bound: a point's IAE over the bound's least IAE at the point's own ISV per joint
  (:meth:`afsmc_gym.paper.bound.BoundTable.least`: the least env-scored IAE of the converged solutions within the
  budgets at each grid node, bilinear in log budgets and log IAE between nodes, none outside the grid), per joint
  and for the sum of the joints.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from afsmc_gym.paper.bound import BOUND_INDICES, BoundTable, PointFloor, load_bound
from afsmc_gym.paper.pareto import dominated
from afsmc_gym.sim.indices import horizon_key
from afsmc_gym.vocabulary import JOINTS, ORACLE_NAMES

__all__ = ["SWEEPS", "FrontPoint", "add_arguments", "add_subparser", "build_front", "main", "run"]

#: Each family's natural trade-off: controller name -> (knob, values); a point is
#: ``make_controller(name, **{knob: value})``. Families whose controller does not exist here are skipped.
SWEEPS: dict[str, tuple[str, list[Any]]] = {
    # the bound M on beta (4.29): the switching gain's ceiling; VUFSW-fit's is (20, 7.3)
    "VUFSW-fit": ("M", [(2.0, 2.0), (5.0, 2.0), (10.0, 4.0), (20.0, 7.3), (40.0, 15.0), (80.0, 30.0)]),
    # the switching gain eta of CSW (13, 6 in section 5); below the disturbance's bound the surface is not reached
    "CSW": ("eta", [(6.5, 3.0), (13.0, 6.0), (26.0, 12.0)]),
    # the natural frequency (rad/s) of the PD and computed-torque error dynamics
    "PD": ("wn", [2.0, 5.0, 10.0, 20.0, 40.0]),
    "CTC": ("wn", [2.0, 5.0, 10.0, 20.0, 40.0]),
    # NMPC's input weight
    "NMPC": ("r", [1e-3, 1e-2, 1e-1, 0.3, 1.0]),
}
#: The controllers that know what no fair controller may (labelled on the front, never compared as entries).
ORACLES = frozenset(ORACLE_NAMES)
#: Horizons of the front (s): the paper's.
HORIZONS = (20.0, 100.0)
#: Where the committed agents are (as ``afsmc-gym evaluate``).
DEFAULT_AGENTS_DIR = "baselines/trained"


@dataclass
class FrontPoint:
    """One policy on the front: where it comes from and its indices per horizon (joint -> index -> value)."""

    name: str
    family: str
    kind: str  # "controller", "sweep", "paper", "agent"
    knob: str | None = None
    value: Any = None
    indices: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form."""
        value = list(self.value) if isinstance(self.value, tuple) else self.value
        return {
            "name": self.name,
            "family": self.family,
            "kind": self.kind,
            "knob": self.knob,
            "value": value,
            "indices": self.indices,
        }


def _value_label(value: Any) -> str:
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(f"{v:g}" for v in value) + ")"
    return f"{value:g}" if isinstance(value, float) else str(value)


def available_controllers() -> list[str]:
    """Every controller name that ``make_controller`` builds here (the paper's, the presets and the references
    that exist in this version)."""
    from afsmc_gym import vocabulary

    names = list(vocabulary.CONTROLLER_NAMES)
    for extra in getattr(vocabulary, "REFERENCE_NAMES", ()):
        if extra not in names:
            names.append(extra)
    return names


def _controller_exists(name: str) -> bool:
    """Whether the harness can build controller ``name`` here (its name is known and its module and extra are
    installed): built once on a one-step env, as the harness builds it."""
    from afsmc_gym.sim import ControllerSpec
    from afsmc_gym.sim.policies import build

    try:
        built = build(ControllerSpec(name), 0.01)
    except (ImportError, ValueError):
        return False
    built.env.close()
    return True


def sweep_specs(say: Callable[[str], None] = print, quick: bool = False) -> list[tuple[Any, FrontPoint]]:
    """The specs of the sweeps of :data:`SWEEPS` whose controller exists (a message for each that does not), with
    their points (indices not yet filled). ``quick`` keeps the first and last value of each sweep."""
    from afsmc_gym.sim import ControllerSpec

    out = []
    for name, (knob, values) in SWEEPS.items():
        if not _controller_exists(name):
            say(f"front: no controller {name!r} in this version (or its extra is missing): its sweep is skipped")
            continue
        vals = [values[0], values[-1]] if quick else values
        for v in vals:
            label = f"{name} {knob}={_value_label(v)}"
            out.append(
                (ControllerSpec(name, overrides={knob: v}, label=label), FrontPoint(label, name, "sweep", knob, v))
            )
    return out


def _paper_points() -> list[FrontPoint]:
    from afsmc_gym.sim import paper_table

    table = paper_table()
    out = []
    for p in table["20"]:
        pt = FrontPoint(f"paper {p}", p, "paper")
        pt.indices = {h: {j: dict(table[h][p][j]) for j in JOINTS} for h in table if p in table[h]}
        out.append(pt)
    return out


def _family_of_agent(name: str) -> str:
    """``"PPO-residual-fit-s0"`` -> ``"PPO-residual-fit"``."""
    head, sep, tail = name.rpartition("-s")
    return head if sep and tail.isdigit() else name


def collect_points(
    *,
    agents: bool = False,
    agents_dir: str = DEFAULT_AGENTS_DIR,
    agents_from: str | None = None,
    horizons: Sequence[float] = HORIZONS,
    jobs: int = 1,
    quick: bool = False,
    say: Callable[[str], None] = print,
) -> list[FrontPoint]:
    """Run every controller at its default, every sweep point and (``agents``) every committed agent for
    ``max(horizons)`` seconds with the harness, and add the paper's rows: the points of the front. ``agents_from``
    is a ``results.json`` that the harness wrote (e.g. ``baselines/trained/results.json``): its agents are placed
    from it instead of being run (every policy in it that is not a controller)."""
    from afsmc_gym.sim import AgentSpec, ControllerSpec, discover_agents, evaluate, sb3_missing

    pairs: list[tuple[Any, FrontPoint]] = []
    for name in available_controllers():
        if not _controller_exists(name):
            say(f"front: controller {name!r} cannot be built here (not in this version, or its extra is missing)")
            continue
        kind = "oracle" if name in ORACLES else "controller"
        pairs.append((ControllerSpec(name), FrontPoint(name, name, kind)))
    pairs += sweep_specs(say, quick=quick)
    if agents:
        found = discover_agents(agents_dir)
        if not found:
            say(f"front: no agents under {Path(agents_dir).resolve()}")
        elif sb3_missing():
            say(f"front: {len(found)} agent(s) under {agents_dir} not scored: stable-baselines3 is not installed")
        else:
            pairs += [(AgentSpec(s.path, optional=True), FrontPoint(Path(s.path).name, "", "agent")) for s in found]
    ev = evaluate([s for s, _ in pairs], horizons, record=False, jobs=jobs, progress=False)
    table = ev.table.to_dict()
    points: list[FrontPoint] = []
    names = list(ev.rollouts)
    # evaluate keeps the order of the specs and drops the optional agents that fail: match by name
    by_name = {p.name: p for _, p in pairs if p.kind != "agent"}
    for n in names:
        pt = by_name.get(n)
        if pt is None:
            pt = FrontPoint(n, _family_of_agent(n), "agent")
        pt.indices = {h: {j: dict(table[h][n][j]) for j in JOINTS} for h in table if n in table.get(h, {})}
        points.append(pt)
    if agents_from is not None:
        points += _agents_from(agents_from, {p.name for p in points}, [horizon_key(h) for h in horizons])
    keys = {horizon_key(h) for h in horizons}
    paper = [p for p in _paper_points() if keys & set(p.indices)]
    for p in paper:
        p.indices = {h: v for h, v in p.indices.items() if h in keys}
    return points + paper


def _agents_from(path: str, taken: set[str], horizons: Sequence[str]) -> list[FrontPoint]:
    """The agents of a harness ``results.json`` (every policy that is not a controller name), at ``horizons``."""
    from afsmc_gym.sim import IndexTable
    from afsmc_gym.vocabulary import KNOWN_CONTROLLER_NAMES

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--agents-from {path!r} does not exist (a results.json of afsmc-gym evaluate)")
    table = IndexTable.from_dict(json.loads(p.read_text(encoding="utf-8"))).to_dict()
    missing = [h for h in horizons if h not in table]
    if missing:
        raise ValueError(f"--agents-from {path!r} has no horizon(s) {missing}; it has {sorted(table, key=float)}")
    names = [n for n in table[horizons[0]] if n not in KNOWN_CONTROLLER_NAMES and n not in taken]
    out = []
    for n in names:
        pt = FrontPoint(n, _family_of_agent(n), "agent")
        pt.indices = {h: {j: dict(table[h][n][j]) for j in JOINTS} for h in horizons if n in table[h]}
        out.append(pt)
    return out


# ---------------------------------------------------------------------- analysis
def _finite(pt: FrontPoint, h: str) -> bool:
    ind = pt.indices.get(h)
    return ind is not None and all(math.isfinite(ind[j][i]) for j in JOINTS for i in ("IAE", "ISV"))


def analyse(points: Sequence[FrontPoint], bounds: Mapping[tuple[str, str], BoundTable]) -> dict[str, Any]:
    """Per horizon: each point's dominance (per joint and on the four indices) and its distance to the bound
    (IAE over the bound's least IAE at its ISV, per joint and for the sum; None outside the bound's grid)."""
    out: dict[str, Any] = {}
    horizons = sorted({h for p in points for h in p.indices}, key=float)
    for h in horizons:
        pts = [p for p in points if _finite(p, h)]
        fair = [p for p in pts if p.kind != "oracle"]
        rows = []
        arr4 = np.array(
            [
                [
                    p.indices[h]["rod1"]["IAE"],
                    p.indices[h]["rod2"]["IAE"],
                    p.indices[h]["rod1"]["ISV"],
                    p.indices[h]["rod2"]["ISV"],
                ]
                for p in fair
            ]
        )
        dom4 = dominated(arr4) if len(fair) else np.zeros(0, dtype=bool)
        dom_j = {
            j: dominated(np.array([[p.indices[h][j]["IAE"], p.indices[h][j]["ISV"]] for p in fair]))
            if len(fair)
            else np.zeros(0, dtype=bool)
            for j in JOINTS
        }
        index_of = {id(p): k for k, p in enumerate(fair)}
        tables = {index: bounds.get((h, index)) for index in BOUND_INDICES}
        for p in pts:
            ind = p.indices[h]
            i1, i2 = ind["rod1"]["ISV"], ind["rod2"]["ISV"]
            ratios: dict[str, dict[str, float | None]] = {}
            leasts: dict[str, dict[str, float | None]] = {}
            for index, table in tables.items():
                ratio: dict[str, float | None] = {}
                least: dict[str, float | None] = {}
                for what in (*JOINTS, "sum"):
                    lv = table.least(what, i1, i2) if table is not None else None
                    val = ind["rod1"][index] + ind["rod2"][index] if what == "sum" else ind[what][index]
                    least[what] = lv
                    ratio[what] = val / lv if lv else None
                ratios[index], leasts[index] = ratio, least
            k = index_of.get(id(p))
            rows.append(
                {
                    "name": p.name,
                    "family": p.family,
                    "kind": p.kind,
                    "indices": ind,
                    "dominated": None if k is None else bool(dom4[k]),
                    "dominated_per_joint": None if k is None else {j: bool(dom_j[j][k]) for j in JOINTS},
                    "bound": leasts["IAE"],
                    "ratio_to_bound": ratios["IAE"],
                    "bound_ITAE": leasts["ITAE"],
                    "ratio_to_bound_ITAE": ratios["ITAE"],
                }
            )
        out[h] = rows
    return out


def best_at(rows: Sequence[Mapping[str, Any]], isv: tuple[float, float], slack: float = 0.02) -> Mapping[str, Any]:
    """The fair point with the least IAE_1 + IAE_2 among those whose ISV per joint is within ``isv`` (times
    ``1 + slack``), or ``ValueError`` if there is none."""
    ok = [
        r
        for r in rows
        if r["kind"] != "oracle"
        and r["indices"]["rod1"]["ISV"] <= isv[0] * (1 + slack)
        and r["indices"]["rod2"]["ISV"] <= isv[1] * (1 + slack)
    ]
    if not ok:
        raise ValueError(f"no point within the ISV {isv}")
    return min(ok, key=lambda r: r["indices"]["rod1"]["IAE"] + r["indices"]["rod2"]["IAE"])


# ---------------------------------------------------------------------- figures
def _bound_floor(table: BoundTable, joint: str) -> tuple[list[float], list[float]]:
    """The per-joint floor: the non-dominated (ISV_j, IAE_j) of the usable bound solutions (env-scored)."""
    pts = [(s["env"][joint]["ISV"], s["env"][joint]["IAE"]) for s in table.usable("sum")]
    if not pts:
        return [], []
    arr = np.array(pts)
    keep = ~dominated(arr)
    front = arr[keep]
    front = front[np.argsort(front[:, 0])]
    return front[:, 0].tolist(), front[:, 1].tolist()


def plot_front(analysis: Mapping[str, Any], bounds: Mapping[tuple[str, str], BoundTable], h: str, path: Path) -> Path:
    """IAE against ISV per joint at horizon ``h`` (log axes): every point, the bound's floor; written to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = analysis[h]
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2))
    families = sorted({r["family"] for r in rows if r["kind"] in ("sweep", "controller", "oracle")})
    colours = {f: plt.cm.tab10(k % 10) for k, f in enumerate(families)}
    for ax, j in zip(axes, JOINTS, strict=True):
        table = bounds.get((h, "IAE"))
        if table is not None:
            x, y = _bound_floor(table, j)
            if x:
                # the floor holds beyond the largest budget solved: more energy can only do as well
                right = max([r["indices"][j]["ISV"] for r in rows] + x) * 1.5
                x, y = [*x, right], [*y, y[-1]]
                if isinstance(table, PointFloor):
                    label = "clairvoyant receding horizon (achievable: an upper estimate of the floor)"
                    ax.step(x, y, where="post", color="k", lw=1.6, ls="--", label=label)
                    ax.plot(x[:-1], y[:-1], "k^", ms=6)
                else:
                    ax.step(x, y, where="post", color="k", lw=1.6, label="clairvoyant bound (floor)")
                    ax.fill_between(x, y, [min(y) * 0.5] * len(y), step="post", color="0.85", zorder=0)
        for fam in families:
            sw = [r for r in rows if r["family"] == fam and r["kind"] == "sweep"]
            if sw:
                ax.plot(
                    [r["indices"][j]["ISV"] for r in sw],
                    [r["indices"][j]["IAE"] for r in sw],
                    "-o",
                    ms=4,
                    color=colours[fam],
                    alpha=0.8,
                    label=f"{fam} sweep",
                )
            for r in rows:
                if r["family"] == fam and r["kind"] in ("controller", "oracle"):
                    ax.plot(
                        r["indices"][j]["ISV"],
                        r["indices"][j]["IAE"],
                        "D" if r["kind"] == "controller" else "*",
                        ms=8,
                        color=colours[fam],
                        mec="k",
                        label=r["name"] + (" (oracle, not an entry)" if r["kind"] == "oracle" else ""),
                    )
        for r in rows:
            if r["kind"] == "paper":
                ax.plot(r["indices"][j]["ISV"], r["indices"][j]["IAE"], "s", mfc="none", mec="C3", ms=9)
                ax.annotate(r["name"], (r["indices"][j]["ISV"], r["indices"][j]["IAE"]), fontsize=7, color="C3")
        agents = [r for r in rows if r["kind"] == "agent"]
        if agents:
            ax.plot(
                [r["indices"][j]["ISV"] for r in agents],
                [r["indices"][j]["IAE"] for r in agents],
                "x",
                color="0.3",
                ms=6,
                label="committed agents",
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"ISV {j} (N^2 m^2 s)")
        ax.set_ylabel(f"IAE {j} (rad s)")
        ax.set_title(f"{j}, {h} s")
        ax.grid(True, which="both", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    uniq = dict(zip(labels, handles, strict=True))
    fig.legend(uniq.values(), uniq.keys(), loc="lower center", ncol=4, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------- the page
def _fmt(v: float | None, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if abs(v) >= 1000:
        return f"{v:.0f}"
    return f"{v:.{digits}g}" if abs(v) < 1 else f"{v:.{digits + 1}g}"


def _row_line(r: Mapping[str, Any]) -> str:
    ind, ratio = r["indices"], r["ratio_to_bound"]
    dom = {None: "-", True: "yes", False: "no"}[r["dominated"]]
    return (
        f"| {r['name']} | {r['kind']} | {_fmt(ind['rod1']['IAE'])} | {_fmt(ind['rod1']['ISV'])} | "
        f"{_fmt(ind['rod2']['IAE'])} | {_fmt(ind['rod2']['ISV'])} | {_fmt(ratio['rod1'])} | {_fmt(ratio['rod2'])} | "
        f"{_fmt(ratio['sum'])} | {dom} |"
    )


HEADER = (
    "| policy | kind | rod1 IAE | rod1 ISV | rod2 IAE | rod2 ISV | rod1 / bound | rod2 / bound | sum / bound | "
    "dominated |\n|---|---|---|---|---|---|---|---|---|---|"
)


def summary(analysis: Mapping[str, Any], isv: tuple[float, float], isv100: tuple[float, float] | None = None) -> str:
    """The two sentences: at VUFSW-fit's ISV, which policy tracks best, and how far the paper's controllers and
    the agents are from the bound (20 s; with ``isv100``, VUFSW-fit's 100 s ISV, the 100 s floor too)."""
    from afsmc_gym.vocabulary import CONTROLLER_NAMES

    def best_txt(h: str, at: tuple[float, float]) -> str:
        best = best_at(analysis[h], at)
        ind = best["indices"]
        total = ind["rod1"]["IAE"] + ind["rod2"]["IAE"]
        floor = best["bound"]["sum"]
        name = "the clairvoyant bound" if h == "20" else "the clairvoyant receding horizon (achievable)"
        return f"{best['name']} (IAE {ind['rod1']['IAE']:.3f} + {ind['rod2']['IAE']:.3f} = {total:.3f}" + (
            f"; {name} within its ISV: {floor:.3f})" if floor else ")"
        )

    def span(h: str, kind: str) -> str:
        rows = analysis.get(h, [])
        vals = sorted(
            r["ratio_to_bound"]["sum"]
            for r in rows
            if r["kind"] == kind
            and r["ratio_to_bound"]["sum"]
            and (kind != "controller" or r["name"] in CONTROLLER_NAMES)
        )
        return f"{vals[0]:.2f} to {vals[-1]:.2f}" if vals else "(none placed)"

    fit = next((r for r in analysis["20"] if r["name"] == "VUFSW-fit"), None)
    fit_txt = f" (VUFSW-fit x{fit['ratio_to_bound']['sum']:.2f})" if fit and fit["ratio_to_bound"]["sum"] else ""
    lead = (
        f"At VUFSW-fit's 20 s ISV ({isv[0]:.0f}, {isv[1]:.0f}), the policy that tracks best within that energy on "
        f"both joints is {best_txt('20', isv)}"
    )
    has100 = isv100 is not None and "100" in analysis
    if isv100 is not None and has100:
        lead += f"; at its 100 s ISV ({isv100[0]:.0f}, {isv100[1]:.0f}) it is {best_txt('100', isv100)}"
    second = (
        "On the sum of the joints' IAE, the paper's controllers (CSW, FSW, VUFSW, VUFSW-fit) lie "
        f"{span('20', 'controller')} times the 20 s bound at their own energy{fit_txt} and the committed agents "
        f"{span('20', 'agent')} times"
    )
    if has100:
        second += (
            f"; at 100 s the paper's controllers lie {span('100', 'controller')} times the clairvoyant receding "
            f"horizon within their energy and the agents {span('100', 'agent')} times"
        )
    return f"{lead}. {second}."


def write_page(
    out: Path,
    points: Sequence[FrontPoint],
    analysis: Mapping[str, Any],
    bounds: Mapping[tuple[str, str], BoundTable],
    bound_path: Path,
    command: str,
) -> dict[str, Path]:
    """docs/front.md, docs/front/front.json and docs/figures/front_{20,100}.png under ``out``."""
    from afsmc_gym.io import atomic_write

    figs = {h: plot_front(analysis, bounds, h, out / "figures" / f"front_{h}.png") for h in analysis}
    fit = next((p for p in points if p.name == "VUFSW-fit"), None)
    isv = (fit.indices["20"]["rod1"]["ISV"], fit.indices["20"]["rod2"]["ISV"]) if fit and "20" in fit.indices else None
    data = {"command": command, "bound": str(bound_path), "points": [p.to_dict() for p in points], "analysis": analysis}
    json_path = out / "front" / "front.json"
    json_path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(json_path, lambda f: f.write(json.dumps(data, indent=1)))

    bound_raw = json.loads(bound_path.read_text(encoding="utf-8")) if bound_path.exists() else {}
    lines = [
        "# The IAE-ISV front and the clairvoyant bound",
        "",
        f"Generated by `{command}` (the bound: `{bound_raw.get('command', 'python -m afsmc_gym.paper.bound')}`, "
        f"cached in `{bound_path.as_posix()}`). Every point is one deterministic episode on the paper's scenario "
        f"(section 5), scored by the harness at {' s and '.join(analysis)} s.",
        "",
    ]
    isv100 = (
        (fit.indices["100"]["rod1"]["ISV"], fit.indices["100"]["rod2"]["ISV"]) if fit and "100" in fit.indices else None
    )
    if isv is not None and "20" in analysis:
        lines += ["**" + summary(analysis, isv, isv100) + "**", ""]
    lines += [
        "## What is on it",
        "",
        "- every controller at its default (diamonds); each family swept along its natural trade-off (lines): "
        + "; ".join(f"{n}: `{k}` over {', '.join(_value_label(v) for v in vals)}" for n, (k, vals) in SWEEPS.items())
        + " (families missing from this version are skipped);",
        "- the paper's Tables 2-3 (open squares), and the committed agents (crosses) with `--agents`;",
        "- at 20 s, the clairvoyant bound (black, grey below it): the least IAE that a controller knowing the true "
        "plant and the disturbance in advance reached within the ISV budgets, by open-loop optimal control "
        "(`afsmc_gym.paper.bound`); the solver's optima are local, so it is the least IAE found, an upper estimate "
        "of the true floor, and a causal controller below it would be a finding (each horizon's section counts "
        "them);",
        "- at 100 s, the clairvoyant receding horizon (dashed, triangles): achievable clairvoyant points, an upper "
        "estimate of the floor (its section below says why and how).",
        "",
        "## How the bound is made",
        "",
        "Direct multiple shooting in CasADi, solved by Ipopt (MUMPS): the state at the start of every 10 ms control "
        "period, the torque held over each period and a slack per error sample are the variables; the plant is "
        "the env's classical RK4 with the paper's true parameters and the square-wave disturbance (known). |e| is "
        "replaced exactly by slack variables (e <= s, -e <= s), and IAE is the trapezoid rule over the slacks. "
        "The objective is a weighted sum of the joints' IAE, the constraints the per-joint ISV budgets and the "
        "env's torque limit (100 N m). Each solution's torque sequence is then played, held over each 10 ms, on "
        "`TwoLinkTracking-v0` at its 1 ms plant step and scored with the env's indices: that env-scored value is "
        "the bound, and the budgets are checked on it. The NLP integrates one RK4 step per 10 ms period and samples "
        "the error every 10 ms (a 1 ms grid in the NLP costs ten times as much; on a 2 s problem it gave the same "
        "IAE to 1e-5). At large budgets the optimiser uses torques whose 1 ms response differs from the NLP's 10 ms "
        "one, and the env-scored IAE is then above the NLP's (the gaps are given below): the bound reported is the "
        "env's score, an achievable trajectory, so it is looser there, never optimistic. An NLP optimum is local: "
        "the bound is the least IAE found, an upper estimate of the true infimum; a weighting whose solution is "
        "beaten on both joints by another solution of the same budgets is a poor local optimum and is not used. "
        "The paper's controllers act every 1 ms, a finer torque than the bound's 10 ms.",
        "",
        "The distance to the bound is a policy's IAE over the bound's least IAE at the policy's own ISV per joint: "
        "at every node of the budget grid, the least env-scored IAE over the usable solutions whose env-scored ISV "
        "lies within the node's budgets (for the sum of the joints: every weighting; for one joint: the weightings "
        "that weight it at least as much as the other joint, equal or that joint alone at 1 : 0.001, so that a "
        "joint's bound is never the by-product of a weighting that favours the other); between nodes, bilinear "
        "interpolation of log IAE in (log B1, log B2); and never above the least IAE of a usable solution whose "
        "ISV is within the policy's own on both joints (an achievable trajectory at no more energy), which is also "
        "the only value outside the grid or next to a node without a usable solution; with neither, no value "
        "(`-`). The floor drawn per joint is the "
        "non-dominated set of the usable solutions on (ISV_i, IAE_i), over every budget of the other joint.",
        "",
    ]
    for note in bound_raw.get("notes", []):
        lines += [f"- {note}"]
    if bound_raw.get("notes"):
        lines.append("")
    for h in analysis:
        for index in BOUND_INDICES:
            table = bounds.get((h, index))
            if table is None or isinstance(table, PointFloor):
                continue
            lines += _grid_status(h, table)
    trade = bound_raw.get("trade")
    if trade:
        for index in BOUND_INDICES:
            lines += _trade_lines(trade, index)
    receding = bound_raw.get("receding")
    if receding:
        lines += _receding_lines(receding, bounds)
    if "20" in analysis and bounds.get(("20", "ITAE")) is not None:
        lines += _itae_lines(analysis["20"])
    for h in analysis:
        rows = analysis[h]
        floor = bounds.get((h, "IAE"))
        what = (
            "the clairvoyant receding horizon's least IAE within the point's ISV (an achievable upper estimate)"
            if isinstance(floor, PointFloor)
            else "the clairvoyant bound's least IAE at the point's ISV"
        )
        below = [
            f"{r['name']} ({w}: {r['ratio_to_bound'][w]:.3f})"
            for r in rows
            if r["kind"] != "oracle"
            for w in (*JOINTS, "sum")
            if r["ratio_to_bound"][w] is not None and r["ratio_to_bound"][w] < 1.0
        ]
        below_txt = (
            f"Fair points below the floor at their energy (a ratio under 1): {len(below)}: " + "; ".join(below) + "."
            if below
            else "Fair points below the floor at their energy (a ratio under 1): none."
        )
        lines += [
            f"## {h} s",
            "",
            f"![IAE against ISV per joint at {h} s](figures/front_{h}.png)",
            "",
            below_txt,
            "",
            f"Ratios: the point's IAE over {what}. Non-dominated points (on the four indices IAE_1, IAE_2, ISV_1, "
            "ISV_2 among the fair entries; the paper's rows are its printed figures):",
            "",
            HEADER,
        ]
        lines += [_row_line(r) for r in rows if r["dominated"] is False]
        lines += ["", f"Every point at {h} s:", "", HEADER]
        lines += [_row_line(r) for r in rows]
        lines.append("")
    page = out / "front.md"
    atomic_write(page, lambda f: f.write("\n".join(lines)))
    return {"page": page, "json": json_path, **{f"figure_{h}": p for h, p in figs.items()}}


def _grid_status(h: str, table: BoundTable) -> list[str]:
    """The lines that say how the bound's grid at ``h`` was solved: statuses, budgets, gaps."""
    sols = [s for s in table.solutions if s.get("source") != "receding"]
    statuses: dict[str, int] = {}
    for s in sols:
        statuses[s["status"]] = statuses.get(s["status"], 0) + 1
    over = sum(1 for s in sols if s.get("within_budgets") is False)
    idx = table.index
    gaps = sorted(
        s["env"][j][idx] - s["predicted"][j][idx] for s in table.usable("sum") if "predicted" in s for j in JOINTS
    )
    gap_txt = (
        f"env {idx} minus NLP {idx} over the usable solutions' joints: median {gaps[len(gaps) // 2]:.2g}, "
        f"largest {gaps[-1]:.2g}"
        if gaps
        else "no usable solution"
    )
    alone = {j: len([s for s in table.usable(j) if s.get("source") != "receding"]) for j in JOINTS}
    weights = sorted({tuple(s["weights"]) for s in sols})
    polished = sum(1 for s in sols if s.get("warm_start"))
    polish_txt = (
        f" {polished} of the solves re-solve a node warm-started from a clairvoyant receding-horizon run over 20 s "
        "(`python -m afsmc_gym.paper.bound --polish`); a solve beaten on both joints by another of the same budgets "
        "is a poor local optimum and is not used."
        if polished
        else ""
    )
    rh = [s for s in table.solutions if s.get("source") == "receding"]
    rh_txt = (
        f" The table also holds the 20 s prefixes of the {len(rh)} clairvoyant receding-horizon runs below (env "
        "trajectories within their own 20 s ISV), which count at every node whose budgets hold them."
        if rh
        else ""
    )
    return [
        f"{idx} bound at {h} s: {len(sols)} solves (the grid's and the trade's) on budgets {table.budgets1} x "
        f"{table.budgets2} with weights {[list(w) for w in weights]}; solver status: "
        + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))
        + f"; env-scored ISV over its budget: {over}; {gap_txt}; usable solutions for one joint: rod1 "
        f"{alone['rod1']}, rod2 {alone['rod2']}." + polish_txt + rh_txt,
        "",
    ]


def _trade_lines(trade: Mapping[str, Any], index: str) -> list[str]:
    """The table of the joints' trade at VUFSW-fit's 20 s ISV for the bound of ``index``."""
    scored = [s for s in trade["solutions"] if s.get("env") and s.get("index", "IAE") == index]
    if not scored:
        return []
    lines = [
        f"## The trade between the joints at VUFSW-fit's ISV (20 s, {index})",
        "",
        f"Budgets ({trade['budgets'][0]:g}, {trade['budgets'][1]:g}); each row one weighting of the joints' {index} "
        "(env-scored):",
        "",
        f"| weights (rod1, rod2) | status | rod1 {index} | rod2 {index} | sum | rod1 ISV | rod2 ISV | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    vals = np.array([[s["env"]["rod1"][index], s["env"]["rod2"][index]] for s in scored])
    poor = list(dominated(vals))
    for s, bad in zip(scored, poor, strict=True):
        e = s["env"]
        note = "a poor local optimum: another weighting's solution is better on both joints" if bad else ""
        lines.append(
            f"| ({s['weights'][0]:g}, {s['weights'][1]:g}) | {s['status']} | {e['rod1'][index]:.4f} | "
            f"{e['rod2'][index]:.4f} | {e['rod1'][index] + e['rod2'][index]:.4f} | {e['rod1']['ISV']:.1f} | "
            f"{e['rod2']['ISV']:.1f} | {note} |"
        )
    lines.append("")
    return lines


def _receding_lines(receding: Mapping[str, Any], bounds: Mapping[tuple[str, str], BoundTable]) -> list[str]:
    """The 100 s floor's section: what it is, every run's windows and statuses, its indices, and its 20 s prefix
    against the 20 s bound (how far the receding horizon is from the full-horizon optimum)."""
    full = bounds.get(("20", "IAE"))
    # the calibration is against the full-horizon NLP's solutions alone (the prefixes themselves are in the table)
    b20 = (
        None
        if full is None
        else BoundTable(
            full.horizon,
            full.index,
            full.budgets1,
            full.budgets2,
            [s for s in full.solutions if s.get("source") != "receding"],
        )
    )
    lines = [
        f"## The {receding['horizon']:g} s floor: a clairvoyant receding horizon",
        "",
        "The full-horizon NLP is not the 100 s floor: its 10 ms open-loop torque does not reproduce on the env's "
        "1 ms plant over 100 s (see the notes above). A control engineer closes that loop: the same clairvoyant "
        f"problem (true plant, disturbance and reference known in advance, torque held over 10 ms, |u| <= 100) is "
        f"solved over a {receding['window']:g} s window from the env's actual state, its first "
        f"{receding['apply']:g} s is played on `TwoLinkTracking-v0` at 1 ms, and the next window is planned from "
        "the state the env reached (`afsmc_gym.paper.bound.RecedingHorizon`). Each window minimises "
        "IAE_1 + IAE_2 + rho_1 ISV_1 + rho_2 ISV_2 (the energy priced, since a per-window share of a 100 s budget "
        "is not known in advance); the prices trace the trade. **What the 100 s floor is:** each run is an "
        "achievable clairvoyant point, an *upper estimate* of the least IAE at its energy, not a proof that no "
        "controller does better; the 100 s ratios are a policy's IAE over the least IAE of the runs whose ISV is "
        "within the policy's on both joints (a step floor, no interpolation; `-` when no run is within). Every "
        "value is the env's score of the torques played.",
        "",
        "| prices (rho_1, rho_2) | windows | solver status | 100 s IAE (rod1, rod2) | 100 s ISV | 20 s IAE sum "
        "| full-horizon NLP at its 20 s ISV | 20 s prefix / NLP |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in receding.get("solutions", []):
        e100 = r["env"].get(horizon_key(float(receding["horizon"])), {})
        e20 = r["env"].get("20")
        st = ", ".join(f"{k} {v}" for k, v in sorted(r["statuses"].items()))
        s20 = e20["rod1"]["IAE"] + e20["rod2"]["IAE"] if e20 else None
        b = b20.least("sum", e20["rod1"]["ISV"], e20["rod2"]["ISV"]) if (e20 and b20 is not None) else None
        lines.append(
            f"| ({r['prices'][0]:g}, {r['prices'][1]:g}) | {r['windows']} | {st} | "
            f"{_fmt(e100['rod1']['IAE'])}, {_fmt(e100['rod2']['IAE'])} | "
            f"{_fmt(e100['rod1']['ISV'])}, {_fmt(e100['rod2']['ISV'])} | {_fmt(s20)} | {_fmt(b)} | "
            f"{_fmt(s20 / b if (s20 is not None and b) else None)} |"
        )
    lines += [
        "",
        "The last column compares the same runs over their first 20 s with the full-horizon 20 s NLP's grid "
        "(interpolated as for the ratios) at the runs' own 20 s energy: a ratio above 1 would be the receding "
        "horizon's loss against the open-loop optimum. Where it is below 1, two things measured here contribute: "
        "the grid's nodes are a factor of 2 to 2.5 apart in each budget and the log-bilinear interpolation between "
        "them lies above what is achievable there; and at large budgets the full-horizon NLP's optimum exploits "
        "its 10 ms model (it predicts IAE (0.3025, 0.0492) at budgets (4000, 2500), the env scores its torques "
        "(0.412, 0.244)), while the priced receding horizon does not spend its energy that way. Re-solving every "
        "20 s node from a receding-horizon plan (`--polish`) converged to the same NLP optima as the grid's own "
        "solves. Both are clairvoyant and achievable, neither proves the infimum, and the 20 s floor takes the "
        "better of the two at every node.",
        "",
    ]
    return lines


def _itae_lines(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The ITAE bound's ratios at 20 s for every point."""
    lines = [
        "## ITAE at 20 s",
        "",
        "The ITAE bound is the same problem with ITAE (int t |e| dt) as the objective, on its own budget grid and "
        "trade (statuses above). Ratios: the point's ITAE over the ITAE bound at its ISV (interpolated as for IAE).",
        "",
    ]
    below = [
        f"{r['name']} ({w}: {r['ratio_to_bound_ITAE'][w]:.3f})"
        for r in rows
        if r["kind"] != "oracle" and r.get("ratio_to_bound_ITAE")
        for w in (*JOINTS, "sum")
        if r["ratio_to_bound_ITAE"][w] is not None and r["ratio_to_bound_ITAE"][w] < 1.0
    ]
    lines += [
        f"Fair points below the ITAE bound at their energy: {len(below)}"
        + (": " + "; ".join(below) if below else "")
        + ".",
        "",
        "| policy | kind | rod1 ITAE | rod2 ITAE | rod1 / bound | rod2 / bound | sum / bound |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ind, ratio = r["indices"], r.get("ratio_to_bound_ITAE") or {}
        lines.append(
            f"| {r['name']} | {r['kind']} | {_fmt(ind['rod1']['ITAE'])} | {_fmt(ind['rod2']['ITAE'])} | "
            f"{_fmt(ratio.get('rod1'))} | {_fmt(ratio.get('rod2'))} | {_fmt(ratio.get('sum'))} |"
        )
    lines.append("")
    return lines


# ---------------------------------------------------------------------- command line
def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``afsmc-gym front``."""
    from afsmc_gym.argtypes import positive_int

    p.add_argument("--out", default="docs", help="docs folder: front.md, front/front.json, figures/front_*.png")
    p.add_argument("--bound", default=None, help="the bound's JSON (default: OUT/front/bound.json)")
    p.add_argument("--agents", action="store_true", help="also place the committed agents (as afsmc-gym evaluate)")
    p.add_argument("--agents-dir", default=DEFAULT_AGENTS_DIR, help="where the agents are (default: %(default)s)")
    p.add_argument(
        "--agents-from",
        metavar="RESULTS_JSON",
        help="place the agents of a results.json written by afsmc-gym evaluate (e.g. baselines/trained/results.json) "
        "instead of running them",
    )
    p.add_argument("--jobs", type=positive_int, default=1, help="worker processes (default: 1)")
    p.add_argument(
        "--reuse-points",
        action="store_true",
        help="take the points of OUT/front/front.json (written before) and redo the analysis and page only",
    )
    p.add_argument("--quick", action="store_true", help="2 s and 4 s horizons, two values per sweep: machinery only")


def add_subparser(sub: Any) -> argparse.ArgumentParser:
    """Add ``front`` to the ``afsmc-gym`` sub-commands."""
    p = sub.add_parser("front", help="the IAE-ISV front of every policy with the clairvoyant bound (docs/front.md)")
    add_arguments(p)
    return p


def _load_points(path: Path) -> list[FrontPoint]:
    """The points of a front.json that this command wrote."""
    if not path.is_file():
        raise FileNotFoundError(f"--reuse-points needs {path} (written by a previous afsmc-gym front)")
    data = json.loads(path.read_text(encoding="utf-8"))
    out = []
    for d in data["points"]:
        value = tuple(d["value"]) if isinstance(d["value"], list) else d["value"]
        out.append(FrontPoint(d["name"], d["family"], d["kind"], d["knob"], value, d["indices"]))
    return out


def _load_command(path: Path) -> str:
    return str(json.loads(path.read_text(encoding="utf-8"))["command"])


def build_front(args: argparse.Namespace, say: Callable[[str], None] = print) -> dict[str, Path]:
    """Run the front as ``args`` say and write its page, JSON and figures."""
    from afsmc_gym.validation import check_output_dir

    out = check_output_dir(args.out, "--out")
    bound_path = Path(args.bound) if args.bound else out / "front" / "bound.json"
    if args.bound and not bound_path.exists():
        raise FileNotFoundError(f"--bound {args.bound!r} does not exist (make it: python -m afsmc_gym.paper.bound)")
    bounds = load_bound(bound_path) if bound_path.exists() else {}
    if not bounds:
        say(f"front: no bound at {bound_path}: the floor and the distances are left out")
    horizons = (2.0, 4.0) if args.quick else HORIZONS
    if args.agents and args.agents_from:
        raise ValueError("--agents runs the agents and --agents-from reads their indices: give one of them")
    if args.reuse_points:
        points = _load_points(out / "front" / "front.json")
        analysis = analyse(points, bounds)
        return write_page(out, points, analysis, bounds, bound_path, _load_command(out / "front" / "front.json"))
    points = collect_points(
        agents=args.agents,
        agents_dir=args.agents_dir,
        agents_from=args.agents_from,
        horizons=horizons,
        jobs=args.jobs,
        quick=args.quick,
        say=say,
    )
    analysis = analyse(points, bounds)
    command = (
        "afsmc-gym front"
        + (" --agents" if args.agents else "")
        + (f" --agents-from {args.agents_from}" if args.agents_from else "")
        + (" --quick" if args.quick else "")
    )
    return write_page(out, points, analysis, bounds, bound_path, command)


def run(args: argparse.Namespace) -> int:
    """``afsmc-gym front`` with parsed ``args``."""
    paths = build_front(args, say=lambda m: print(m, file=sys.stderr))
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m afsmc_gym.paper.front`` (the same as ``afsmc-gym front``)."""
    from afsmc_gym.validation import CLI_ERRORS

    parser = argparse.ArgumentParser(prog="afsmc-gym front", description=__doc__.split("\n\n")[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except CLI_ERRORS as exc:
        print(f"afsmc-gym front: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
