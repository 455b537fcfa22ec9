"""Speed of the evaluation harness: the four controllers of Tables 2-3 over 100 s (both horizons, one run each).

    python benchmarks/bench_evaluation.py [--repeats 3] [--horizon 100]

Prints, measured side by side in one process (best of ``--repeats``; the machines are shared and noisy):

- the wall time of ``evaluate(["CSW", "FSW", "VUFSW", "VUFSW-fit"], (20, 100))`` serially (``jobs=1``) and over
  the CPUs (``jobs=2``), with and without recording the traces for the figures, after a warm-up run (the
  compiled closed loop, :mod:`afsmc_gym.kernels.loop`, loaded from numba's cache);
- the cost of one env step through ``gym.make``'s wrappers against ``env.unwrapped`` (the harness steps the
  unwrapped env for the controllers), and of one controller ``predict``, per step.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import afsmc_gym  # noqa: F401  (registers the env)
from afsmc_gym.controllers import make_controller
from afsmc_gym.sim import evaluate


def best_of(repeats: int, fn: object) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        best = min(best, time.perf_counter() - t0)
    return best


def step_us(unwrapped: bool, steps: int, repeats: int) -> float:
    env = gym.make("TwoLinkTracking-v0", horizon=None)
    target = env.unwrapped if unwrapped else env
    target.reset(seed=0)
    a = np.zeros(2)

    def run() -> None:
        for _ in range(steps):
            target.step(a)

    return best_of(repeats, run) / steps * 1e6


def predict_us(name: str, steps: int, repeats: int) -> float:
    env = gym.make("TwoLinkTracking-v0")
    obs, _ = env.reset(seed=0)
    c = make_controller(name)

    def run() -> None:
        c.reset()
        for _ in range(steps):
            c.predict(obs)

    return best_of(repeats, run) / steps * 1e6


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--horizon", type=float, default=100.0)
    p.add_argument("--steps", type=int, default=20000, help="steps for the per-step figures")
    args = p.parse_args()
    hs = (20.0, args.horizon)
    names = ["CSW", "FSW", "VUFSW", "VUFSW-fit"]
    print(f"CPUs: {os.cpu_count()}; busy: {os.getloadavg()[0]:.2f} runnable processes (1 min mean)")
    evaluate(names, (1.0,), jobs=1, record=False)  # warm-up: the kernels loaded (or compiled) once
    rows = []
    for jobs in (1, 2):
        for record in (True, False):
            t = best_of(args.repeats, lambda j=jobs, r=record: evaluate(names, hs, jobs=j, record=r))
            rows.append((jobs, record, t))
            print(
                f"evaluate {len(names)} controllers x {args.horizon:g} s, jobs={jobs}, record={record!s:5}: {t:6.2f} s"
            )
    serial = rows[0][2]
    print(f"  parallel / serial (recording): {rows[2][2] / serial:.2f}")
    wrapped, bare = step_us(False, args.steps, args.repeats), step_us(True, args.steps, args.repeats)
    print(
        f"env step via gym.make wrappers: {wrapped:5.1f} us; env.unwrapped: {bare:5.1f} us (ratio {wrapped / bare:.2f})"
    )
    for name in names:
        print(f"{name:5} predict: {predict_us(name, args.steps, args.repeats):5.1f} us/step")


if __name__ == "__main__":
    main()
