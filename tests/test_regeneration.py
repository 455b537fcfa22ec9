"""Regeneration check: a sample of every committed table is recomputed through its owner's public functions and
each committed number must lie within its table's verification tolerance (``docs/reproducibility.md``).

A printed number passes when ``|printed - recomputed| <= half a unit of its last printed digit + rtol |recomputed|``
(the digits of an integer's trailing zeros are not taken as significant). The samples:

- ``docs/reproduction.md``: every cell of Tables 2-3 (CSW, FSW, VUFSW, VUFSW-fit at 20 s and 100 s; the paper's
  columns too); the ablation rows of FSW without projection (to :data:`~afsmc_gym.paper.digits.TOLERANCE`)
  and of VUFSW without projection (chaotic: to :data:`~afsmc_gym.paper.digits.CHAOTIC_TOLERANCE`);
- ``docs/fit.md``: the fitted cell beside the paper's VUFSW rows (both horizons, every index) and the published
  distances of CSW, FSW and VUFSW;
- ``baselines/trained/RESULTS.md``: the controllers' rows and the rows of one single-seed agent group
  (PPO-residual-fit-robust) and one three-seed group (PPO: mean and sample standard deviation) at 20 s and 100 s, to
  :func:`baselines.report.agent_tolerance` for the agents;
- ``docs/leaderboard.json``: the nominal point's IAE of the paper's controllers' entries (to ``TOLERANCE``) and of
  the agent entries PPO-s0 and TD3-s2 (to :data:`LEADERBOARD_AGENT_RTOL`).

:func:`test_an_edited_number_fails` edits one committed number of each table in memory and checks the comparison
then fails, so none of the checks above can pass whatever the files say.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from afsmc_gym.paper.digits import CHAOTIC_TOLERANCE, TOLERANCE
from afsmc_gym.sim import AgentSpec, ControllerSpec, evaluate, paper_distance
from afsmc_gym.vocabulary import INDICES, JOINTS

ROOT = Path(__file__).resolve().parents[1]
REPRODUCTION = ROOT / "docs" / "reproduction.md"
FIT = ROOT / "docs" / "fit.md"
RESULTS = ROOT / "baselines" / "trained" / "RESULTS.md"
LEADERBOARD = ROOT / "docs" / "leaderboard.json"
TRAINED = ROOT / "baselines" / "trained"
CONTROLLERS = ("CSW", "FSW", "VUFSW", "VUFSW-fit")
#: Relative tolerance of an agent's nominal IAE on the leaderboard: the largest move measured across MKL's code
#: paths is 1.8e-5 (TD3-s2, rod1; ``docs/reproducibility.md``), so 1e-3.
LEADERBOARD_AGENT_RTOL = 1e-3

Nested = dict[str, Any]
Pairs = list[tuple[str, str, float, float]]


# ---------------------------------------------------------------------- comparing a printed number
def half_unit(text: str) -> float:
    """Half a unit of the last significant digit of a printed number (``"0.4"`` -> 0.05, ``"17061"`` -> 0.5,
    ``"90000"`` -> 5000: an integer's trailing zeros may be rounding)."""
    digits = text.strip().lstrip("+-x")
    if "." in digits:
        return 0.5 * 10.0 ** -len(digits.split(".")[1])
    stripped = digits.rstrip("0")
    return 0.5 * 10.0 ** (len(digits) - len(stripped)) if stripped else 0.5


def within(text: str, value: float, rtol: float) -> bool:
    """Whether the printed ``text`` is ``value`` to its last printed digit plus ``rtol`` relative."""
    printed = float(text.strip().lstrip("x"))
    return math.isfinite(value) and abs(printed - value) <= half_unit(text) + rtol * abs(value)


def mismatches(pairs: list[tuple[str, str, float, float]]) -> list[str]:
    """``(where, printed, recomputed, rtol)`` pairs that fail :func:`within`, described."""
    return [f"{w}: committed {t}, recomputed {v!r} (rtol {r:g})" for w, t, v, r in pairs if not within(t, v, r)]


# ---------------------------------------------------------------------- reading the committed tables
def markdown_rows(text: str, heading: str) -> Iterator[list[str]]:
    """The cells of every table row between ``heading`` (a line starting with it) and the next heading."""
    inside = False
    for line in text.splitlines():
        if line.startswith("#"):
            inside = line.startswith(heading)
            continue
        if inside and line.startswith("|") and not line.startswith("|---"):
            yield [c.strip() for c in line.strip().strip("|").split("|")]


def reproduction_tables(text: str) -> dict[tuple[str, str, str, str], str]:
    """``(horizon, policy, joint, index) -> printed`` of Tables 2-3 (ours) in ``docs/reproduction.md``."""
    out = {}
    for h in ("20", "100"):
        for row in markdown_rows(text, f"### First {h} s"):
            if row[0] in CONTROLLERS:
                for n, i in enumerate(INDICES):
                    out[(h, row[0], row[1], i)] = row[2 + 3 * n]
    return out


def ablation_rows(text: str, label: str) -> dict[tuple[str, str, str], str]:
    """``(horizon, joint, index) -> printed`` of the ablation variant ``label`` (its row and the next)."""
    rows = list(markdown_rows(text, "### Projection on or off"))
    start = next(n for n, r in enumerate(rows) if r[0].replace(" *(chaotic)*", "").strip("*") == label)
    out = {}
    for row in rows[start : start + 2]:
        for n, (j, i) in enumerate((j, i) for j in JOINTS for i in INDICES):
            out[(row[1], j, i)] = row[2 + n]
    return out


def fit_cells(text: str) -> dict[tuple[str, str, str], str]:
    """``(horizon, joint, index) -> printed ours`` of the fitted cell's table in ``docs/fit.md``."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"\| (20|100) \| (rod[12]) \| (.*) \|$", line)
        if m:
            for i, cell in zip(INDICES, m.group(3).split(" | "), strict=True):
                out[(m.group(1), m.group(2), i)] = cell.split(" / ")[0]
    return out


def fit_published(text: str) -> dict[str, str]:
    """The published distances ``x...`` of CSW, FSW and VUFSW in ``docs/fit.md``'s comparison line."""
    m = re.search(r"with the published parameters: CSW x(\d+\.\d+), FSW x(\d+\.\d+), VUFSW x(\d+\.\d+)", text)
    assert m, "docs/fit.md has no line with the published distances"
    return dict(zip(("CSW", "FSW", "VUFSW"), m.groups(), strict=True))


def results_rows(text: str, group: str) -> dict[tuple[str, str, str], tuple[str, str | None]]:
    """``(horizon, joint, index) -> (mean, sd or None)`` of ``group``'s row in ``RESULTS.md``'s index tables."""
    out = {}
    for h in ("20", "100"):
        for row in markdown_rows(text, f"### {h} s"):
            if row[0] == group and len(row) == 2 + len(JOINTS) * len(INDICES) and row[1].isdigit():
                for cell, (j, i) in zip(row[2:], ((j, i) for j in JOINTS for i in INDICES), strict=True):
                    mean, _, sd = cell.partition(" ± ")
                    out[(h, j, i)] = (mean, sd or None)
                break
    return out


# ---------------------------------------------------------------------- recomputed once per module
@pytest.fixture(scope="module")
def controllers() -> Nested:
    """The four controllers' indices on the paper's scenario, 20 s and 100 s."""
    return evaluate(list(CONTROLLERS), (20.0, 100.0), record=False).table.to_dict()  # type: ignore[no-any-return]


@pytest.fixture(scope="module")
def without_projection() -> Nested:
    """FSW and VUFSW with ``projection=False`` (the ablation's rows)."""
    specs = [ControllerSpec(n, overrides={"projection": False}, label=n) for n in ("FSW", "VUFSW")]
    return evaluate(specs, (20.0, 100.0), record=False).table.to_dict()  # type: ignore[no-any-return]


AGENTS = ("ppo-s0", "ppo-s1", "ppo-s2", "ppo-residual-fit-robust-s0")


@pytest.fixture(scope="module")
def agents() -> Nested:
    """The indices of the sampled agents of ``RESULTS.md``, as ``baselines.report.score`` computes them."""
    import torch

    torch.set_num_threads(1)
    specs = [AgentSpec(str(TRAINED / a)) for a in AGENTS]
    return evaluate(specs, (20.0, 100.0), record=False).table.to_dict()  # type: ignore[no-any-return]


# ---------------------------------------------------------------------- the checks
def reproduction_pairs(text: str, controllers: Nested, without_projection: Nested) -> Pairs:
    from afsmc_gym.sim import paper_table

    paper = paper_table()
    pairs = []
    for (h, p, j, i), printed in reproduction_tables(text).items():
        pairs.append((f"reproduction.md Table {h} s {p} {j} {i}", printed, controllers[h][p][j][i], TOLERANCE))
    for h in ("20", "100"):
        for row in markdown_rows(text, f"### First {h} s"):
            if row[0] in ("CSW", "FSW", "VUFSW"):
                for n, i in enumerate(INDICES):
                    pairs.append(
                        (
                            f"reproduction.md paper {h} s {row[0]} {row[1]} {i}",
                            row[3 + 3 * n],
                            paper[h][row[0]][row[1]][i],
                            0.0,
                        )
                    )
    for name, label, rtol in (
        ("FSW", "FSW, projection=False", TOLERANCE),
        ("VUFSW", "VUFSW, projection=False", CHAOTIC_TOLERANCE),
    ):
        for (h, j, i), printed in ablation_rows(text, label).items():
            pairs.append((f"reproduction.md {label} {h} s {j} {i}", printed, without_projection[h][name][j][i], rtol))
    return pairs


def fit_pairs(text: str, controllers: Nested) -> Pairs:
    pairs = [
        (f"fit.md VUFSW-fit {h} s {j} {i}", printed, controllers[h]["VUFSW-fit"][j][i], TOLERANCE)
        for (h, j, i), printed in fit_cells(text).items()
    ]
    for name, printed in fit_published(text).items():
        indices = {h: controllers[h][name] for h in ("20", "100")}
        pairs.append((f"fit.md published distance {name}", printed, paper_distance(indices, name), TOLERANCE))
    return pairs


def results_pairs(text: str, controllers: Nested, agents: Nested) -> Pairs:
    import statistics

    from baselines.report import agent_tolerance

    pairs = []
    for c in CONTROLLERS:
        for (h, j, i), (mean, _) in results_rows(text, c).items():
            pairs.append((f"RESULTS.md {c} {h} s {j} {i}", mean, controllers[h][c][j][i], TOLERANCE))
    for group, members in (
        ("PPO", ("PPO-s0", "PPO-s1", "PPO-s2")),
        ("PPO-residual-fit-robust", ("PPO-residual-fit-robust-s0",)),
    ):
        rows = results_rows(text, group)
        assert rows, f"RESULTS.md has no row {group}"
        for (h, j, i), (mean, sd) in rows.items():
            values = [agents[h][m][j][i] for m in members]
            rtol = agent_tolerance(group)
            pairs.append((f"RESULTS.md {group} {h} s {j} {i} mean", mean, statistics.fmean(values), rtol))
            if sd is not None:
                # each seed within rtol moves the sample sd by at most about 2 rtol of the largest seed
                s = statistics.stdev(values)
                slack = rtol * max(abs(v) for v in values) * 2.0
                pairs.append((f"RESULTS.md {group} {h} s {j} {i} sd", sd, s, slack / max(abs(s), 1e-300)))
    return pairs


def leaderboard_pairs(board: Nested) -> Pairs:
    from afsmc_gym.agents import load_agent
    from afsmc_gym.robustness.leaderboard.protocol import Protocol, evaluation_points
    from afsmc_gym.robustness.leaderboard.runner import run_agent, run_controllers

    protocol = Protocol.from_dict(board["protocol"])
    nominal = evaluation_points(protocol)[:1]
    assert nominal[0].group == "nominal"
    entries = {e["name"]: e for e in board["entries"]}
    # the paper's controllers (the references PD, CTC, NMPC, CTC-oracle are not in the sample)
    presets = [e["preset"] for e in entries.values() if e["kind"] == "controller" and e["preset"] in CONTROLLERS]
    ran = run_controllers(presets, nominal, protocol)
    pairs = []
    for e in entries.values():
        if e["kind"] == "controller" and e["preset"] in CONTROLLERS:
            got, rtol = ran[e["preset"]].outcomes[0].iae, TOLERANCE
        elif e["name"] in ("PPO-s0", "TD3-s2"):
            got, rtol = (
                run_agent(load_agent(str(ROOT / e["path"])), nominal, protocol).outcomes[0].iae,
                LEADERBOARD_AGENT_RTOL,
            )
        else:
            continue
        committed = e["points"][0]["IAE"]
        for k, j in enumerate(JOINTS):
            pairs.append((f"leaderboard {e['name']} nominal IAE {j}", repr(committed[k]), got[k], rtol))
    return pairs


def test_reproduction_md(controllers: Nested, without_projection: Nested) -> None:
    pairs = reproduction_pairs(REPRODUCTION.read_text(encoding="utf-8"), controllers, without_projection)
    assert len(pairs) == 4 * 2 * 2 * 3 + 3 * 2 * 2 * 3 + 2 * 2 * 2 * 3
    assert mismatches(pairs) == []


def test_fit_md(controllers: Nested) -> None:
    pairs = fit_pairs(FIT.read_text(encoding="utf-8"), controllers)
    assert len(pairs) == 2 * 2 * 3 + 3
    assert mismatches(pairs) == []


def test_results_md(controllers: Nested, agents: Nested) -> None:
    pairs = results_pairs(RESULTS.read_text(encoding="utf-8"), controllers, agents)
    assert len(pairs) == 4 * 12 + 12 * 2 + 12
    assert mismatches(pairs) == []


@pytest.fixture(scope="module")
def leaderboard() -> Pairs:
    return leaderboard_pairs(json.loads(LEADERBOARD.read_text(encoding="utf-8")))


def test_leaderboard_nominal(leaderboard: Pairs) -> None:
    assert len(leaderboard) >= 2 * 6
    assert mismatches(leaderboard) == []


def _edit_first_number(text: str, pattern: str, factor: float = 1.01) -> str:
    """``text`` with the first number matched by ``pattern`` (group 1) times ``factor`` (printed as many digits)."""
    m = re.search(pattern, text)
    assert m, pattern
    old = m.group(1)
    decimals = len(old.split(".")[1]) if "." in old else 0
    new = f"{float(old) * factor:.{decimals}f}"
    return text[: m.start(1)] + new + text[m.end(1) :]


def test_an_edited_number_fails(
    controllers: Nested, without_projection: Nested, agents: Nested, leaderboard: Pairs
) -> None:
    """One committed number of each table, edited by 1 % (an agent's by twice its tolerance), is caught."""
    from baselines.report import agent_tolerance

    text = REPRODUCTION.read_text(encoding="utf-8")
    edited = _edit_first_number(text, r"\| CSW \| rod1 \| ([\d.]+) \|")
    assert len(mismatches(reproduction_pairs(edited, controllers, without_projection))) == 1
    text = FIT.read_text(encoding="utf-8")
    edited = _edit_first_number(text, r"\| 100 \| rod2 \| ([\d.]+) / ")
    assert len(mismatches(fit_pairs(edited, controllers))) == 1
    text = RESULTS.read_text(encoding="utf-8")
    edited = _edit_first_number(text, r"\| PPO \| 3 \| ([\d.]+) ± ", 1.01 + 2.0 * agent_tolerance("PPO"))
    assert len(mismatches(results_pairs(edited, controllers, agents))) == 1
    where, printed, value, rtol = leaderboard[0]
    assert not within(repr(float(printed) * 1.01), value, rtol)
    agent = next(p for p in leaderboard if p[0].startswith("leaderboard PPO-s0"))
    assert not within(repr(float(agent[1]) * (1.0 + 2.0 * LEADERBOARD_AGENT_RTOL)), agent[2], agent[3])


@pytest.mark.parametrize(
    ("value", "rtol", "printed"),
    [
        (0.4407393544946116, 1e-9, "0.44074"),  # 5 significant digits survive 1e-9
        (17060.668751251014, 1e-9, "17061"),  # numbers of 1e4 and more: every integer digit
        (5.21, 1e-9, "5.21"),
        (0.4407393544946116, 0.2, "0.4"),  # 0.44 +- 0.088: only the first digit survives
        (94502.44, 0.2, "100000"),  # +- 18900: not even the ten thousands survive
        (1.2859, 0.2, "1"),
        (0.0, 0.2, "0"),
    ],
)
def test_surviving_prints_only_the_digits_within_the_tolerance(value: float, rtol: float, printed: str) -> None:
    from afsmc_gym.paper.digits import surviving

    assert surviving(value, rtol) == printed
    assert within(printed, value, rtol)


def test_within_uses_the_last_printed_digit() -> None:
    assert half_unit("0.4") == pytest.approx(0.05)
    assert half_unit("17061") == 0.5
    assert half_unit("90000") == 5000.0
    assert half_unit("x2.922") == pytest.approx(0.0005)
    assert within("0.88506", 0.8850587861642938, 1e-9)
    assert not within("0.88507", 0.8850587861642938, 1e-9)
    assert within("1.2821", 1.28211916789285, 1e-9) and not within("1.2822", 1.28211916789285, 1e-9)
