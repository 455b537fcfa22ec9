"""Statistics of a robustness benchmark: per policy over the Monte-Carlo runs, per factor over the sweeps.

:func:`summarize`: per index and joint the median, the interquartile range (25th and 75th percentiles), the CVaR
at 90 % (the mean of the worst 10 %, :func:`cvar`), the worst case (largest value) over the runs that finished,
and the nominal value; per policy the share of runs that diverged (its failure rate, ``failure_rate``) and the
share whose applied torque ever exceeded the config's ``torque_bound``. A diverged run has no
index (NaN): it counts in the divergence share and is left out of the quantiles, and the worst case of a policy
with diverged runs is shown as "diverged". :func:`sweep_table`: IAE rod1 + rod2 per factor, policy and level.
:func:`findings`: plain statements read off both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from afsmc_gym.robustness.runner import DIVERGED, SKIPPED, BenchmarkResult, PolicyRuns
from afsmc_gym.vocabulary import INDICES, JOINTS

__all__ = ["CVAR_LEVEL", "cvar", "findings", "summarize", "sweep_table"]

#: The level of the CVaR that :func:`summarize` reports: the mean of the worst 10 % of the runs.
CVAR_LEVEL = 0.9


def cvar(values: Sequence[float] | np.ndarray, level: float = CVAR_LEVEL) -> float:
    """The conditional value at risk of ``values`` (larger is worse) at ``level``: the mean of the worst
    ``1 - level`` share of the sample, the boundary sample weighted by the share of it that falls inside.

    With ``n`` values sorted from the worst, ``m = (1 - level) n`` and ``k = floor(m)``:
    ``(x_1 + ... + x_k + (m - k) x_{k+1}) / m``; for the 100 values ``1 .. 100`` at 90 % that is the mean of
    ``91 .. 100``, 95.5. Non-finite values raise ``ValueError`` (leave diverged runs out and count them apart);
    an empty sample gives NaN.
    """
    if isinstance(level, bool) or not (isinstance(level, (int, float)) and 0 <= level < 1):
        raise ValueError(f"CVaR level must be a number in [0, 1), got {level!r}")
    x = np.sort(np.asarray(values, dtype=np.float64).ravel())[::-1]
    if not np.all(np.isfinite(x)):
        raise ValueError(f"CVaR needs finite values, got {x[~np.isfinite(x)][:3].tolist()}")
    if not x.size:
        return math.nan
    m = (1.0 - level) * x.size
    if m <= 0:
        return float(x[0])
    k = math.floor(m + 1e-12)
    total = math.fsum(x[:k].tolist())
    if k < x.size and m > k:
        total += (m - k) * float(x[k])
    return total / m


def _position(runs: PolicyRuns) -> dict[int, int]:
    return {int(sid): row for row, sid in enumerate(runs.scenario_ids.tolist())}


def _select(runs: PolicyRuns, ids: Sequence[int]) -> tuple[dict[str, np.ndarray], np.ndarray, list[str]]:
    pos = _position(runs)
    rows = np.array([pos[i] for i in ids], dtype=np.int64)
    return {k: v[rows] for k, v in runs.indices.items()}, runs.peak_torque[rows], [runs.status[r] for r in rows]


def summarize(result: BenchmarkResult, group: str = "monte_carlo") -> dict[str, dict[str, Any]]:
    """Per policy: ``n``, ``diverged`` and ``torque_exceeded`` shares, ``skipped`` count and, per index and
    joint, ``median``, ``q25``, ``q75``, ``cvar90``, ``worst`` and ``nominal`` over the scenarios of ``group``;
    ``failure_rate`` is the ``diverged`` share (a Monte-Carlo run fails when it diverges)."""
    ids = [s.id for s in result.scenarios if s.group == group]
    nominal_ids = [s.id for s in result.scenarios if s.group == "nominal"]
    bound = result.config.torque_bound
    out: dict[str, dict[str, Any]] = {}
    for name, runs in result.runs.items():
        if not ids:
            continue
        idx, peak, status = _select(runs, ids)
        nominal = _select(runs, nominal_ids)[0] if nominal_ids else None
        taken = np.array([s != SKIPPED for s in status])
        n = int(taken.sum())
        diverged = np.array([s == DIVERGED for s in status])
        exceeded = (peak.max(axis=1) > bound) & taken
        entry: dict[str, Any] = {
            "n": n,
            "skipped": int((~taken).sum()),
            "diverged": float(diverged.sum() / n) if n else math.nan,
            "failure_rate": float(diverged.sum() / n) if n else math.nan,
            "torque_exceeded": float(exceeded.sum() / n) if n else math.nan,
            "torque_bound": bound,
            "indices": {},
        }
        for i in INDICES:
            per_joint: dict[str, dict[str, float]] = {}
            for j, joint in enumerate(JOINTS):
                v = idx[i][:, j]
                v = v[np.isfinite(v)]
                stats = {
                    "median": float(np.median(v)) if v.size else math.nan,
                    "q25": float(np.percentile(v, 25)) if v.size else math.nan,
                    "q75": float(np.percentile(v, 75)) if v.size else math.nan,
                    "cvar90": cvar(v) if v.size else math.nan,
                    "worst": float(v.max()) if v.size else math.nan,
                    "nominal": float(nominal[i][0, j]) if nominal is not None else math.nan,
                }
                per_joint[joint] = stats
            entry["indices"][i] = per_joint
        out[name] = entry
    return out


def _total_iae(runs: PolicyRuns, ids: Sequence[int]) -> tuple[np.ndarray, list[str]]:
    idx, _, status = _select(runs, ids)
    return idx["IAE"].sum(axis=1), status


def sweep_table(result: BenchmarkResult) -> dict[str, dict[str, list[tuple[Any, float, str]]]]:
    """factor -> policy -> ``[(level, IAE rod1 + rod2, status), ...]`` in the config's level order."""
    out: dict[str, dict[str, list[tuple[Any, float, str]]]] = {}
    for factor in result.config.sweeps:
        scen = [s for s in result.scenarios if s.group == "sweep" and s.factor == factor]
        if not scen:
            continue
        ids = [s.id for s in scen]
        out[factor] = {}
        for name, runs in result.runs.items():
            total, status = _total_iae(runs, ids)
            out[factor][name] = [(s.level, float(v), st) for s, v, st in zip(scen, total, status, strict=True)]
    return out


