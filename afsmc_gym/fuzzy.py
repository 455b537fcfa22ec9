"""Fuzzy systems of the paper's section 3: triangular partitions, product-inference bases, variable universes.

A fuzzy system with singleton fuzzifier, product inference and centre-average defuzzifier has the output

    u_o(z) = xi(z)' theta                                                                  (3.2)

with the fuzzy basis

    xi_j(z) = prod_i A_ij(z_i),   j = 1..N                                                 (3.3)

(the paper writes (3.3) without the centre-average denominator ``sum_j prod_i A_ij(z_i)``; on a partition of
unity like the ones here that denominator is 1, so the two coincide and the basis sums to 1).

Every input is covered by a :class:`TriangularPartition`: ``n`` triangular sets with peaks uniformly spaced on
``[lo, hi]`` and overlap 0.5 (each set reaches zero at the peaks of its neighbours), so at most two
memberships of an input are nonzero and the memberships of one input sum to 1. With ``shoulders=True`` (the
default) the outer sets are shoulders: membership 1 beyond the ends of the universe, so the basis never
vanishes.

A :class:`ProductBasis` over ``m`` partitions has ``prod_i n_i`` rules in :func:`itertools.product` order:
rule ``j`` is the tuple ``(j_1, ..., j_m)`` of set indices in
``itertools.product(range(n_1), ..., range(n_m))``, the first input varying slowest, so
``j = sum_i j_i * prod_{l > i} n_l``. The equivalent-control system of (4.9) (four inputs, three sets each, 81
rules) is :func:`equivalent_control_basis`.

Variable universe (3.4)-(3.5): the universe ``[-E, E]`` of an input contracts to ``[-alpha(z) E, alpha(z) E]``
with the contraction-expansion factor ``alpha(z) = 1 - lambda exp(-k z^2)`` (section 5); evaluating the sets
of the contracted universe at ``z`` is evaluating the initial sets at ``z / alpha(z)``
(:func:`contracted_input`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from afsmc_gym.typing import FloatArray, IndexArray

__all__ = [
    "ProductBasis",
    "TriangularPartition",
    "contracted_input",
    "contraction_factor",
    "equivalent_control_basis",
    "switching_partition",
]


@dataclass(frozen=True)
class TriangularPartition:
    """``n`` uniform triangular sets on ``[lo, hi]`` with overlap 0.5 (a partition of unity).

    Peaks ``c_j = lo + j w`` with ``w = (hi - lo) / (n - 1)``, ``j = 0..n-1``. Memberships:

        A_j(z) = max(0, 1 - |z - c_j| / w)                         (interior sets, and all sets for |z|
        inside) A_0(z) = 1 for z <= lo,   A_{n-1}(z) = 1 for z >= hi       (shoulders, when
        ``shoulders=True``)

    With shoulders the memberships equal the triangles evaluated at ``clip(z, lo, hi)``, so they sum to 1 for
    every real ``z``. Without shoulders they vanish outside ``(lo - w, hi + w)``.
    """

    lo: float
    hi: float
    n: int
    shoulders: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n < 2:
            raise ValueError(f"a triangular partition needs an integer n >= 2 sets, got n={self.n!r}")
        if not (math.isfinite(self.lo) and math.isfinite(self.hi)) or not self.lo < self.hi:
            raise ValueError(f"a triangular partition needs finite lo < hi, got lo={self.lo!r}, hi={self.hi!r}")

    @property
    def width(self) -> float:
        """Distance between neighbouring peaks (the half-base of each triangle)."""
        return (self.hi - self.lo) / (self.n - 1)

    @property
    def centres(self) -> FloatArray:
        """Peaks ``c_j``, shape ``(n,)``."""
        return np.linspace(self.lo, self.hi, self.n)

    def membership(self, z: ArrayLike) -> FloatArray:
        """All memberships ``A_j(z)``, shape ``z.shape + (n,)`` (formula in the class docstring)."""
        zz = np.asarray(z, dtype=np.float64)
        if self.shoulders:
            zz = np.clip(zz, self.lo, self.hi)
        return np.maximum(0.0, 1.0 - np.abs(zz[..., None] - self.centres) / self.width)

    def active(self, z: ArrayLike) -> tuple[IndexArray, FloatArray]:
        """Sparse memberships: ``(k, f)`` with ``A_k(z) = 1 - f``, ``A_{k+1}(z) = f`` and all others 0.

        ``k`` is in ``[0, n - 2]`` and ``f`` in ``[0, 1]``; shapes are ``z.shape``. Only defined with
        shoulders (without them a point outside the universe has fewer than two, possibly zero, nonzero
        memberships).
        """
        if not self.shoulders:
            raise ValueError("TriangularPartition.active needs shoulders=True (use membership() otherwise)")
        z = np.asarray(z, dtype=np.float64)
        t = (np.clip(z, self.lo, self.hi) - self.lo) / self.width
        k = np.minimum(np.floor(t), self.n - 2).astype(np.intp)
        return k, t - k

    def active_scalar(self, z: float) -> tuple[int, float]:
        """:meth:`active` for one Python float (a fast path; ``tests/core/test_fuzzy.py`` holds the two equal)."""
        lo = self.lo
        if z <= lo:
            return 0, 0.0
        if z >= self.hi:
            return self.n - 2, 1.0
        t = (z - lo) / self.width
        k = int(t)
        if k > self.n - 2:
            k = self.n - 2
        return k, t - k


def contraction_factor(z: ArrayLike, lam: float = 0.95, k: float = 1.0) -> FloatArray:
    """Contraction-expansion factor ``alpha(z) = 1 - lam exp(-k z^2)`` of the variable universe (3.4), section
    5.

    ``alpha(0) = 1 - lam`` (the narrowest universe) and ``alpha -> 1`` as ``|z| -> inf``. Needs
    ``0 <= lam < 1`` (so that ``alpha > 0``) and ``k >= 0``.
    """
    _check_vu(lam, k)
    z = np.asarray(z, dtype=np.float64)
    return 1.0 - lam * np.exp(-k * z * z)


def contracted_input(z: ArrayLike, lam: float = 0.95, k: float = 1.0) -> FloatArray:
    """``z / alpha(z)``: the point at which the initial sets are evaluated on the contracted universe
    (3.5)."""
    z = np.asarray(z, dtype=np.float64)
    return z / contraction_factor(z, lam, k)


def _check_vu(lam: float, k: float) -> None:
    if not (math.isfinite(lam) and 0.0 <= lam < 1.0):
        raise ValueError(f"the variable-universe lambda must be in [0, 1) so that alpha > 0, got {lam!r}")
    if not (math.isfinite(k) and k >= 0.0):
        raise ValueError(f"the variable-universe k must be finite and >= 0, got {k!r}")


class ProductBasis:
    """Product-inference, centre-average fuzzy basis (3.3) over several inputs.

    Rule order is :func:`itertools.product` order over the inputs' sets (first input slowest); :attr:`rules`
    lists the set-index tuple of every rule.
    """

    def __init__(self, partitions: Sequence[TriangularPartition]) -> None:
        if len(partitions) == 0:
            raise ValueError("a product basis needs at least one input partition")
        self.partitions = tuple(partitions)
        sizes = [p.n for p in self.partitions]
        self.sizes = tuple(sizes)
        self.n_inputs = len(sizes)
        self.n_rules = int(np.prod(sizes))
        #: ``strides[i] = prod_{l > i} n_l``: rule index ``j = sum_i j_i strides[i]``.
        self.strides = np.array([int(np.prod(sizes[i + 1 :])) for i in range(self.n_inputs)], dtype=np.intp)
        #: The set-index tuple of every rule, in rule order.
        self.rules: tuple[tuple[int, ...], ...] = tuple(itertools.product(*(range(n) for n in sizes)))
        # The 2^m corners of the active hypercube, in itertools.product order over {0, 1}^m.
        self._corners = np.array(list(itertools.product((0, 1), repeat=self.n_inputs)), dtype=np.intp)
        self._corner_offsets = self._corners @ self.strides
        self._shoulders = all(p.shoulders for p in self.partitions)

    @property
    def n_active(self) -> int:
        """Number of basis entries that can be nonzero at one point (``2^m``)."""
        return 1 << self.n_inputs

    def _split(self, z: ArrayLike) -> FloatArray:
        z = np.asarray(z, dtype=np.float64)
        if z.shape[-1:] != (self.n_inputs,):
            raise ValueError(f"the basis takes inputs of shape (..., {self.n_inputs}), got shape {z.shape}")
        return z

    def __call__(self, z: ArrayLike) -> FloatArray:
        """The dense basis ``xi(z)``, shape ``z.shape[:-1] + (n_rules,)``, in rule order (one call for a
        batch)."""
        z = self._split(z)
        out = self.partitions[0].membership(z[..., 0])
        for i in range(1, self.n_inputs):
            m = self.partitions[i].membership(z[..., i])
            out = (out[..., :, None] * m[..., None, :]).reshape(*z.shape[:-1], -1)
        return out

    def sparse(self, z: ArrayLike) -> tuple[IndexArray, FloatArray]:
        """The ``2^m`` possibly nonzero entries: ``(indices, weights)``, each of shape
        ``z.shape[:-1] + (2^m,)``.

        ``xi(z)[indices] = weights`` and every other entry is 0. The indices of one point are distinct.
        Needs shoulders on every input.
        """
        z = self._split(z)
        if not self._shoulders:
            raise ValueError("ProductBasis.sparse needs shoulders=True on every partition")
        lead = z.shape[:-1]
        base = np.zeros(lead, dtype=np.intp)
        w = np.ones((*lead, 1))
        # weight of a corner: prod_i (f_i if corner_i else 1 - f_i), built input by input as an outer product
        # (corners in itertools.product order: the first input slowest)
        for i, p in enumerate(self.partitions):
            k, f = p.active(z[..., i])
            base += k * int(self.strides[i])
            pair = np.empty((*lead, 2))
            pair[..., 1] = f
            np.subtract(1.0, f, out=pair[..., 0])
            w = (w[..., :, None] * pair[..., None, :]).reshape(*lead, -1)
        return base[..., None] + self._corner_offsets, w

    def evaluate(self, z: ArrayLike, theta: ArrayLike) -> FloatArray:
        """The fuzzy system output ``xi(z)' theta`` (3.2); ``theta`` has shape ``(..., n_rules)``."""
        return np.einsum("...j,...j->...", self(z), np.asarray(theta, dtype=np.float64))


def equivalent_control_basis(universe: float = 1.0, n_sets: int = 3, shoulders: bool = True) -> ProductBasis:
    """The basis ``xi(x)`` of (4.9): inputs ``x = [q1, dq1, q2, dq2]``, ``n_sets`` sets each on
    ``[-E, E]``."""
    part = TriangularPartition(-universe, universe, n_sets, shoulders)
    return ProductBasis([part] * 4)


def switching_partition(universe: float = 2.0, n_sets: int = 7, shoulders: bool = True) -> TriangularPartition:
    """The partition of the switching system's input ``s_i`` (4.10)-(4.11), Table 1: NB..PB on ``[-E, E]``."""
    return TriangularPartition(-universe, universe, n_sets, shoulders)
