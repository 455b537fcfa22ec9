"""Seeded noise that is the same for one env and for a batch: a noise disturbance and measurement noise.

Both draw their values in blocks from ``numpy.random.default_rng([seed, stream, block])``: the value of
interval ``j`` of one env depends only on that env's seed, the stream (joint or observed quantity) and ``j``,
never on the order of evaluation, the batch size or the other envs. Env ``i`` of a batch with seeds
``seeds[i]`` therefore sees bit for bit the noise of a single env with seed ``seeds[i]``.

- :class:`NoiseSignal`: a piecewise-constant disturbance, uniform on ``[-A, A]``, held over intervals of
  ``interval`` seconds (a :class:`~afsmc_gym.signals.Signal`, so the envs take it like the square wave).
- :class:`MeasurementNoise`: Gaussian noise on the measured joint angles and rates, added to the observation
  the policy sees (not to the plant), consistently with the errors derived from them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.signals import Signal, _is_multiple, _per_joint

__all__ = ["BLOCK", "MeasurementNoise", "NoiseSignal", "block_uniform", "noisy_observation"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Intervals (or control steps) per generator block.
BLOCK = 4096


def _seeds(name: str, seed: Any) -> IntArray:
    arr = np.asarray(seed)
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
        raise TypeError(f"{name} must be an integer or an array of integers, got {seed!r}")
    if arr.ndim > 1:
        raise ValueError(f"{name} must be a scalar or have shape (N,), got shape {arr.shape}")
    if np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0, got {arr.tolist()}")
    return arr.astype(np.int64)


def block_uniform(seed: int, stream: int, block: int, size: int = BLOCK) -> FloatArray:
    """``size`` uniform draws on [0, 1) of block ``block`` of stream ``stream`` of ``seed`` (deterministic)."""
    return np.random.default_rng([int(seed), int(stream), int(block)]).random(size)


def _block_normal(seed: int, block: int, size: int, width: int) -> FloatArray:
    return np.random.default_rng([int(seed), 1_000_003, int(block)]).standard_normal((size, width))


class NoiseSignal(Signal):
    """Piecewise-constant noise: on ``[j T, (j + 1) T)`` joint ``c`` holds ``A_c (2 U_j - 1)``, ``U_j ~ U[0, 1)``.

    ``amplitude`` A and ``interval`` T broadcast like every signal's parameters (a scalar, one per joint, or
    shape ``(N, 2)`` for one signal per env); ``seed`` is an integer or one per env (shape ``(N,)``). ``U_j`` is
    the ``j mod BLOCK``-th draw of :func:`block_uniform` ``(seed, joint, j // BLOCK)``, so the value at a time
    depends only on the seed, the joint and the interval index. Times before 0 take the first interval's value.
    """

    piecewise_constant = True

    def __init__(self, amplitude: ArrayLike = 1.0, interval: ArrayLike = 0.5, seed: Any = 0) -> None:
        self.amplitude = _per_joint("amplitude", amplitude)
        self.interval = _per_joint("interval", interval, positive=True)
        self.seed = _seeds("seed", seed)
        rows = {a.shape[0] for a in (self.amplitude, self.interval) if a.ndim == 2}
        if self.seed.ndim == 1:
            rows.add(self.seed.shape[0])
        if len(rows) > 1:
            raise ValueError(f"amplitude, interval and seed must agree on the number of envs, got {sorted(rows)}")
        self.rows = rows.pop() if rows else 0  # 0: one shared signal
        n = max(self.rows, 1)
        self._seed_rows = np.broadcast_to(self.seed, (n,)) if self.seed.ndim else np.full(n, int(self.seed))
        # Hot path (the vector env: one time per env): the current block of every (env, joint).
        self._blk = np.full((n, 2), -1, dtype=np.int64)
        self._vals = np.zeros((n, 2, BLOCK))
        self._cache: dict[tuple[int, int, int], FloatArray] = {}

    def _uniform_grid(self, j: IntArray) -> FloatArray:
        """Draws for ``j`` of shape ``(n, 2)``: row r is env r (or the shared signal), column c is joint c."""
        blk = j // BLOCK
        stale = blk != self._blk
        if stale.any():
            for r, c in np.argwhere(stale).tolist():
                self._vals[r, c] = block_uniform(self._seed_rows[r], c, blk[r, c])
                self._blk[r, c] = blk[r, c]
        n = j.shape[0]
        return self._vals[np.arange(n)[:, None], np.arange(2)[None, :], j - blk * BLOCK]

    def _uniform_any(self, j: IntArray, rows: IntArray, cols: IntArray) -> FloatArray:
        blk = j // BLOCK
        out = np.empty(j.shape)
        keys = np.stack([rows.ravel(), cols.ravel(), blk.ravel()], axis=1)
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        flat_off = (j - blk * BLOCK).ravel()
        flat = out.reshape(-1)
        for u, (r, c, b) in enumerate(uniq.tolist()):
            key = (int(self._seed_rows[r]), c, b)
            vals = self._cache.get(key)
            if vals is None:
                if len(self._cache) > 64:
                    self._cache.clear()
                vals = self._cache[key] = block_uniform(*key)
            sel = inverse == u
            flat[sel] = vals[flat_off[sel]]
        return out

    def value(self, t: ArrayLike) -> FloatArray:
        tt = np.asarray(t, dtype=np.float64)[..., None]
        j = np.maximum(np.floor(tt / self.interval), 0.0).astype(np.int64)
        if self.rows:
            j = np.broadcast_to(j, np.broadcast_shapes(j.shape, (self.rows, 2)))
        else:
            j = np.broadcast_to(j, np.broadcast_shapes(j.shape, (2,)))
        if self.rows and j.shape == (self.rows, 2):
            u = self._uniform_grid(j)
        elif not self.rows and j.shape == (2,):
            u = self._uniform_grid(j[None])[0]
        else:
            rows = np.broadcast_to(np.arange(max(self.rows, 1))[:, None], (max(self.rows, 1), 2))
            if not self.rows:
                rows = rows[0]
            cols = np.broadcast_to(np.arange(2), j.shape)
            u = self._uniform_any(j, np.broadcast_to(rows, j.shape), cols)
        return np.asarray(self.amplitude * (2.0 * u - 1.0), dtype=np.float64)

    def grid_value(self, times: FloatArray) -> FloatArray:
        """Every env (or the shared signal) at each of the 1-D ``times``, shape ``(B, R, 2)``: one gather when the
        times stay in the generator blocks held for each (env, joint), else one time after another."""
        tt = np.asarray(times, dtype=np.float64)
        j = np.maximum(np.floor(tt[:, None, None] / self.interval), 0.0).astype(np.int64)
        n = max(self.rows, 1)
        j = np.broadcast_to(j, (tt.size, n, 2))
        blk = j // BLOCK
        if tt.size and np.array_equal(blk[0], blk[-1]):  # j is monotonic in t: one block per (env, joint)
            self._uniform_grid(j[0])  # make the held blocks those of j
            u = self._vals[np.arange(n)[:, None], np.arange(2)[None, :], j - blk * BLOCK]
        else:
            u = np.stack([self._uniform_grid(row) for row in j]) if tt.size else np.zeros((0, n, 2))
        return np.asarray(self.amplitude * (2.0 * u - 1.0), dtype=np.float64).reshape(tt.size, n, 2)

    def edges_aligned(self, h: float) -> bool:
        return all(_is_multiple(float(p), h) for p in self.interval.ravel())

    def __repr__(self) -> str:
        return (
            f"NoiseSignal(amplitude={self.amplitude.tolist()}, interval={self.interval.tolist()}, "
            f"seed={self.seed.tolist()})"
        )


class MeasurementNoise:
    """Gaussian noise on the measured state ``[q1, dq1, q2, dq2]`` of ``N`` envs, one seeded stream per env.

    ``std`` has shape ``(4,)`` or ``(N, 4)`` (rad for angles, rad/s for rates); ``seeds`` shape ``(N,)``.
    :meth:`sample` gives the noise at control step ``k`` (shape ``(N, 4)``): the ``k mod BLOCK``-th row of a
    standard-normal block drawn from ``default_rng([seed, 1000003, k // BLOCK])``, times ``std``. Envs whose
    std is 0 draw nothing.
    """

    def __init__(self, std: ArrayLike, seeds: Any) -> None:
        self.seeds = _seeds("seeds", seeds)
        if self.seeds.ndim != 1:
            raise ValueError(f"seeds must have shape (N,), got {self.seeds.shape}")
        n = self.seeds.shape[0]
        arr = np.asarray(std, dtype=np.float64)
        if arr.shape == (4,):
            arr = np.broadcast_to(arr, (n, 4))
        if arr.shape != (n, 4):
            raise ValueError(f"measurement noise std must have shape (4,) or ({n}, 4), got {arr.shape}")
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"measurement noise std must be finite and >= 0, got {arr.tolist()}")
        self.std = np.array(arr)
        self.num_envs = n
        self._noisy = np.flatnonzero(np.any(self.std > 0, axis=1))
        self._block = -1
        # (BLOCK, N, 4), the std folded in: a step reads one contiguous (N, 4) slab.
        self._table = np.zeros((0, n, 4))

    @property
    def active(self) -> bool:
        """Whether any env has noise."""
        return bool(self._noisy.size)

    def sample(self, k: int) -> FloatArray:
        """The noise ``(N, 4)`` on the state measured at control step ``k`` (a new array)."""
        if not self._noisy.size:
            return np.zeros((self.num_envs, 4))
        b, i = divmod(int(k), BLOCK)
        if b != self._block:
            if self._table.shape[0] != BLOCK:
                self._table = np.zeros((BLOCK, self.num_envs, 4))
            table = self._table  # refilled in place (the samples handed out are copies)
            for env in self._noisy.tolist():
                table[:, env] = _block_normal(int(self.seeds[env]), b, BLOCK, 4) * self.std[env]
            self._block = b
        return self._table[i].copy()


def noisy_observation(obs: FloatArray, noise: FloatArray) -> FloatArray:
    """The observation computed from a noisy state measurement ``x + n`` (``obs`` ``(N, 14)``, ``noise`` ``(N, 4)``).

    The state entries get ``n``; the errors ``e = y_d - q`` get ``-n_q`` and ``de = dy_d - dq`` get ``-n_dq``;
    the reference entries are unchanged (the reference is known exactly).
    """
    out = np.array(obs, dtype=np.float64)
    out[:, 0:4] += noise
    out[:, 4:6] -= noise[:, 0::2]
    out[:, 6:8] -= noise[:, 1::2]
    return out