def findings(result: BenchmarkResult) -> list[str]:
    """Plain statements read off the results: per policy, the Monte-Carlo divergence share and median IAE
    against the nominal one, and the sweep factors that make it diverge or raise its IAE the most."""
    out = []
    summary = summarize(result)
    sweeps = sweep_table(result)
    for name in result.policies:
        parts = []
        e = summary.get(name)
        if e is not None and e["n"]:
            iae = e["indices"]["IAE"]
            ratios = [iae[j]["median"] / iae[j]["nominal"] for j in JOINTS if iae[j]["nominal"]]
            text = (
                f"diverges in {100 * e['diverged']:.1f} % of the {e['n']} Monte-Carlo runs and exceeds "
                f"{e['torque_bound']:g} N*m in {100 * e['torque_exceeded']:.1f} %"
            )
            if len(ratios) == 2 and all(math.isfinite(r) for r in ratios):
                text += "; its median IAE is " + " and ".join(f"{r:.2g}x" for r in ratios) + " the nominal one"
            elif not all(math.isfinite(iae[j]["nominal"]) for j in JOINTS):
                text += "; it diverges in the nominal scenario"
            parts.append(text)
        nominal_total = None
        nominal = [s.id for s in result.scenarios if s.group == "nominal"]
        if nominal:
            nominal_total = float(_total_iae(result.runs[name], nominal)[0][0])
        div_factors = []
        worst: tuple[float, str, Any] | None = None
        for factor, per_policy in sweeps.items():
            pts = per_policy.get(name, [])
            dv = [lv for lv, _, st in pts if st == DIVERGED]
            if dv:
                div_factors.append(f"{factor} = {', '.join(str(v) for v in dv)}")
            for lv, v, st in pts:
                if st != DIVERGED and math.isfinite(v) and (worst is None or v > worst[0]):
                    worst = (v, factor, lv)
        if div_factors:
            shown = div_factors if len(div_factors) <= 4 else [*div_factors[:4], f"{len(div_factors) - 4} more factors"]
            parts.append("in the sweeps it diverges at " + "; ".join(shown))
        if worst is not None and nominal_total:
            parts.append(
                f"its largest finished sweep IAE (rod1 + rod2) is {worst[0] / nominal_total:.2g}x the nominal one, "
                f"at {worst[1]} = {worst[2]}"
            )
        if parts:
            out.append(f"- **{name}** " + "; ".join(parts) + ".")
    return out
