"""Regression references: the indices of the four controllers on the paper's scenario (20 s and 100 s) and on six
scenarios of the default robustness benchmark, held to 1e-9 relative.

The references (``tests/data/regression_references.json``) come in two sets:

- ``glibc``: recorded at commit 62e06ca, the last whose plant took ``sin q2`` and ``cos q2`` from libm (glibc
  2.36). These are the references the kernels were written against (issue 11).
- ``sincos``: recorded at ddc2983 with the plant's own sine and cosine (:func:`afsmc_gym.dynamics.sincos`,
  fdlibm's algorithm as branch-free arithmetic, which LLVM vectorises over envs; at most 1 ulp from glibc's, 3 % of
  the values 1 ulp off).

- ``reference_sincos``: recorded when the reference ``sin t`` also took its sine from ``dynamics.sincos``
  (:func:`afsmc_gym.signals.sin_cos`, instead of ``np.sin``, which calls glibc and follows its CPU variant:
  ``docs/reproducibility.md``). It moved the paper's scenario by at most 3.7e-11 (CSW, 100 s) and the sensitive
  robustness scenarios by up to 2.8e-9 (FSW, scenario 195).

What holds them:

- the package as it is gives the ``reference_sincos`` set to 1e-9 (the same arithmetic: the same bits);
- the package with libm's sine put back in the plant and in the reference gives the ``glibc`` set to 1e-9
  (measured: the same bits, every value), in a subprocess that compiles the kernels afresh: every law, the plant,
  the index integrals and the robustness runner are what they were, and the sine is the one change between the
  two sets;
- the two sets are apart by no more than ten times what a change of one ulp of the initial angle ``q1(0)`` moves
  the same run (measured live here). That is at most 2e-13 relative at 20 s on the paper's scenario; over 100 s,
  CSW's ``sign(s)`` switching amplifies last bits, and the sine moves it by 2.8e-8 where one ulp of ``q1(0)`` moves
  it by 4e-8 (FSW, VUFSW and VUFSW-fit at most 6e-14). In the robustness scenarios, the sine moves VUFSW-fit on
  scenario 32 (``Ie`` -25 %, peak torque 61 N m, chattering) by 9e-4 where one ulp of ``q1(0)`` moves it by 1e-3.
  So a 1e-9 reference across the two sines is not a property of the laws on those runs: any last-bit change of
  any input, libm's included, moves them by as much.

Distance to the paper (Table 2, ours / paper, 20 s):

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

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from afsmc_gym.sim import evaluate, paper_table
from afsmc_gym.vocabulary import INDICES, JOINTS

RTOL = 1e-9
#: How far apart the two sines' references may be, in units of a one-ulp change of ``q1(0)`` (see the docstring).
ULP_FACTOR = 10.0
#: Below this relative distance two runs count as equal whatever the one-ulp change gives (float noise).
FLOOR = 1e-12

DATA = Path(__file__).resolve().parents[1] / "data" / "regression_references.json"
REFERENCES: dict[str, Any] = json.loads(DATA.read_text())
POLICIES = ("CSW", "FSW", "VUFSW", "VUFSW-fit")
HORIZONS = ("20", "100")
SCENARIO_IDS: list[int] = REFERENCES["robustness"]["scenario_ids"]

Nested = dict[str, Any]


def paper_indices(initial_state: tuple[float, ...] | None = None) -> Nested:
    """``{horizon: {policy: {joint: {index: value}}}}`` of the four controllers on the paper's scenario."""
    env_kwargs = None if initial_state is None else {"initial_state": list(initial_state)}
    ev = evaluate(list(POLICIES), horizons=(20.0, 100.0), record=False, jobs=1, env_kwargs=env_kwargs)
    return ev.table.to_dict()  # type: ignore[no-any-return]


def robustness_indices(shift_q1: bool = False) -> Nested:
    """``{policy: {scenario id: {index: [rod1, rod2]}}}`` on :data:`SCENARIO_IDS` of the default robustness config,
    as ``runs.csv`` has them (``None``: diverged); ``shift_q1`` moves every start's ``q1(0)`` up by one ulp."""
    from afsmc_gym.robustness import RobustnessConfig, generate_scenarios, run_controllers

    config = RobustnessConfig.from_dict({})
    scenarios = [s for s in generate_scenarios(config) if s.id in SCENARIO_IDS]
    if shift_q1:
        scenarios = [
            dataclasses.replace(
                s, initial_state=(float(np.nextafter(s.initial_state[0], np.inf)), *s.initial_state[1:])
            )
            for s in scenarios
        ]
    runs = run_controllers(list(POLICIES), scenarios, config)
    out: Nested = {}
    for name, r in runs.items():
        out[name] = {
            str(int(sid)): {i: [None if np.isnan(v) else float(v) for v in r.indices[i][k]] for i in INDICES}
            for k, sid in enumerate(r.scenario_ids)
        }
    return out


def _values(tree: Any) -> np.ndarray:
    """The leaves of a nested dict/list, in key order, ``None`` as NaN."""
    if isinstance(tree, dict):
        return np.concatenate([_values(tree[k]) for k in sorted(tree)]) if tree else np.empty(0)
    if isinstance(tree, list):
        return np.concatenate([_values(v) for v in tree])
    return np.array([np.nan if tree is None else float(tree)])


