"""The cost of the libm-free sine in the signal tables, measured side by side in one process.

    python benchmarks/bench_signals.py [--repeats 7]

The reference table of the paper's scenario takes ``sin`` and ``cos`` of ``k h`` for every plant step.
:class:`afsmc_gym.signals.Sinusoid` takes them from :func:`afsmc_gym.dynamics.sincos` (the same bits on every
machine) instead of ``np.sin``/``np.cos`` (glibc's, picked by CPU). Prints, for one table block (the block size
:class:`afsmc_gym.envs.tables.SignalTable` uses for a shared signal) and for the 100 s of the paper's scenario:

- ``np.sin`` + ``np.cos`` against :func:`afsmc_gym.signals.sin_cos` (``sincos`` compiled over the array, what
  the tables run) and against ``sincos``'s numpy form, on the same times (the raw ratios);
- ``Sinusoid.grid_evaluate`` as the tables call it (it now runs ``sin_cos``), against the same arithmetic with
  ``np.sin``/``np.cos``;
- the wall time of one compiled 100 s closed loop of VUFSW (:func:`afsmc_gym.sim.harness.run_spec`,
  tables included), so the table cost can be read against a whole run.

Best of ``--repeats``; the machines are shared and noisy, read the ratios.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from afsmc_gym.dynamics import sincos
from afsmc_gym.envs.tables import SignalTable
from afsmc_gym.signals import Sinusoid, paper_disturbance, paper_reference, sin_cos
from afsmc_gym.sim import ControllerSpec, run_spec


def best(fn: Callable[[], object], repeats: int) -> float:
    """The best wall time of ``repeats`` calls of ``fn`` (s)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def numpy_evaluate(ref: Sinusoid, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`Sinusoid.evaluate` with ``np.sin``/``np.cos`` (the previous arithmetic), for the comparison."""
    arg = ref.frequency * t[:, None] + ref.phase
    s, c = np.sin(arg), np.cos(arg)
    w = ref.frequency
    return ref.amplitude * s + ref.offset, ref.amplitude * w * c, -ref.amplitude * w * w * s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    h = 1e-3
    block = SignalTable(paper_reference(), paper_disturbance(), h).block
    ref = paper_reference()
    print(f"table block: {block} steps; the paper's 100 s: {int(100 / h)} steps")
    for label, n in (("one block", block), ("100 s", int(100 / h))):
        t = np.arange(n, dtype=np.float64) * h
        t_np = best(lambda t=t: (np.sin(t), np.cos(t)), args.repeats)
        t_sc = best(lambda t=t: sin_cos(t), args.repeats)
        t_np_form = best(lambda t=t: sincos(t), args.repeats)
        e_np = best(lambda t=t: numpy_evaluate(ref, t), args.repeats)
        e_sc = best(lambda t=t: ref.grid_evaluate(t), args.repeats)
        print(
            f"{label:>9}: np.sin+np.cos {1e6 * t_np:9.1f} us, sin_cos {1e6 * t_sc:9.1f} us (x{t_sc / t_np:.2f}), "
            f"sincos's numpy form {1e6 * t_np_form:9.1f} us (x{t_np_form / t_np:.2f}); "
            f"reference table np {1e6 * e_np:9.1f} us, sin_cos {1e6 * e_sc:9.1f} us (x{e_sc / e_np:.2f}; "
            f"+{1e9 * (e_sc - e_np) / n:.1f} ns per plant step)"
        )
    run_spec(ControllerSpec("VUFSW"), (1.0,), record=False)  # compile outside the timing
    loop = best(lambda: run_spec(ControllerSpec("VUFSW"), (100.0,), record=False), max(1, args.repeats // 3))
    t = np.arange(int(100 / h), dtype=np.float64) * h
    extra = best(lambda: ref.grid_evaluate(t), args.repeats) - best(lambda: numpy_evaluate(ref, t), args.repeats)
    print(
        f"VUFSW 100 s closed loop (compiled, tables included): {loop:.3f} s; the sin_cos tables add "
        f"{1e3 * extra:.2f} ms to it ({100 * extra / loop:.1f} %)"
    )


if __name__ == "__main__":
    main()
