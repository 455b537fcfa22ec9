"""The shared checks of :mod:`afsmc_gym.validation`: numbers (:func:`check_number`), whole numbers of steps
(:func:`whole_steps`, :func:`is_whole_multiple`) and the single envs' actions (:func:`action_pair`). The file and
folder checks are in ``test_bad_input.py``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from afsmc_gym.validation import action_pair, check_number, is_whole_multiple, whole_steps


# ---------------------------------------------------------------------- check_number
@pytest.mark.parametrize(
    ("value", "kwargs", "expected"),
    [
        (1, {}, 1.0),
        (2.5, {}, 2.5),
        (np.float32(0.5), {}, 0.5),
        (np.int64(3), {}, 3.0),
        ("1e-3", {}, 1e-3),  # PyYAML reads 1e-3 as a string
        (0.0, {"nonnegative": True}, 0.0),
        (1e-9, {"positive": True}, 1e-9),
        (math.inf, {"finite": False, "positive": True}, math.inf),
        (3, {"integer": True, "minimum": 2}, 3),
        (np.int32(0), {"integer": True, "minimum": 0}, 0),
        (4.0, {"integer": True, "whole_floats": True}, 4),
    ],
)
def test_check_number_accepts(value: Any, kwargs: dict[str, Any], expected: float) -> None:
    out = check_number(value, "x", **kwargs)
    assert out == expected
    assert type(out) is (int if kwargs.get("integer") else float)


@pytest.mark.parametrize(
    ("value", "kwargs", "exc", "match"),
    [
        # the wrong type: TypeError, or the caller's exception
        ("fast", {}, TypeError, r"^x must be a real number, got 'fast'$"),
        (True, {}, TypeError, r"^x must be a real number, got True$"),
        (None, {}, TypeError, r"^x must be a real number, got None$"),
        ([1, 2], {}, TypeError, r"^x must be a real number, got \[1, 2\]$"),
        ("1.5", {"allow_str": False}, TypeError, r"^x must be a real number, got '1.5'$"),
        ("fast", {"type_error": ValueError}, ValueError, r"^x must be a real number, got 'fast'$"),
        (2.0, {"integer": True}, TypeError, r"^x must be an integer, got 2.0$"),
        (2.5, {"integer": True, "whole_floats": True}, TypeError, r"^x must be an integer, got 2.5$"),
        (np.bool_(True), {"integer": True}, TypeError, r"^x must be an integer, got "),
        # a bad value: ValueError naming the rule it breaks
        (math.nan, {}, ValueError, r"^x must be finite, got nan$"),
        ("inf", {}, ValueError, r"^x must be finite, got 'inf'$"),
        (0.0, {"positive": True}, ValueError, r"^x must be > 0, got 0.0$"),
        (-1.0, {"nonnegative": True}, ValueError, r"^x must be >= 0, got -1.0$"),
        (-math.inf, {"finite": False, "nonnegative": True}, ValueError, r"^x must be >= 0, got -inf$"),
        (1, {"integer": True, "minimum": 2}, ValueError, r"^x must be an integer >= 2, got 1$"),
        (-1, {"integer": True, "positive": True}, ValueError, r"^x must be an integer > 0, got -1$"),
    ],
)
def test_check_number_rejects_naming_value_and_expectation(
    value: Any, kwargs: dict[str, Any], exc: type[Exception], match: str
) -> None:
    with pytest.raises(exc, match=match):
        check_number(value, "x", **kwargs)


def test_check_number_type_errors_are_not_value_errors() -> None:
    """The env's keyword arguments pin TypeError for a wrong type and ValueError for a bad value."""
    with pytest.raises(TypeError) as info:
        check_number("fast", "control_period", positive=True)
    assert not isinstance(info.value, ValueError)
    with pytest.raises(ValueError) as info2:
        check_number(-1.0, "control_period", positive=True)
    assert not isinstance(info2.value, TypeError)


# ---------------------------------------------------------------------- whole_steps
@pytest.mark.parametrize(
    ("duration", "period", "minimum", "expected"),
    [
        (0.02, 1e-3, 1, 20),  # 0.02 / 1e-3 = 20.000000000000004
        (0.02, 0.01, 1, 2),
        (100.0, 1e-3, 1, 100_000),
        (0.3, 0.1, 1, 3),  # 2.9999999999999996
        (0.0, 0.01, 0, 0),  # a zero delay
        (1e-2, 1e-4, 1, 100),
    ],
)
def test_whole_steps_counts(duration: float, period: float, minimum: int, expected: int) -> None:
    k = whole_steps(duration, period, what="horizon", minimum=minimum)
    assert k == expected
    assert type(k) is int
    assert is_whole_multiple(duration, period)