def relative_distance(a: Any, b: Any) -> float:
    """Max relative distance of two trees of the same shape; NaNs must sit at the same places (same divergences)."""
    x, y = _values(a), _values(b)
    if x.shape != y.shape:
        raise ValueError(f"trees of different sizes: {x.shape} and {y.shape}")
    nan = np.isnan(x)
    if not np.array_equal(nan, np.isnan(y)):
        return float("inf")
    if nan.all():
        return 0.0
    return float(np.max(np.abs(x[~nan] - y[~nan]) / np.abs(y[~nan])))


@pytest.fixture(scope="module")
def paper() -> Nested:
    return paper_indices()


@pytest.fixture(scope="module")
def robustness() -> Nested:
    return robustness_indices()


@pytest.mark.parametrize("horizon", HORIZONS)
@pytest.mark.parametrize("policy", POLICIES)
def test_paper_scenario_references(paper: Nested, policy: str, horizon: str) -> None:
    ref = REFERENCES["paper"]["reference_sincos"][horizon][policy]
    for joint in JOINTS:
        for index in INDICES:
            got = paper[horizon][policy][joint][index]
            assert got == pytest.approx(ref[joint][index], rel=RTOL), (joint, index)


@pytest.mark.parametrize("policy", POLICIES)
def test_robustness_references(robustness: Nested, policy: str) -> None:
    ref = REFERENCES["robustness"]["reference_sincos"][policy]
    assert sorted(robustness[policy]) == sorted(ref)
    for sid in ref:
        assert relative_distance(robustness[policy][sid], ref[sid]) <= RTOL, (policy, sid)


#: Run by the subprocess of the libm test: the package with libm's sine in the plant, then both index sets.
LIBM_SINE = """
import json, math, sys
from numba.extending import register_jitable
import afsmc_gym.dynamics as dynamics

@register_jitable(inline="always", error_model="numpy")
def libm_sincos(x):
    return math.sin(x), math.cos(x)

dynamics.sincos = libm_sincos  # before any kernel compiles: the plant inlines dynamics' global
import numpy as np
import afsmc_gym.signals as signals
signals.sin_cos = lambda a: (np.sin(a), np.cos(a))  # the reference's sine from libm too, as when recorded
sys.path.insert(0, sys.argv[1])
from test_regression import paper_indices, robustness_indices

json.dump({"paper": paper_indices(), "robustness": robustness_indices()}, sys.stdout)
"""


def test_with_libm_sine_the_kernels_give_the_glibc_references(tmp_path: Path) -> None:
    """The kernels compiled with libm's ``sin``/``cos`` in the plant give the references recorded before the plant
    had its own sine (to 1e-9; measured: bit for bit). A fresh ``NUMBA_CACHE_DIR`` keeps the package's compiled
    kernels out of it."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    proc = subprocess.run(
        [sys.executable, "-c", LIBM_SINE, str(Path(__file__).resolve().parent)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout)
    for horizon in HORIZONS:
        for policy in POLICIES:
            ref = REFERENCES["paper"]["glibc"][horizon][policy]
            assert relative_distance(got["paper"][horizon][policy], ref) <= RTOL, (horizon, policy)
    for policy in POLICIES:
        for sid, ref in REFERENCES["robustness"]["glibc"][policy].items():
            assert relative_distance(got["robustness"][policy][sid], ref) <= RTOL, (policy, sid)


def test_the_two_sines_are_apart_by_what_one_ulp_of_the_start_moves(paper: Nested, robustness: Nested) -> None:
    """Each reference's move from libm's sine to the plant's is at most ``ULP_FACTOR`` times the move that one ulp
    of ``q1(0)`` makes in the same run (above the ``FLOOR`` of float noise); and the runs that move by more than
    1e-9 are the ill-conditioned ones the docstring names, no other."""
    x0 = (float(np.nextafter(1.0, 2.0)), 0.0, 1.0, 0.0)  # the paper's start, q1(0) one ulp up
    shifted_paper = paper_indices(x0)
    shifted_robustness = robustness_indices(shift_q1=True)
    sensitive = set()
    for horizon in HORIZONS:
        for policy in POLICIES:
            sine = relative_distance(REFERENCES["paper"]["glibc"][horizon][policy], paper[horizon][policy])
            ulp = relative_distance(shifted_paper[horizon][policy], paper[horizon][policy])
            assert sine <= ULP_FACTOR * max(ulp, FLOOR), (horizon, policy, sine, ulp)
            if sine > RTOL:
                sensitive.add((policy, f"paper {horizon} s"))
    for policy in POLICIES:
        for sid in REFERENCES["robustness"]["glibc"][policy]:
            here = robustness[policy][sid]
            sine = relative_distance(REFERENCES["robustness"]["glibc"][policy][sid], here)
            ulp = relative_distance(shifted_robustness[policy][sid], here)
            assert sine <= ULP_FACTOR * max(ulp, FLOOR), (policy, sid, sine, ulp)
            if sine > RTOL:
                sensitive.add((policy, f"scenario {sid}"))
    assert sensitive == {
        ("CSW", "paper 100 s"),
        ("CSW", "scenario 62"),
        ("FSW", "scenario 195"),
        ("VUFSW-fit", "scenario 32"),
    }


def test_distance_to_the_paper_is_as_documented(paper: Nested) -> None:
    """The ratios ours / paper quoted in the module docstring (to 2 decimals)."""
    table = paper_table()["20"]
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
            got = paper["20"][policy][joint][index] / table[policy][joint][index]
            assert got == pytest.approx(ratio, abs=0.006), (policy, joint, index)
