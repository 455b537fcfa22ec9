"""Schema version 2 of every ``results.json``: strict JSON (``null`` for a number that does not exist), a
divergence record per policy and a ``schema_version`` beside the horizon keys; the loaders read version 1 too."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from afsmc_gym.paper.results import strict, write_json, write_results
from afsmc_gym.sim import evaluate
from afsmc_gym.sim.indices import SCHEMA_VERSION, IndexTable, is_horizon_key
from afsmc_gym.sim.paper_tables import paper_table

ROOT = Path(__file__).resolve().parents[1]


def strict_load(text: str) -> Any:
    """``json.loads`` that fails on NaN / Infinity, as a strict JSON parser does."""

    def reject(token: str) -> None:
        raise AssertionError(f"non-strict JSON token {token}")

    return json.loads(text, parse_constant=reject)


def diverged_table() -> IndexTable:
    table = IndexTable.from_dict(paper_table())
    table.set("100", "TD3", {j: {i: math.nan for i in ("IAE", "ITAE", "ISV")} for j in ("rod1", "rod2")})
    table.set("20", "TD3", {j: {i: math.nan for i in ("IAE", "ITAE", "ISV")} for j in ("rod1", "rod2")})
    table.diverged["TD3"] = 2.0
    return table


def test_to_json_is_strict_with_divergence_records() -> None:
    doc = diverged_table().to_json()
    text = json.dumps(doc, allow_nan=False)
    back = strict_load(text)
    assert back["schema_version"] == SCHEMA_VERSION == 2
    assert back["20"]["TD3"]["rod1"]["IAE"] is None
    assert back["divergence"]["TD3"] == {"status": "diverged", "time": 2.0}
    assert back["divergence"]["CSW"] == {"status": "finished", "time": None}
    # the contract's nesting is untouched: every horizon key still maps policy -> joint -> index -> number
    assert [k for k in back if is_horizon_key(k)] == ["20", "100"]
    assert back["100"]["VUFSW"] == paper_table()["100"]["VUFSW"]


def test_v2_round_trip_and_v1_files_load() -> None:
    table = diverged_table()
    back = IndexTable.from_dict(json.loads(json.dumps(table.to_json())))
    assert back.diverged == {"TD3": 2.0}
    assert json.dumps(back.to_json()) == json.dumps(table.to_json())
    # a version 1 file: bare NaN, no schema_version, no divergence records (as 0.1.0 wrote them: json.dump's NaN)
    cells = {j: {i: 1.0 for i in ("IAE", "ITAE", "ISV")} for j in ("rod1", "rod2")}
    nan = {j: {i: math.nan for i in ("IAE", "ITAE", "ISV")} for j in ("rod1", "rod2")}
    text = json.dumps({"20": {"CSW": cells, "TD3-s0": cells}, "100": {"CSW": cells, "TD3-s0": nan}})
    assert "NaN" in text
    v1 = json.loads(text)
    assert "schema_version" not in v1
    old = IndexTable.from_dict(v1)
    assert old.horizons == ["20", "100"] and "CSW" in old.policies
    nan_policies = {p for h, p, _, _, v in old.cells() if math.isnan(v)}
    assert nan_policies == {"TD3-s0"}
    doc = old.to_json()
    assert all(doc["divergence"][p]["status"] == "diverged" for p in nan_policies)
    json.dumps(doc, allow_nan=False)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"schema_version": 3}, "schema_version"),
        ({"schema_version": "2"}, "schema_version"),
        ({"divergence": {"CSW": {"status": "exploded"}}}, "divergence"),
        ({"divergence": {"CSW": {"status": "diverged", "time": "soon"}}}, "time"),
    ],
)
def test_bad_schema_fields_raise(change: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        IndexTable.from_dict({**paper_table(), **change})


def test_strict_replaces_non_finite_numbers() -> None:
    assert strict({"a": [1.0, math.nan, (math.inf, 2)], "b": {"c": -math.inf}, "d": "NaN"}) == {
        "a": [1.0, None, [None, 2]],
        "b": {"c": None},
        "d": "NaN",
    }


def test_write_json_refuses_nan_and_keeps_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "x.json"
    write_json(target, {"ok": 1})
    with pytest.raises(ValueError):
        write_json(target, {"bad": math.nan})
    assert json.loads(target.read_text()) == {"ok": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


def test_evaluate_writes_schema_2(tmp_path: Path) -> None:
    ev = evaluate(["CSW"], horizons=(0.1,), record=False)
    write_results(ev, tmp_path, figures=False)
    doc = strict_load((tmp_path / "results.json").read_text(encoding="utf-8"))
    assert doc["schema_version"] == 2
    assert doc["divergence"] == {"CSW": {"status": "finished", "time": None}}
    assert doc["0.1"]["CSW"]["rod1"]["IAE"] == ev.to_dict()["0.1"]["CSW"]["rod1"]["IAE"]
    assert IndexTable.from_dict(doc).to_dict() == ev.to_dict()
