"""The bound fit (afsmc_gym.paper.fit) and the VUFSW-fit preset: the distance, the batched grid against the
harness, per-env bounds, the preset wherever a controller name goes, and its regression values."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from afsmc_gym.cli import main
from afsmc_gym.config import (
    POLICY_NAMES,
    VUFSW_FIT,
    VUFSWConfig,
    base_controller_name,
    config_from_dict,
    default_config,
    load_configs,
    paper_row,
    preset_yaml,
)
from afsmc_gym.controllers import make_controller
from afsmc_gym.envs.residual import register_residual
from afsmc_gym.paper.fit import GridResult, bound_grid, grid_distance, refine_around
from afsmc_gym.paper.report import paper_distance
from afsmc_gym.robustness import RobustnessConfig
from afsmc_gym.sim import ControllerSpec, evaluate, paper_table
from afsmc_gym.vocabulary import INDICES, JOINTS, canonical_name

ROOT = Path(__file__).resolve().parents[2]


# ---------------------------------------------------------------------- the distance
def _as_grid(table: dict, row: str, scale: np.ndarray) -> dict:
    return {h: {j: {i: table[h][row][j][i] * scale for i in INDICES} for j in JOINTS} for h in ("20", "100")}


def test_distance_is_one_on_the_paper_and_the_mean_log_ratio_elsewhere() -> None:
    paper = paper_table()
    scale = np.array([[1.0, 2.0], [0.5, math.e]])
    d = grid_distance(_as_grid(paper, "VUFSW", scale), "VUFSW")
    np.testing.assert_allclose(d, scale.clip(min=1.0) * (1.0 / scale).clip(min=1.0), rtol=1e-12)
    assert d[0, 0] == 1.0


def test_distance_is_inf_where_a_run_diverged_and_the_report_agrees() -> None:
    paper = paper_table()
    g = _as_grid(paper, "CSW", np.array([[1.0, 1.5]]))
    g["100"]["rod2"]["ISV"] = np.array([[math.nan, 1.0]])
    d = grid_distance(g, "CSW")
    assert math.isinf(d[0, 0]) and math.isfinite(d[0, 1])
    one = {h: {j: {i: float(v[0, 1]) for i, v in per.items()} for j, per in joints.items()} for h, joints in g.items()}
    assert d[0, 1] == pytest.approx(paper_distance(one, "CSW"), rel=1e-12)


def test_distance_without_paper_figures_is_an_error() -> None:
    with pytest.raises(ValueError, match="no row"):
        grid_distance({"2": {j: {i: np.ones(1) for i in INDICES} for j in JOINTS}}, "VUFSW")


def test_best_region_and_refinement_on_a_synthetic_grid() -> None:
    v1, v2 = np.arange(2.0, 7.0), np.arange(2.0, 5.0)
    paper = paper_table()
    bowl = 1.0 + 0.1 * (v1[:, None] - 4.0) ** 2 + 0.01 * (v2[None, :] - 3.0) ** 2
    g = GridResult("VUFSW", "M", v1, v2, _as_grid(paper, "VUFSW", bowl), np.full(bowl.shape, np.nan), "VUFSW")
    assert g.best() == (4.0, 3.0, pytest.approx(1.0))
    reg = g.region(0.05)
    assert reg[2, 1] and reg.sum() == 3  # (4, 2..4): 1.01 <= 1.05; M_1 = 3 or 5 is 1.1
    a1, a2 = refine_around(g, ((1.0, 0.5), (10.0, 1.0)))
    np.testing.assert_array_equal(a1, [3.0, 3.5, 4.0, 4.5, 5.0])
    np.testing.assert_array_equal(a2, [2.0, 3.0, 4.0])  # clipped to the coarse range
    data = json.loads(g.to_json())
    assert data["best"] == {"values": [4.0, 3.0], "distance": pytest.approx(1.0)}


# ---------------------------------------------------------------------- the batched grid = the harness
@pytest.mark.parametrize(
    ("controller", "field", "cells", "overrides"),
    [
        ("VUFSW", "M", [(2.0, 2.0), (20.0, 7.3), (9.0, 3.0)], {}),
        ("FSW", "Ms", [(50.0, 20.0), (5.0, 2.0)], {}),
        ("FSW", "Ms", [(50.0, 20.0)], {"fsw_contracted_input": True}),
    ],
)
def test_every_grid_cell_equals_a_harness_run(controller: str, field: str, cells: list, overrides: dict) -> None:
    """A cell of the batched grid is the single-env run of that controller with that bound (to 1e-9: the batched
    and the single-env paths sum the fuzzy basis in another order)."""
    v1 = sorted({c[0] for c in cells})
    v2 = sorted({c[1] for c in cells})
    g = bound_grid(controller, field, v1, v2, horizons=(1.0, 2.0), overrides=overrides, jobs=1)
    specs = [ControllerSpec(controller, overrides={**overrides, field: c}, label=f"{c[0]}-{c[1]}") for c in cells]
    ev = evaluate(specs, horizons=(1.0, 2.0), record=False, jobs=1, progress=False)
    for c in cells:
        cell = g.cell(*c)
        ref = ev.rollouts[f"{c[0]}-{c[1]}"].indices
        for h in ("1", "2"):
            for j in JOINTS:
                for i in INDICES:
                    assert cell[h][j][i] == pytest.approx(ref[h][j][i], rel=1e-9), (c, h, j, i)


def test_grid_in_two_workers_equals_one_process() -> None:
    a = bound_grid("VUFSW", "M", [2.0, 8.0], [2.0, 5.0], horizons=(0.5,), jobs=1)
    b = bound_grid("VUFSW", "M", [2.0, 8.0], [2.0, 5.0], horizons=(0.5,), jobs=2)
    for j in JOINTS:
        for i in INDICES:
            np.testing.assert_array_equal(a.indices["0.5"][j][i], b.indices["0.5"][j][i])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"values1": [], "values2": [2.0]}, "at least one value"),
        ({"values1": [-1.0], "values2": [2.0]}, ">= 0"),
        ({"values1": [2.0], "values2": [2.0], "jobs": 0}, "jobs"),
        ({"values1": [2.0], "values2": [2.0], "overrides": {"M": (3.0, 3.0)}}, "axis"),
    ],
)
def test_bound_grid_rejects_bad_input(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        bound_grid("VUFSW", "M", horizons=(0.1,), **kwargs)


# ---------------------------------------------------------------------- per-env bounds
@pytest.mark.parametrize(("name", "field"), [("VUFSW", "M"), ("FSW", "Ms"), ("CSW", "Me")])
def test_per_env_bounds_equal_one_controller_per_bound(name: str, field: str) -> None:
    bounds = np.array([[1.0, 0.5], [3.0, 2.0], [0.2, 0.1]]) * (10.0 if field != "Me" else 1.0)
    from afsmc_gym.envs.two_link_tracking_vector import TwoLinkTrackingVectorEnv

    env = TwoLinkTrackingVectorEnv(num_envs=3)
    obs, _ = env.reset(seed=0)
    batch = make_controller(name, num_envs=3)
    batch.set_env_bounds(field, bounds)
    singles = [make_controller(name, num_envs=1, **{field: tuple(b)}) for b in bounds]
    for _ in range(300):
        u = batch.act(obs)
        ref = np.array([c.act(obs[i]) for i, c in enumerate(singles)])
        np.testing.assert_allclose(u, ref, rtol=1e-11, atol=1e-11)
        obs, *_ = env.step(u)


def test_per_env_bounds_at_one_env_and_after_a_reset() -> None:
    c = make_controller("VUFSW", num_envs=1)
    c.set_env_bounds("M", (9.0, 4.0))
    ref = make_controller("VUFSW", num_envs=1, M=(9.0, 4.0))
    env = gym.make("TwoLinkTracking-v0")
    obs, _ = env.reset(seed=0)
    for _ in range(300):
        u = c.act(obs)
        assert np.array_equal(u, ref.act(obs))
        obs, *_ = env.step(u)
    c.reset(num_envs=1)  # back to the config's bound
    published = make_controller("VUFSW", num_envs=1)
    obs, _ = env.reset(seed=0)
    for _ in range(300):
        u = c.act(obs)
        assert np.array_equal(u, published.act(obs))
        obs, *_ = env.step(u)


@pytest.mark.parametrize(
    ("field", "values", "match"),
    [
        ("Ms", (1.0, 1.0), "no per-env bound 'Ms'"),
        ("M", [[1.0, 2.0, 3.0]], "broadcast"),
        ("M", (math.nan, 1.0), "finite"),
        ("M", (-1.0, 1.0), ">= 0"),
    ],
)
def test_set_env_bounds_rejects_bad_input(field: str, values: object, match: str) -> None:
    c = make_controller("VUFSW", num_envs=2)
    with pytest.raises(ValueError, match=match):
        c.set_env_bounds(field, values)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="batch size"):
        make_controller("VUFSW").set_env_bounds("M", (1.0, 1.0))


# ---------------------------------------------------------------------- the preset everywhere
def test_preset_names_and_config() -> None:
    assert POLICY_NAMES == ("CSW", "FSW", "VUFSW", "VUFSW-fit")
    assert canonical_name("vufsw-FIT") == "VUFSW-fit"
    assert base_controller_name("VUFSW-fit") == "VUFSW" and paper_row("VUFSW-fit") == "VUFSW"
    assert paper_row("SAC-s0") == "SAC-s0"
    cfg = default_config("VUFSW-fit")
    assert isinstance(cfg, VUFSWConfig) and cfg.M == (20.0, 7.3)
    assert cfg.replace(M=VUFSWConfig().M) == VUFSWConfig()  # nothing else differs from section 5
    assert default_config("VUFSW").M == (2.0, 2.0)  # the published VUFSW is unchanged
    assert config_from_dict("VUFSW-fit", {"gamma3": 4.0}).M == (20.0, 7.3)


def test_preset_file_equals_the_embedded_preset() -> None:
    path = ROOT / "configs" / "vufsw_fit.yaml"
    assert path.read_text(encoding="utf-8") == preset_yaml("VUFSW-fit")
    assert load_configs(path) == {"VUFSW-fit": VUFSW_FIT.config()}
    assert "afsmc-gym fit" in path.read_text(encoding="utf-8")  # the file says where its values came from
    with pytest.raises(ValueError, match="not a preset"):
        preset_yaml("CSW")


def test_make_controller_and_spec_resolve_the_preset() -> None:
    c = make_controller("VUFSW-fit")
    assert c.config == VUFSW_FIT.config()
    assert make_controller("vufsw-fit", {"gamma3": 2.0}).config.M == (20.0, 7.3)  # type: ignore[attr-defined]
    spec = ControllerSpec("vufsw-fit")
    assert spec.name == "VUFSW-fit" and spec.display == "VUFSW-fit"
    with pytest.raises(ValueError, match="VUFSW-fit"):
        ControllerSpec("VUFSW-fitted")
    with pytest.raises(ValueError, match="VUFSWConfig"):
        make_controller("VUFSW-fit", default_config("CSW"))


def test_evaluate_cli_runs_the_preset_beside_the_paper(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ev"
    argv = ["evaluate", "--policy", "VUFSW-fit", "--horizons", "0.5", "--out", str(out), "--no-discover"]
    assert main([*argv, "--no-figures", "--no-progress"]) == 0
    data = json.loads((out / "results.json").read_text())
    assert list(data["0.5"]) == ["VUFSW-fit"]


def test_robustness_and_residual_env_take_the_preset() -> None:
    from afsmc_gym.robustness import nominal_scenario, run_controllers

    cfg = RobustnessConfig.from_dict({"policies": ["CSW", "vufsw-fit"], "horizon": 0.5})
    assert cfg.policies == ("CSW", "VUFSW-fit")
    assert RobustnessConfig().policies == POLICY_NAMES
    runs = run_controllers(["VUFSW", "VUFSW-fit"], [nominal_scenario()], cfg)
    assert set(runs) == {"VUFSW", "VUFSW-fit"}
    assert runs["VUFSW"].indices["IAE"][0, 0] != runs["VUFSW-fit"].indices["IAE"][0, 0]
    register_residual()
    env = gym.make("TwoLinkTrackingResidual-v0", base_controller="VUFSW-fit", horizon=0.5)
    assert env.unwrapped.base_controller == "VUFSW-fit"
    assert env.unwrapped.controller.config.M == (20.0, 7.3)


# ---------------------------------------------------------------------- regression
def test_vufsw_fit_distance_to_the_paper() -> None:
    """VUFSW-fit (M = (20, 7.3), section 5 otherwise) on the paper's scenario: distance x1.1108 to Tables 2-3 (the
    published VUFSW: x2.92). Ours / paper: 20 s rod1 1.01 / 1.16 / 0.98, rod2 0.98 / 1.20 / 1.00; 100 s rod1
    1.07 / 1.27 / 1.04, rod2 1.09 / 1.42 / 1.10 (IAE / ITAE / ISV). Its indices are regression references of
    tests/sim/test_regression.py (1e-9)."""
    ev = evaluate(["VUFSW-fit"], horizons=(20.0, 100.0), record=False, jobs=1, progress=False)
    assert paper_distance(ev.rollouts["VUFSW-fit"].indices, "VUFSW-fit") == pytest.approx(1.1108, abs=5e-4)


@pytest.mark.slow
def test_fit_command_quick(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fit", "--quick", "--out", str(tmp_path), "--jobs", "1", "--no-progress"]) == 0
    assert "VUFSW-fit: M = (" in capsys.readouterr().out
    for name in (
        "fit.md",
        "figures/fit_vufsw.png",
        "figures/fit_fsw.png",
        "figures/fit_beta.png",
        "fit/vufsw_coarse.json",
        "fit/vufsw_fine.json",
        "fit/fsw_fixed.json",
        "fit/fsw_contracted.json",
    ):
        assert (tmp_path / name).is_file(), name
    coarse = json.loads((tmp_path / "fit" / "vufsw_coarse.json").read_text())
    assert coarse["values1"] == [2.0, 20.0] and len(coarse["distance"]) == 2
    fine = json.loads((tmp_path / "fit" / "vufsw_fine.json").read_text())
    fitted = load_configs(tmp_path / "fit" / "vufsw_fit.yaml")["VUFSW-fit"]
    assert fitted.M == tuple(fine["best"]["values"])  # type: ignore[attr-defined]
