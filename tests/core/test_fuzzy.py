"""Tests of afsmc_gym.fuzzy: partitions, product bases (3.2)-(3.3), variable universe (3.4)-(3.5)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from afsmc_gym.fuzzy import (
    ProductBasis,
    TriangularPartition,
    contracted_input,
    contraction_factor,
    equivalent_control_basis,
    switching_partition,
)

EQ3 = TriangularPartition(-1.0, 1.0, 3)
SW7 = switching_partition()
reals = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@pytest.mark.parametrize(
    ("z", "expected"),
    [
        (-5.0, [1.0, 0.0, 0.0]),  # left shoulder
        (-1.0, [1.0, 0.0, 0.0]),
        (-0.5, [0.5, 0.5, 0.0]),
        (0.0, [0.0, 1.0, 0.0]),
        (0.25, [0.0, 0.75, 0.25]),
        (1.0, [0.0, 0.0, 1.0]),
        (1e9, [0.0, 0.0, 1.0]),  # right shoulder
    ],
)
def test_membership_three_sets(z: float, expected: list[float]) -> None:
    assert_allclose(EQ3.membership(z), expected, atol=1e-15)


@pytest.mark.parametrize(
    ("z", "expected"),
    [
        (0.0, [0, 0, 0, 1, 0, 0, 0]),
        (1.0 / 3.0, [0, 0, 0, 0.5, 0.5, 0, 0]),
        (-2.0, [1, 0, 0, 0, 0, 0, 0]),
        (-3.0, [1, 0, 0, 0, 0, 0, 0]),
        (5.0, [0, 0, 0, 0, 0, 0, 1]),
        (1.5, [0, 0, 0, 0, 0, 0.75, 0.25]),
    ],
)
def test_membership_switching_sets(z: float, expected: list[float]) -> None:
    assert_allclose(SW7.membership(z), expected, atol=1e-12)


@pytest.mark.parametrize(("z", "expected"), [(-1.5, [0.5, 0.0, 0.0]), (-3.0, [0.0, 0.0, 0.0]), (2.0, [0, 0, 0])])
def test_membership_without_shoulders(z: float, expected: list[float]) -> None:
    part = TriangularPartition(-1.0, 1.0, 3, shoulders=False)
    assert_allclose(part.membership(z), expected, atol=1e-15)


def test_partition_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError, match="n >= 2"):
        TriangularPartition(-1.0, 1.0, 1)
    with pytest.raises(ValueError, match="lo < hi"):
        TriangularPartition(1.0, -1.0, 3)
    with pytest.raises(ValueError, match="shoulders"):
        TriangularPartition(-1.0, 1.0, 3, shoulders=False).active(0.0)


@settings(max_examples=200, deadline=None)
@given(st.lists(reals, min_size=4, max_size=4))
def test_basis_is_a_partition_of_unity_everywhere(z: list[float]) -> None:
    xi = equivalent_control_basis()(np.array(z))
    assert xi.shape == (81,)
    assert np.all(xi >= 0.0)
    assert_allclose(xi.sum(), 1.0, rtol=1e-12)
    assert np.count_nonzero(xi) <= 16


@settings(max_examples=200, deadline=None)
@given(reals)
def test_switching_memberships_sum_to_one(z: float) -> None:
    mu = SW7.membership(z)
    assert np.all(mu >= 0.0) and np.count_nonzero(mu) <= 2
    assert_allclose(mu.sum(), 1.0, rtol=1e-12)


def test_vectorised_basis_equals_direct_per_rule_product() -> None:
    rng = np.random.default_rng(0)
    z = rng.uniform(-1.5, 1.5, size=(50, 4))
    basis = equivalent_control_basis()
    xi = basis(z)
    rules = list(itertools.product(range(3), repeat=4))
    assert basis.rules == tuple(rules)
    for n in range(z.shape[0]):
        direct = [np.prod([EQ3.membership(z[n, i])[r[i]] for i in range(4)]) for r in rules]
        assert_allclose(xi[n], direct, rtol=1e-14, atol=1e-15)


def test_product_basis_of_mixed_partitions() -> None:
    parts = [TriangularPartition(-1.0, 1.0, 3), TriangularPartition(0.0, 4.0, 5)]
    basis = ProductBasis(parts)
    z = np.array([0.5, 2.5])
    xi = basis(z)
    expected = np.outer(parts[0].membership(0.5), parts[1].membership(2.5)).ravel()
    assert_allclose(xi, expected)
    assert basis.n_rules == 15 and basis.strides.tolist() == [5, 1]


def test_sparse_basis_equals_dense() -> None:
    rng = np.random.default_rng(1)
    z = np.concatenate([rng.uniform(-3, 3, size=(200, 4)), np.array([[-1.0, 0.0, 1.0, 1e6]])])
    basis = equivalent_control_basis()
    idx, w = basis.sparse(z)
    dense = np.zeros((z.shape[0], 81))
    np.put_along_axis(dense, idx, w, axis=1)
    assert_allclose(dense, basis(z), atol=1e-15)
    for row in idx:
        assert len(set(row.tolist())) == 16  # distinct: scatter updates never collide


@pytest.mark.parametrize("z", [-10.0, -2.0, -1.3, -0.2, 0.0, 1e-12, 0.7, 1.999, 2.0, 3.0])
def test_active_scalar_equals_active(z: float) -> None:
    k, f = SW7.active(z)
    ks, fs = SW7.active_scalar(z)
    assert int(k) == ks
    assert_allclose(float(f), fs, atol=1e-15)


def test_contraction_factor_and_contracted_input() -> None:
    assert_allclose(contraction_factor(0.0), 0.05)
    assert_allclose(contracted_input(0.0), 0.0)
    assert_allclose(contracted_input(0.01), 0.01 / (1 - 0.95 * np.exp(-1e-4)))
    # near s = 0 the universe is 20 times narrower: the input is magnified 20 times
    assert_allclose(contracted_input(1e-6) / 1e-6, 20.0, rtol=1e-6)
    for s in (10.0, -10.0, 100.0):
        assert_allclose(contraction_factor(s), 1.0, atol=1e-30)
        assert_allclose(contracted_input(s), s)
    # odd function
    s = np.linspace(-3, 3, 61)
    assert_allclose(contracted_input(-s), -contracted_input(s))
    with pytest.raises(ValueError, match="lambda"):
        contraction_factor(0.0, lam=1.0)
    with pytest.raises(ValueError, match="k must"):
        contraction_factor(0.0, k=-1.0)


def test_fuzzy_system_output() -> None:
    basis = equivalent_control_basis()
    theta = np.arange(81.0)
    z = np.array([0.0, 0.0, 0.0, 0.0])
    assert_allclose(basis.evaluate(z, theta), 40.0)  # the rule (1, 1, 1, 1) = 27 + 9 + 3 + 1


@pytest.mark.parametrize(("lo", "hi", "n"), [(-1.0, 1.0, 3), (-2.0, 2.0, 7), (0.0, 5.0, 4)])
def test_partitions_equal_scikit_fuzzy_trimf(lo: float, hi: float, n: int) -> None:
    """Inside the universe every set is scikit-fuzzy's ``trimf`` with feet at the neighbouring peaks (an independent
    implementation); beyond it the outer sets are shoulders (1), which ``trimf`` does not model. Skipped where
    scikit-fuzzy cannot be imported (the ``dev`` extra brings it and SciPy, which it needs without declaring it)."""
    skfuzzy = pytest.importorskip("skfuzzy")
    part = TriangularPartition(lo, hi, n)
    z = np.linspace(lo, hi, 1001)
    w = part.width
    expected = np.stack([skfuzzy.trimf(z, [c - w, c, c + w]) for c in part.centres], axis=-1)
    assert_allclose(part.membership(z), expected, atol=1e-12)
