"""Reference and disturbance sampled on the plant's step grid, shared by the single and the vector env.

The samples are computed in blocks from the integer step index (``t_k = k h``, midpoint ``(k + 1/2) h``), so a
square wave never takes the wrong side of an edge by round-off in an accumulated time, and both envs see
bit-identical signals. A signal either is shared by every env (parameters of shape ``(2,)``: one table row) or
has one parameter row per env (shape ``(N, 2)``: ``N`` table rows). The single env reads rows as Python floats;
the vector env takes a column view for envs in lockstep and gathers columns with numpy otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from afsmc_gym.signals import Reference, Signal
from afsmc_gym.typing import FloatArray

__all__ = ["SignalTable", "disturbance_stages", "signal_rows"]

Stage = tuple[float, float]

#: Table entries (floats) per block and part; a block holds ``block * 6 * rows`` of them.
BLOCK_ENTRIES = 1 << 18
#: Memory the blocks of one table may hold at once before the least recently used are dropped.
TABLE_BYTES = 64 << 20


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


def signal_rows(reference: Reference, disturbance: Signal) -> tuple[int, int]:
    """Parameter rows of the reference and of the disturbance: 1 for a shared signal, ``N`` for one per env."""
    r = np.shape(reference.evaluate(0.0)[0])
    d = np.shape(disturbance.value(0.0))
    return (r[0] if len(r) == 2 else 1), (d[0] if len(d) == 2 else 1)


class SignalTable:
    """Blocks of samples, each ``(block, 6, rows)`` per part: the reference rows ``[yd1, yd2, dyd1, dyd2, ddyd1,
    ddyd2]`` at ``k h`` (part 0) and the disturbance stages ``[d0_1, d0_2, dm_1, dm_2, de_1, de_2]`` of plant step
    ``k`` (part 1), with one row per parameter row of the signal (1 if shared).

    Blocks are computed on demand with :meth:`Signal.grid_value` and :meth:`Reference.grid_evaluate`; block 0
    (where every episode starts) is kept, the others are dropped least recently used first once the table holds
    more than :data:`TABLE_BYTES`. A gather that would need more blocks at once than fit evaluates the signals
    directly at each env's time instead (the same numbers).
    """

    def __init__(self, reference: Reference, disturbance: Signal, h: float, block: int | None = None) -> None:
        self.reference = reference
        self.disturbance = disturbance
        self.h = h
        self.rows = signal_rows(reference, disturbance)
        width = max(self.rows)
        self.block = int(block) if block is not None else int(min(8192, max(16, BLOCK_ENTRIES // (6 * width))))
        self.max_blocks = max(3, TABLE_BYTES // (self.block * 6 * sum(self.rows) * 8))
        self._blocks: dict[int, tuple[FloatArray, FloatArray]] = {}  # insertion order = least recently used first
        self._rows: dict[int, tuple[list[Any], list[Any]]] = {}
        self._window_block: tuple[int, tuple[FloatArray, FloatArray]] | None = None

    def _compute(self, b: int) -> tuple[FloatArray, FloatArray]:
        k = np.arange(b * self.block, (b + 1) * self.block, dtype=np.int64)
        kf = k.astype(np.float64)
        dis = self.disturbance
        mid = dis.grid_value((kf + 0.5) * self.h)
        stages = (
            (mid, mid, mid)
            if dis.piecewise_constant
            else (dis.grid_value(kf * self.h), mid, dis.grid_value((kf + 1.0) * self.h))
        )
        out = []
        for part, parts in ((0, self.reference.grid_evaluate(kf * self.h)), (1, stages)):
            # (block, rows, 2) each -> one (block, 6, rows) array: a step's column of every env is one slab.
            arr = np.empty((self.block, 6, self.rows[part]))
            for j, values in enumerate(parts):
                arr[:, 2 * j : 2 * j + 2, :] = values.transpose(0, 2, 1)
            arr.flags.writeable = False
            out.append(arr)
        return out[0], out[1]

    def _block(self, b: int) -> tuple[FloatArray, FloatArray]:
        blocks = self._blocks
        blk = blocks.pop(b, None)
        if blk is None:
            blk = self._compute(b)
            while len(blocks) >= self.max_blocks:
                old = next((key for key in blocks if key != 0), None)
                if old is None:
                    break
                del blocks[old]
                self._rows.pop(old, None)
        blocks[b] = blk  # now the most recently used
        return blk

    def _row_block(self, b: int) -> tuple[list[Any], list[Any]]:
        rows = self._rows.get(b)
        if rows is None:
            ref, dist = self._block(b)
            rows = (
                [tuple(r) for r in ref[:, :, 0].tolist()],
                [((r[0], r[1]), (r[2], r[3]), (r[4], r[5])) for r in dist[:, :, 0].tolist()],
            )
            self._rows[b] = rows
        return rows

    def reference_at(self, k: int) -> tuple[float, float, float, float, float, float]:
        """``(yd1, yd2, dyd1, dyd2, ddyd1, ddyd2)`` at ``t = k h`` (of the first row)."""
        b, i = divmod(k, self.block)
        return self._row_block(b)[0][i]  # type: ignore[no-any-return]

    def disturbance_at(self, k: int) -> tuple[Stage, Stage, Stage]:
        """Disturbance at the start, midpoint and end of plant step ``k`` (of the first row)."""
        b, i = divmod(k, self.block)
        return self._row_block(b)[1][i]  # type: ignore[no-any-return]

    def window(self, k: int, steps: int) -> tuple[FloatArray, FloatArray, int]:
        """The signals of plant steps ``k .. k + steps - 1`` for every env at once, as the plant kernel reads them
        (:mod:`afsmc_gym.kernels.plant`): ``(dist, ref, ofs)`` with the disturbance stages of step ``k + j`` at
        ``dist[ofs + j]`` and the reference at ``(k + j) h`` at ``ref[ofs + j]``, each row ``(6, rows)``; views of
        one block when the window lies in it, else a copy (read-only either way)."""
        b, i = divmod(int(k), self.block)
        if i + steps < self.block:
            cached = self._window_block
            if cached is None or cached[0] != b:
                cached = self._window_block = (b, self._block(b))
            ref, dist = cached[1]
            return dist, ref, i
        dist = np.stack([self.column(k + j, 1) for j in range(steps)])
        ref = np.stack([self.column(k + j, 0) for j in range(steps + 1)])
        dist.flags.writeable = ref.flags.writeable = False
        return dist, ref, 0

    def gather_window(self, k: NDArray[np.int64], steps: int) -> tuple[FloatArray, FloatArray]:
        """:meth:`window` for envs at their own steps ``k`` (N,): ``(dist, ref)`` of shapes ``(steps, 6, N)`` and
        ``(steps + 1, 6, N)``, env ``i`` in column ``i``, row ``j`` for step ``k[i] + j`` (read-only)."""
        dist = np.stack([self.gather_part(k + j, 1) for j in range(steps)])
        ref = np.stack([self.gather_part(k + j, 0) for j in range(steps + 1)])
        dist.flags.writeable = ref.flags.writeable = False
        return dist, ref

    def series(self, k0: int, n: int) -> tuple[FloatArray, FloatArray]:
        """The signals of plant steps ``k0 .. k0 + n - 1`` as the closed-loop kernel reads them
        (:mod:`afsmc_gym.kernels.loop`): ``dist`` ``(n, 6, rows)``, the disturbance stages of step ``k0 + m`` in
        row ``m``, and ``ref`` ``(n + 1, 6, rows)``, the reference at ``(k0 + m) h`` (read-only)."""
        b, i = divmod(int(k0), self.block)
        if i + n < self.block:  # views of one block
            ref, dist = self._block(b)
            return dist[i : i + n], ref[i : i + n + 1]
        dist, ref = (np.concatenate(p) for p in self.series_pieces(k0, n))
        dist.flags.writeable = ref.flags.writeable = False
        return dist, ref

    def series_pieces(self, k0: int, n: int) -> tuple[list[FloatArray], list[FloatArray]]:
        """:meth:`series` as the consecutive block slices that make it up: ``(dist, ref)``, the slices of each
        part in step order (read-only views; concatenated they are :meth:`series`)."""
        parts: list[list[FloatArray]] = [[], []]
        for part, count in ((0, n + 1), (1, n)):
            k = int(k0)
            end = k + count
            while k < end:
                b, i = divmod(k, self.block)
                take = min(self.block - i, end - k)
                parts[part].append(self._block(b)[part][i : i + take])
                k += take
        return parts[1], parts[0]

    def column(self, k: int, part: int) -> FloatArray:
        """The ``(6, rows)`` column of step ``k`` for every env at once (a read-only view)."""
        b, i = divmod(int(k), self.block)
        return self._block(b)[part][i]

    def gather(self, k: NDArray[np.int64]) -> tuple[FloatArray, FloatArray]:
        """Columns for steps ``k``: reference ``(6, N)`` at ``k h`` and disturbance stages ``(6, N)`` of step ``k``."""
        return self.gather_part(k, 0), self.gather_part(k, 1)

    def gather_part(self, k: NDArray[np.int64], part: int) -> FloatArray:
        """Columns ``(6, N)`` of the reference (``part=0``) or of the disturbance stages (``part=1``): env ``i`` at
        its own step ``k[i]`` (``N = k.size``; a table with one row per env needs ``N == rows``)."""
        rows = self.rows[part]
        n = k.size
        if rows != 1 and n != rows:
            raise ValueError(f"the signal has {rows} parameter rows but {n} step indices were given")
        b = k // self.block
        i = k - b * self.block
        cols: Any = 0 if rows == 1 else np.arange(n)
        b0 = int(b[0])
        if b0 == b.min() == b.max():
            return self._block(b0)[part][i, :, cols].T
        blocks = np.unique(b).tolist()
        if len({0, *blocks}) > self.max_blocks:  # more than fit beside block 0: evaluate each env at its own time
            return self._direct(k, part)
        out = np.empty((6, n))
        for bb in blocks:
            sel = np.flatnonzero(b == bb)
            out[:, sel] = self._block(bb)[part][i[sel], :, cols if rows == 1 else sel].T
        return out

    def _direct(self, k: NDArray[np.int64], part: int) -> FloatArray:
        if part == 0:
            yd, dyd, ddyd = self.reference.evaluate(k.astype(np.float64) * self.h)
            return np.concatenate([yd, dyd, ddyd], axis=-1).T
        return np.concatenate(disturbance_stages(self.disturbance, k, self.h), axis=-1).T
