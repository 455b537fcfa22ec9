"""Cold and warm start, side by side: each case in a fresh subprocess, cold with an empty numba cache, then warm
with the cache the cold run filled.

    python benchmarks/bench_cold.py [--root PATH ...] [--cases import,step,evaluate,monte-carlo,warmup]
                                    [--num-envs 1000] [--jobs 2] [--repeats 1]

Cases: ``import`` (``import afsmc_gym``), ``step`` (``gym.make("TwoLinkTracking-v0")``, reset and the first
``env.step``: the step alone is timed inside the process), ``evaluate`` (``afsmc-gym evaluate --no-discover --jobs
1``, figures included), ``monte-carlo`` (``benchmarks/bench_robustness.py --monte-carlo --no-steps``: the
Monte Carlo of the three controllers on ``--num-envs`` plants with ``--jobs`` workers) and ``warmup``
(``afsmc-gym warmup``; its warm figure is the time to load every kernel from the cache).

Every ``--root`` (default: this checkout) is a checkout of the project whose code runs (``PYTHONPATH`` and the
working folder set to it), so that two versions are measured in one run, case by case, one after the other: the
table prints each root's figures and, for a second root, the ratio of the first to it. Wall-clock seconds and CPU
seconds (the process and its children; CPU time is less sensitive than wall time to other work on the machine).
A root without the ``warmup`` command is reported as ``-``. Bytecode is not written (``PYTHONDONTWRITEBYTECODE``):
a root may be read-only.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

STEP = """
import time
import numpy as np
import gymnasium as gym
import afsmc_gym
env = gym.make("TwoLinkTracking-v0")
env.reset(seed=0)
t0, c0 = time.perf_counter(), time.process_time()
env.step(np.array([1.0, 0.5]))
print(f"STEP {time.perf_counter() - t0} {time.process_time() - c0}")
"""

CASES = ("import", "step", "evaluate", "monte-carlo", "warmup")


def command(case: str, root: Path, out: Path, args: argparse.Namespace) -> list[str] | None:
    py = sys.executable
    if case == "import":
        return [py, "-c", "import afsmc_gym"]
    if case == "step":
        return [py, "-c", STEP]
    if case == "evaluate":
        return [
            py,
            "-m",
            "afsmc_gym.cli",
            "evaluate",
            "--no-discover",
            "--jobs",
            "1",
            "--no-progress",
            "--out",
            str(out),
        ]
    if case == "monte-carlo":
        script = root / "benchmarks" / "bench_robustness.py"
        return [
            py,
            str(script),
            "--monte-carlo",
            "--no-steps",
            "--num-envs",
            str(args.num_envs),
            "--jobs",
            str(args.jobs),
        ]
    if case == "warmup":
        if not (root / "afsmc_gym" / "kernels" / "warmup.py").is_file():
            return None
        return [py, "-m", "afsmc_gym.cli", "warmup", "--quiet"]
    raise ValueError(f"unknown case {case!r}; expected one of {CASES}")


def run(cmd: list[str], root: Path, cache: Path) -> tuple[float, float, tuple[float, float] | None]:
    """Wall and CPU seconds of ``cmd`` (with its children), and the first step's wall and CPU seconds if it printed
    them."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(root), "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("AFSMC_GYM_CPU", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed in {root}:\n{proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    step = next(
        (
            (float(line.split()[1]), float(line.split()[2]))
            for line in proc.stdout.splitlines()
            if line.startswith("STEP ")
        ),
        None,
    )
    return wall, cpu, step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", action="append", type=Path, help="a checkout to measure (repeatable)")
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated, of: " + ", ".join(CASES))
    parser.add_argument("--num-envs", type=int, default=1000, help="Monte-Carlo plants (default: %(default)s)")
    parser.add_argument("--jobs", type=int, default=2, help="Monte-Carlo worker processes (default: %(default)s)")
    parser.add_argument("--repeats", type=int, default=1, help="cold/warm pairs per case and root (best kept)")
    args = parser.parse_args()
    roots = [r.resolve() for r in (args.root or [HERE])]
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    for c in cases:
        if c not in CASES:
            parser.error(f"unknown case {c!r}; expected some of {', '.join(CASES)}")
    print(
        "cold (empty numba cache) and warm (the cache the cold run filled), each in a fresh process; "
        f"{os.cpu_count()} CPUs"
    )
    cols = ("cold wall", "cold CPU", "warm wall", "warm CPU", "cold/warm")
    print(f"{'case':12s} {'root':28s} " + " ".join(f"{c:>9s}" for c in cols))
    rows = [(c, c) for c in cases if c != "step"]
    if "step" in cases:
        rows[0:0] = [("step", "step alone"), ("step", "step process")]
    measured: dict[tuple[str, Path], list[tuple[tuple[float, float, float], tuple[float, float, float]]]] = {}
    for case, row in rows:
        figures: list[tuple[float, float, float, float] | None] = []
        for root in roots:
            best: tuple[float, float, float, float] | None = None
            if (case, root) not in measured:  # the step's two rows come from the same runs
                runs = measured[(case, root)] = []
                for _ in range(args.repeats):
                    with tempfile.TemporaryDirectory(prefix="bench-cold-") as tmp:
                        cmd = command(case, root, Path(tmp) / "out", args)
                        if cmd is None:
                            break
                        cache = Path(tmp) / "numba"
                        runs.append((run(cmd, root, cache), run(cmd, root, cache)))
            for (cw, cc, cs), (ww, wc, ws) in measured[(case, root)]:
                if row == "step alone" and cs is not None and ws is not None:  # timed inside the process
                    (cw, cc), (ww, wc) = cs, ws
                got = (cw, cc, ww, wc)
                best = got if best is None else tuple(min(a, b) for a, b in zip(best, got, strict=True))  # type: ignore[assignment]
            figures.append(best)
            label = str(root)[-28:]
            if best is None:
                print(f"{row:12s} {label:28s} {'-':>9s} {'-':>9s} {'-':>9s} {'-':>9s} {'-':>9s}")
                continue
            cw, cc, ww, wc = best
            print(f"{row:12s} {label:28s} {cw:9.2f} {cc:9.2f} {ww:9.2f} {wc:9.2f} {cw / ww:9.2f}")
        if len(roots) > 1 and figures[0] is not None:
            for root, fig in zip(roots[1:], figures[1:], strict=True):
                if fig is None:
                    continue
                r = [a / b for a, b in zip(figures[0], fig, strict=True)]
                print(f"{'':12s} {'ratio first / ' + root.name:28s} {r[0]:9.3f} {r[1]:9.3f} {r[2]:9.3f} {r[3]:9.3f}")
    print(
        "step alone: the first env.step, timed inside its process (wall, the process's CPU during it); step process "
        "and the others: the whole process and its children"
    )


if __name__ == "__main__":
    main()
