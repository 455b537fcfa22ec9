"""``afsmc-gym warmup``: compile every kernel into numba's cache, so that no later process compiles one.

A kernel is compiled once per combination of its arguments' types. The package's callers pass the signal tables
in three forms (a read-only view of one table block, a writable concatenation of several blocks, and the closed
loop's env-major view of per-env tables), the rest of the arguments always in one form; :data:`VARIANTS` lists,
per kernel, the forms it is called with, and :func:`warmup` compiles each (from small arrays of the same types,
without running anything: numba loads it from the cache instead when it is there). ``tests/kernels/test_cold_start.py``
checks that after a warmup the env, the vector env, the controllers, the evaluation, the robustness runner and
the residual env compile nothing.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

import numba
import numpy as np

from afsmc_gym import signals
from afsmc_gym.kernels import controllers as kc
from afsmc_gym.kernels import loop, plant
from afsmc_gym.kernels.references import REFERENCE_KIND0
from afsmc_gym.observation import OBS_DIM

__all__ = ["VARIANTS", "warmup"]

#: The forms of the signal tables ``(dist, ref)`` the callers pass: the tables of one block (read-only views),
#: several blocks concatenated (writable), and the closed loop's env-major layout of per-env tables (a transposed
#: view, neither C- nor F-contiguous).
SIGNAL_FORMS = ("block", "concatenated", "env-major", "flat")

#: ``kernel name -> the signal forms it is compiled for``.
VARIANTS: dict[str, tuple[str, ...]] = {
    "plant_envs": ("block", "concatenated"),
    "plant_lockstep": ("block", "concatenated"),
    "controller_step": ("block",),
    "closed_loop": ("block", "concatenated", "env-major"),
    "closed_loop_references": ("block", "concatenated", "env-major"),
    # the signal tables' sine and cosine (afsmc_gym.signals.sin_cos): flat float64 arrays, no signal table
    "sin_cos": ("flat",),
}


def _signal(form: str, rows: int, r: int) -> np.ndarray:
    if form == "env-major":  # two envs at least: with one, numpy (and numba) see the transpose as C-contiguous
        return np.zeros((max(r, 2), rows, 6)).transpose(1, 2, 0)
    out = np.zeros((rows, 6, r))
    if form == "block":
        out.flags.writeable = False
    return out


def _plant(n: int) -> tuple[np.ndarray, ...]:
    two = [np.zeros((n, 2)) for _ in range(5)]  # u, e, iae, itae, isv
    return (np.zeros((n, 4)), two[0], np.zeros(n, dtype=np.int64), *two[1:], np.zeros((n, 2)), np.zeros((n, OBS_DIM)))


def _controller(n: int) -> tuple[np.ndarray, ...]:
    return (
        np.zeros(kc.N_PARAMS + 7),
        np.zeros((n, 2, 81)),
        np.zeros((n, 2)),
        np.zeros((n, 2, 7)),
        np.zeros((n, 2)),
        np.zeros((n, 3, 2)),
        np.zeros((n, 4, 2)),
    )


def _arguments(kernel: str, form: str) -> tuple[Any, ...]:
    """Small arguments of ``kernel`` of the types its callers pass, signals in ``form``."""
    n = 4
    dist, ref = _signal(form, 2, 1), _signal(form, 3, 1)
    lim = plant.limit_vector(1e-3, 1, 100.0, 1000.0, 1.0, 1e-4, 1e-3, 100.0)
    flags = np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
    if kernel == "plant_envs":
        return (_plant(n), np.zeros((1, 4)), dist, ref, np.zeros(1, dtype=np.int64), lim, *flags, np.zeros(n))
    if kernel == "plant_lockstep":
        return (_plant(n), np.zeros((1, 4)), dist, ref, 0, lim, *flags, np.zeros(n))
    if kernel == "controller_step":
        scratch = np.zeros(kc.N_SCRATCH), np.zeros(kc.N_ACTIVE, dtype=np.int64)
        return (kc.VUFSW, np.zeros((n, OBS_DIM)), _controller(n), np.zeros((n, 2)), *scratch)
    if kernel in ("closed_loop", "closed_loop_references"):
        status, when, marks = (np.zeros(n, dtype=np.int64) for _ in range(3))
        inputs = loop.LoopInputs(np.zeros((1, 4)), dist, ref, lim, np.empty((0, 0, 4)), np.empty((0, 2)), marks)
        outputs = loop.LoopOutputs(
            np.empty(0), np.zeros((n, 2)), status, when, np.zeros((1, n, 6)), np.empty((0, 0, OBS_DIM)),
            np.empty((0, 0, 2)),
        )  # fmt: skip
        records = (_controller(n), _plant(n), inputs, outputs, loop.LoopScratch.allocate(n))
        kind = kc.VUFSW if kernel == "closed_loop" else REFERENCE_KIND0
        return (kind, *(tuple(r) for r in records), 0, 1)
    if kernel == "sin_cos":
        return (np.zeros(4), np.zeros(4), np.zeros(4))
    raise ValueError(f"unknown kernel {kernel!r}; expected one of {sorted(VARIANTS)}")


def _dispatcher(kernel: str) -> Any:
    return {
        "plant_envs": plant.plant_envs,
        "plant_lockstep": plant.plant_lockstep,
        "controller_step": kc.controller_batch,
        "closed_loop": loop.closed_loop,
        "closed_loop_references": loop.closed_loop_references,
        "sin_cos": signals._sincos_loop,
    }[kernel]


def compile_kernel(kernel: str, form: str) -> float:
    """Compile ``kernel`` (a key of :data:`VARIANTS`) for signals in ``form`` (:data:`SIGNAL_FORMS`), or load it
    from the cache; returns the seconds it took."""
    if form not in SIGNAL_FORMS:
        raise ValueError(f"unknown signal form {form!r}; expected one of {SIGNAL_FORMS}")
    dispatcher = _dispatcher(kernel)
    sig = tuple(numba.typeof(a) for a in _arguments(kernel, form))
    t0 = time.perf_counter()
    dispatcher.compile(sig)
    return time.perf_counter() - t0


def warmup(
    verbose: bool = True, kernels: Iterable[str] | None = None, *, write: Callable[[str], Any] | None = None
) -> dict[str, float]:
    """Compile every kernel of :data:`VARIANTS` (or of ``kernels``) for every form its callers pass, into numba's
    cache (loaded from it where it is there already). Returns ``kernel name -> seconds`` (all its forms); with
    ``verbose``, prints one line per kernel (to stderr, or through ``write``)."""
    names = list(VARIANTS) if kernels is None else list(kernels)
    unknown = sorted(set(names) - set(VARIANTS))
    if unknown:
        raise ValueError(f"unknown kernel(s) {unknown}; expected a subset of {sorted(VARIANTS)}")
    say = write if write is not None else (lambda line: print(line, file=sys.stderr))
    out: dict[str, float] = {}
    for name in names:
        out[name] = sum(compile_kernel(name, form) for form in VARIANTS[name])
        if verbose:
            say(f"afsmc-gym warmup: {name:16s} {out[name]:6.2f} s ({len(VARIANTS[name])} signature(s))")
    return out
