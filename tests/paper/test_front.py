"""The front's dominance on a synthetic set, and the clairvoyant bound: a short-horizon solve converges, is
reproduced by the env, respects its budgets, and no controller's closed-loop result lies below it at its energy."""

from __future__ import annotations

import json

import numpy as np
import pytest

from afsmc_gym.paper.bound import BoundTable, HeldTorque, PointFloor
from afsmc_gym.paper.pareto import dominated, dominates, dominators, non_dominated

# ---------------------------------------------------------------------- dominance (pure, no solver)

#: (IAE, ISV) points: 0, 1, 3 trade against each other; 2 is beaten by 1 in both; 4 equals 1 (duplicates do not
#: dominate each other); 5 is beaten by 0 in ISV and equal in IAE.
SYNTHETIC = np.array(
    [
        [0.5, 1000.0],
        [0.3, 2000.0],
        [0.4, 2500.0],
        [0.1, 8000.0],
        [0.3, 2000.0],
        [0.5, 1200.0],
    ]
)


def test_dominance_on_a_synthetic_set() -> None:
    assert non_dominated(SYNTHETIC) == [0, 1, 3, 4]
    np.testing.assert_array_equal(dominated(SYNTHETIC), [False, False, True, False, False, True])
    assert dominators(SYNTHETIC) == [[], [], [1, 4], [], [], [0]]


def test_dominates_needs_one_strict_improvement() -> None:
    assert dominates([0.3, 2000.0], [0.4, 2500.0])
    assert dominates([0.5, 1000.0], [0.5, 1200.0])
    assert not dominates([0.3, 2000.0], [0.3, 2000.0])
    assert not dominates([0.1, 8000.0], [0.5, 1000.0])


def test_dominance_in_four_indices() -> None:
    # (IAE1, IAE2, ISV1, ISV2): the second is better on joint 1 and worse on joint 2, so neither dominates
    pts = [[0.4, 0.3, 2900.0, 440.0], [0.3, 0.4, 2900.0, 440.0], [0.4, 0.3, 3000.0, 440.0]]
    assert non_dominated(pts) == [0, 1]


@pytest.mark.parametrize("bad", [[1.0, 2.0], [[np.nan, 1.0]], np.zeros((2, 2, 2))])
def test_dominance_rejects_bad_points(bad: object) -> None:
    with pytest.raises(ValueError, match="points must"):
        dominated(bad)  # type: ignore[arg-type]


# ---------------------------------------------------------------------- the bound table's interpolation
def _solution(
    isv: tuple[float, float],
    iae: tuple[float, float],
    converged: bool = True,
    weights: tuple[float, float] = (1.0, 1.0),
    budgets: tuple[float, float] | None = None,
) -> dict:
    env = {j: {"IAE": iae[c], "ITAE": 0.0, "ISV": isv[c]} for c, j in enumerate(("rod1", "rod2"))}
    return {
        "converged": converged,
        "env": env,
        "status": "Solve_Succeeded" if converged else "Infeasible",
        "weights": list(weights),
        "budgets": list(budgets or isv),
    }


