"""Compute cost per control step of every policy, measured side by side in one process.

    python benchmarks/bench_policies.py [--seconds 5] [--agent baselines/trained/sac-s1] [--setups]
                                        [--histogram docs/figures/nmpc_solve_times.png]

Each policy runs one episode of the paper's scenario (``--seconds`` long) through SB3's ``predict`` on one env,
and every ``predict`` call is timed twice: wall time (``time.perf_counter_ns``) and the process's CPU time
(``time.process_time_ns``, which does not advance while the process is descheduled, so the two separate the
solver's own cost from the shared machine's scheduling): the paper's controllers (CSW, FSW, VUFSW,
VUFSW-fit), the references (PD, CTC, CTC-plain, CTC-oracle, NMPC, NMPC-plain: docs/references.md) and one
committed SB3 agent. The table gives, per policy, its control period, the median and 99th percentile of the
compute time per control step in microseconds (a control step is one decision: one call for the 1 ms controllers,
one call every 10 ms for NMPC and the agents; NMPC's calls in between return the held torque and are reported
apart), and the ratio of the median to the control period's budget. NMPC's solve times go to a histogram
(``--histogram``). ``--setups`` also runs NMPC's solver set-ups (Gauss-Newton with the active-set QP, with and
without generated C code, with qrqp, CasADi's sqpmethod, Ipopt) over the same episode and prints their solve
times and their indices over it: what the set-up costs in tracking. The machines are shared and noisy: read the
ratios of one run.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import afsmc_gym  # noqa: F401  (registers the env)
from afsmc_gym.controllers import make_controller

PAPER = ["CSW", "FSW", "VUFSW", "VUFSW-fit"]
REFERENCES = ["PD", "CTC", "CTC-plain", "CTC-oracle", "NMPC", "NMPC-plain"]


def timed_episode(policy: Any, env: gym.Env[Any, Any], steps: int) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """``steps`` control steps of ``policy`` on ``env`` from its reset; the wall ns and the process CPU ns of every
    ``predict`` call, and the last step's info."""
    obs, info = env.reset()
    ns = np.empty(steps, dtype=np.int64)
    cpu = np.empty(steps, dtype=np.int64)
    start = np.ones(1, dtype=bool)
    clock, cpu_clock = time.perf_counter_ns, time.process_time_ns
    for k in range(steps):
        c0, t0 = cpu_clock(), clock()
        action, _ = policy.predict(obs, episode_start=start, deterministic=True)
        ns[k], cpu[k] = clock() - t0, cpu_clock() - c0
        start = None
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            return ns[: k + 1], cpu[: k + 1], info
    return ns, cpu, info


def row(name: str, period: float, wall_us: np.ndarray, cpu_us: np.ndarray, extra: str = "") -> str:
    med, p99 = np.median(wall_us), np.percentile(wall_us, 99)
    cmed, cp99 = np.median(cpu_us), np.percentile(cpu_us, 99)
    return (
        f"| {name} | {period * 1e3:g} | {med:.1f} | {p99:.1f} | {cmed:.1f} | {cp99:.1f} | "
        f"{med / (period * 1e6):.4f} | {extra} |"
    )


def indices(info: dict[str, Any]) -> str:
    iae, isv = np.asarray(info["IAE"]), np.asarray(info["ISV"])
    return f"IAE {iae[0]:.4f}/{iae[1]:.4f}, ISV {isv[0]:.0f}/{isv[1]:.0f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="episode length (s) per policy")
    parser.add_argument("--agent", default="baselines/trained/sac-s1", help="a committed SB3 agent run folder")
    parser.add_argument("--histogram", default="docs/figures/nmpc_solve_times.png")
    parser.add_argument("--setups", action="store_true", help="also compare NMPC's solver set-ups")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")

    dt = 1e-3
    steps = round(args.seconds / dt)
    print(f"compute per control step, one env, {args.seconds:g} s of the paper's scenario per policy\n")
    cols = ["policy", "period (ms)", "wall median (us)", "wall p99 (us)", "CPU median (us)", "CPU p99 (us)"]
    print("| " + " | ".join([*cols, "wall median / period", ""]) + " |")
    print("|---|---|---|---|---|---|---|---|")
    nmpc_solves: tuple[np.ndarray, np.ndarray] | None = None
    for name in PAPER + REFERENCES:
        env = gym.make("TwoLinkTracking-v0", horizon=None)
        kw: dict[str, Any] = {"env": env} if name == "CTC-oracle" else {}
        policy = make_controller(name, dt=dt, **kw)
        timed_episode(policy, env, 50)  # compile, build, warm the caches
        policy = make_controller(name, dt=dt, **kw)
        ns, cpu, info = timed_episode(policy, env, steps)
        us, cpu_us = ns / 1e3, cpu / 1e3
        if name.startswith("NMPC"):
            hold = policy.hold
            solves, cpu_solves = us[::hold], cpu_us[::hold]
            held = np.delete(us, np.s_[::hold])
            extra = f"held calls: median {np.median(held):.1f} us; {indices(info)}"
            print(row(name, hold * dt, solves, cpu_solves, extra))
            if name == "NMPC":
                nmpc_solves = (solves, cpu_solves)
        else:
            print(row(name, dt, us, cpu_us, indices(info)))
    agent_path = Path(args.agent)
    if agent_path.exists():
        from baselines.agents import load_agent  # the repository's SB3 loader (needs the extra [rl])

        torch_threads()
        agent = load_agent(str(agent_path))
        env = agent.make_env(args.seconds + 1.0)
        period = float(env.unwrapped.control_period)
        n = round(args.seconds / period)
        timed_episode(agent, env, 20)
        ns, cpu, info = timed_episode(agent, env, n)
        print(row(f"{agent.name} (SB3)", period, ns / 1e3, cpu / 1e3))
    if nmpc_solves is not None:
        wall, cpu_s = nmpc_solves
        for label, v in (("wall", wall), ("CPU", cpu_s)):
            print(
                f"\nNMPC solve steps, {label} time: {v.size}, median {np.median(v):.0f} us, p99 "
                f"{np.percentile(v, 99):.0f} us, max {v.max():.0f} us, above 5 ms: {int((v > 5000).sum())}"
            )
        print(f"p99 wall / p99 CPU: {np.percentile(wall, 99) / np.percentile(cpu_s, 99):.2f}")
        if args.histogram:
            histogram(wall, cpu_s, Path(args.histogram))
            print(f"histogram: {args.histogram}")
    if args.setups:
        setups(steps, dt)


