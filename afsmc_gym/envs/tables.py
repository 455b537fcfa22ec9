"""Reference and disturbance sampled on the plant's step grid, for the single env's pure-Python step.

The samples are computed in blocks with the same numpy calls and the same time formulas as the vector env
(``t_k = k h``, midpoint ``(k + 1/2) h``), from the integer step index, so both envs see bit-identical signals.
"""

from __future__ import annotations

import numpy as np

from afsmc_gym.signals import Reference, Signal

__all__ = ["SignalTable", "disturbance_stages"]

Stage = tuple[float, float]


def disturbance_stages(disturbance: Signal, k: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The disturbance at the RK4 stage times of plant steps ``k`` (start, midpoint, end).

    A piecewise-constant signal is sampled once, at the midpoint ``(k + 1/2) h``, and held over the step: with its
    edges on step boundaries this is exact, and the midpoint is ``h/2`` away from any edge, so round-off in the
    time can never pick the wrong side.
    """
    kf = k.astype(np.float64)
    mid = disturbance.value((kf + 0.5) * h)
    if disturbance.piecewise_constant:
        return mid, mid, mid
    return disturbance.value(kf * h), mid, disturbance.value((kf + 1.0) * h)


class SignalTable:
    """Lazily built blocks of ``(y_d, dy_d, ddy_d)`` at ``k h`` and disturbance stages of step ``k``."""

    def __init__(self, reference: Reference, disturbance: Signal, h: float, block: int = 8192) -> None:
        self.reference = reference
        self.disturbance = disturbance
        self.h = h
        self.block = block
        self._ref: dict[int, list[tuple[float, float, float, float, float, float]]] = {}
        self._dist: dict[int, list[tuple[Stage, Stage, Stage]]] = {}

    def _build(self, b: int) -> None:
        # Keep the first block (every episode starts there), the previous and the new one: memory stays bounded.
        for old in [key for key in self._ref if key not in (0, b - 1)]:
            del self._ref[old], self._dist[old]
        k = np.arange(b * self.block, (b + 1) * self.block, dtype=np.int64)
        yd, dyd, ddyd = self.reference.evaluate(k.astype(np.float64) * self.h)
        ref = np.concatenate([yd, dyd, ddyd], axis=-1)
        self._ref[b] = [tuple(r) for r in ref.tolist()]  # type: ignore[misc]
        d0, dm, d1 = disturbance_stages(self.disturbance, k, self.h)
        self._dist[b] = [
            ((a0, a1), (b0, b1), (c0, c1))
            for (a0, a1), (b0, b1), (c0, c1) in zip(d0.tolist(), dm.tolist(), d1.tolist())
        ]

    def reference_at(self, k: int) -> tuple[float, float, float, float, float, float]:
        """``(yd1, yd2, dyd1, dyd2, ddyd1, ddyd2)`` at ``t = k h``."""
        b, i = divmod(k, self.block)
        rows = self._ref.get(b)
        if rows is None:
            self._build(b)
            rows = self._ref[b]
        return rows[i]

    def disturbance_at(self, k: int) -> tuple[Stage, Stage, Stage]:
        """Disturbance at the start, midpoint and end of plant step ``k``."""
        b, i = divmod(k, self.block)
        rows = self._dist.get(b)
        if rows is None:
            self._build(b)
            rows = self._dist[b]
        return rows[i]
