"""Seeded noise that is the same for one env and for a batch: a noise disturbance and measurement noise.

Both draw their values in blocks from ``numpy.random.default_rng([seed, stream, block])``: the value of
interval ``j`` of one env depends only on that env's seed, the stream (joint or observed quantity) and ``j``,
never on the order of evaluation, the batch size or the other envs. Env ``i`` of a batch with seeds
``seeds[i]`` therefore sees bit for bit the noise of a single env with seed ``seeds[i]``.

- :class:`~afsmc_gym.signals.NoiseSignal` (defined in :mod:`afsmc_gym.signals`, signal kind "noise"): a
  piecewise-constant disturbance, uniform on ``[-A, A]``, held over intervals of ``interval`` seconds.
- :class:`MeasurementNoise`: Gaussian noise on the measured joint angles and rates, added to the observation
  the policy sees (not to the plant), consistently with the errors derived from them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.signals import BLOCK, NoiseSignal, as_seeds, block_uniform

__all__ = ["BLOCK", "MeasurementNoise", "NoiseSignal", "block_uniform", "noisy_observation"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def _block_normal(seed: int, block: int, size: int, width: int) -> FloatArray:
    return np.random.default_rng([int(seed), 1_000_003, int(block)]).standard_normal((size, width))


class MeasurementNoise:
    """Gaussian noise on the measured state ``[q1, dq1, q2, dq2]`` of ``N`` envs, one seeded stream per env.

    ``std`` has shape ``(4,)`` or ``(N, 4)`` (rad for angles, rad/s for rates); ``seeds`` shape ``(N,)``.
    :meth:`sample` gives the noise at control step ``k`` (shape ``(N, 4)``): the ``k mod BLOCK``-th row of a
    standard-normal block drawn from ``default_rng([seed, 1000003, k // BLOCK])``, times ``std``. Envs whose
    std is 0 draw nothing.
    """

    def __init__(self, std: ArrayLike, seeds: Any) -> None:
        self.seeds = as_seeds("seeds", seeds)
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
        # the std folded in, one block each: (BLOCK, N, 4) for sample (a step reads one contiguous (N, 4) slab)
        # and (N, BLOCK, 4) for series (a chunk of steps of one env is contiguous); refilled in place
        self._table = np.zeros((0, n, 4))
        self._env_table = np.zeros((n, 0, 4))
        self._blocks = [-1, -1]

    @property
    def active(self) -> bool:
        """Whether any env has noise."""
        return bool(self._noisy.size)

    def _fill(self, which: int, b: int, out: FloatArray) -> None:
        """Block ``b`` of every noisy env into ``out`` ``(N, BLOCK, 4)`` (a view of the table ``which``)."""
        if self._blocks[which] != b:
            for env in self._noisy.tolist():
                np.multiply(_block_normal(int(self.seeds[env]), b, BLOCK, 4), self.std[env], out=out[env])
            self._blocks[which] = b

    def sample(self, k: int) -> FloatArray:
        """The noise ``(N, 4)`` on the state measured at control step ``k`` (a new array)."""
        if not self._noisy.size:
            return np.zeros((self.num_envs, 4))
        b, i = divmod(int(k), BLOCK)
        if self._table.shape[0] != BLOCK:
            self._table = np.zeros((BLOCK, self.num_envs, 4))
        self._fill(0, b, self._table.transpose(1, 0, 2))
        return self._table[i].copy()

    def series(self, k0: int, n: int) -> FloatArray:
        """The noise of control steps ``k0 .. k0 + n - 1`` env-major, ``(N, n, 4)`` (a new array), as the
        closed-loop kernel reads it; the steps must lie in one block of :data:`BLOCK` steps."""
        if (k0 % BLOCK) + n > BLOCK:
            raise ValueError(f"steps {k0}..{k0 + n - 1} straddle a noise block of {BLOCK} steps")
        if not self._noisy.size:
            return np.zeros((self.num_envs, n, 4))
        if self._env_table.shape[1] != BLOCK:
            self._env_table = np.zeros((self.num_envs, BLOCK, 4))
        self._fill(1, k0 // BLOCK, self._env_table)
        i = k0 % BLOCK
        return self._env_table[:, i : i + n].copy()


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
