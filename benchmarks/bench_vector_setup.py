"""The native vector env's set-up cost: making ``N`` envs and resetting them with a seed, per env.

    python benchmarks/bench_vector_setup.py [--sizes 10000 100000 1000000] [--tree /path/to/other/checkout]

Prints, for each ``N``, the seconds to construct ``TwoLinkTrackingVectorEnv(num_envs=N)``, to ``reset(seed=0)``
it, and to step it once (a second step: the first loads the compiled kernels), and the microseconds per env.
With ``--tree`` the same figures of another checkout (for example main's) are measured in a subprocess of the
same interpreter, alternately with this one, and the ratios
printed. The machines are shared and noisy: read the ratios.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

_MEASURE = r"""
import json, sys, time
import numpy as np
from afsmc_gym.envs import TwoLinkTrackingVectorEnv
n = int(sys.argv[1])
t0 = time.perf_counter(); env = TwoLinkTrackingVectorEnv(num_envs=n); t1 = time.perf_counter()
env.reset(seed=0); t2 = time.perf_counter()
env.step(np.zeros((n, 2)))
t3 = time.perf_counter(); env.step(np.zeros((n, 2))); t4 = time.perf_counter()
print(json.dumps({"make": t1 - t0, "reset": t2 - t1, "step": t4 - t3}))
"""


def measure(tree: str, n: int) -> dict[str, float]:
    """Make, reset and one step of ``n`` envs of the checkout at ``tree``, in a fresh process (warm kernels: a first
    small run compiles or loads them)."""
    subprocess.run([sys.executable, "-c", _MEASURE, "4"], cwd=tree, check=True, capture_output=True)
    out = subprocess.run([sys.executable, "-c", _MEASURE, str(n)], cwd=tree, check=True, capture_output=True)
    return json.loads(out.stdout.decode().strip().splitlines()[-1])  # type: ignore[no-any-return]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument("--tree", default=None, help="another checkout to measure side by side")
    args = parser.parse_args()
    start = time.perf_counter()
    print("native vector env set-up: seconds (us per env)")
    for n in args.sizes:
        ours = measure(".", n)
        line = f"  N={n:8d}  " + "  ".join(f"{k} {v:7.3f} s ({v / n * 1e6:6.2f} us)" for k, v in ours.items())
        print(line)
        if args.tree is not None:
            other = measure(args.tree, n)
            print(
                f"  {'other':>10s}  "
                + "  ".join(f"{k} {v:7.3f} s ({v / n * 1e6:6.2f} us)" for k, v in other.items())
                + "   ratio ours/other: "
                + ", ".join(f"{k} {ours[k] / other[k]:.3f}" for k in ours)
            )
    print(f"({time.perf_counter() - start:.0f} s in all)")


if __name__ == "__main__":
    main()
