"""The closed loop of a controller and the plant, compiled: K control steps without a return to Python.

:func:`closed_loop` runs, env after env, the step the Python loop ``u = controller.act(obs); obs = env.step(u)``
makes, with the same kernels (:func:`afsmc_gym.kernels.controllers.controller_env` and
:func:`afsmc_gym.kernels.plant.plant_env`), so its numbers are those of that loop bit for bit. Per control step:

1. the observation the controller sees: the env's, plus the measurement noise if there is any (the state entries
   get ``n``, the errors ``-n_q`` and ``-n_dq``, as :func:`afsmc_gym.robustness.noise.noisy_observation`);
2. the controller's torque; a non-finite torque ends the env's run there (``status = 1``, ``when`` = the control
   step);
3. plus the env's ``extra`` torque, if given (the residual agent's, held over the call), the sum clipped to
   ``+-max_torque`` (what the env applies) and its peak ``|u|``;
4. the plant's control period; a divergence ends the run (``status = 2``, ``when`` = the plant step count of the
   last finite state); otherwise its reward is added to ``rsum``, if given;
5. the indices copied out at the horizons ``marks`` (control steps counted from 0), and, if recording, the
   observation and the torque.

Envs of one call advance in lockstep (every live env at control step ``step0 + j``), so the signal tables are
indexed by the step only: ``dist`` (steps * substeps, 6, R) and ``ref`` (steps * substeps + 1, 6, R), rows
from the chunk's first plant step, as :func:`~afsmc_gym.kernels.plant.plant_step` reads them (``R = 1``: shared
signals, else column ``i`` for env ``i``); the plant coefficients ``a`` are (1, 4) or (N, 4); the measurement
noise ``noise`` is (N, steps, 4), or empty for none.

The plant is :func:`~afsmc_gym.kernels.plant.plant_env` (the plant kernel's per-env path, with
:func:`~afsmc_gym.dynamics.sincos` for ``sin q2``, ``cos q2``), inlined here. numba alone would check the on-disk
cache of :func:`closed_loop` against this file only, not against the files it inlines (:mod:`afsmc_gym.kernels.plant`,
:mod:`afsmc_gym.kernels.controllers`, :mod:`afsmc_gym.dynamics`); :mod:`afsmc_gym.kernels.jit` stamps it with all of
them, so a change of any recompiles it.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from afsmc_gym.kernels.controllers import KERNEL_OPTIONS, ControllerState, controller_env
from afsmc_gym.kernels.jit import jit
from afsmc_gym.kernels.plant import PlantArrays, plant_env
from afsmc_gym.observation import DE, OBS_DIM, STATE, E
from afsmc_gym.typing import FloatArray, IntArray

__all__ = ["HELD", "RUNNING", "AgentPeriod", "KernelController", "closed_loop"]


# The observation's layout (:mod:`afsmc_gym.observation`), as compile-time constants.
_X0, _E0, _DE0 = STATE.start, E.start, DE.start

#: ``status`` values: still running, ended by a non-finite torque, ended by a plant divergence.
RUNNING, NON_FINITE_TORQUE, DIVERGED = 0, 1, 2
#: ``status`` of an env that a call must not advance (it ended and waits for its reset).
HELD = 3


@jit(**KERNEL_OPTIONS, error_model="numpy")
def closed_loop(
    kind: int,
    ctrl: ControllerState,
    plant: PlantArrays,
    a: FloatArray,
    dist: FloatArray,
    ref: FloatArray,
    lim: FloatArray,
    noise: FloatArray,
    extra: FloatArray,
    rsum: FloatArray,
    peak: FloatArray,
    status: IntArray,
    when: IntArray,
    marks: IntArray,
    out: FloatArray,
    rec_obs: FloatArray,
    rec_u: FloatArray,
    scratch: FloatArray,
    idx: IntArray,
    reward: FloatArray,
    step0: int,
    steps: int,
) -> None:
    """``steps`` control steps (``step0`` to ``step0 + steps - 1``) of the N envs whose ``status`` is 0.

    ``ctrl`` the controller's state (:data:`~afsmc_gym.kernels.controllers.ControllerState`), ``plant`` the plant's
    (:data:`~afsmc_gym.kernels.plant.PlantArrays`, ``lim`` with ``max_torque`` at index 7; its ``u`` is the applied
    torque), ``peak`` (N, 2) the largest ``|u|``, all advanced in place. ``extra`` (N, 2) is added to the
    controller's torque and ``rsum`` (N,) sums the plant steps' rewards; either may be empty (none). At the end of
    control step ``s`` equal to ``marks[m]`` the indices go to ``out[m, i]`` as
    ``[IAE_1, IAE_2, ITAE_1, ITAE_2, ISV_1, ISV_2]``. When ``rec_obs`` (N, steps, 14) and ``rec_u`` (N, steps, 2)
    are not empty, row ``j`` gets the observation after step ``step0 + j`` and its torque.
    ``scratch`` (64,), ``idx`` (16,) and ``reward`` (N,) are scratch: the kernel allocates nothing (it is compiled
    without reference counting, see :mod:`afsmc_gym.kernels.controllers`)."""
    p, theta_e, omega_hat, theta_s, beta, bounds, parts = ctrl
    x, u, k, e, iae, itae, isv, dmid, obs = plant
    n = x.shape[0]
    substeps = int(lim[1])
    max_torque = lim[7]
    record = rec_obs.shape[0] > 0
    add = extra.shape[0] > 0
    sums = rsum.shape[0] > 0
    seen = scratch[0:OBS_DIM]
    uc = scratch[OBS_DIM : OBS_DIM + 2]
    w = scratch[OBS_DIM + 2 : OBS_DIM + 34]
    for i in range(n):
        if status[i] != RUNNING:
            continue
        o = obs[i]
        th, om, ts, bt, bnd, pt = theta_e[i], omega_hat[i], theta_s[i], beta[i], bounds[i], parts[i]
        for j in range(steps):
            for m in range(OBS_DIM):
                seen[m] = o[m]
            if noise.shape[0] > 0:
                nz = noise[i, j]
                for m in range(4):
                    seen[_X0 + m] = seen[_X0 + m] + nz[m]
                seen[_E0] = seen[_E0] - nz[0]
                seen[_E0 + 1] = seen[_E0 + 1] - nz[2]
                seen[_DE0] = seen[_DE0] - nz[1]
                seen[_DE0 + 1] = seen[_DE0 + 1] - nz[3]
            controller_env(kind, seen, p, th, om, ts, bt, bnd, uc, pt, w, idx)
            if not (math.isfinite(uc[0]) and math.isfinite(uc[1])):
                status[i] = NON_FINITE_TORQUE
                when[i] = step0 + j
                break
            for m in range(2):
                v = uc[m] + extra[i, m] if add else uc[m]
                if v > max_torque:
                    v = max_torque
                elif v < -max_torque:
                    v = -max_torque
                u[i, m] = v
                if abs(v) > peak[i, m]:
                    peak[i, m] = abs(v)
            if plant_env(i, plant, a, dist, ref, j * substeps, lim, reward):
                status[i] = DIVERGED
                when[i] = k[i]
                break
            if sums:
                rsum[i] += reward[i]
            s = step0 + j + 1
            for mk in range(marks.shape[0]):
                if marks[mk] == s:
                    row = out[mk, i]
                    row[0] = iae[i, 0]
                    row[1] = iae[i, 1]
                    row[2] = itae[i, 0]
                    row[3] = itae[i, 1]
                    row[4] = isv[i, 0]
                    row[5] = isv[i, 1]
            if record:
                for m in range(OBS_DIM):
                    rec_obs[i, j, m] = o[m]
                rec_u[i, j, 0] = u[i, 0]
                rec_u[i, j, 1] = u[i, 1]


class KernelController(Protocol):
    """What :class:`AgentPeriod` needs of a controller (:class:`~afsmc_gym.controllers.FuzzySMCController` is one):
    its law's kernel ``kind`` and its state as the kernels take it."""

    @property
    def kind(self) -> int: ...

    def kernel_state(self) -> ControllerState: ...


