"""The paper's controllers in closed loop with the plant, compiled: the adapter of :mod:`afsmc_gym.kernels.loop`.

:func:`run_closed_loop` runs one controller (``N`` envs of one :class:`~afsmc_gym.controllers.FuzzySMCController`)
on ``N`` plants for a number of control steps, calling the closed-loop kernel once per chunk of steps; the
harness (:func:`afsmc_gym.sim.rollout.simulate` with a controller) and the robustness runner
(:func:`afsmc_gym.robustness.runner.run_controllers`) use it. The numbers are bit for bit those of the Python loop
``controller.predict`` / ``env.step`` on the same envs: the kernel runs the same compiled laws.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from afsmc_gym.controllers.base import FuzzySMCController
from afsmc_gym.envs.tables import SignalTable
from afsmc_gym.kernels.loop import (
    DIVERGED,
    NON_FINITE_TORQUE,
    RUNNING,
    LoopInputs,
    LoopOutputs,
    LoopScratch,
    loop_kernel,
)
from afsmc_gym.kernels.plant import PlantArrays
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.typing import FloatArray

__all__ = ["DIVERGED", "NON_FINITE_TORQUE", "RUNNING", "LoopResult", "PlantState", "run_closed_loop"]


#: Table entries (floats) of the signals fetched for one chunk of steps (it bounds the chunk's memory).
CHUNK_ENTRIES = 1 << 21


@dataclass
class PlantState:
    """The plant kernel's state of ``N`` envs (advanced in place): ``x`` (N, 4), ``k`` (N,) plant steps, ``e``,
    ``iae``, ``itae``, ``isv``, ``dmid``, ``u`` (N, 2), ``obs`` (N, 14)."""

    x: FloatArray
    k: NDArray[np.int64]
    e: FloatArray
    iae: FloatArray
    itae: FloatArray
    isv: FloatArray
    dmid: FloatArray
    u: FloatArray
    obs: FloatArray

    def arrays(self) -> PlantArrays:
        """The arrays as the kernels take them (:data:`afsmc_gym.kernels.plant.PlantArrays`)."""
        return PlantArrays(self.x, self.u, self.k, self.e, self.iae, self.itae, self.isv, self.dmid, self.obs)

    @classmethod
    def start(cls, obs: FloatArray) -> PlantState:
        """The state at step 0 from the initial observations ``obs`` (N, 14)."""
        n = obs.shape[0]
        # copies, always: for N = 1 the slices are already contiguous, and ascontiguousarray would hand back views
        # of ``obs``, so that several plants started from one ``obs`` would share (and overwrite) one state
        return cls(
            x=np.array(obs[:, 0:4], dtype=np.float64, order="C"),
            k=np.zeros(n, dtype=np.int64),
            e=np.array(obs[:, 4:6], dtype=np.float64, order="C"),
            iae=np.zeros((n, 2)),
            itae=np.zeros((n, 2)),
            isv=np.zeros((n, 2)),
            dmid=np.zeros((n, 2)),
            u=np.zeros((n, 2)),
            obs=np.array(obs, dtype=np.float64, order="C"),
        )


@dataclass
class LoopResult:
    """What a closed loop returns: per env ``status`` (:data:`RUNNING`, :data:`NON_FINITE_TORQUE`,
    :data:`DIVERGED`), ``when`` (the control step of a non-finite torque, the plant step count of a divergence),
    ``peak`` (N, 2) torque, ``indices`` (H, N, 6) ``[IAE_1, IAE_2, ITAE_1, ITAE_2, ISV_1, ISV_2]`` at each mark
    (NaN where not reached), ``steps_done`` (N,) control steps completed, and the traces ``obs`` (N, T, 14) and
    ``u`` (N, T, 2) when recorded."""

    status: NDArray[np.int64]
    when: NDArray[np.int64]
    peak: FloatArray
    indices: FloatArray
    steps_done: NDArray[np.int64]
    obs: FloatArray | None = None
    u: FloatArray | None = None


def _env_major(pieces: Sequence[FloatArray]) -> FloatArray:
    """A signal table ``(M, 6, R)``, given as the consecutive slices ``(m_j, 6, R)`` that make it up
    (:meth:`~afsmc_gym.envs.tables.SignalTable.series_pieces`), with its entries laid out env-major (an ``(R, M,
    6)`` array seen through its transpose): the kernel runs env after env through the chunk's steps, and in the
    table's own layout each step of one env reads 6 entries ``8 R`` bytes apart, rows ``48 R`` bytes apart (a
    cache miss per entry when ``R`` is large). Same shape and values as the slices concatenated; shared signals
    (``R = 1``) are concatenated as they are."""
    r = pieces[0].shape[2]
    if r == 1:
        return pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
    m = sum(p.shape[0] for p in pieces)
    out = np.empty((r, m, 6))
    j = 0
    for piece in pieces:
        # each slice's (m_j 6, R) -> (R, m_j 6) transpose straight into its place, in slabs of _SLAB rows: a slab's
        # source and destination stay in the cache (numpy's one-pass strided copy is about twice as slow at R = 500)
        take = piece.shape[0]
        src = piece.reshape(take * 6, r)
        dst = out[:, j : j + take].reshape(r, take * 6)
        for a in range(0, take * 6, _SLAB):
            dst[:, a : a + _SLAB] = src[a : a + _SLAB].T
        j += take
    return out.transpose(1, 2, 0)


#: Rows of the signal table transposed at a time by :func:`_env_major`.
_SLAB = 256


def run_closed_loop(
    pairs: Sequence[tuple[FuzzySMCController, PlantState]],
    table: SignalTable,
    a: FloatArray,
    lim: FloatArray,
    steps: int,
    *,
    marks: Sequence[int] = (),
    noise: Callable[[int, int], FloatArray] | None = None,
    record: bool = False,
    progress: Callable[[int], None] | None = None,
    timer: Callable[[int, float, float], None] | None = None,
) -> list[LoopResult]:
    """Run each controller (state for N envs, as it is: reset it first for a new episode) on its own plants (N
    envs each, the same scenarios) for ``steps`` control steps, chunk by chunk: the signals and the noise of a
    chunk are fetched once for every pair.

    ``table`` holds the reference and disturbance (one row, or one per env), ``a`` (1, 4) or (N, 4) the plant
    coefficients, ``lim`` the plant kernel's limits (:func:`afsmc_gym.kernels.plant.plant_env`, ``max_torque`` at
    index 7). ``noise(k0, n)``, if given, returns the measurement noise ``(N, n, 4)`` of control steps
    ``k0 .. k0 + n - 1``; chunks never straddle a multiple of :data:`afsmc_gym.signals.BLOCK` steps.
    ``progress(n)`` is called after each chunk and pair with the steps made times the number of envs;
    ``timer(p, cpu, wall)`` with the seconds that pair ``p`` spent in the kernel."""
    import time

    from afsmc_gym.signals import BLOCK

    if not pairs:
        raise ValueError("run_closed_loop needs at least one (controller, plant) pair")
    n = pairs[0][1].x.shape[0]
    for c, plant in pairs:
        if c.num_envs != n or plant.x.shape[0] != n:
            raise ValueError(
                f"every controller and plant must hold {n} env(s), got {c.num_envs} and {plant.x.shape[0]}"
            )
    k_start = int(pairs[0][1].k[0])
    if not all((plant.k == k_start).all() for _, plant in pairs):
        raise ValueError("the envs of a closed loop must start at the same plant step")
    substeps = int(lim[1])
    rows = max(table.rows)
    chunk = max(1, min(steps, CHUNK_ENTRIES // (6 * rows * substeps)))
    mk = np.array(sorted(marks), dtype=np.int64)
    res = [
        LoopResult(
            status=np.zeros(n, dtype=np.int64),
            when=np.full(n, -1, dtype=np.int64),
            peak=np.zeros((n, 2)),
            indices=np.full((mk.size, n, 6), np.nan),
            steps_done=np.zeros(n, dtype=np.int64),
            obs=np.empty((n, steps, OBS_DIM)) if record else None,
            u=np.empty((n, steps, 2)) if record else None,
        )
        for _ in pairs
    ]
    no_rec_obs, no_rec_u = np.empty((0, 0, OBS_DIM)), np.empty((0, 0, 2))
    no_noise, no_extra, no_rsum = np.empty((0, 0, 4)), np.empty((0, 2)), np.empty(0)
    scratch = tuple(LoopScratch.allocate(n))
    s0 = 0
    while s0 < steps and any((r.status == RUNNING).any() for r in res):
        m = min(chunk, steps - s0)
        if noise is not None:
            m = min(m, BLOCK - s0 % BLOCK)
        dist, ref = (_env_major(t) for t in table.series_pieces(k_start + s0 * substeps, m * substeps))
        nz = noise(s0, m) if noise is not None else no_noise
        for p, ((c, plant), r) in enumerate(zip(pairs, res, strict=True)):
            if not (r.status == RUNNING).any():
                continue
            cpu, wall = time.process_time(), time.perf_counter()
            # chunk buffers of their own (C-contiguous: one compiled signature), copied into the traces after
            ch_obs = np.empty((n, m, OBS_DIM)) if record else no_rec_obs
            ch_u = np.empty((n, m, 2)) if record else no_rec_u
            outputs = LoopOutputs(
                rsum=no_rsum, peak=r.peak, status=r.status, when=r.when, out=r.indices, rec_obs=ch_obs, rec_u=ch_u
            )
            inputs = LoopInputs(a=a, dist=dist, ref=ref, lim=lim, noise=nz, extra=no_extra, marks=mk)
            # the records as plain tuples, as closed_loop takes them (:mod:`afsmc_gym.kernels.loop`)
            loop_kernel(c.kind)(
                c.kind, tuple(c.kernel_state()), tuple(plant.arrays()), tuple(inputs), tuple(outputs), scratch, s0, m
            )
            if r.obs is not None and r.u is not None:
                r.obs[:, s0 : s0 + m] = ch_obs
                r.u[:, s0 : s0 + m] = ch_u
            if timer is not None:
                timer(p, time.process_time() - cpu, time.perf_counter() - wall)
            if progress is not None:
                progress(m * n)
        s0 += m
    for r in res:  # control steps completed: a run ended at control step `when` (torque) or in it (divergence)
        r.steps_done = np.where(r.status == RUNNING, steps, 0)
        torque = r.status == NON_FINITE_TORQUE
        r.steps_done[torque] = r.when[torque]
        div = r.status == DIVERGED
        r.steps_done[div] = r.when[div] // substeps
    return res
