"""Compute cost per control step of every policy, measured side by side in one process.

    python benchmarks/bench_policies.py [--seconds 5] [--agent baselines/trained/sac-s1] [--setups]
                                        [--histogram docs/figures/nmpc_solve_times.png]

Each policy runs one episode of the paper's scenario (``--seconds`` long) through SB3's ``predict`` on one env,
and every ``predict`` call is timed (``time.perf_counter_ns``): the paper's controllers (CSW, FSW, VUFSW,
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


def timed_episode(policy: Any, env: gym.Env[Any, Any], steps: int) -> tuple[np.ndarray, dict[str, Any]]:
    """``steps`` control steps of ``policy`` on ``env`` from its reset; the ns of every ``predict`` call and the
    last step's info."""
    obs, info = env.reset()
    ns = np.empty(steps, dtype=np.int64)
    start = np.ones(1, dtype=bool)
    clock = time.perf_counter_ns
    for k in range(steps):
        t0 = clock()
        action, _ = policy.predict(obs, episode_start=start, deterministic=True)
        ns[k] = clock() - t0
        start = None
        obs, _, term, trunc, info = env.step(action)
        if term or trunc:
            return ns[: k + 1], info
    return ns, info


def row(name: str, period: float, per_step_us: np.ndarray, extra: str = "") -> str:
    med, p99 = np.median(per_step_us), np.percentile(per_step_us, 99)
    return f"| {name} | {period * 1e3:g} | {med:.1f} | {p99:.1f} | {med / (period * 1e6):.4f} | {extra} |"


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
    print("| policy | period (ms) | median (us) | p99 (us) | median / period | |")
    print("|---|---|---|---|---|---|")
    nmpc_solves: np.ndarray | None = None
    for name in PAPER + REFERENCES:
        env = gym.make("TwoLinkTracking-v0", horizon=None)
        kw: dict[str, Any] = {"env": env} if name == "CTC-oracle" else {}
        policy = make_controller(name, dt=dt, **kw)
        timed_episode(policy, env, 50)  # compile, build, warm the caches
        policy = make_controller(name, dt=dt, **kw)
        ns, info = timed_episode(policy, env, steps)
        us = ns / 1e3
        if name.startswith("NMPC"):
            hold = policy.hold
            solves = us[::hold]
            held = np.delete(us, np.s_[::hold])
            extra = f"held calls: median {np.median(held):.1f} us; {indices(info)}"
            print(row(name, hold * dt, solves, extra))
            if name == "NMPC":
                nmpc_solves = np.array(policy.solve_log.seconds) * 1e6
        else:
            print(row(name, dt, us, indices(info)))
    agent_path = Path(args.agent)
    if agent_path.exists():
        from baselines.agents import load_agent  # the repository's SB3 loader (needs the extra [rl])

        torch_threads()
        agent = load_agent(str(agent_path))
        env = agent.make_env(args.seconds + 1.0)
        period = float(env.unwrapped.control_period)
        n = round(args.seconds / period)
        timed_episode(agent, env, 20)
        ns, info = timed_episode(agent, env, n)
        print(row(f"{agent.name} (SB3)", period, ns / 1e3))
    if nmpc_solves is not None:
        med, p99 = np.median(nmpc_solves), np.percentile(nmpc_solves, 99)
        print(
            f"\nNMPC solves: {nmpc_solves.size}, median {med:.0f} us, p99 {p99:.0f} us, max {nmpc_solves.max():.0f} us"
        )
        if args.histogram:
            histogram(nmpc_solves, Path(args.histogram))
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
    print("| set-up | solves | median (us) | p99 (us) | mean iterations | success | indices over the episode |")
    print("|---|---|---|---|---|---|---|")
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
        _, info = timed_episode(policy, env, steps)
        log = policy.solve_log
        s = np.array(log.seconds) * 1e6
        print(
            f"| {label} (built in {built:.1f} s) | {s.size} | {np.median(s):.0f} | {np.percentile(s, 99):.0f} | "
            f"{np.mean(log.iterations):.2f} | {np.mean(log.success):.3f} | {indices(info)} |"
        )


def histogram(solves_us: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    bins = np.logspace(np.log10(max(solves_us.min(), 1.0)), np.log10(solves_us.max() * 1.05), 60)
    ax.hist(solves_us, bins=bins, color="#4477aa")
    ax.set_xscale("log")
    med, p99 = np.median(solves_us), np.percentile(solves_us, 99)
    for v, lab, ls in ((med, "median", "-"), (p99, "99th percentile", "--"), (1000.0, "1 ms target", ":")):
        ax.axvline(v, color="k", ls=ls, lw=1, label=f"{lab} {v:.0f} us" if lab != "1 ms target" else lab)
    ax.set_xlabel("NMPC solve time per 10 ms control step (us)")
    ax.set_ylabel("solves")
    ax.set_title("NMPC (default set-up) on the paper's scenario")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
