"""Roll a policy out to the end of an episode and read the paper's indices on the 1 ms grid at given times.

The evaluation harness (``afsmc_gym.evaluation``) is the reference scorer; this module is what training
(periodic evaluation) and the benchmark report use, following the same protocol: reset with a seed, call
``predict(obs, episode_start=...)`` until truncation, read ``info["IAE"]``, ``info["ITAE"]``,
``info["ISV"]`` (per joint) when ``info["time"]`` reaches each horizon.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from afsmc_gym.vocabulary import INDICES, JOINTS, PolicyPredictor

__all__ = ["rollout_indices"]


def rollout_indices(
    policy: PolicyPredictor,
    env: gym.Env[Any, Any],
    horizons: Sequence[float] = (20.0,),
    seed: int = 0,
    strict: bool = True,
) -> tuple[dict[str, dict[str, dict[str, float]]], float]:
    """One deterministic episode of ``policy`` on ``env``.

    Returns ``({"20": {"rod1": {"IAE": ..., "ITAE": ..., "ISV": ...}, "rod2": {...}}, ...}, return)``, the
    indices read at each horizon (s), which must not exceed the env's. An episode that ends early (divergence)
    raises ``RuntimeError`` if ``strict``, else gives NaN indices for the horizons not reached.
    """
    obs, info = env.reset(seed=seed)
    targets = sorted(float(h) for h in horizons)
    out: dict[str, dict[str, dict[str, float]]] = {}
    total = 0.0
    start = np.ones(1, dtype=bool)
    state = None
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        t = float(info["time"])
        while targets and t >= targets[0] - 1e-9:
            h = targets.pop(0)
            out[f"{h:g}"] = {joint: {name: float(info[name][j]) for name in INDICES} for j, joint in enumerate(JOINTS)}
        if terminated or truncated:
            break
    if (terminated or targets) and not strict:
        nan = float("nan")
        for h in targets:
            out[f"{h:g}"] = {joint: dict.fromkeys(INDICES, nan) for joint in JOINTS}
    elif terminated or targets:
        raise RuntimeError(
            f"the episode ended at t = {info['time']:.3f} s (diverged={info.get('diverged')}) before the "
            f"horizon(s) {targets}"
        )
    return out, total
