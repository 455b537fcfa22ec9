"""Controller speed against the env step, measured side by side in one process.

    python benchmarks/bench_controllers.py [--steps 5000] [--repeats 5] [--num-envs 1000]

For each controller (CSW, FSW, VUFSW) prints the cost of one controller step for one env (one kernel call) and
for a batch of ``--num-envs`` envs (one kernel call; also per env), next to one plant step
(``dynamics.rk4_components`` run by Python on floats) and one ``TwoLinkTracking-v0`` step
(``env.unwrapped.step``), and the wall time of a closed loop over the paper's 100 s at 1 ms: ``act`` and
``env.step`` from Python, and the compiled closed loop the harness runs
(:func:`afsmc_gym.sim.harness.run_spec`, :mod:`afsmc_gym.kernels.loop`). Observations are those of a real
closed-loop run, so the projections are as active as in use. Best of ``--repeats``; the machines are shared and
noisy, read the ratios.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import afsmc_gym  # noqa: F401  (registers the env)
from afsmc_gym.controllers import make_controller
from afsmc_gym.dynamics import PlantParams, rk4_components
from afsmc_gym.sim.harness import run_spec
from afsmc_gym.sim.policies import ControllerSpec


def recorded_observations(name: str, steps: int) -> list[np.ndarray]:
    env = gym.make("TwoLinkTracking-v0", horizon=None).unwrapped
    ctrl = make_controller(name)
    obs, _ = env.reset(seed=0)
    out = []
    for _ in range(steps):
        out.append(obs)
        obs, *_ = env.step(ctrl.act(obs))
    return out


def best_of(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        best = min(best, fn())
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--num-envs", type=int, default=1000)
    parser.add_argument("--no-closed-loop", action="store_true", help="skip the 100 s closed loops")
    args = parser.parse_args()

    a = tuple(PlantParams().coefficients().tolist())
    x0 = (1.0, 0.0, 1.0, 0.0)
    d = (1.0,) * 6

    def plant() -> float:
        x = x0
        t0 = time.perf_counter()
        for _ in range(args.steps):
            x = rk4_components(*x, 0.1, 0.1, *d, 1e-3, *a)
        return (time.perf_counter() - t0) / args.steps * 1e6

    env = gym.make("TwoLinkTracking-v0", horizon=None).unwrapped
    zero = np.zeros(2)

    def env_step() -> float:
        env.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(args.steps):
            env.step(zero)
        return (time.perf_counter() - t0) / args.steps * 1e6

    t_plant = best_of(plant, args.repeats)
    t_env = best_of(env_step, args.repeats)
    print(f"plant step (rk4_components)      {t_plant:8.2f} us")
    print(f"env step (env.unwrapped.step)     {t_env:8.2f} us")
    print()
    n = args.num_envs
    rng = np.random.default_rng(0)
    header = f"{'controller':10s} {'N=1 us':>9s} {'x plant':>8s} {'x env':>7s} {f'N={n} us':>12s} {'us/env':>8s}"
    print(header + ("" if args.no_closed_loop else f" {'100 s loop':>11s} {'compiled':>9s}"))
    for name in ("CSW", "FSW", "VUFSW"):
        obs = recorded_observations(name, args.steps)
        ctrl = make_controller(name)

        def single(ctrl=ctrl, obs=obs) -> float:
            ctrl.reset()
            t0 = time.perf_counter()
            for o in obs:
                ctrl.act(o)
            return (time.perf_counter() - t0) / len(obs) * 1e6

        batch_obs = np.stack(obs[: min(200, len(obs))])
        batch_obs = batch_obs[:, None, :] + 0.01 * rng.normal(size=(batch_obs.shape[0], n, 14))
        bctrl = make_controller(name, num_envs=n)

        def batched(bctrl=bctrl, batch_obs=batch_obs) -> float:
            bctrl.reset(num_envs=n)
            t0 = time.perf_counter()
            for o in batch_obs:
                bctrl.act(o)
            return (time.perf_counter() - t0) / batch_obs.shape[0] * 1e6

        t1 = best_of(single, args.repeats)
        tn = best_of(batched, args.repeats)
        line = f"{name:10s} {t1:9.2f} {t1 / t_plant:8.2f} {t1 / t_env:7.2f} {tn:12.1f} {tn / n:8.3f}"
        if not args.no_closed_loop:
            ctrl.reset()
            lenv = gym.make("TwoLinkTracking-v0", horizon=100.0).unwrapped
            o, _ = lenv.reset(seed=0)
            t0 = time.perf_counter()
            done = False
            while not done:
                o, _, term, trunc, _ = lenv.step(ctrl.act(o))
                done = term or trunc
            line += f" {time.perf_counter() - t0:9.2f} s"
            run_spec(ControllerSpec(name), (1.0,), record=False)  # warm-up
            t0 = time.perf_counter()
            run_spec(ControllerSpec(name), (100.0,), record=False)
            line += f" {time.perf_counter() - t0:7.3f} s"
        print(line)


if __name__ == "__main__":
    main()
