"""The robustness leaderboard, the second protocol of the robustness app: a fixed protocol, entries re-run to be
listed, per-axis scores and their mean. ``afsmc_gym.leaderboard`` is its old path (a deprecated re-export).

>>> from afsmc_gym.robustness.leaderboard import PROTOCOL, load_entries, run_board, write_board   # doctest: +SKIP
>>> rows, elapsed = run_board(load_entries("leaderboard/entries"), PROTOCOL, jobs=2)    # doctest: +SKIP
>>> write_board(rows, PROTOCOL, "docs")                                                # doctest: +SKIP

- :mod:`~afsmc_gym.robustness.leaderboard.protocol`: :data:`PROTOCOL` (version 2.0, points scored with a margin band
  around the threshold; ``docs/protocol.md`` is generated from it), :data:`PROTOCOL_1` (all or nothing),
  :func:`evaluation_points`, :func:`quick_protocol`.
- :mod:`~afsmc_gym.robustness.leaderboard.runner`: the points as the one scenario record (:func:`point_scenario`)
  on the one runner (:mod:`afsmc_gym.robustness.runner`): :func:`run_controllers` (batched, one vector env) and
  :func:`run_agent` (one episode per point, the actuator wrappers around the agent's env).
- :mod:`~afsmc_gym.robustness.leaderboard.score`: :func:`score` (mean point credit per axis, their mean),
  :func:`cvar`, :func:`tail_risk`.
- :mod:`~afsmc_gym.robustness.leaderboard.entries`: entry folders ``leaderboard/entries/<name>/entry.yaml``.
- :mod:`~afsmc_gym.robustness.leaderboard.board`: :func:`run_board`, :func:`write_board`, :func:`load_board` and
  :func:`merge_rows` (re-run some entries without dropping the others).
- :mod:`~afsmc_gym.cli.leaderboard`: ``afsmc-gym leaderboard``.
"""

from afsmc_gym.robustness.leaderboard.board import (
    BoardRow,
    board_markdown,
    load_board,
    merge_rows,
    risk_markdown,
    run_board,
    sort_rows,
    write_board,
)
from afsmc_gym.robustness.leaderboard.entries import (
    Entry,
    add_agent_entry,
    check_agent_folder,
    load_entries,
    load_entry,
    write_entry,
)
from afsmc_gym.robustness.leaderboard.protocol import (
    PROTOCOL,
    PROTOCOL_1,
    Axis,
    Criterion,
    Perturbation,
    Point,
    Protocol,
    evaluation_points,
    protocol_markdown,
    quick_protocol,
)
from afsmc_gym.robustness.leaderboard.runner import Outcome, Outcomes, run_agent, run_controllers
from afsmc_gym.robustness.leaderboard.score import Score, cvar, score, tail_risk

__all__ = [
    "PROTOCOL",
    "PROTOCOL_1",
    "Axis",
    "BoardRow",
    "Criterion",
    "Entry",
    "Outcome",
    "Outcomes",
    "Perturbation",
    "Point",
    "Protocol",
    "Score",
    "add_agent_entry",
    "board_markdown",
    "check_agent_folder",
    "cvar",
    "evaluation_points",
    "load_board",
    "load_entries",
    "load_entry",
    "merge_rows",
    "protocol_markdown",
    "quick_protocol",
    "risk_markdown",
    "run_agent",
    "run_board",
    "run_controllers",
    "score",
    "sort_rows",
    "tail_risk",
    "write_board",
    "write_entry",
]