def torch_threads() -> None:
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def setups(steps: int, dt: float) -> None:
    """NMPC's solver set-ups over the same episode: solve times and the indices reached."""
    print("\nNMPC solver set-ups (the default config otherwise), over the same episode\n")
    print(
        "| set-up | solves | wall median (us) | wall p99 (us) | CPU median (us) | CPU p99 (us) | mean iterations "
        "| success | indices over the episode |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for label, kw in (
        ("gn-active, 1 iteration, CasADi VM", {"codegen": False}),
        ("gn-active, 1 iteration, generated C (gcc -O2; the default)", {}),
        ("gn-active, 3 iterations, VM", {"max_iter": 3, "codegen": False}),
        ("gn-qrqp, 1 iteration, VM", {"solver": "gn-qrqp", "codegen": False}),
        ("sqpmethod + qrqp, exact Hessian, 1 iteration, VM", {"solver": "sqp-qrqp", "codegen": False}),
        ("ipopt to convergence (<= 50 iterations), VM", {"solver": "ipopt", "max_iter": 50, "codegen": False}),
    ):
        t0 = time.perf_counter()
        policy = make_controller("NMPC", dt=dt, **kw)
        built = time.perf_counter() - t0
        env = gym.make("TwoLinkTracking-v0", horizon=None)
        _, cpu, info = timed_episode(policy, env, steps)
        log = policy.solve_log
        s = np.array(log.seconds) * 1e6
        c = cpu[:: policy.hold] / 1e3
        print(
            f"| {label} (built in {built:.1f} s) | {s.size} | {np.median(s):.0f} | {np.percentile(s, 99):.0f} | "
            f"{np.median(c):.0f} | {np.percentile(c, 99):.0f} | {np.mean(log.iterations):.2f} | "
            f"{np.mean(log.success):.3f} | {indices(info)} |"
        )


def histogram(wall_us: np.ndarray, cpu_us: np.ndarray, path: Path) -> None:
    """NMPC's solve steps: wall time and process CPU time, on one log axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    lo = max(min(wall_us.min(), cpu_us.min()), 1.0)
    bins = np.logspace(np.log10(lo), np.log10(max(wall_us.max(), cpu_us.max()) * 1.05), 60)
    ax.hist(wall_us, bins=bins, color="#4477aa", alpha=0.7, label="wall time")
    ax.hist(cpu_us, bins=bins, color="#ee6677", alpha=0.6, label="process CPU time")
    ax.set_xscale("log")
    for v, lab, ls, col in (
        (np.median(wall_us), "wall median", "-", "#224466"),
        (np.percentile(wall_us, 99), "wall p99", "--", "#224466"),
        (np.percentile(cpu_us, 99), "CPU p99", "--", "#aa3344"),
        (1000.0, "1 ms target", ":", "k"),
        (5000.0, "5 ms target", "-.", "k"),
    ):
        ax.axvline(v, color=col, ls=ls, lw=1, label=f"{lab} {v:.0f} us" if "target" not in lab else lab)
    ax.set_xlabel("NMPC compute per 10 ms control step (us)")
    ax.set_ylabel("solves")
    ax.set_title("NMPC (default set-up) on the paper's scenario")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
