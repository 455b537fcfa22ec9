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


def _per_env_signals(n: int) -> tuple[Sinusoid, SquareWave]:
    rng = np.random.default_rng(4)
    ref = Sinusoid(amplitude=rng.uniform(0.5, 1.5, (n, 2)), frequency=rng.uniform(0.5, 1.5, (n, 2)))
    dist = SquareWave(amplitude=rng.uniform(0.5, 2.0, (n, 2)), period=np.round(rng.uniform(0.5, 2.0, (n, 2)), 3))
    return ref, dist


def test_per_env_table_equals_direct_evaluation() -> None:
    """A table with one row per env: lockstep columns and gathers at each env's own step (across blocks, and
    past the number of blocks held at once) are bit for bit the signals evaluated at that env's time."""
    n, h = 5, 1e-3
    ref, dist = _per_env_signals(n)
    table = SignalTable(ref, dist, h, block=64)
    assert table.rows == (n, n)
    rng = np.random.default_rng(0)
    cases = [
        np.full(n, 7),  # lockstep
        np.array([0, 1, 2, 63, 64]),  # two blocks
        rng.integers(0, 64 * table.max_blocks * 3, n),  # more blocks than are held: direct evaluation
        rng.integers(0, 100_000, n),
    ]
    for k in cases:
        yd, dyd, ddyd = ref.evaluate(k * h)
        d0, dm, d1 = disturbance_stages(dist, k, h)
        assert np.array_equal(table.gather_part(k, 0), np.concatenate([yd, dyd, ddyd], axis=-1).T)
        assert np.array_equal(table.gather_part(k, 1), np.concatenate([d0, dm, d1], axis=-1).T)
    col = table.column(7, 0)
    assert col.shape == (6, n) and not col.flags.writeable
    assert np.array_equal(col, table.gather_part(np.full(n, 7), 0))
    with pytest.raises(ValueError, match="5 parameter rows but 3 step indices"):
        table.gather_part(np.zeros(3, dtype=np.int64), 0)


def test_table_holds_the_blocks_in_use() -> None:
    """Envs in two far-apart blocks (envs reset at different times): both blocks stay, nothing is recomputed;
    the table never holds more than max_blocks blocks."""
    ref, dist = _per_env_signals(4)
    table = SignalTable(ref, dist, 1e-3, block=32)
    calls = []
    compute = table._compute
    table._compute = lambda b: calls.append(b) or compute(b)  # type: ignore[method-assign]
    k = np.array([0, 0, 3200, 3200])
    for _ in range(30):
        table.gather_part(k, 0)
        table.gather_part(k, 1)
        k = k + 1
    assert sorted(set(calls)) == [0, 100] and len(calls) == 2
    for b in range(3 * table.max_blocks):
        table.column(b * 32, 0)
        assert len(table._blocks) <= table.max_blocks
    assert 0 in table._blocks  # every episode starts there
    # as many blocks as fit beside block 0: held, not recomputed at every step; one more: direct evaluation
    table.max_blocks = 4
    for blocks, computed in (([1000, 1007, 1014, 1007], 3), ([2000, 2001, 2002, 2003], 0)):
        calls.clear()
        k = 32 * np.array(blocks) + 5
        for _ in range(10):
            table.gather_part(k, 1)
        assert len(calls) == computed
        assert np.array_equal(table.gather_part(k, 1), table._direct(k, 1))


def test_grid_value_equals_value() -> None:
    """Signal.grid_value / Reference.grid_evaluate (the tables' block evaluation) give value/evaluate's numbers."""
    times = np.arange(0, 300) * 1e-3 + 0.0005
    ref, dist = _per_env_signals(3)
    for sig in (dist, paper_disturbance(), Step(amplitude=[1.0, 2.0], time=0.1), Zero()):
        grid = sig.grid_value(times)
        rows = 3 if sig is dist else 1
        assert grid.shape == (times.size, rows, 2)
        for j, t in enumerate(times[::37]):
            assert np.array_equal(grid[j * 37], np.reshape(sig.value(np.full(rows, t) if rows > 1 else t), (rows, 2)))
    parts = ref.grid_evaluate(times)
    direct = ref.evaluate(times[:, None])
    for p, d in zip(parts, direct, strict=True):
        assert np.array_equal(p, d)


def test_noise_signal_from_config() -> None:
    """Kind "noise": seeded uniform noise on [-A, A] held over intervals; the same seed gives the same values."""
    sig = signal_from_config({"kind": "noise", "amplitude": [1.0, 0.5], "interval": 0.25, "seed": 3})
    again = signal_from_config({"kind": "noise", "amplitude": [1.0, 0.5], "interval": 0.25, "seed": 3})
    other = signal_from_config({"kind": "noise", "amplitude": [1.0, 0.5], "interval": 0.25, "seed": 4})
    t = np.arange(0, 10, 0.01)
    v = sig.value(t)
    assert np.array_equal(v, again.value(t)) and not np.array_equal(v, other.value(t))
    assert np.all(np.abs(v) <= [1.0, 0.5]) and sig.piecewise_constant
    assert np.array_equal(v[:25], np.broadcast_to(v[0], (25, 2)))  # held over [0, 0.25)
    assert len(np.unique(v[:, 0])) == 40  # one value per interval
    with pytest.raises(ValueError, match="seed must be >= 0"):
        signal_from_config({"kind": "noise", "seed": -1})