def test_bound_table_nodes_take_the_least_solution_within_budgets() -> None:
    alone1 = (1.0, 1e-3)
    table = BoundTable(
        horizon=20.0,
        index="IAE",
        budgets1=[1000.0, 4000.0],
        budgets2=[100.0, 400.0],
        solutions=[
            _solution((1000.0, 100.0), (0.8, 0.4), weights=alone1),
            _solution((4000.0, 100.0), (0.2, 0.5), weights=alone1),
            _solution((990.0, 390.0), (0.7, 0.1), weights=alone1, budgets=(1000.0, 400.0)),
            _solution((3900.0, 400.0), (0.01, 0.01), converged=False),  # not converged: never used
            _solution((1000.0, 100.0), (0.05, 0.45), weights=(1e-3, 1.0)),  # joint 2 alone: not for joint 1
            # beaten on both joints by the joint-2 solution of the same budgets: a poor local optimum
            _solution((1000.0, 100.0), (0.06, 0.5), weights=alone1),
        ],
    )
    rod1 = table.node_values("rod1")
    np.testing.assert_array_equal(rod1, [[0.8, 0.7], [0.2, 0.2]])
    np.testing.assert_allclose(table.node_values("sum"), [[0.5, 0.5], [0.5, 0.5]], rtol=1e-15)
    np.testing.assert_array_equal(table.node_values("rod2"), [[0.45, 0.45], [0.45, 0.45]])
    # the beaten solution (0.06, 0.5) would be the least rod2 at no node anyway; drop the only rod2 solution:
    only1 = BoundTable(20.0, "IAE", [1000.0, 4000.0], [100.0, 400.0], table.solutions[:3])
    assert np.all(np.isnan(only1.node_values("rod2")))  # every solution weights joint 1 alone
    assert only1.least("rod2", 1000.0, 100.0) is None
    # at a node the interpolation is the node's value; half-way (in log) between two nodes, their geometric mean
    assert table.least("rod1", 1000.0, 100.0) == pytest.approx(0.8, rel=1e-12)
    assert table.least("rod1", 2000.0, 100.0) == pytest.approx(np.sqrt(0.8 * 0.2), rel=1e-12)
    # outside the grid no extrapolation: the least solution within the budgets (rod1 0.2 at (4000, 100))
    assert table.least("rod1", 5000.0, 100.0) == pytest.approx(0.2, rel=1e-15)
    assert table.least("rod1", 900.0, 100.0) is None  # nothing within, outside the grid
    # never above a solution within the budgets: a solution at (1500, 100) with rod1 0.1 becomes the node value
    # at (4000, 100); below 1500 the interpolation holds, from 1500 on the solution itself undercuts it
    low = BoundTable(
        20.0,
        "IAE",
        table.budgets1,
        table.budgets2,
        [*table.solutions[:3], _solution((1500.0, 100.0), (0.1, 0.5), weights=alone1)],
    )
    assert low.least("rod1", 1400.0, 100.0) == pytest.approx(
        0.8 ** (1 - np.log(1.4) / np.log(4)) * 0.1 ** (np.log(1.4) / np.log(4)), rel=1e-12
    )
    assert low.least("rod1", 1500.0, 100.0) == pytest.approx(0.1, rel=1e-15)
    with pytest.raises(ValueError, match="what must be"):
        table.node_values("rod3")


def test_held_torque_holds_each_torque_for_its_period() -> None:
    u = np.array([[1.0, -1.0], [2.0, -2.0]])
    pol = HeldTorque(u, hold=3)
    got = [pol.predict(None, episode_start=np.array([k == 0]))[0][0] for k in range(8)]
    assert got == [1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0, 2.0]  # then the last one, held
    with pytest.raises(ValueError, match="shape"):
        HeldTorque(np.zeros(3), hold=1)


# ---------------------------------------------------------------------- the bound, solved (CasADi)
HORIZON = 2.0
#: The receding horizon's energy prices in its test (IAE per N^2 m^2 s): over 2 s their runs spend (132, 41),
#: (506, 89) and (1067, 303); every controller here but FSW spends more than one of them on both joints.
RH_PRICES = [(1e-3, 1e-3), (1e-4, 1e-3), (1e-4, 1e-4)]


@pytest.fixture(scope="module")
def controllers_2s() -> dict[str, dict]:
    """The paper's controllers (and the references that exist) over 2 s: their indices per joint."""
    from afsmc_gym.sim import evaluate

    names = ["CSW", "FSW", "VUFSW", "VUFSW-fit"]
    try:
        from afsmc_gym.controllers import make_controller

        for ref in ("PD", "CTC"):
            make_controller(ref)
            names.append(ref)
    except (ValueError, ImportError):
        pass
    ev = evaluate(names, horizons=(HORIZON,), record=False)
    return ev.table.to_dict()["2"]


@pytest.fixture(scope="module")
def problem():  # type: ignore[no-untyped-def]
    pytest.importorskip("casadi", reason="the clairvoyant bound needs the extra [mpc] (casadi)")
    from afsmc_gym.paper.bound import BoundProblem

    return BoundProblem(HORIZON, "IAE")


