"""A reward aligned with the paper's indices, per joint, for residual (or plain) agents: :class:`IndexReward`.

The tracking env's own reward is ``-(w_e dIAE + w_u dISV) / dt`` summed over both joints, with one weight for the
error and one for the torque. The indices the benchmark scores are per joint and include the ITAE, and the targets
are relative to a base controller (IAE and ITAE below the base's, ISV within a few percent of the base's *on each
joint*). :class:`IndexReward` replaces the reward by

$$r_k = -\\frac{1}{\\Delta t}\\sum_{i=1,2} \\bigl(a_i\\,\\Delta\\mathrm{IAE}_{i,k} + b_i\\,\\Delta\\mathrm{ITAE}_{i,k}
+ c_i\\,\\Delta\\mathrm{ISV}_{i,k}\\bigr),$$

computed from the running indices the env reports in ``info`` (``IAE``, ``ITAE``, ``ISV``: one value per joint,
integrated on the plant's 1 ms grid), so the return of an episode is minus the weighted sum of its indices divided by
the agent period. With ``a_i = 1 / IAE_base,i``, ``b_i = 1 / ITAE_base,i`` and ``c_i = energy / ISV_base,i``
(:func:`relative_weights`) every index counts as a fraction of the base's, and ``energy`` prices one percent of a
joint's torque energy against one percent of its IAE. An episode that diverges keeps the env's own divergence
penalty (the env's reward of that step is added), so diverging never pays.

The wrapper is for training envs only; scoring reads the indices, never the reward.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from afsmc_gym.typing import FloatArray

__all__ = ["IndexReward", "IndexRewardWeights", "index_reward", "relative_weights"]

_KEYS = ("iae", "itae", "isv")


def _joint_pair(name: str, value: Any) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number or a pair of numbers (one per joint), got {value!r}") from None
    if arr.size == 1:
        arr = np.repeat(arr, 2)
    if arr.size != 2 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be one or two finite values >= 0 (one per joint), got {value!r}")
    return arr


class IndexRewardWeights:
    """Per-joint weights ``iae``, ``itae``, ``isv`` of :class:`IndexReward` (each a pair, or one value for both)."""

    def __init__(self, iae: Any = 1.0, itae: Any = 0.0, isv: Any = 1e-4) -> None:
        self.iae = _joint_pair("reward.iae", iae)
        self.itae = _joint_pair("reward.itae", itae)
        self.isv = _joint_pair("reward.isv", isv)
        if not (self.iae.any() or self.itae.any()):
            raise ValueError("reward: at least one of iae, itae must be > 0 (else the reward ignores the error)")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], where: str = "reward") -> IndexRewardWeights:
        """Weights from a mapping with keys among ``iae``, ``itae``, ``isv``; other keys raise ``ValueError``."""
        if not isinstance(values, Mapping):
            raise TypeError(f"{where} must be a mapping with keys among {list(_KEYS)}, got {values!r}")
        unknown = [k for k in values if k not in _KEYS]
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown}; valid keys are {list(_KEYS)}")
        return cls(**dict(values))

    def to_dict(self) -> dict[str, list[float]]:
        """YAML-ready values."""
        return {k: [float(v) for v in getattr(self, k)] for k in _KEYS}


def relative_weights(
    base: Mapping[str, Mapping[str, float]], *, iae: float = 1.0, itae: float = 1.0, energy: float = 1.0
) -> dict[str, list[float]]:
    """Weights that count every index as a fraction of the base's: ``iae / IAE_base,i``, ``itae / ITAE_base,i``,
    ``energy / ISV_base,i`` for joint ``i``. ``base``: ``{"rod1": {"IAE": ..., "ITAE": ..., "ISV": ...}, "rod2":
    {...}}`` (the harness's layout at one horizon)."""
    out: dict[str, list[float]] = {"iae": [], "itae": [], "isv": []}
    for joint in ("rod1", "rod2"):
        if joint not in base:
            raise ValueError(f"base indices must have the joints 'rod1' and 'rod2', got {list(base)}")
        for key, name, w in (("iae", "IAE", iae), ("itae", "ITAE", itae), ("isv", "ISV", energy)):
            v = float(base[joint][name])
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"base {joint} {name} must be finite and > 0, got {v!r}")
            out[key].append(float(w) / v)
    return out


def index_reward(
    weights: IndexRewardWeights, prev: FloatArray, info: Mapping[str, Any], period: float
) -> tuple[float, FloatArray]:
    """The reward of one step from the running indices in ``info`` and their values ``prev`` before it (shape
    ``(3, 2)``: IAE, ITAE, ISV by joint); returns the reward and the new running values."""
    now = np.array((info["IAE"], info["ITAE"], info["ISV"]), dtype=np.float64).reshape(3, 2)
    d = now - prev
    r = -(weights.iae @ d[0] + weights.itae @ d[1] + weights.isv @ d[2]) / period
    return float(r), now


class IndexReward(gym.Wrapper[Any, Any, Any, Any]):
    """Replace the env's reward by the per-joint index reward (see the module); the env must report ``IAE``,
    ``ITAE``, ``ISV`` in ``info`` and have a ``control_period`` (the agent's period, s)."""

    def __init__(self, env: gym.Env[Any, Any], iae: Any = 1.0, itae: Any = 0.0, isv: Any = 1e-4) -> None:
        super().__init__(env)
        self.weights = IndexRewardWeights(iae, itae, isv)
        period = getattr(env.unwrapped, "control_period", None)
        if period is None or not float(period) > 0:
            raise ValueError(f"IndexReward needs an env with a control_period > 0, got {period!r}")
        self.period = float(period)
        self._prev = np.zeros((3, 2))

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._prev = np.zeros((3, 2))
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        r, self._prev = index_reward(self.weights, self._prev, info, self.period)
        if terminated:  # divergence: keep the env's penalty
            r += float(reward)
        return obs, r, terminated, truncated, info
