"""Robustness benchmark timings and the 1000 s hardening runs, measured side by side in one process.

    python benchmarks/bench_robustness.py [--num-envs 1000] [--steps 2000] [--repeats 3]
                                          [--monte-carlo] [--jobs 2] [--hardening --long 1000]

- step costs: one native vector env step (perturbed plants, per-env reference and disturbance, as in the
  Monte Carlo) and one batched controller step (CSW, FSW, VUFSW) at ``--num-envs`` envs, per call and per
  env; best of ``--repeats``.
- ``--monte-carlo``: the Monte-Carlo evaluation of the three controllers on ``--num-envs`` perturbed plants
  over 20 s (the default config's ``monte_carlo`` section, no sweeps), wall-clock and CPU time, with ``--jobs``
  worker processes, as ``afsmc-gym robustness`` runs it (``run_benchmark``: each worker takes a share of the
  scenarios and runs the three controllers side by side on one vector env, ended runs held).
- ``--hardening``: each controller for ``--long`` seconds (1000 s: 1e6 control steps) on the paper's scenario
  (single env, the controllers' single-env path) and, batched, on 4 perturbed plants for ``--long / 10`` s:
  checks that nothing becomes non-finite and prints the adaptive estimates' norms over time (drift).

The machines are shared and noisy: read the CPU times and the ratios, not a single wall-clock figure.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from afsmc_gym.controllers import make_controller
from afsmc_gym.envs import TwoLinkTrackingVectorEnv
from afsmc_gym.envs.tracking import TwoLinkTrackingEnv
from afsmc_gym.robustness import RobustnessConfig, batch_signals, generate_scenarios, run_benchmark


def best_of(fn, repeats: int) -> float:
    return min(fn() for _ in range(repeats))


def step_costs(n: int, steps: int, repeats: int) -> None:
    cfg = RobustnessConfig.from_dict({"monte_carlo": {"n": n}, "sweeps": None})
    scen = generate_scenarios(cfg, parts=("monte_carlo",))[1:]
    ref, dist = batch_signals(scen)
    env = TwoLinkTrackingVectorEnv(
        num_envs=n, params=[s.params for s in scen], reference=ref, disturbance=dist, horizon=None
    )
    obs, _ = env.reset(seed=0, options={"state": np.array([s.initial_state for s in scen])})
    ctrl = make_controller("VUFSW", num_envs=n)
    record = []
    for _ in range(steps):
        record.append(obs)
        obs, *_ = env.step(ctrl.act(obs))
    u = np.zeros((n, 2))

    def env_step() -> float:
        env.reset(seed=0, options={"state": np.array([s.initial_state for s in scen])})
        t0 = time.process_time()
        for _ in range(steps):
            env.step(u)
        return (time.process_time() - t0) / steps

    e = best_of(env_step, repeats)
    print(
        f"vector env step, {n} perturbed plants: {e * 1e6:8.1f} us CPU per call = {e / n * 1e6:.3f} us per plant-step"
    )
    for name in ("CSW", "FSW", "VUFSW"):
        c = make_controller(name, num_envs=n)

        def ctrl_step(c=c) -> float:
            c.reset(num_envs=n)
            t0 = time.process_time()
            for o in record:
                c.act(o)
            return (time.process_time() - t0) / steps

        t = best_of(ctrl_step, repeats)
        print(f"{name:5s} batched step, {n} envs: {t * 1e6:8.1f} us CPU per call = {t / n * 1e6:.3f} us per env-step")


def monte_carlo(n: int, jobs: int, backend: str = "local") -> None:
    cfg = RobustnessConfig.from_dict({"monte_carlo": {"n": n}, "sweeps": None, "policies": ["CSW", "FSW", "VUFSW"]})
    scen = generate_scenarios(cfg, parts=("monte_carlo",))[1:]
    executor = None
    if backend == "ray":
        from afsmc_gym.distributed import RayExecutor

        ray_pool = RayExecutor(num_cpus=jobs)  # started once, outside the timing (as a running cluster would be)
        executor = lambda k: RayExecutor()  # noqa: E731
    result = run_benchmark(cfg, scen, jobs=jobs, executor=executor)
    if backend == "ray":
        ray_pool.shutdown()
    cpu = sum(r.cpu for r in result.runs.values())
    steps = round(cfg.horizon / cfg.control_period)
    workers = "Ray CPU(s)" if backend == "ray" else "process(es)"
    print(
        f"Monte Carlo: {len(result.runs)} controllers x {n} perturbed plants x {cfg.horizon:g} s ({steps} steps) in "
        f"{result.elapsed:.1f} s wall-clock with {jobs} {workers}; {cpu:.1f} s CPU in the runs "
        f"({cpu / (len(result.runs) * n * steps) * 1e6:.2f} us CPU per env-step, env and controller together)"
    )
    for name, r in result.runs.items():
        print(f"  {name:5s}: {r.cpu:6.1f} s CPU, {int(r.diverged.sum())} diverged")


def hardening(long: float) -> None:
    steps = round(long / 1e-3)
    marks = {round(steps * f) for f in (0.1, 0.25, 0.5, 0.75, 1.0)}
    print(f"Hardening: {long:g} s ({steps} steps) per controller on the paper's scenario (single env)")
    for name in ("CSW", "FSW", "VUFSW"):
        env = TwoLinkTrackingEnv(horizon=None)
        ctrl = make_controller(name, num_envs=1)
        obs, _ = env.reset(seed=0)
        t0 = time.process_time()
        window = 0.0
        last_iae = np.zeros(2)
        for k in range(1, steps + 1):
            obs, _, terminated, _, info = env.step(ctrl.act(obs))
            if terminated:
                print(f"  {name}: DIVERGED at {env.time:g} s")
                break
            if k in marks:
                st = ctrl.internals()
                iae = np.asarray(info["IAE"])
                window_iae = (iae - last_iae) / (k / 1000 - window)  # mean |e| since the last mark
                last_iae, window = iae, k / 1000
                extra = ""
                if "beta" in st:
                    extra = f" beta={np.round(st['beta'][0], 4).tolist()}"
                if "theta_s" in st:
                    extra = f" |theta_s|={np.round(np.linalg.norm(st['theta_s'][0], axis=-1), 4).tolist()}"
                finite = all(np.all(np.isfinite(v)) for v in st.values()) and np.all(np.isfinite(obs))
                print(
                    f"  {name:5s} t={k / 1000:7.1f} s finite={finite} "
                    f"|theta_e|={np.round(np.linalg.norm(st['theta_e'][0], axis=-1), 4).tolist()} "
                    f"omega_hat={np.round(st['omega_hat'][0], 4).tolist()}{extra} "
                    f"mean|e| since last={np.round(window_iae, 5).tolist()}"
                )
        print(f"  {name}: {time.process_time() - t0:.1f} s CPU")
    short = long / 10
    cfg = RobustnessConfig.from_dict({"horizon": short, "monte_carlo": {"n": 4}, "sweeps": None})
    scen = generate_scenarios(cfg)
    result = run_benchmark(cfg, scen, jobs=1)
    print(f"Hardening, batched: {short:g} s, the nominal plant and 4 Monte-Carlo scenarios per controller")
    for name, r in result.runs.items():
        iae = r.indices["IAE"]
        print(
            f"  {name:5s}: status {r.status}, IAE/T rod1 {np.round(iae[:, 0] / short, 5).tolist()}, {r.cpu:.1f} s CPU"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--num-envs", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--monte-carlo", action="store_true", help="time the whole Monte Carlo")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--backend", choices=("local", "ray"), default="local", help="--monte-carlo on Ray")
    parser.add_argument("--hardening", action="store_true", help="the long runs")
    parser.add_argument("--long", type=float, default=1000.0, help="seconds of the long runs")
    parser.add_argument("--no-steps", action="store_true", help="skip the step costs")
    args = parser.parse_args()
    if not args.no_steps:
        step_costs(args.num_envs, args.steps, args.repeats)
    if args.monte_carlo:
        monte_carlo(args.num_envs, args.jobs, args.backend)
    if args.hardening:
        hardening(args.long)


if __name__ == "__main__":
    main()