@pytest.fixture(scope="module")
def problem_itae():  # type: ignore[no-untyped-def]
    pytest.importorskip("casadi", reason="the clairvoyant bound needs the extra [mpc] (casadi)")
    from afsmc_gym.paper.bound import BoundProblem

    return BoundProblem(HORIZON, "ITAE")


def test_short_bound_converges_and_the_env_reproduces_it(problem) -> None:  # type: ignore[no-untyped-def]
    sol = problem.solve((2000.0, 300.0), (1.0, 1.0))
    assert sol.status == "Solve_Succeeded", sol.status
    assert sol.converged and sol.within_budgets()
    # the NLP's plant is the env's RK4 and the error is sampled every 10 ms in the NLP, at 1 ms on the env: the
    # two IAE agree to 1e-3 rad s (measured: 1e-5) and the ISV of the held torque is the same sum (1e-9 relative)
    for j in ("rod1", "rod2"):
        assert sol.env[j]["IAE"] == pytest.approx(sol.predicted[j]["IAE"], abs=1e-3)
        assert sol.env[j]["ISV"] == pytest.approx(sol.predicted[j]["ISV"], rel=1e-9)
    # the budget binds on at least one joint (a bound with slack energy would not be the least IAE)
    assert max(sol.env[j]["ISV"] / b for j, b in zip(("rod1", "rod2"), sol.budgets, strict=True)) > 0.999
    json.dumps(sol.to_dict())  # strict JSON


def test_no_controller_lies_below_the_bound_at_its_energy(problem, controllers_2s) -> None:  # type: ignore[no-untyped-def]
    for name, ind in controllers_2s.items():
        budgets = (ind["rod1"]["ISV"], ind["rod2"]["ISV"])
        total = ind["rod1"]["IAE"] + ind["rod2"]["IAE"]
        sol = problem.solve(budgets, (1.0, 1.0))
        assert sol.converged, (name, sol.status)
        assert sol.within_budgets(), name
        bound = sol.env["rod1"]["IAE"] + sol.env["rod2"]["IAE"]
        assert bound < total, (name, bound, total)
        if name not in ("VUFSW-fit", "CTC"):
            continue
        # joint by joint (the other joint's IAE weighted 1e-3), for the two that track best
        for c, j in enumerate(("rod1", "rod2")):
            w = (1.0, 1e-3) if c == 0 else (1e-3, 1.0)
            sj = problem.solve(budgets, w, warm=sol)
            assert sj.converged, (name, j, sj.status)
            assert sj.env[j]["IAE"] < ind[j]["IAE"], (name, j, sj.env[j]["IAE"], ind[j]["IAE"])


def test_itae_objective_is_the_time_weighted_trapezoid(problem, problem_itae) -> None:  # type: ignore[no-untyped-def]
    sol = problem_itae.solve((2000.0, 300.0), (1.0, 1.0))
    assert sol.status == "Solve_Succeeded", sol.status
    assert sol.index == "ITAE" and sol.within_budgets()
    for j in ("rod1", "rod2"):
        # the NLP samples |e| every 10 ms, the env every 1 ms: they agree to 1e-4 (measured 2e-5 on this problem)
        assert sol.env[j]["ITAE"] == pytest.approx(sol.predicted[j]["ITAE"], abs=1e-4)
    other = problem.solve((2000.0, 300.0), (1.0, 1.0))

    def total(s: object, i: str) -> float:
        return s.env["rod1"][i] + s.env["rod2"][i]  # type: ignore[attr-defined]

    # the ITAE optimum has the lower ITAE sum, the IAE optimum of the same budgets the lower IAE sum
    assert total(sol, "ITAE") < total(other, "ITAE")
    assert total(sol, "IAE") > total(other, "IAE")


def test_no_controller_lies_below_the_itae_bound_at_its_energy(problem_itae, controllers_2s) -> None:  # type: ignore[no-untyped-def]
    for name, ind in controllers_2s.items():
        budgets = (ind["rod1"]["ISV"], ind["rod2"]["ISV"])
        sol = problem_itae.solve(budgets, (1.0, 1.0))
        assert sol.converged, (name, sol.status)
        assert sol.within_budgets(), name
        bound = sol.env["rod1"]["ITAE"] + sol.env["rod2"]["ITAE"]
        assert bound < ind["rod1"]["ITAE"] + ind["rod2"]["ITAE"], (name, bound, ind)


