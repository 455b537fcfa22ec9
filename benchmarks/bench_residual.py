"""PPO's training rate on the residual env against Pendulum-v1, measured side by side in one process.

    python benchmarks/bench_residual.py [--steps 20480] [--repeats 3]

SB3's PPO with its defaults (MlpPolicy, n_steps 2048, one env, one torch thread) learns for ``--steps`` agent
steps on ``Pendulum-v1`` and on ``TwoLinkTrackingResidual-v0`` (VUFSW at 1 ms under a residual held for 10 ms),
alternately, ``--repeats`` times each; printed: the best agent steps per second of each and their ratio, and the
cost of one residual env step (``gym.make``, zero action) against one Pendulum step. The machines are shared and
noisy: read the ratios.

Then the batched residual env (``TwoLinkTrackingResidualVectorEnv`` through ``baselines.vec_env.VectorEnvAdapter``)
against ``DummyVecEnv`` over single residual envs, as the benchmark's residual PPO trains
(``configs/ppo_residual_fit.yaml``; ``baselines.envs.make_training_vec_env``): agent steps per second of the
vec env alone (random actions) at 8 and 64 envs, and of that PPO training on 8 envs.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO

import afsmc_gym  # noqa: F401  (registers the envs)
from baselines.agents import build_model
from baselines.config import TrainConfig, load_train_config
from baselines.envs import make_agent_env, make_training_vec_env


def _vec_envs(config: TrainConfig) -> dict[str, object]:
    from stable_baselines3.common.env_util import make_vec_env

    return {
        "DummyVecEnv": make_vec_env(
            lambda: make_agent_env(config, config.train_horizon, training=True), n_envs=config.n_envs, seed=0
        ),
        "native": make_training_vec_env(config, 0),
    }


def vec_env_rate(env: object, steps: int) -> float:
    rng = np.random.default_rng(0)
    n = env.num_envs  # type: ignore[attr-defined]
    acts = rng.uniform(-1, 1, (64, n, 2)).astype(np.float32)
    env.reset()  # type: ignore[attr-defined]
    t0 = time.perf_counter()
    for j in range(steps):
        env.step(acts[j % 64])  # type: ignore[attr-defined]
    return steps * n / (time.perf_counter() - t0)


def vec_ppo_rate(config: TrainConfig, env: object, steps: int) -> float:
    model = build_model(config, env, 0)  # type: ignore[arg-type]
    t0 = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - t0)


def ppo_rate(env_id: str, steps: int) -> float:
    model = PPO("MlpPolicy", gym.make(env_id), seed=0, device="cpu")
    t0 = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - t0)


def step_us(env_id: str, steps: int) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return (time.perf_counter() - t0) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20480)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    ids = ("Pendulum-v1", "TwoLinkTrackingResidual-v0")
    best = dict.fromkeys(ids, 0.0)
    for _ in range(args.repeats):
        for env_id in ids:
            best[env_id] = max(best[env_id], ppo_rate(env_id, args.steps))
    us = {env_id: min(step_us(env_id, 4000) for _ in range(3)) for env_id in ids}
    print(f"PPO (SB3 defaults, one env, one torch thread), {args.steps} agent steps, best of {args.repeats}")
    for env_id in ids:
        print(f"  {env_id:28s} {best[env_id]:7.0f} steps/s   env step {us[env_id]:7.1f} us")
    ratio = best[ids[1]] / best[ids[0]]
    print(f"  ratio residual / Pendulum = {ratio:.3f} (target >= 0.9)")

    config = load_train_config("configs/ppo_residual_fit.yaml")
    print("batched residual env against DummyVecEnv (configs/ppo_residual_fit.yaml), agent steps/s, best of repeats")
    for n in (8, 64):
        envs = _vec_envs(config.replace(n_envs=n))
        rate = {k: max(vec_env_rate(e, max(4000 // n, 50)) for _ in range(args.repeats)) for k, e in envs.items()}
        print(
            f"  env alone, {n:2d} envs: DummyVecEnv {rate['DummyVecEnv']:8.0f}   native {rate['native']:8.0f}   "
            f"ratio = {rate['native'] / rate['DummyVecEnv']:.2f}"
        )
    envs = _vec_envs(config)
    ppo = dict.fromkeys(envs, 0.0)
    for _ in range(args.repeats):
        for k, e in envs.items():
            ppo[k] = max(ppo[k], vec_ppo_rate(config, e, args.steps))
    print(
        f"  PPO on {config.n_envs} envs:  DummyVecEnv {ppo['DummyVecEnv']:8.0f}   native {ppo['native']:8.0f}   "
        f"ratio = {ppo['native'] / ppo['DummyVecEnv']:.2f}   (Pendulum, one env: {best[ids[0]]:.0f})"
    )


if __name__ == "__main__":
    main()