class AgentPeriod:
    """:func:`closed_loop` for one agent period of N envs with a held extra torque, no measurement noise and no
    recording (the residual envs' step): its scratch and output arrays allocated once.

    After :meth:`run`, ``status`` (N,) and ``when`` (N,) say how each env's period ended and ``rsum`` (N,) holds
    the sum of its plant steps' rewards."""

    def __init__(self, n: int) -> None:
        self.status = np.zeros(n, dtype=np.int64)
        self.when = np.zeros(n, dtype=np.int64)
        self.rsum = np.zeros(n)
        self._peak = np.zeros((n, 2))
        self._reward = np.zeros(n)
        self._scratch = np.zeros(64)
        self._idx = np.zeros(16, dtype=np.int64)
        self._noise = np.empty((0, 0, 4))
        self._marks = np.empty(0, dtype=np.int64)
        self._out = np.empty((0, 1, 6))
        self._rec_obs = np.empty((0, 0, OBS_DIM))
        self._rec_u = np.empty((0, 0, 2))
        # closed_loop's arguments after ``rsum``, in order (no marks, no recording)
        self._rest = (
            self._peak, self.status, self.when, self._marks, self._out, self._rec_obs, self._rec_u, self._scratch,
            self._idx, self._reward,
        )  # fmt: skip

    def run(
        self,
        controller: KernelController,
        plant: PlantArrays,
        a: FloatArray,
        lim: FloatArray,
        signals: tuple[FloatArray, FloatArray],
        extra: FloatArray,
        steps: int,
        active: NDArray[np.bool_] | None = None,
    ) -> None:
        """``steps`` control steps of ``controller`` (its state for N envs) on ``plant`` for the envs ``active``
        (all if None), with ``extra`` (N, 2) added to the controller's torque; ``signals`` is ``(dist, ref)``, and
        the arrays are as :func:`closed_loop` takes them."""
        if active is None:
            self.status.fill(RUNNING)
        else:
            np.copyto(self.status, np.where(active, RUNNING, HELD))
        self.when.fill(-1)
        self.rsum.fill(0.0)
        dist, ref = signals
        closed_loop(
            controller.kind, controller.kernel_state(), plant, a, dist, ref, lim, self._noise, extra, self.rsum,
            *self._rest, 0, steps,
        )  # fmt: skip
