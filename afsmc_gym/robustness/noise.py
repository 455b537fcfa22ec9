"""Seeded noise that is the same for one env and for a batch: a noise disturbance and measurement noise.

Both draw their values in blocks from ``numpy.random.default_rng([seed, stream, block])``: the value of
interval ``j`` of one env depends only on that env's seed, the stream (joint or observed quantity) and ``j``,
never on the order of evaluation, the batch size or the other envs. Env ``i`` of a batch with seeds
``seeds[i]`` therefore sees bit for bit the noise of a single env with seed ``seeds[i]``.

- :class:`~afsmc_gym.signals.NoiseSignal` (defined in :mod:`afsmc_gym.signals`, signal kind "noise"): a
  piecewise-constant disturbance, uniform on ``[-A, A]``, held over intervals of ``interval`` seconds.
- :class:`~afsmc_gym.wrappers.effects.MeasurementNoise` and
  :func:`~afsmc_gym.wrappers.effects.noisy_observation`: Gaussian noise on the measured joint angles and rates,
  added to the observation the policy sees (not to the plant), consistently with the errors derived from them.
  Defined once in :mod:`afsmc_gym.wrappers.effects`, the module of every effect, which the Gymnasium wrappers
  and the leaderboard's runner use too; re-exported here.
"""

from __future__ import annotations

from afsmc_gym.signals import BLOCK, NoiseSignal, block_uniform
from afsmc_gym.wrappers.effects import MeasurementNoise, noisy_observation

__all__ = ["BLOCK", "MeasurementNoise", "NoiseSignal", "block_uniform", "noisy_observation"]
