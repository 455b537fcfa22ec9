"""Scores from outcomes: each axis's mean point credit (the share of its points that succeed under an
all-or-nothing criterion), their mean, and the tail risk of the indices over the scored points.

Tail risk, reported beside the scores and not scored: per joint the median and the CVaR at 90 % of the IAE over
the points that finished (:func:`cvar`, the mean of the worst 10 %), and the failure rate (the share of scored
points that do not succeed) and divergence rate.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from afsmc_gym.robustness.leaderboard.protocol import Point, Protocol
from afsmc_gym.robustness.leaderboard.runner import Outcome
from afsmc_gym.robustness.stats import cvar  # one CVaR for the Monte Carlo and the leaderboard

__all__ = ["Score", "cvar", "score", "tail_risk"]


def tail_risk(outcomes: Sequence[Outcome], threshold: float, level: float = 0.9) -> dict[str, Any]:
    """The tail risk of ``outcomes``: ``n``, ``failure_rate`` (the share that do not succeed under ``threshold``),
    ``diverged_rate``, and per joint the ``median`` and the ``cvar`` at ``level`` of the IAE over the outcomes
    that finished (NaN when none did)."""
    n = len(outcomes)
    finished = [o for o in outcomes if not o.diverged]
    out: dict[str, Any] = {
        "n": n,
        "failure_rate": sum(not o.success(threshold) for o in outcomes) / n if n else math.nan,
        "diverged_rate": (n - len(finished)) / n if n else math.nan,
        "cvar_level": level,
        "IAE_median": [],
        "IAE_cvar": [],
    }
    for j in range(2):
        v = [o.iae[j] for o in finished if math.isfinite(o.iae[j])]
        out["IAE_median"].append(statistics.median(v) if v else math.nan)
        out["IAE_cvar"].append(cvar(v, level) if v else math.nan)
    return out


@dataclass
class Score:
    """One entry's scores under one protocol version: ``axes[group]`` in [0, 1] (the random set as "random"),
    ``overall`` their mean, and the nominal point's success and IAE per joint (not scored). ``counts[group]`` is
    (successes, points) and ``partial[group]`` the number of points that earned partial credit (in the margin
    band); ``risk`` is :func:`tail_risk` over the scored points."""

    version: str
    overall: float
    axes: dict[str, float]
    nominal_success: bool
    nominal_iae: tuple[float, float]
    successes: int
    points: int
    counts: dict[str, tuple[int, int]] = field(default_factory=dict)
    partial: dict[str, int] = field(default_factory=dict)
    risk: dict[str, Any] = field(default_factory=dict)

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
            **({"partial": dict(self.partial)} if self.partial else {}),
            **({"risk": _strict(self.risk)} if self.risk else {}),
        }


def _strict(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _strict(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_strict(v) for v in d]
    if isinstance(d, float) and not math.isfinite(d):
        return None
    return d


def score(points: Sequence[Point], outcomes: Sequence[Outcome], protocol: Protocol) -> Score:
    """Score ``outcomes`` (one per point, in the order of ``points``) under ``protocol``.

    Every scored group of the protocol (:attr:`Protocol.groups`) must have all its points; a missing group
    or a point of an unknown group raises ``ValueError``.
    """
    if len(points) != len(outcomes):
        raise ValueError(f"{len(points)} points but {len(outcomes)} outcomes")
    crit = protocol.criterion
    thr = crit.threshold
    counts: dict[str, list[int]] = {g: [0, 0] for g in protocol.groups}
    credits: dict[str, list[float]] = {g: [] for g in protocol.groups}
    nominal: Outcome | None = None
    scored: list[Outcome] = []
    for p, o in zip(points, outcomes, strict=True):
        if p.group == "nominal":
            nominal = o
            continue
        if p.group not in counts:
            raise ValueError(f"point {p.label} is not in a group of protocol {protocol.version}")
        counts[p.group][0] += int(o.success(thr))
        counts[p.group][1] += 1
        credits[p.group].append(crit.credit(o.diverged, o.tail_error))
        scored.append(o)
    expected = {a.name: len(a.points) for a in protocol.axes}
    if protocol.random_points:
        expected["random"] = protocol.random_points
    for g, n in expected.items():
        if counts[g][1] != n:
            raise ValueError(f"group {g!r} has {counts[g][1]} outcomes; protocol {protocol.version} has {n} points")
    if nominal is None:
        raise ValueError("no outcome for the nominal point")
    if crit.margin:
        axes = {g: math.fsum(credits[g]) / counts[g][1] for g in counts}
        partial = {g: sum(0.0 < c < 1.0 for c in credits[g]) for g in counts}
    else:  # all or nothing: the share of successes, as version 1.0 computed it
        axes = {g: c[0] / c[1] for g, c in counts.items()}
        partial = {}
    return Score(
        version=protocol.version,
        overall=sum(axes.values()) / len(axes),
        axes=axes,
        nominal_success=nominal.success(thr),
        nominal_iae=nominal.iae,
        successes=sum(c[0] for c in counts.values()),
        points=sum(c[1] for c in counts.values()),
        counts={g: (c[0], c[1]) for g, c in counts.items()},
        partial=partial,
        risk=tail_risk(scored, thr),
    )