@pytest.mark.parametrize(
    ("duration", "period", "minimum", "match"),
    [
        (
            0.0105,
            1e-3,
            1,
            r"^horizon \(0\.0105 s\) must be a whole number of control periods \(0\.001 s\), at least 1; "
            r"it is 10\.5 of them$",
        ),
        (0.0, 1e-3, 1, r"^horizon \(0\.0 s\) must be a whole number of control periods \(0\.001 s\), at least 1;"),
        (0.0004, 1e-3, 1, r"at least 1; it is 0\.4 of them$"),
        (-0.01, 1e-2, 0, r"at least 0; it is -1 of them$"),
        (0.02 + 1e-10, 1e-3, 1, r"whole number of control periods"),  # 1e-7 steps off: more than 1e-9 * 20
    ],
)
def test_whole_steps_rejects_naming_value_period_and_expectation(
    duration: float, period: float, minimum: int, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        whole_steps(duration, period, what="horizon", minimum=minimum)


def test_whole_steps_names_what_and_unit() -> None:
    match = r"^agent_period \(0\.0105 s\) must be a whole number of plant steps \(0\.001 s\)"
    with pytest.raises(ValueError, match=match):
        whole_steps(0.0105, 1e-3, what="agent_period", unit="plant steps")


def test_whole_tolerance_is_relative_to_the_quotient() -> None:
    """1e-9 of the count (at least 1e-9 of a step): long horizons keep their rounding, a stray step does not pass."""
    assert is_whole_multiple(1e4, 1e-4)  # 1e8 steps; the division's rounding is far above 1e-9 of one step
    assert is_whole_multiple(1e-3 + 1e-13, 1e-3)
    assert not is_whole_multiple(1e-3 + 1e-11, 1e-3)
    assert not is_whole_multiple(1.0 + 1e-3, 1e-3 * 2)


# ---------------------------------------------------------------------- the callers keep their semantics
def test_callers_keep_their_exception_types_and_string_rules() -> None:
    """TypeError for a wrong type in the env and the plant, ValueError everywhere in the YAML configs and the
    leaderboard; numeric strings are numbers in the configs and the env's keywords, not in the dataclasses."""
    from afsmc_gym.config import CSWConfig
    from afsmc_gym.dynamics import PlantParams
    from afsmc_gym.envs.task import TaskSpec
    from afsmc_gym.leaderboard.protocol import Perturbation
    from afsmc_gym.robustness.config import RobustnessConfig

    assert CSWConfig.from_dict({"k0": "2e-3"}).k0 == 2e-3
    assert TaskSpec.build(control_period="1e-3").control_period == 1e-3
    with pytest.raises(TypeError, match=r"PlantParams\.m1 must be a real number, got '1\.5'"):
        PlantParams(m1="1.5")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"Perturbation\.payload must be a real number, got '0\.1'"):
        Perturbation(payload="0.1")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"Perturbation\.link2_scale must be > 0, got 0\.0"):
        Perturbation(link2_scale=0.0)
    with pytest.raises(ValueError, match=r"CSWConfig\.eq_sets must be an integer, got 3\.0"):
        CSWConfig.from_dict({"eq_sets": 3.0})
    with pytest.raises(TypeError, match=r"substeps must be an integer, got 2\.0"):
        TaskSpec.build(substeps=2.0)
    with pytest.raises(ValueError, match=r"seed must be an integer >= 0, got -1"):
        RobustnessConfig.from_dict({"seed": -1, "policies": ["CSW"]})
    assert RobustnessConfig.from_dict({"seed": 3.0, "policies": ["CSW"]}).seed == 3


# ---------------------------------------------------------------------- action_pair
@pytest.mark.parametrize(
    "action",
    [
        np.array([0.25, -3.0]),
        np.array([0.25, -3.0], dtype=np.float32),  # both exact in float32: the same floats
        [0.25, -3],
        (0.25, -3.0),
        np.array([0.25, -3.0], dtype=np.float64).reshape(2, 1)[:, 0],  # a strided view
    ],
)
def test_action_pair_reads_every_form_the_same(action: Any) -> None:
    got = action_pair(action, "2 torques")
    assert got == (0.25, -3.0) and all(type(v) is float for v in got)


def test_action_pair_keeps_float32_values_exactly() -> None:
    a = np.array([0.1, -0.7], dtype=np.float32)
    assert action_pair(a, "x") == (float(a[0]), float(a[1]))


@pytest.mark.parametrize(
    ("action", "error", "match"),
    [
        ([0.5, "x"], TypeError, r"^action must be an array of 2 torques, got \[0.5, 'x'\]$"),
        ({"u": 1}, TypeError, r"got \{'u': 1\}$"),
        (None, ValueError, r"got shape \(\): None$"),  # numpy reads None as a NaN scalar
        (np.zeros(3), ValueError, r"^action must have shape \(2,\), 2 torques; got shape \(3,\)"),
        (np.zeros((1, 2)), ValueError, r"got shape \(1, 2\)"),
        (1.0, ValueError, r"got shape \(\)"),
        (np.array([np.nan, 0.0]), ValueError, r"^action must be finite, 2 torques; got \[nan, 0.0\]$"),
        (np.array([0.0, np.inf], dtype=np.float32), ValueError, r"must be finite.*inf"),
        ([0, -np.inf], ValueError, r"must be finite"),
    ],
)
def test_action_pair_names_a_bad_action(action: Any, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        action_pair(action, "2 torques")
