"""The robustness leaderboard: a fixed protocol, entries re-run to be listed, per-axis scores and their mean.

>>> from afsmc_gym.leaderboard import PROTOCOL, load_entries, run_board, write_board   # doctest: +SKIP
>>> rows, elapsed = run_board(load_entries("leaderboard/entries"), PROTOCOL, jobs=2)    # doctest: +SKIP
>>> write_board(rows, PROTOCOL, "docs")                                                # doctest: +SKIP

- :mod:`~afsmc_gym.leaderboard.protocol`: :data:`PROTOCOL` (version 1.0; ``docs/protocol.md`` is generated from
  it), :func:`evaluation_points`, :func:`quick_protocol`.
- :mod:`~afsmc_gym.leaderboard.runner`: :func:`run_controllers` (batched, one vector env) and :func:`run_agent`
  (one episode per point, the actuator wrappers around the agent's env).
- :mod:`~afsmc_gym.leaderboard.score`: :func:`score` (share of successes per axis, their mean).
- :mod:`~afsmc_gym.leaderboard.entries`: entry folders ``leaderboard/entries/<name>/entry.yaml``.
- :mod:`~afsmc_gym.leaderboard.board`: :func:`run_board`, :func:`write_board`.
- :mod:`~afsmc_gym.leaderboard.cli`: ``afsmc-gym leaderboard``.
"""

from afsmc_gym.leaderboard.board import BoardRow, board_markdown, run_board, write_board
from afsmc_gym.leaderboard.entries import Entry, add_agent_entry, load_entries, load_entry, write_entry
from afsmc_gym.leaderboard.protocol import (
    PROTOCOL,
    Axis,
    Criterion,
    Perturbation,
    Point,
    Protocol,
    evaluation_points,
    protocol_markdown,
    quick_protocol,
)
from afsmc_gym.leaderboard.runner import Outcome, Outcomes, run_agent, run_controllers
from afsmc_gym.leaderboard.score import Score, score

__all__ = [
    "PROTOCOL",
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
    "evaluation_points",
    "load_entries",
    "load_entry",
    "protocol_markdown",
    "quick_protocol",
    "run_agent",
    "run_board",
    "run_controllers",
    "score",
    "write_board",
    "write_entry",
]