def test_bad_budgets_raise(problem) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="budgets"):
        problem.solve((2000.0,), (1.0, 1.0))
    with pytest.raises(ValueError, match=r"budgets\[1\]"):
        problem.solve((2000.0, -1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match="weights must not both be 0"):
        problem.solve((2000.0, 300.0), (0.0, 0.0))


def test_point_floor_is_the_least_point_within_the_energy() -> None:
    floor = PointFloor.from_receding(
        {
            "solutions": [
                {"weights": [1.0, 1.0], "env": {"100": _solution((1000.0, 200.0), (0.5, 0.2))["env"]}},
                {"weights": [1.0, 1.0], "env": {"100": _solution((3000.0, 300.0), (0.3, 0.1))["env"]}},
                {"weights": [1.0, 1.0], "env": {"20": _solution((900.0, 100.0), (0.01, 0.01))["env"]}},  # not 100
            ]
        },
        "100",
    )
    assert len(floor.solutions) == 2
    assert floor.least("sum", 1000.0, 200.0) == pytest.approx(0.7, rel=1e-15)
    assert floor.least("sum", 2999.0, 1e6) == pytest.approx(0.7, rel=1e-15)  # the second is over its ISV_1
    assert floor.least("rod1", 5000.0, 400.0) == pytest.approx(0.3, rel=1e-15)
    assert floor.least("sum", 999.0, 1e6) is None  # no point within: no floor, no ratio
    with pytest.raises(ValueError, match="what must be"):
        floor.least("rod3", 1.0, 1.0)


def test_receding_horizon_plays_on_the_env_and_no_controller_lies_below_it(controllers_2s) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("casadi", reason="the clairvoyant receding horizon needs the extra [mpc] (casadi)")
    from afsmc_gym.paper.bound import RecedingHorizon

    rh = RecedingHorizon(HORIZON, window=1.0, apply=0.5)
    runs = [rh.run(rho, (1.0, 1.0)) for rho in RH_PRICES]
    for sol in runs:
        assert sol.converged, sol.status_counts()
        assert len(sol.statuses) == 4  # 2 s in steps of 0.5 s
        assert np.all(np.abs(sol.u) <= 100.0)
        (env,) = sol.env.values()
        # the replay of the torques played scores exactly what the env reported while the receding horizon played
        for j in ("rod1", "rod2"):
            for i in ("IAE", "ITAE", "ISV"):
                assert env[j][i] == sol.played[j][i], (j, i)
    # the floor as the front reads it: the least IAE of the runs within a controller's ISV on both joints
    floor = PointFloor.from_receding({"solutions": [r.to_dict() for r in runs]}, "2")
    compared = 0
    for name, ind in controllers_2s.items():
        least = floor.least("sum", ind["rod1"]["ISV"], ind["rod2"]["ISV"])
        if least is not None:
            compared += 1
            assert ind["rod1"]["IAE"] + ind["rod2"]["IAE"] > least, (name, least, ind)
    assert compared >= 4, compared  # measured: CSW, VUFSW, VUFSW-fit, PD, CTC (FSW spends less than every run)
    with pytest.raises(ValueError, match="apply"):
        RecedingHorizon(HORIZON, window=0.5, apply=1.0)
    with pytest.raises(ValueError, match="prices"):
        rh.run((1e-3,), (1.0, 1.0))


# ---------------------------------------------------------------------- the front's analysis on synthetic points
def test_front_analysis_dominance_and_distance_to_the_bound() -> None:
    from afsmc_gym.paper.front import FrontPoint, analyse, best_at

    def pt(name: str, kind: str, iae: tuple[float, float], isv: tuple[float, float]) -> FrontPoint:
        p = FrontPoint(name, name, kind)
        p.indices = {"20": {j: {"IAE": iae[c], "ITAE": 0.0, "ISV": isv[c]} for c, j in enumerate(("rod1", "rod2"))}}
        return p

    table = BoundTable(
        horizon=20.0,
        index="IAE",
        budgets1=[1000.0, 4000.0],
        budgets2=[100.0, 400.0],
        solutions=[
            _solution((1000.0, 100.0), (0.2, 0.3), weights=(1.0, 1e-3)),
            _solution((1000.0, 100.0), (0.3, 0.1), weights=(1e-3, 1.0)),
            _solution((1000.0, 100.0), (0.22, 0.12)),
            _solution((4000.0, 400.0), (0.05, 0.2), weights=(1.0, 1e-3)),
            _solution((4000.0, 400.0), (0.2, 0.02), weights=(1e-3, 1.0)),
            _solution((4000.0, 400.0), (0.06, 0.03)),
        ],
    )
    points = [
        pt("A", "controller", (0.4, 0.2), (1000.0, 100.0)),
        pt("B", "controller", (0.5, 0.3), (1000.0, 100.0)),  # dominated by A
        pt("C", "agent", (0.1, 0.1), (4000.0, 400.0)),
        pt("O", "oracle", (0.01, 0.01), (1000.0, 100.0)),  # not an entry: never dominates, never ranked
        pt("X", "agent", (0.3, 0.3), (9000.0, 100.0)),  # outside the bound's grid: the solutions within it
        pt("Y", "agent", (0.5, 0.6), (900.0, 100.0)),  # outside, and no solution within it
    ]
    rows = {r["name"]: r for r in analyse(points, {("20", "IAE"): table})["20"]}
    assert [rows[n]["dominated"] for n in "ABCXY"] == [False, True, False, False, False]
    assert rows["O"]["dominated"] is None
    assert rows["A"]["ratio_to_bound"]["rod1"] == pytest.approx(0.4 / 0.2, rel=1e-12)
    assert rows["A"]["ratio_to_bound"]["rod2"] == pytest.approx(0.2 / 0.1, rel=1e-12)
    assert rows["A"]["ratio_to_bound"]["sum"] == pytest.approx(0.6 / 0.34, rel=1e-12)
    assert rows["C"]["ratio_to_bound"]["rod2"] == pytest.approx(0.1 / 0.02, rel=1e-12)
    assert rows["X"]["ratio_to_bound"]["sum"] == pytest.approx(0.6 / 0.34, rel=1e-12)
    assert rows["Y"]["ratio_to_bound"]["sum"] is None
    assert best_at(list(rows.values()), (1000.0, 100.0))["name"] == "A"  # the oracle is left out
    with pytest.raises(ValueError, match="no point within"):
        best_at(list(rows.values()), (10.0, 10.0))


def test_the_package_imports_without_casadi_and_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    from afsmc_gym.paper import bound

    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi now raises ImportError
    import afsmc_gym.paper.front  # noqa: F401  (no casadi at import time)

    with pytest.raises(ImportError, match=r"afsmc-gym\[mpc\]"):
        bound.require_casadi()
    with pytest.raises(ImportError, match=r"\[mpc\]"):
        bound.BoundProblem(2.0)


def test_no_committed_point_lies_below_the_committed_floor() -> None:
    """The committed front (docs/front/front.json's points) against the committed bound (docs/front/bound.json):
    every fair point's IAE (per joint and summed) at 20 s and 100 s, and its ITAE at 20 s, is at or above the
    floor at its energy wherever the floor has a value, and the 20 s and 100 s floors have a value for most
    points (the comparison is not empty)."""
    from pathlib import Path

    from afsmc_gym.paper.bound import load_bound
    from afsmc_gym.paper.front import _load_points, analyse

    docs = Path(__file__).resolve().parents[2] / "docs" / "front"
    analysis = analyse(_load_points(docs / "front.json"), load_bound(docs / "bound.json"))
    for h, keys in (("20", ("ratio_to_bound", "ratio_to_bound_ITAE")), ("100", ("ratio_to_bound",))):
        rows = [r for r in analysis[h] if r["kind"] != "oracle"]
        placed = [r for r in rows if r["ratio_to_bound"]["sum"] is not None]
        assert len(placed) >= len(rows) // 2, (h, len(placed), len(rows))
        for r in rows:
            for key in keys:
                for what, v in r[key].items():
                    assert v is None or v >= 1.0, (h, key, r["name"], what, v)
