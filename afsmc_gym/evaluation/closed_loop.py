"""The paper's controllers in closed loop with the plant, compiled: the adapter of :mod:`afsmc_gym.kernels.loop`.

:func:`run_closed_loop` runs one controller (``N`` envs of one :class:`~afsmc_gym.controllers.FuzzySMCController`)
on ``N`` plants for a number of control steps, calling the closed-loop kernel once per chunk of steps; the
harness (:func:`afsmc_gym.evaluation.rollout.simulate` with a controller) and the robustness runner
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
from afsmc_gym.kernels.loop import DIVERGED, NON_FINITE_TORQUE, RUNNING, closed_loop
from afsmc_gym.observation import OBS_DIM

__all__ = ["DIVERGED", "NON_FINITE_TORQUE", "RUNNING", "LoopResult", "PlantState", "run_closed_loop"]

FloatArray = NDArray[np.float64]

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

    @classmethod
    def start(cls, obs: FloatArray) -> PlantState:
        """The state at step 0 from the initial observations ``obs`` (N, 14)."""
        n = obs.shape[0]
        return cls(
            x=np.ascontiguousarray(obs[:, 0:4]),
            k=np.zeros(n, dtype=np.int64),
            e=np.ascontiguousarray(obs[:, 4:6]),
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


def run_closed_loop(
    controller: FuzzySMCController,
    plant: PlantState,
    table: SignalTable,
    a: FloatArray,
    lim: FloatArray,
    steps: int,
    *,
    marks: Sequence[int] = (),
    noise: Callable[[int, int], FloatArray] | None = None,
    record: bool = False,
    progress: Callable[[int], None] | None = None,
) -> LoopResult:
    """Run ``controller`` (state for N envs, as it is: reset it first for a new episode) on ``plant`` (N envs)
    for ``steps`` control steps.

    ``table`` holds the reference and disturbance (one row, or one per scenario: env ``i`` reads row
    ``i % rows``), ``a`` (A, 4) the plant coefficients (row ``i % A``), ``lim`` the plant kernel's limits
    (:func:`afsmc_gym.kernels.plant.plant_env`, ``max_torque`` at index 7). ``noise(k0, n)``, if given, returns
    the measurement noise ``(B, n, 4)`` of control steps ``k0 .. k0 + n - 1`` (env ``i`` reads row ``i % B``);
    chunks never straddle a multiple of :data:`afsmc_gym.signals.BLOCK` steps. ``progress(n)`` is called after
    each chunk with the steps it made times the number of envs."""
    from afsmc_gym.signals import BLOCK

    n = plant.x.shape[0]
    if controller.num_envs != n:
        raise ValueError(f"the controller holds state for {controller.num_envs} env(s), the plant has {n}")
    substeps = int(lim[1])
    rows = max(table.rows)
    chunk = max(1, min(steps, CHUNK_ENTRIES // (6 * rows * substeps)))
    mk = np.array(sorted(marks), dtype=np.int64)
    out = np.full((mk.size, n, 6), np.nan)
    status = np.zeros(n, dtype=np.int64)
    when = np.full(n, -1, dtype=np.int64)
    peak = np.zeros((n, 2))
    rec_obs = np.empty((n, steps, OBS_DIM)) if record else np.empty((0, 0, OBS_DIM))
    rec_u = np.empty((n, steps, 2)) if record else np.empty((0, 0, 2))
    no_rec_obs, no_rec_u = np.empty((0, 0, OBS_DIM)), np.empty((0, 0, 2))
    no_noise = np.empty((0, 0, 4))
    k_start = int(plant.k[0])
    if not (plant.k == k_start).all():
        raise ValueError("the envs of a closed loop must start at the same plant step")
    c = controller
    s0 = 0
    while s0 < steps:
        m = min(chunk, steps - s0)
        if noise is not None:
            m = min(m, BLOCK - s0 % BLOCK)
        dist, ref = table.series(k_start + s0 * substeps, m * substeps)
        nz = noise(s0, m) if noise is not None else no_noise
        # chunk buffers of their own (C-contiguous: one compiled signature), copied into the traces after
        ch_obs = np.empty((n, m, OBS_DIM)) if record else no_rec_obs
        ch_u = np.empty((n, m, 2)) if record else no_rec_u
        closed_loop(
            c.kind,
            c._params,
            c._theta_e,
            c._omega_hat,
            c._theta_s,
            c._beta,
            c._bounds,
            c._parts,
            plant.x,
            plant.k,
            plant.e,
            plant.iae,
            plant.itae,
            plant.isv,
            plant.dmid,
            a,
            dist,
            ref,
            lim,
            nz,
            plant.obs,
            plant.u,
            peak,
            status,
            when,
            mk,
            out,
            ch_obs,
            ch_u,
            s0,
            m,
        )
        if record:
            rec_obs[:, s0 : s0 + m] = ch_obs
            rec_u[:, s0 : s0 + m] = ch_u
        s0 += m
        if progress is not None:
            progress(m * n)
        if not (status == RUNNING).any():
            break
    done = np.where(status == RUNNING, steps, 0)
    ended = status != RUNNING
    if ended.any():  # a run ended at control step when (torque) or after plant step when (divergence)
        done[status == NON_FINITE_TORQUE] = when[status == NON_FINITE_TORQUE]
        div = status == DIVERGED
        done[div] = when[div] // substeps
    return LoopResult(
        status=status,
        when=when,
        peak=peak,
        indices=out,
        steps_done=done,
        obs=rec_obs if record else None,
        u=rec_u if record else None,
    )
