"""Pareto dominance over points of several indices to minimise (IAE and ISV per joint), as pure functions.

A point ``a`` dominates ``b`` when ``a <= b`` in every index and ``a < b`` in at least one. Equal points do not
dominate each other, so duplicates are both non-dominated.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["dominated", "dominates", "dominators", "non_dominated"]


def _points(points: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] < 1:
        raise ValueError(f"points must have shape (n, m): n points of m indices to minimise, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = sorted({int(i) for i in np.nonzero(~np.isfinite(arr))[0]})
        raise ValueError(f"points must be finite (leave diverged runs out), got non-finite values in rows {bad}")
    return arr


def dominates(a: ArrayLike, b: ArrayLike) -> bool:
    """Whether point ``a`` dominates point ``b`` (both of m indices to minimise)."""
    pa = np.asarray(a, dtype=np.float64)
    pb = np.asarray(b, dtype=np.float64)
    if pa.shape != pb.shape or pa.ndim != 1:
        raise ValueError(f"a and b must be two points of the same length, got shapes {pa.shape} and {pb.shape}")
    pts = _points(np.stack([pa, pb]))
    return bool(np.all(pts[0] <= pts[1]) and np.any(pts[0] < pts[1]))


def dominators(points: ArrayLike) -> list[list[int]]:
    """For each point, the indices of the points that dominate it (empty: it is non-dominated)."""
    arr = _points(points)
    le = np.all(arr[:, None, :] <= arr[None, :, :], axis=2)  # le[i, j]: i <= j everywhere
    lt = np.any(arr[:, None, :] < arr[None, :, :], axis=2)
    dom = le & lt  # dom[i, j]: i dominates j
    return [[int(i) for i in np.nonzero(dom[:, j])[0]] for j in range(arr.shape[0])]


def dominated(points: ArrayLike) -> NDArray[np.bool_]:
    """A mask, true where a point is dominated by another of ``points`` (shape ``(n, m)``, minimised)."""
    return np.array([bool(d) for d in dominators(points)], dtype=bool)


def non_dominated(points: ArrayLike) -> list[int]:
    """The indices of the non-dominated points (the Pareto front), in their order."""
    return [i for i, d in enumerate(dominated(points)) if not d]
