"""The paper's Tables 2 and 3 (performance indices at 20 s and 100 s), embedded as package data.

``afsmc_gym/data/paper_tables.json`` is a copy of the project's ``paper_tables.json``; its ``"horizons"`` entry
has the same layout as ``results.json``: horizon ("20", "100") -> controller ("CSW", "FSW", "VUFSW") -> joint
("rod1", "rod2") -> index ("IAE", "ITAE", "ISV") -> float.
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from typing import Any

__all__ = ["paper_table", "paper_tables_raw", "paper_value"]


@lru_cache(maxsize=1)
def paper_tables_raw() -> dict[str, Any]:
    """The embedded ``paper_tables.json`` as parsed JSON (source, units, note, horizons)."""
    text = resources.files("afsmc_gym").joinpath("data/paper_tables.json").read_text(encoding="utf-8")
    data: dict[str, Any] = json.loads(text)
    return data


def paper_table() -> dict[str, dict[str, dict[str, dict[str, float]]]]:
    """Tables 2 ("20") and 3 ("100") in the ``results.json`` layout (a fresh copy: safe to modify)."""
    horizons = paper_tables_raw()["horizons"]
    return {
        h: {p: {j: {i: float(v) for i, v in idx.items()} for j, idx in joints.items()} for p, joints in pol.items()}
        for h, pol in horizons.items()
    }


def paper_value(horizon: str, policy: str, joint: str, index: str) -> float | None:
    """The paper's figure for one cell, or ``None`` when the paper has none (another horizon or an RL agent)."""
    try:
        return float(paper_tables_raw()["horizons"][horizon][policy][joint][index])
    except KeyError:
        return None
