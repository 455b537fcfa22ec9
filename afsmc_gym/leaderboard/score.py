"""Scores from outcomes: the share of each axis's points that succeed, and their mean."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from afsmc_gym.leaderboard.protocol import Point, Protocol
from afsmc_gym.leaderboard.runner import Outcome

__all__ = ["Score", "score"]


@dataclass
class Score:
    """One entry's scores under one protocol version: ``axes[group]`` in [0, 1] (the random set as "random"),
    ``overall`` their mean, and the nominal point's success and IAE per joint (not scored)."""

    version: str
    overall: float
    axes: dict[str, float]
    nominal_success: bool
    nominal_iae: tuple[float, float]
    successes: int
    points: int
    counts: dict[str, tuple[int, int]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "protocol_version": self.version,
            "overall": self.overall,
            "axes": dict(self.axes),
            "counts": {k: list(v) for k, v in self.counts.items()},
            "nominal": {"success": self.nominal_success, "IAE": [num(v) for v in self.nominal_iae]},
            "successes": self.successes,
            "points": self.points,
        }


def score(points: Sequence[Point], outcomes: Sequence[Outcome], protocol: Protocol) -> Score:
    """Score ``outcomes`` (one per point, in the order of ``points``) under ``protocol``.

    Every scored group of the protocol (:attr:`Protocol.groups`) must have all its points; a missing group
    or a point of an unknown group raises ``ValueError``.
    """
    if len(points) != len(outcomes):
        raise ValueError(f"{len(points)} points but {len(outcomes)} outcomes")
    thr = protocol.criterion.threshold
    counts: dict[str, list[int]] = {g: [0, 0] for g in protocol.groups}
    nominal: Outcome | None = None
    for p, o in zip(points, outcomes, strict=True):
        if p.group == "nominal":
            nominal = o
            continue
        if p.group not in counts:
            raise ValueError(f"point {p.label} is not in a group of protocol {protocol.version}")
        counts[p.group][0] += int(o.success(thr))
        counts[p.group][1] += 1
    expected = {a.name: len(a.points) for a in protocol.axes}
    if protocol.random_points:
        expected["random"] = protocol.random_points
    for g, n in expected.items():
        if counts[g][1] != n:
            raise ValueError(f"group {g!r} has {counts[g][1]} outcomes; protocol {protocol.version} has {n} points")
    if nominal is None:
        raise ValueError("no outcome for the nominal point")
    axes = {g: c[0] / c[1] for g, c in counts.items()}
    return Score(
        version=protocol.version,
        overall=sum(axes.values()) / len(axes),
        axes=axes,
        nominal_success=nominal.success(thr),
        nominal_iae=nominal.iae,
        successes=sum(c[0] for c in counts.values()),
        points=sum(c[1] for c in counts.values()),
        counts={g: (c[0], c[1]) for g, c in counts.items()},
    )
