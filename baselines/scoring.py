"""Roll a policy out to the end of an episode and read the paper's indices on the 1 ms grid at given times.

The evaluation harness (``afsmc_gym.sim``) is the reference scorer; this module is what training
(periodic evaluation) and the benchmark report use, on the harness's episode loop
(:func:`afsmc_gym.sim.rollout.episode`: reset with a seed, ``predict(obs, episode_start=...)`` until the
episode ends), reading ``info["IAE"]``, ``info["ITAE"]``, ``info["ISV"]`` (per joint) when ``info["time"]``
reaches each horizon.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym

from afsmc_gym.sim.rollout import episode
from afsmc_gym.typing import PolicyPredictor
from afsmc_gym.vocabulary import INDICES, JOINTS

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
    raises ``RuntimeError`` if ``strict``, else gives NaN indices for the horizons not reached. A non-finite index at
    a horizon the episode reached raises ``FloatingPointError`` naming it.
    """
    targets = sorted(float(h) for h in horizons)
    out: dict[str, dict[str, dict[str, float]]] = {}
    total = 0.0
    terminated = False
    info: dict[str, Any] = {}
    for st in episode(policy, env, seed=seed):
        info, terminated = st.info, st.terminated
        if st.k == 0:
            continue
        total += st.reward
        t = float(info["time"])
        while targets and t >= targets[0] - 1e-9:
            h = targets.pop(0)
            out[f"{h:g}"] = {joint: {name: float(info[name][j]) for name in INDICES} for j, joint in enumerate(JOINTS)}
            bad = [
                f"{joint} {name}"
                for joint, vals in out[f"{h:g}"].items()
                for name, v in vals.items()
                if not math.isfinite(v)
            ]
            if bad:  # the plant reached the horizon: a NaN here is arithmetic gone wrong, not a divergence
                raise FloatingPointError(f"non-finite index {', '.join(bad)} at {h:g} s (t = {t:.3f} s reached)")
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
