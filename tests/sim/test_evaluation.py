"""Tests of the evaluation harness (afsmc_gym.sim): indices, schema, determinism, files."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import afsmc_gym  # noqa: F401  (registers the env)
from afsmc_gym import io as afsmc_io
from afsmc_gym.paper.results import write_results
from afsmc_gym.sim import (
    AgentSpec,
    ControllerSpec,
    IndexTable,
    PolicyObject,
    evaluate,
    paper_table,
    resolve_specs,
    simulate,
)
from afsmc_gym.vocabulary import INDICES, JOINTS


class ConstantTorque:
    """Stand-in policy: the same torque at every step (SB3 predict protocol)."""

    def __init__(self, u: tuple[float, float]) -> None:
        self.u = np.array(u, dtype=np.float64)

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        return self.u.copy(), None


def check_schema(data: Any, horizons: set[str], policies: set[str]) -> None:
    """The results.json contract: horizon -> policy -> joint -> index -> float, nothing else."""
    assert isinstance(data, dict) and set(data) == horizons
    for h in horizons:
        assert set(data[h]) == policies
        for p in policies:
            assert set(data[h][p]) == set(JOINTS) == {"rod1", "rod2"}
            for j in JOINTS:
                assert set(data[h][p][j]) == set(INDICES) == {"IAE", "ITAE", "ISV"}
                for i in INDICES:
                    assert type(data[h][p][j][i]) is float


def test_results_json_schema(tmp_path: Path) -> None:
    ev = evaluate(["CSW", "FSW", "VUFSW"], horizons=(0.5, 1.0), record=False)
    write_results(ev, tmp_path, figures=False)
    data = json.loads((tmp_path / "results.json").read_text())
    assert data.pop("schema_version") == 2
    assert data.pop("divergence") == {p: {"status": "finished", "time": None} for p in ("CSW", "FSW", "VUFSW")}
    check_schema(data, {"0.5", "1"}, {"CSW", "FSW", "VUFSW"})
    assert data == ev.table.to_dict()


def test_paper_tables_have_the_results_layout() -> None:
    check_schema(paper_table(), {"20", "100"}, {"CSW", "FSW", "VUFSW"})
    assert paper_table()["20"]["VUFSW"]["rod1"]["IAE"] == 0.3923
    assert paper_table()["100"]["CSW"]["rod1"]["ISV"] == 16863.0


@pytest.mark.parametrize("u", [(0.0, 0.0), (1.0, -0.5)])
def test_indices_of_a_constant_torque_equal_a_hand_computation(u: tuple[float, float]) -> None:
    """IAE, ITAE by the trapezoid rule on the recorded trace; ISV = u^2 T exactly."""
    horizon = 0.5
    ev = evaluate([PolicyObject("const", ConstantTorque(u))], horizons=(0.25, horizon))
    r = ev.rollouts["const"]
    assert r.t.shape == (501,) and r.u.shape == (500, 2)
    np.testing.assert_array_equal(r.u, np.broadcast_to(u, (500, 2)))
    for h in (0.25, horizon):
        n = round(h / 1e-3)
        t, e = r.t[: n + 1], np.abs(r.e[: n + 1])
        key = "0.25" if h == 0.25 else "0.5"
        for col, joint in enumerate(JOINTS):
            got = ev.table.values[key]["const"][joint]
            iae = float(np.sum(0.5 * np.diff(t) * (e[1:, col] + e[:-1, col])))
            te = t * e[:, col]
            itae = float(np.sum(0.5 * np.diff(t) * (te[1:] + te[:-1])))
            assert got["IAE"] == pytest.approx(iae, rel=1e-12)
            assert got["ITAE"] == pytest.approx(itae, rel=1e-12)
            assert got["ISV"] == pytest.approx(u[col] ** 2 * h, rel=1e-12, abs=1e-15)
    # The error starts at y_d(0) - q(0) = 0 - 1.
    np.testing.assert_allclose(r.e[0], [-1.0, -1.0])


def test_wrapped_and_unwrapped_stepping_agree() -> None:
    """The agent path (wrapped env, state recorded, reference evaluated afterwards) equals the fast path."""
    runs = []
    for unwrapped, raw in ((True, True), (False, True), (False, False)):
        env = gym.make("TwoLinkTracking-v0", horizon=0.3)
        policy = ConstantTorque((2.0, 1.0))
        runs.append(simulate(policy, env, (0.3,), step_unwrapped=unwrapped, raw_observation=raw))
    a = runs[0]
    for b in runs[1:]:
        assert a.indices == b.indices
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_allclose(a.yd, b.yd, rtol=0, atol=1e-15)
        np.testing.assert_allclose(a.dyd, b.dyd, rtol=0, atol=1e-15)


def test_sliding_surface_of_the_trace() -> None:
    ev = evaluate(["VUFSW"], horizons=(0.1,))
    r = ev.rollouts["VUFSW"]
    np.testing.assert_allclose(r.s, r.de + 5.0 * r.e)
    # s(0) = de(0) + 5 e(0) = (cos 0 - 0) + 5 (0 - 1) = -4 for both joints.
    np.testing.assert_allclose(r.s[0], [-4.0, -4.0])


def test_determinism_serial_and_parallel() -> None:
    first = evaluate(["CSW", "FSW", "VUFSW"], horizons=(0.5, 1.0), record=False)
    second = evaluate(["CSW", "FSW", "VUFSW"], horizons=(0.5, 1.0), record=False)
    parallel = evaluate(["CSW", "FSW", "VUFSW"], horizons=(0.5, 1.0), record=False, jobs=2)
    assert first.table.to_dict() == second.table.to_dict() == parallel.table.to_dict()


def test_controller_dt_follows_the_control_period() -> None:
    ev = evaluate(["CSW"], horizons=(0.2,), control_period=2e-3)
    assert ev.rollouts["CSW"].meta["dt"] == 2e-3 and "dt" not in ev.rollouts["CSW"].meta["config"]
    assert ev.rollouts["CSW"].control_period == 2e-3
    with pytest.raises(ValueError, match="control period"):
        ControllerSpec("CSW", overrides={"dt": 1e-4})


def test_overrides_and_labels() -> None:
    spec = ControllerSpec("vufsw", overrides={"M": (5.0, 5.0)}, label="VUFSW M=5")
    ev = evaluate([spec, "VUFSW"], horizons=(0.5,), record=False)
    assert ev.table.policies == ["VUFSW M=5", "VUFSW"]
    assert ev.table.values["0.5"]["VUFSW M=5"] != ev.table.values["0.5"]["VUFSW"]


def test_unknown_policy_names_the_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown policy 'PID'.*'CSW', 'FSW', 'VUFSW'"):
        resolve_specs(["PID"])
    with pytest.raises(ValueError, match="valid names"):
        evaluate(["LQR"], horizons=(0.1,))


def test_missing_agent_path_is_a_clear_error(tmp_path: Path) -> None:
    missing = tmp_path / "no-such-agent"
    with pytest.raises(FileNotFoundError, match="no-such-agent"):
        resolve_specs([], [str(missing)])
    with pytest.raises(FileNotFoundError, match="does not exist"):
        evaluate([AgentSpec(str(missing))], horizons=(0.1,))


def test_optional_agent_that_fails_is_skipped(tmp_path: Path) -> None:
    bad = tmp_path / "broken"
    bad.mkdir()
    with pytest.warns(UserWarning, match="skipping the agent"):
        ev = evaluate(["CSW", AgentSpec(str(bad), optional=True)], horizons=(0.1,), record=False)
    assert ev.table.policies == ["CSW"]


def test_divergence_gives_nan_after_it() -> None:
    # 100 N*m on both joints throws the arm past |q| = 100 rad in about 1.4 s.
    ev = evaluate([PolicyObject("push", ConstantTorque((100.0, 100.0)))], horizons=(0.5, 3.0))
    assert math.isfinite(ev.table.values["0.5"]["push"]["rod1"]["IAE"])
    assert math.isnan(ev.table.values["3"]["push"]["rod1"]["IAE"])
    assert 0.5 < ev.table.diverged["push"] < 3.0
    assert "diverged" in ev.table.to_markdown()


def test_bad_horizons_and_jobs() -> None:
    with pytest.raises(ValueError, match="whole number of control periods"):
        evaluate(["CSW"], horizons=(0.0105,))
    with pytest.raises(ValueError, match="jobs"):
        evaluate(["CSW"], horizons=(0.1,), jobs=0)


def test_index_table_round_trip_and_validation() -> None:
    table = IndexTable.from_dict(paper_table())
    assert table.to_dict() == paper_table()
    assert table.horizons == ["20", "100"]
    ratios = table.ratios(IndexTable.paper())
    assert all(v == 1.0 for *_, v in ratios.cells())
    bad = paper_table()
    del bad["20"]["CSW"]["rod1"]["ISV"]
    with pytest.raises(ValueError, match="ISV"):
        IndexTable.from_dict(bad)
    md = table.to_markdown()
    assert "Table 2" in md and "Table 3" in md and "| CSW | rod1 | 0.8485 | 0.8485 | 1.00 |" in md
    lines = table.to_csv().splitlines()
    assert lines[0] == "horizon,policy,joint,index,value,paper,ratio"
    assert len(lines) == 1 + 2 * 3 * 2 * 3


def test_atomic_write_keeps_the_previous_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ev = evaluate(["CSW"], horizons=(0.1,), record=False)
    write_results(ev, tmp_path, figures=False)
    before = (tmp_path / "results.json").read_bytes()

    def broken_dump(obj: Any, fh: Any, **kwargs: Any) -> None:
        fh.write('{"20": {"CSW": ')  # a partial write, then the serialiser fails
        raise RuntimeError("serialiser failed")

    monkeypatch.setattr(afsmc_io.json, "dump", broken_dump)  # the strict JSON writer of afsmc_gym.io
    with pytest.raises(RuntimeError, match="serialiser failed"):
        write_results(ev, tmp_path, figures=False)
    assert (tmp_path / "results.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv", "results.json", "results.md"]


def test_figures_are_written(tmp_path: Path) -> None:
    ev = evaluate(["CSW", "VUFSW"], horizons=(0.5,))
    paths = write_results(ev, tmp_path)
    for stem in ("fig1_tracking", "fig2_tracking_error", "fig3_sliding_surface", "fig4_torque"):
        png = paths[stem]
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 1000
    from afsmc_gym.paper.plotting import plot_quantity

    fig = plot_quantity([ev.rollouts["CSW"]], "torque")
    assert len(fig.axes) == 2
    with pytest.raises(ValueError, match="valid ones"):
        plot_quantity(list(ev.rollouts.values()), "energy")


def test_figures_stay_legible_with_many_policies() -> None:
    """The legend of Figures 1-4 stands below the axes whatever the number of policies (with 25 it used to cover
    the curves), and more than ten policies get distinct colour-and-line styles."""
    from afsmc_gym.paper.plotting import plot_quantity

    ev = evaluate(["CSW"], horizons=(0.2,))
    base = ev.rollouts["CSW"]
    many = [dataclasses.replace(base, name=f"policy-{k}") for k in range(25)]
    fig = plot_quantity(many, "tracking")
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    legend = fig.legends[0].get_window_extent(renderer)
    for ax in fig.axes:
        assert not legend.overlaps(ax.get_window_extent(renderer))
    styles = {(tuple(line.get_color()), line.get_linestyle()) for line in fig.axes[0].lines[:25]}
    assert len(styles) == 25
