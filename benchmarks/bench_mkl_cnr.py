"""The cost of MKL's reproducible branch (``MKL_CBWR=COMPATIBLE``) for a committed agent's ``predict``.

    python benchmarks/bench_mkl_cnr.py [--agent baselines/trained/ppo-s0] [--steps 2000] [--repeats 5]

MKL reads ``MKL_CBWR`` once, at its first call in a process, so the two settings run in child processes, one after
the other in each repeat (interleaved, so the load of a shared machine falls on both alike). Each child loads the
agent, steps its env for ``--steps`` agent steps with one torch thread and prints the time per ``predict``; the
parent prints the best of ``--repeats`` for each setting and the ratio. ``docs/reproducibility.md`` says what the
setting does to the agents' numbers.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import sys, time
import numpy as np
import torch
torch.set_num_threads(1)
from afsmc_gym.agents import load_agent
agent = load_agent(sys.argv[1])
env = agent.make_env(20.0)
obs, _ = env.reset(seed=0)
steps = int(sys.argv[2])
state, start = None, np.ones(1, dtype=bool)
agent.predict(obs, state=state, episode_start=start, deterministic=True)  # warm up (and MKL's first call)
t = 0.0
for _ in range(steps):
    t0 = time.perf_counter()
    action, state = agent.predict(obs, state=state, episode_start=start, deterministic=True)
    t += time.perf_counter() - t0
    start = None
    obs, _, terminated, truncated, _ = env.step(action)
    if terminated or truncated:
        obs, _ = env.reset(seed=0)
        start = np.ones(1, dtype=bool)
print(t / steps)
"""


def child(agent: str, steps: int, cbwr: str | None) -> float:
    """Seconds per ``predict`` in a child process with ``MKL_CBWR=cbwr`` (unset for None)."""
    env = {k: v for k, v in os.environ.items() if k != "MKL_CBWR"}
    env.update(OMP_NUM_THREADS="1", PYTHONPATH=os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]))
    if cbwr is not None:
        env["MKL_CBWR"] = cbwr
    out = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", CHILD, agent, str(steps)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agent", default=str(ROOT / "baselines" / "trained" / "ppo-s0"))
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    auto, cnr = [], []
    for _ in range(args.repeats):
        auto.append(child(args.agent, args.steps, None))
        cnr.append(child(args.agent, args.steps, "COMPATIBLE"))
    a, c = min(auto), min(cnr)
    print(
        f"{Path(args.agent).name}: predict {1e6 * a:.1f} us (MKL's default dispatch), {1e6 * c:.1f} us "
        f"(MKL_CBWR=COMPATIBLE): x{c / a:.3f}"
    )


if __name__ == "__main__":
    main()
