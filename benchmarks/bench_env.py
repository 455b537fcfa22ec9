"""Env speed against Gymnasium's anchors, and against other checkouts, measured side by side in one run.

    python benchmarks/bench_env.py [--steps 20000] [--repeats 5] [--vector-steps 200]
    python benchmarks/bench_env.py --tree OTHER [--tree ...] [--rounds 3]

Without ``--tree``: the cost of one ``TwoLinkTracking-v0`` step next to ``Acrobot-v1`` (the same two-link arm,
RK4) and ``Pendulum-v1``, all made with ``gym.make`` (same wrapper stack), and the native vector env's plant steps
per second next to CartPole's native vector env, in this process. The figures are ratios: the machines are shared
and noisy.

With ``--tree``: this checkout and every ``OTHER`` (a checkout or an export of the project, e.g. ``git archive
dd98c29`` of 0.5.1 unpacked in /tmp) measured in fresh subprocesses (``PYTHONPATH`` and the working folder set to
the tree), alternating tree after tree for ``--rounds`` rounds, so that every tree sees the same load: the single
env's step (wall and CPU microseconds, best of the repeats) and the native vector env at N = 1024 and 4096 (plant
steps per second), the best and the median over the rounds, with each other tree's ratio to this checkout. Each
subprocess first steps every case once (compiling or loading its kernels) before it times anything.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

HERE = Path(__file__).resolve().parents[1]
VECTOR_SIZES = (1024, 4096)


def us_per_step(env_id: str, steps: int, repeats: int, action: object | None = None) -> tuple[float, float]:
    """``(wall, cpu)`` microseconds per ``env.step`` of ``gym.make(env_id)``, each the best of ``repeats``."""
    env = gym.make(env_id)
    env.reset(seed=0)
    act = env.action_space.sample() if action is None else action
    env.step(act)  # compiles or loads the kernels outside the timing
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeats):
        env.reset(seed=0)
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(act)
            if term or trunc:
                env.reset()
        best = min(best, (time.perf_counter() - t0) / steps)
        best_cpu = min(best_cpu, (time.process_time() - c0) / steps)
    env.close()
    return best * 1e6, best_cpu * 1e6


def vector_steps_per_s(env_id: str, num_envs: int, steps: int, repeats: int, action: np.ndarray) -> float:
    """Plant steps per second of the native vector env of ``env_id`` at ``num_envs`` (best of ``repeats``)."""
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    envs.step(action)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            envs.step(action)
        best = min(best, (time.perf_counter() - t0) / steps)
    envs.close()
    return num_envs / best


def measure_ours(args: argparse.Namespace) -> dict[str, float]:
    """The figures of the ``TwoLinkTracking-v0`` envs of the package this process imports."""
    import afsmc_gym  # noqa: F401  (registers the env)

    wall, cpu = us_per_step("TwoLinkTracking-v0", args.steps, args.repeats, np.array([1.0, 0.5]))
    out = {"single_us": wall, "single_cpu_us": cpu}
    for n in VECTOR_SIZES:
        out[f"vector_{n}"] = vector_steps_per_s(
            "TwoLinkTracking-v0", n, args.vector_steps, args.repeats, np.zeros((n, 2))
        )
    return out


def run_tree(tree: Path, args: argparse.Namespace) -> dict[str, float]:
    """:func:`measure_ours` in a fresh subprocess that imports the package of ``tree``."""
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--steps", str(args.steps)]
    cmd += ["--repeats", str(args.repeats), "--vector-steps", str(args.vector_steps)]
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"the measurement of {tree} failed:\n{proc.stderr[-3000:]}")
    found: dict[str, float] = json.loads(proc.stdout.strip().splitlines()[-1])
    return found


def compare(trees: list[Path], args: argparse.Namespace) -> None:
    """Every tree measured ``args.rounds`` times, alternating; the best of each figure and the ratios."""
    seen: dict[Path, list[dict[str, float]]] = {t: [] for t in trees}
    for r in range(args.rounds):
        for tree in trees:
            got = run_tree(tree, args)
            print(f"round {r + 1} {tree}: " + ", ".join(f"{k} {v:.4g}" for k, v in got.items()), flush=True)
            seen[tree].append(got)
    for label in ("best", "median"):
        if label == "best":
            figures = {
                t: {k: (min if k.startswith("single") else max)(g[k] for g in runs) for k in runs[0]}
                for t, runs in seen.items()
            }
        else:
            figures = {t: {k: float(np.median([g[k] for g in runs])) for k in runs[0]} for t, runs in seen.items()}
        table(trees, figures, f"{label} over {args.rounds} rounds")


def table(trees: list[Path], best: dict[Path, dict[str, float]], title: str) -> None:
    """One figure per tree and case, and the ratios of this checkout (the first tree) to the others."""
    base = trees[0]
    rows = [("single env step, wall us", "single_us"), ("single env step, CPU us", "single_cpu_us")]
    rows += [(f"vector env N={n}, M plant-steps/s", f"vector_{n}") for n in VECTOR_SIZES]
    print(f"\n{title} (this checkout first; ratio = this checkout / tree, > 1 is faster here)")
    print(
        f"{'case':36s}"
        + "".join(f" {str(t)[-28:]:>28s}" for t in trees)
        + "".join(f" {'ratio vs ' + t.name:>22s}" for t in trees[1:])
    )
    for label, key in rows:
        cells = "".join(f" {best[t][key] / (1e6 if key.startswith('vector') else 1):28.3f}" for t in trees)
        ratios = ""
        for t in trees[1:]:
            # time per step: other / this; throughput: this / other
            ratio = best[t][key] / best[base][key] if key.startswith("single") else best[base][key] / best[t][key]
            ratios += f" {ratio:22.3f}"
        print(f"{label:36s}{cells}{ratios}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--vector-steps", type=int, default=200)
    parser.add_argument("--tree", action="append", type=Path, default=[], help="another checkout to compare with")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds with --tree (default: 3)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    for name in ("steps", "repeats", "vector_steps", "rounds"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")

    if args.worker:
        print(json.dumps(measure_ours(args)))
        return
    if args.tree:
        missing = [t for t in args.tree if not (t / "afsmc_gym" / "__init__.py").is_file()]
        if missing:
            raise ValueError(f"--tree must be a checkout of the project (with afsmc_gym/), got {missing}")
        compare([HERE, *(t.resolve() for t in args.tree)], args)
        return

    sys.path.insert(0, str(HERE))  # this checkout's package, not an installed one
    ours = measure_ours(args)
    acrobot, _ = us_per_step("Acrobot-v1", args.steps, args.repeats, 1)
    pendulum, _ = us_per_step("Pendulum-v1", args.steps, args.repeats, np.array([0.5], dtype=np.float32))
    single = ours["single_us"]
    print("single env, us per step (gym.make, best of repeats)")
    print(f"  TwoLinkTracking-v0 {single:8.2f} us   (CPU {ours['single_cpu_us']:.2f} us)")
    print(f"  Acrobot-v1         {acrobot:8.2f} us   ratio ours/Acrobot  = {single / acrobot:.3f} (target <= 0.25)")
    print(f"  Pendulum-v1        {pendulum:8.2f} us   ratio ours/Pendulum = {single / pendulum:.3f}")

    print("native vector env, plant steps per second")
    for n in VECTOR_SIZES:
        ours_v = ours[f"vector_{n}"]
        cart_v = vector_steps_per_s("CartPole-v1", n, args.vector_steps, args.repeats, np.ones(n, dtype=np.int64))
        print(
            f"  N={n:5d}  TwoLinkTracking {ours_v / 1e6:6.2f} M/s   CartPole {cart_v / 1e6:6.2f} M/s   "
            f"ratio = {ours_v / cart_v:.3f}" + ("   (target >= 0.7)" if n == 4096 else "")
        )


if __name__ == "__main__":
    main()
