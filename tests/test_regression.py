"""Regression test: the indices of the three controllers on the paper's scenario, first 20 s (Table 2).

Reference values are what this implementation produced (1 ms control period, RK4 at 1 ms, the paper's
parameters of section 5 and the default readings of DESIGN.md), recorded on 2026-12-13. They are NOT the paper's
figures: the paper's Table 2 is given beside them, with the distance, so that a change that moves an index is
seen, and so that one that moves us towards (or away from) the paper is visible in review.

Tolerance: relative 1e-6. The run is deterministic (same machine: bit-identical), but a sliding-mode loop with a
``sign(s)`` switching term can amplify last-bit differences of libm or of numpy's summation order across
platforms; those stay far below 1e-6, while any change of a law, a parameter, the integration or the index
integration moves these figures by 1e-4 or more.

Distance to the paper (Table 2, ours / paper):

======= ====== ======================== ========================
policy  joint  IAE / ITAE / ISV         comment
======= ====== ======================== ========================
CSW     rod1   1.04 / 0.91 / 1.00       close
CSW     rod2   0.85 / 1.18 / 1.03       close
FSW     rod1   1.20 / 1.26 / 0.84       errors 20-26 % larger
FSW     rod2   1.29 / 1.41 / 0.80       errors 29-41 % larger
VUFSW   rod1   2.80 / 7.40 / 0.64       errors 3-7x the paper's
VUFSW   rod2   2.61 / 6.11 / 0.63       errors 3-6x the paper's
======= ====== ======================== ========================
"""

from __future__ import annotations

import pytest

from afsmc_gym.evaluation import JOINTS, evaluate, paper_table

RTOL = 1e-6

#: Our indices over the first 20 s (see the module docstring).
REFERENCE_20S: dict[str, dict[str, dict[str, float]]] = {
    "CSW": {
        "rod1": {"IAE": 0.885058786164295, "ITAE": 1.4393875585741511, "ISV": 3399.8063172765187},
        "rod2": {"IAE": 0.35629452339473827, "ITAE": 0.3899038727537034, "ISV": 724.3376048944859},
    },
    "FSW": {  # re-recorded when a projected Euler step stopped growing a norm on its bound (moved <= 1.1e-6)
        "rod1": {"IAE": 2.8704857093552687, "ITAE": 16.24005168630311, "ISV": 1613.1152893232218},
        "rod2": {"IAE": 1.488316988697498, "ITAE": 7.581489963979362, "ISV": 203.89116123941326},
    },
    "VUFSW": {
        "rod1": {"IAE": 1.0971775598044182, "ITAE": 2.8604955118077005, "ISV": 1909.023457419733},
        "rod2": {"IAE": 0.7444207854127826, "ITAE": 1.9431589670176797, "ISV": 277.24028260769944},
    },
}


@pytest.fixture(scope="module")
def table_20s() -> dict[str, dict[str, dict[str, float]]]:
    ev = evaluate(["CSW", "FSW", "VUFSW"], horizons=(20.0,), record=False, jobs=2)
    return ev.table.to_dict()["20"]


@pytest.mark.parametrize("joint", JOINTS)
@pytest.mark.parametrize("index", ["IAE", "ITAE", "ISV"])
@pytest.mark.parametrize("policy", ["CSW", "FSW", "VUFSW"])
def test_indices_at_20s(table_20s: dict[str, dict[str, dict[str, float]]], policy: str, joint: str, index: str) -> None:
    got = table_20s[policy][joint][index]
    assert got == pytest.approx(REFERENCE_20S[policy][joint][index], rel=RTOL)


def test_distance_to_the_paper_is_as_documented(table_20s: dict[str, dict[str, dict[str, float]]]) -> None:
    """The ratios ours / paper quoted in the module docstring (to 2 decimals)."""
    paper = paper_table()["20"]
    documented = {
        ("CSW", "rod1"): (1.04, 0.91, 1.00),
        ("CSW", "rod2"): (0.85, 1.18, 1.03),
        ("FSW", "rod1"): (1.20, 1.26, 0.84),
        ("FSW", "rod2"): (1.29, 1.41, 0.80),
        ("VUFSW", "rod1"): (2.80, 7.40, 0.64),
        ("VUFSW", "rod2"): (2.61, 6.11, 0.63),
    }
    for (policy, joint), ratios in documented.items():
        for index, ratio in zip(("IAE", "ITAE", "ISV"), ratios, strict=True):
            got = table_20s[policy][joint][index] / paper[policy][joint][index]
            assert got == pytest.approx(ratio, abs=0.006), (policy, joint, index)
