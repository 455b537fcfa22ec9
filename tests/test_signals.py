"""Reference and disturbance signals, and their sampling on the plant grid."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from afsmc_gym.envs.tables import SignalTable, disturbance_stages
from afsmc_gym.signals import (
    CallableSignal,
    Sinusoid,
    SquareWave,
    Step,
    Zero,
    paper_disturbance,
    reference_from_config,
    signal_from_config,
)


@pytest.mark.parametrize("h", [1e-3, 1e-4, 5e-4])
def test_square_wave_sign_on_both_sides_of_every_edge_up_to_100s(h: float) -> None:
    """MATLAB's square(2 pi t): +1 on [k, k + 1/2), -1 on [k + 1/2, k + 1); sampled per plant step."""
    n = round(100.0 / h)
    d0, dm, d1 = disturbance_stages(paper_disturbance(), np.arange(n, dtype=np.int64), h)
    assert np.array_equal(d0, dm) and np.array_equal(d1, dm)  # held over the step
    half = round(0.5 / h)
    k = np.arange(n)
    expected = np.where((k // half) % 2 == 0, 1.0, -1.0)  # exact integer arithmetic on the step index
    assert np.array_equal(dm[:, 0], expected)
    assert np.array_equal(dm[:, 1], expected)
    # Both sides of every edge (the step just before and just after t = m/2).
    edges = np.arange(1, 200) * half
    assert np.all(dm[edges - 1, 0] == -dm[edges, 0])
    assert not np.any(dm == 0.0)


def test_square_wave_table_matches_stages() -> None:
    table = SignalTable(Sinusoid(), paper_disturbance(), 1e-3, block=1000)
    for k in (0, 499, 500, 999, 1000, 1500, 99_999):
        d = table.disturbance_at(k)
        expected = 1.0 if (k // 500) % 2 == 0 else -1.0
        assert d == ((expected, expected),) * 3
    ref, dist = table.gather(np.array([0, 1500, 99_999]))
    assert_allclose(ref[0], np.sin(np.array([0, 1500, 99_999]) * 1e-3))
    assert ref.shape == (6, 3) and dist.shape == (6, 3)


def test_sinusoid_derivatives() -> None:
    s = Sinusoid(amplitude=[1.0, 2.0], frequency=[1.0, 3.0], phase=0.2, offset=[0.0, 0.5])
    t = np.linspace(0, 5, 11)
    y, dy, ddy = s.evaluate(t)
    assert y.shape == (11, 2)
    eps = 1e-6
    y_p, _, _ = s.evaluate(t + eps)
    y_m, _, _ = s.evaluate(t - eps)
    assert_allclose(dy, (y_p - y_m) / (2 * eps), atol=1e-7)
    assert_allclose(ddy, (y_p - 2 * y + y_m) / eps**2, atol=2e-3)


def test_batched_parameters_give_one_signal_per_env() -> None:
    s = SquareWave(amplitude=np.array([[1.0, 1.0], [2.0, 0.5]]))
    v = s.value(np.array([0.1, 0.7]))
    assert_allclose(v, [[1.0, 1.0], [-2.0, -0.5]])


def test_step_and_zero() -> None:
    st = Step(amplitude=[1.0, -1.0], time=2.0)
    assert_allclose(st.value(np.array([1.999, 2.0])), [[0.0, 0.0], [1.0, -1.0]])
    assert_allclose(Zero().value(3.0), [0.0, 0.0])


def test_edges_aligned() -> None:
    assert paper_disturbance().edges_aligned(1e-3)
    assert not SquareWave(period=1.0003).edges_aligned(1e-3)


def test_callable_signal() -> None:
    sig = CallableSignal(lambda t: (t, -t))
    assert_allclose(sig.value(np.array([1.0, 2.0])), [[1.0, -1.0], [2.0, -2.0]])
    with pytest.raises(ValueError, match="2 values"):
        CallableSignal(lambda t: (t,)).value(1.0)
    with pytest.raises(TypeError, match="callable"):
        CallableSignal(3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("config", "match"),
    [
        ({"kind": "triangle"}, "unknown signal kind"),
        ({"kind": "square", "periodd": 1.0}, "periodd"),
        ({"kind": "square", "period": -1.0}, "period"),
        ({"kind": "sine", "amplitude": [1.0, 2.0, 3.0]}, "amplitude"),
        ({"kind": "square", "duty": 1.5}, "duty"),
    ],
)
def test_bad_signal_configs(config: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        signal_from_config(config)


def test_configs_build_signals() -> None:
    assert isinstance(signal_from_config({"kind": "square", "amplitude": 2.0}), SquareWave)
    assert isinstance(reference_from_config({"kind": "sine", "frequency": 2.0}), Sinusoid)
    with pytest.raises(ValueError, match="reference kind"):
        reference_from_config({"kind": "square"})
