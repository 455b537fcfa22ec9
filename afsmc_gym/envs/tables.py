"""Reference and disturbance sampled on the plant's step grid, shared by the single and the vector env.

The samples are computed in blocks from the integer step index (``t_k = k h``, midpoint ``(k + 1/2) h``), so a
square wave never takes the wrong side of an edge by round-off in an accumulated time, and both envs see
bit-identical signals. The single env reads rows as Python floats; the vector env gathers columns with numpy.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from afsmc_gym.signals import Reference, Signal

__all__ = ["SignalTable", "disturbance_stages"]

FloatArray = NDArray[np.float64]
Stage = tuple[float, float]


def disturbance_stages(
    disturbance: Signal, k: NDArray[np.int64], h: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The disturbance at the RK4 stage times of plant steps ``k`` (start, midpoint, end), each ``k.shape + (2,)``.

    A piecewise-constant signal is sampled once, at the midpoint ``(k + 1/2) h``, and held over the step: with its
    edges on step boundaries this is exact, and the midpoint is ``h/2`` away from any edge.
    """
    kf = k.astype(np.float64)
    mid = disturbance.value((kf + 0.5) * h)
    if disturbance.piecewise_constant:
        return mid, mid, mid
    return disturbance.value(kf * h), mid, disturbance.value((kf + 1.0) * h)


def is_shared(reference: Reference, disturbance: Signal) -> bool:
    """True when both signals are the same for every env (parameters of shape (2,), not (N, 2))."""
    return reference.evaluate(0.0)[0].shape == (2,) and disturbance.value(0.0).shape == (2,)


class SignalTable:
    """Blocks of samples: rows ``[yd1, yd2, dyd1, dyd2, ddyd1, ddyd2]`` at ``k h`` and the disturbance stages
    ``[d0_1, d0_2, dm_1, dm_2, de_1, de_2]`` of plant step ``k``."""

    def __init__(self, reference: Reference, disturbance: Signal, h: float, block: int = 8192) -> None:
        self.reference = reference
        self.disturbance = disturbance
        self.h = h
        self.block = block
        self._blocks: dict[int, tuple[FloatArray, FloatArray]] = {}
        self._rows: dict[int, tuple[list[Any], list[Any]]] = {}

    def _block(self, b: int) -> tuple[FloatArray, FloatArray]:
        blk = self._blocks.get(b)
        if blk is None:
            # Keep the first block (every episode starts there) and the last few: memory stays bounded.
            for old in [key for key in self._blocks if key != 0 and abs(key - b) > 2]:
                del self._blocks[old]
                self._rows.pop(old, None)
            k = np.arange(b * self.block, (b + 1) * self.block, dtype=np.int64)
            yd, dyd, ddyd = self.reference.evaluate(k.astype(np.float64) * self.h)
            d0, dm, d1 = disturbance_stages(self.disturbance, k, self.h)
            blk = (
                np.ascontiguousarray(np.concatenate([yd, dyd, ddyd], axis=-1).T),
                np.ascontiguousarray(np.concatenate([d0, dm, d1], axis=-1).T),
            )
            self._blocks[b] = blk
        return blk

    def _row_block(self, b: int) -> tuple[list[Any], list[Any]]:
        rows = self._rows.get(b)
        if rows is None:
            ref, dist = self._block(b)
            rows = (
                [tuple(r) for r in ref.T.tolist()],
                [((r[0], r[1]), (r[2], r[3]), (r[4], r[5])) for r in dist.T.tolist()],
            )
            self._rows[b] = rows
        return rows

    def reference_at(self, k: int) -> tuple[float, float, float, float, float, float]:
        """``(yd1, yd2, dyd1, dyd2, ddyd1, ddyd2)`` at ``t = k h``."""
        b, i = divmod(k, self.block)
        return self._row_block(b)[0][i]  # type: ignore[no-any-return]

    def disturbance_at(self, k: int) -> tuple[Stage, Stage, Stage]:
        """Disturbance at the start, midpoint and end of plant step ``k``."""
        b, i = divmod(k, self.block)
        return self._row_block(b)[1][i]  # type: ignore[no-any-return]

    def gather(self, k: NDArray[np.int64]) -> tuple[FloatArray, FloatArray]:
        """Columns for steps ``k``: reference ``(6, N)`` at ``k h`` and disturbance stages ``(6, N)`` of step ``k``."""
        return self.gather_part(k, 0), self.gather_part(k, 1)

    def gather_part(self, k: NDArray[np.int64], part: int) -> FloatArray:
        """Columns ``(6, N)`` of the reference (``part=0``) or of the disturbance stages (``part=1``) for ``k``."""
        b = k // self.block
        b0 = int(b[0])
        if np.all(b == b0):
            return self._block(b0)[part][:, k - b0 * self.block]
        out = np.empty((6, k.size))
        for bb in np.unique(b).tolist():
            sel = b == bb
            out[:, sel] = self._block(bb)[part][:, k[sel] - bb * self.block]
        return out
