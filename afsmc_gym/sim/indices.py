"""The paper's performance indices as a data object: :class:`IndexTable`.

Layout (the ``results.json`` contract, docs/readings.md, "The results.json contract"): horizon in seconds as a
string (``"20"``, ``"100"``) -> policy name (``"CSW"``, ``"FSW"``, ``"VUFSW"``, ``"VUFSW-fit"`` or an agent's name)
-> joint (``"rod1"``, ``"rod2"``) -> index (``"IAE"``, ``"ITAE"``, ``"ISV"``) -> float, with

    IAE_i = int_0^T |e_i| dt,   ITAE_i = int_0^T t |e_i| dt,   ISV_i = int_0^T u_i^2 dt

integrated by the env on the plant's own grid (see :class:`afsmc_gym.envs.TwoLinkTrackingEnv`).

Schema version 2 of the file (:meth:`IndexTable.to_json`) is strict JSON: ``null`` where a number does not exist
(a diverged run; version 1 wrote a bare ``NaN``), and two top-level keys beside the horizon keys:
``"schema_version": 2`` and ``"divergence"``: policy -> ``{"status": "finished" | "diverged", "time": seconds or
null}``. :meth:`IndexTable.from_dict` reads both versions (it skips every key that is not a horizon).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from afsmc_gym.sim.paper_tables import paper_table
from afsmc_gym.vocabulary import INDICES, JOINTS

if TYPE_CHECKING:
    pass

__all__ = ["SCHEMA_VERSION", "IndexTable", "Indices", "horizon_key", "is_horizon_key"]

#: The version of the ``results.json`` layout that :meth:`IndexTable.to_json` writes.
SCHEMA_VERSION = 2

#: joint -> index -> value, for one policy at one horizon.
Indices = dict[str, dict[str, float]]


def horizon_key(horizon: float) -> str:
    """The ``results.json`` key of a horizon in seconds: ``20.0 -> "20"``, ``0.5 -> "0.5"``."""
    h = float(horizon)
    if not math.isfinite(h) or h <= 0:
        raise ValueError(f"a horizon must be a finite number of seconds > 0, got {horizon!r}")
    return str(int(h)) if h.is_integer() else repr(h)


def is_horizon_key(key: Any) -> bool:
    """Whether a top-level key of a ``results.json`` is a horizon (``"20"``), not ``"schema_version"`` etc."""
    if not isinstance(key, str):
        return False
    try:
        return math.isfinite(float(key))
    except ValueError:
        return False


def check_schema_version(data: Mapping[str, Any], where: str = "results") -> int:
    """The ``schema_version`` of a results mapping (1 when absent); a newer or malformed one raises ``ValueError``."""
    version = data.get("schema_version", 1)
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= SCHEMA_VERSION:
        raise ValueError(
            f"{where}: schema_version must be an integer from 1 to {SCHEMA_VERSION} (this version of afsmc-gym), "
            f"got {version!r}"
        )
    return version


def _check_indices(where: str, joints: Any) -> Indices:
    if not isinstance(joints, Mapping) or set(joints) != set(JOINTS):
        got = sorted(joints) if isinstance(joints, Mapping) else joints
        raise ValueError(f"{where}: expected the joints {list(JOINTS)}, got {got!r}")
    out: Indices = {}
    for j in JOINTS:
        idx = joints[j]
        if not isinstance(idx, Mapping) or set(idx) != set(INDICES):
            got = sorted(idx) if isinstance(idx, Mapping) else idx
            raise ValueError(f"{where}.{j}: expected the indices {list(INDICES)}, got {got!r}")
        row: dict[str, float] = {}
        for i in INDICES:
            v = idx[i]
            if v is None:  # schema 2: a value that does not exist (a diverged run)
                v = math.nan
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"{where}.{j}.{i} must be a number or null, got {v!r}")
            row[i] = float(v)
        out[j] = row
    return out


@dataclass
class IndexTable:
    """IAE, ITAE and ISV per joint, per policy, per horizon (see the module docstring for the layout).

    A policy that diverged before a horizon has NaN there (``diverged`` gives the time it diverged at).
    """

    values: dict[str, dict[str, Indices]] = field(default_factory=dict)
    #: policy name -> time (s) at which its run diverged, for the policies that did.
    diverged: dict[str, float] = field(default_factory=dict)

    # ------------------------------------------------------------------ building
    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> IndexTable:
        """Validate and copy a ``results.json``-shaped mapping, schema version 1 or 2 (wrong keys or values
        raise ``ValueError``). Top-level keys that are not horizons are skipped, except ``"schema_version"`` (a
        newer one raises) and ``"divergence"`` (read into :attr:`diverged`)."""
        if not isinstance(data, Mapping):
            raise ValueError(f"an index table must be a mapping of horizons, got {data!r}")
        check_schema_version(data)
        values: dict[str, dict[str, Indices]] = {}
        for h, policies in data.items():
            if not is_horizon_key(h):
                if isinstance(h, str):
                    continue
                raise ValueError(f"horizon keys must be strings of seconds such as '20', got {h!r}")
            if not isinstance(policies, Mapping):
                raise ValueError(f"[{h!r}] must map policy names to joints, got {policies!r}")
            values[h] = {str(p): _check_indices(f"[{h!r}][{p!r}]", joints) for p, joints in policies.items()}
        diverged: dict[str, float] = {}
        records = data.get("divergence", {})
        if not isinstance(records, Mapping):
            raise ValueError(f"['divergence'] must map policy names to records, got {records!r}")
        for p, rec in records.items():
            if not isinstance(rec, Mapping) or rec.get("status") not in ("finished", "diverged"):
                raise ValueError(
                    f"['divergence'][{p!r}] must be {{'status': 'finished' | 'diverged', 'time': ...}}, got {rec!r}"
                )
            if rec["status"] == "diverged":
                t = rec.get("time")
                if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float))):
                    raise ValueError(f"['divergence'][{p!r}]['time'] must be a number or null, got {t!r}")
                diverged[str(p)] = math.nan if t is None else float(t)
        return cls(values, diverged)

    @classmethod
    def paper(cls) -> IndexTable:
        """Tables 2 and 3 of the paper."""
        return cls.from_dict(paper_table())

    def set(self, horizon: str, policy: str, indices: Mapping[str, Mapping[str, float]]) -> None:
        """Set one policy's indices at one horizon (validated)."""
        self.values.setdefault(horizon, {})[policy] = _check_indices(f"[{horizon!r}][{policy!r}]", indices)

    # ------------------------------------------------------------------ reading
    @property
    def horizons(self) -> list[str]:
        """Horizon keys, shortest first."""
        return sorted(self.values, key=float)

    @property
    def policies(self) -> list[str]:
        """Policy names in order of first appearance."""
        seen: dict[str, None] = {}
        for h in self.horizons:
            for p in self.values[h]:
                seen.setdefault(p)
        return list(seen)

    def value(self, horizon: str, policy: str, joint: str, index: str) -> float:
        """One cell; a missing key raises ``KeyError`` naming what exists."""
        try:
            return self.values[horizon][policy][joint][index]
        except KeyError:
            raise KeyError(
                f"no value for ({horizon!r}, {policy!r}, {joint!r}, {index!r}); horizons {self.horizons}, "
                f"policies {self.policies}"
            ) from None

    def cells(self) -> Iterator[tuple[str, str, str, str, float]]:
        """``(horizon, policy, joint, index, value)`` for every cell, in table order."""
        for h in self.horizons:
            for p, joints in self.values[h].items():
                for j in JOINTS:
                    for i in INDICES:
                        yield h, p, j, i, joints[j][i]

    def to_dict(self) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
        """The ``results.json`` layout, as plain nested dicts (a copy)."""
        return {
            h: {p: {j: dict(joints[j]) for j in JOINTS} for p, joints in self.values[h].items()} for h in self.horizons
        }

    def to_json(self) -> dict[str, Any]:
        """The ``results.json`` document, schema version 2: strict JSON (``null`` for a value that does not
        exist), ``"schema_version"`` and, per policy, a ``"divergence"`` record (``status``, ``time`` in s or
        null) beside the horizon keys."""
        doc: dict[str, Any] = {"schema_version": SCHEMA_VERSION}
        for h, policies in self.to_dict().items():
            doc[h] = {
                p: {j: {i: (v if math.isfinite(v) else None) for i, v in idx.items()} for j, idx in joints.items()}
                for p, joints in policies.items()
            }
        # a policy with a missing value but no recorded time (a table built by hand) diverged at an unknown time
        missing = {p for h, p, _, _, v in self.cells() if not math.isfinite(v)}
        doc["divergence"] = {
            p: (
                {"status": "diverged", "time": _finite_or_none(self.diverged.get(p, math.nan))}
                if p in self.diverged or p in missing
                else {"status": "finished", "time": None}
            )
            for p in self.policies
        }
        return doc

    def ratios(self, reference: IndexTable) -> IndexTable:
        """Cell-wise ``self / reference`` where the reference has the cell (NaN where it is 0)."""
        out = IndexTable()
        for h in self.horizons:
            for p, joints in self.values[h].items():
                ref = _reference_row(reference, h, p)
                if ref is None:
                    continue
                out.set(
                    h,
                    p,
                    {
                        j: {i: (joints[j][i] / ref[j][i] if ref[j][i] != 0 else math.nan) for i in INDICES}
                        for j in JOINTS
                    },
                )
        return out

    # ------------------------------------------------------------------ text formats
    def to_csv(self, reference: IndexTable | None = None) -> str:
        """Long format: ``horizon,policy,joint,index,value,paper,ratio`` (empty where the paper has no value)."""
        ref = IndexTable.paper() if reference is None else reference
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["horizon", "policy", "joint", "index", "value", "paper", "ratio"])
        for h, p, j, i, v in self.cells():
            pv = (_reference_row(ref, h, p) or {}).get(j, {}).get(i)
            ratio = v / pv if pv else None
            w.writerow([h, p, j, i, repr(v), "" if pv is None else repr(pv), "" if ratio is None else repr(ratio)])
        return buf.getvalue()

    def to_markdown(self, reference: IndexTable | None = None, *, digits: int = 4) -> str:
        """One Markdown table per horizon: each figure beside the paper's (Table 2 at 20 s, Table 3 at 100 s)
        and the ratio ours/paper."""
        ref = IndexTable.paper() if reference is None else reference
        names = {"20": "Table 2", "100": "Table 3"}
        parts: list[str] = []
        for h in self.horizons:
            title = f"### First {h} s"
            if h in names and h in ref.values:
                title += f" (paper: {names[h]})"
            head = ["Policy", "Joint"]
            for i in INDICES:
                head += [i, f"{i} paper", "ratio"]
            lines = [title, "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            for p, joints in self.values[h].items():
                late = p in self.diverged and self.diverged[p] < float(h)
                label = f"{p} (diverged at {self.diverged[p]:g} s)" if late else p
                for j in JOINTS:
                    row = [label, j]
                    for i in INDICES:
                        v = joints[j][i]
                        pv = (_reference_row(ref, h, p) or {}).get(j, {}).get(i)
                        row.append(_fmt(v, digits))
                        row.append("-" if pv is None else _fmt(pv, digits))
                        row.append("-" if not pv else f"{v / pv:.2f}")
                    lines.append("| " + " | ".join(row) + " |")
            parts.append("\n".join(lines))
        return "\n\n".join(parts) + "\n"


def _reference_row(reference: IndexTable, horizon: str, policy: str) -> Indices | None:
    """The reference's row for ``policy``: its own, or for a preset the row of the controller it configures
    ("VUFSW-fit" is compared with the paper's VUFSW)."""
    from afsmc_gym.config import paper_row

    rows = reference.values.get(horizon, {})
    return rows.get(policy, rows.get(paper_row(policy)))


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _fmt(v: float, digits: int) -> str:
    if math.isnan(v):
        return "NaN"
    if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
        return f"{v:.{digits}e}"
    return f"{v:.{digits}f}"


def paper_distance(indices: dict[str, Indices], controller: str) -> float:
    """How far a run is from the paper's figures of ``controller``: ``exp(mean |log(ours / paper)|)`` over the 12
    cells of both horizons it has (1 = identical; 2 = on average a factor 2 off)."""
    from afsmc_gym.config import paper_row

    paper = paper_table()
    logs = []
    for h, joints in indices.items():
        ref = paper.get(h, {}).get(paper_row(controller))
        if ref is None:
            continue
        for j in JOINTS:
            for i in INDICES:
                v, p = joints[j][i], ref[j][i]
                if v > 0 and p > 0 and math.isfinite(v):
                    logs.append(abs(math.log(v / p)))
    return math.exp(sum(logs) / len(logs)) if logs else math.nan
