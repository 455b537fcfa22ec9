"""Env speed against Gymnasium's anchors, measured side by side in one process.

    python benchmarks/bench_env.py [--steps 20000] [--repeats 5]

Prints the cost of one ``TwoLinkTracking-v0`` step next to ``Acrobot-v1`` (the same two-link arm, RK4) and
``Pendulum-v1``, all made with ``gym.make`` (same wrapper stack), and the native vector env's plant steps per
second next to CartPole's native vector env. The figures are ratios: the machines are shared and noisy.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import afsmc_gym  # noqa: F401  (registers the env)


def us_per_step(env_id: str, steps: int, repeats: int, action: object | None = None) -> float:
    env = gym.make(env_id)
    env.reset(seed=0)
    act = env.action_space.sample() if action is None else action
    best = float("inf")
    for _ in range(repeats):
        env.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(act)
            if term or trunc:
                env.reset()
        best = min(best, (time.perf_counter() - t0) / steps)
    env.close()
    return best * 1e6


def vector_steps_per_s(env_id: str, num_envs: int, steps: int, repeats: int, action: np.ndarray) -> float:
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            envs.step(action)
        best = min(best, (time.perf_counter() - t0) / steps)
    envs.close()
    return num_envs / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--vector-steps", type=int, default=200)
    args = parser.parse_args()

    ours = us_per_step("TwoLinkTracking-v0", args.steps, args.repeats, np.array([1.0, 0.5]))
    acrobot = us_per_step("Acrobot-v1", args.steps, args.repeats, 1)
    pendulum = us_per_step("Pendulum-v1", args.steps, args.repeats, np.array([0.5], dtype=np.float32))
    print("single env, us per step (gym.make, best of repeats)")
    print(f"  TwoLinkTracking-v0 {ours:8.2f} us")
    print(f"  Acrobot-v1         {acrobot:8.2f} us   ratio ours/Acrobot  = {ours / acrobot:.3f} (target <= 0.25)")
    print(f"  Pendulum-v1        {pendulum:8.2f} us   ratio ours/Pendulum = {ours / pendulum:.3f}")

    print("native vector env, plant steps per second")
    for n in (1024, 4096):
        ours_v = vector_steps_per_s("TwoLinkTracking-v0", n, args.vector_steps, args.repeats, np.zeros((n, 2)))
        cart_v = vector_steps_per_s("CartPole-v1", n, args.vector_steps, args.repeats, np.ones(n, dtype=np.int64))
        print(
            f"  N={n:5d}  TwoLinkTracking {ours_v / 1e6:6.2f} M/s   CartPole {cart_v / 1e6:6.2f} M/s   "
            f"ratio = {ours_v / cart_v:.3f}" + ("   (target >= 0.7)" if n == 4096 else "")
        )


if __name__ == "__main__":
    main()
