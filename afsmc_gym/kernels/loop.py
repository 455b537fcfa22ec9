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

The kernel's arguments are five records besides ``kind`` and the step range: the controller's state
(:class:`~afsmc_gym.kernels.controllers.ControllerState`), the plant's (:class:`~afsmc_gym.kernels.plant.PlantArrays`),
what the call reads (:class:`LoopInputs`), what it writes (:class:`LoopOutputs`) and its scratch
(:class:`LoopScratch`). Each is passed as ``tuple(record)``, as the plant kernels take theirs (numba types a
NamedTuple argument in Python at every call, a plain tuple in C), and named again inside.

The plant is :func:`~afsmc_gym.kernels.plant.plant_env` (the plant kernel's per-env path, with
:func:`~afsmc_gym.dynamics.sincos` for ``sin q2``, ``cos q2``), inlined here. numba alone would check the on-disk
cache of :func:`closed_loop` against this file only, not against the files it inlines (:mod:`afsmc_gym.kernels.plant`,
:mod:`afsmc_gym.kernels.controllers`, :mod:`afsmc_gym.dynamics`); :mod:`afsmc_gym.kernels.jit` stamps it with all of
them, so a change of any recompiles it.
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol

import numpy as np

from afsmc_gym.kernels.controllers import KERNEL_OPTIONS, N_ACTIVE, N_SCRATCH, ControllerState, fuzzy_env, reference_law
from afsmc_gym.kernels.jit import jit
from afsmc_gym.kernels.plant import PlantArrays, plant_env
from afsmc_gym.kernels.references import REFERENCE_KIND0
from afsmc_gym.observation import LAYOUT
from afsmc_gym.typing import ArrayTuple, BoolArray, FloatArray, IntArray

__all__ = [
    "HELD",
    "N_LOOP_SCRATCH",
    "RUNNING",
    "AgentPeriod",
    "KernelController",
    "LoopInputs",
    "LoopOutputs",
    "LoopScratch",
    "closed_loop",
    "closed_loop_references",
    "loop_kernel",
]

# The observation's layout (:mod:`afsmc_gym.observation`), as compile-time constants.
_X0, _E0, _DE0, _OBS = LAYOUT.state, LAYOUT.e, LAYOUT.de, LAYOUT.dim
_NJ, _NX = LAYOUT.n_joints, LAYOUT.n_state

#: ``status`` values: still running, ended by a non-finite torque, ended by a plant divergence.
RUNNING, NON_FINITE_TORQUE, DIVERGED = 0, 1, 2
#: ``status`` of an env that a call must not advance (it ended and waits for its reset).
HELD = 3
#: The length of :attr:`LoopScratch.w`: the observation the controller sees, its torque, the laws' scratch.
N_LOOP_SCRATCH = LAYOUT.dim + LAYOUT.n_joints + N_SCRATCH


class LoopInputs(NamedTuple):
    """What :func:`closed_loop` reads: the plant coefficients ``a`` (1, 4) or (N, 4), the signal tables ``dist``
    and ``ref`` (module docstring), the plant kernel's limits ``lim`` (``max_torque`` at index 7), the
    measurement ``noise`` (N, steps, 4) or empty (none), the ``extra`` torque (N, 2) or empty (none), and the
    ``marks`` (the control steps, counted from 0, at whose end the indices are copied out)."""

    a: FloatArray
    dist: FloatArray
    ref: FloatArray
    lim: FloatArray
    noise: FloatArray
    extra: FloatArray
    marks: IntArray


class LoopOutputs(NamedTuple):
    """What :func:`closed_loop` writes, per env: ``rsum`` (N,) the sum of the plant steps' rewards (or empty:
    none), ``peak`` (N, 2) the largest ``|u|``, ``status`` (N,) and ``when`` (N,) how its run ended (read too: only
    the envs whose ``status`` is :data:`RUNNING` advance), ``out`` (M, N, 6) the indices at the marks
    ``[IAE_1, IAE_2, ITAE_1, ITAE_2, ISV_1, ISV_2]``, and the traces ``rec_obs`` (N, steps, 14) and ``rec_u``
    (N, steps, 2), or empty (no recording)."""

    rsum: FloatArray
    peak: FloatArray
    status: IntArray
    when: IntArray
    out: FloatArray
    rec_obs: FloatArray
    rec_u: FloatArray


class LoopScratch(NamedTuple):
    """The scratch of :func:`closed_loop` (it allocates nothing: it is compiled without reference counting, see
    :mod:`afsmc_gym.kernels.controllers`): ``w`` (:data:`N_LOOP_SCRATCH`,), ``idx`` (16,) and ``reward`` (N,)."""

    w: FloatArray
    idx: IntArray
    reward: FloatArray

    @classmethod
    def allocate(cls, n: int) -> LoopScratch:
        """The scratch of a call on ``n`` envs."""
        return cls(np.zeros(N_LOOP_SCRATCH), np.zeros(N_ACTIVE, dtype=np.int64), np.zeros(n))


# The loop, written once (:func:`_loop_body`), is compiled as two kernels that differ in the law they inline (the
# global ``_law``, bound per kernel): :func:`closed_loop` with the paper's three laws
# (:func:`~afsmc_gym.kernels.controllers.fuzzy_env`) and :func:`closed_loop_references` with the references'
# (:func:`~afsmc_gym.kernels.controllers.reference_law`), so that an evaluation of the paper's controllers
# compiles no reference law: with both in one kernel its compilation took about 1.45 times as long (numba's IR
# inliner is superlinear in the inlined code, numba issue 8989). ``_KINDS`` is the range of kinds a kernel runs.
_law: Callable[..., None] = fuzzy_env
_KINDS: tuple[int, int] = (0, REFERENCE_KIND0)


def _loop_body(
    kind: int,
    ctrl_arrays: ArrayTuple,
    plant_arrays: ArrayTuple,
    inputs_arrays: ArrayTuple,
    outputs_arrays: ArrayTuple,
    scratch_arrays: ArrayTuple,
    step0: int,
    steps: int,
) -> None:
    """``steps`` control steps (``step0`` to ``step0 + steps - 1``) of the N envs whose ``status`` is 0.

    The records, each as ``tuple(record)``: the controller's state (:class:`~afsmc_gym.kernels.controllers
    .ControllerState`) and the plant's (:class:`~afsmc_gym.kernels.plant.PlantArrays`, its ``u`` the applied
    torque), advanced in place; :class:`LoopInputs` (``extra``, if not empty, is added to the controller's
    torque); :class:`LoopOutputs` (at the end of control step ``s`` equal to ``marks[m]`` the indices go to
    ``out[m, i]``; when ``rec_obs`` and ``rec_u`` are not empty, row ``j`` gets the observation after step
    ``step0 + j`` and its torque); :class:`LoopScratch`."""
    if kind < _KINDS[0] or kind >= _KINDS[1]:
        raise ValueError("this closed-loop kernel does not run that controller kind: see loop_kernel(kind)")
    ctrl = ControllerState(*ctrl_arrays)
    plant = PlantArrays(*plant_arrays)
    inputs = LoopInputs(*inputs_arrays)
    outputs = LoopOutputs(*outputs_arrays)
    scratch = LoopScratch(*scratch_arrays)
    p, theta_e, omega_hat, theta_s = ctrl.p, ctrl.theta_e, ctrl.omega_hat, ctrl.theta_s
    beta, bounds, parts = ctrl.beta, ctrl.bounds, ctrl.parts
    u, k, iae, itae, isv, obs = plant.u, plant.k, plant.iae, plant.itae, plant.isv, plant.obs
    a, dist, ref, lim, noise, extra, marks = inputs
    rsum, peak, status, when, out, rec_obs, rec_u = outputs
    idx, reward = scratch.idx, scratch.reward
    n = plant.x.shape[0]
    substeps = int(lim[1])
    max_torque = lim[7]
    record = rec_obs.shape[0] > 0
    add = extra.shape[0] > 0
    sums = rsum.shape[0] > 0
    seen = scratch.w[0:_OBS]
    uc = scratch.w[_OBS : _OBS + _NJ]
    w = scratch.w[_OBS + _NJ : _OBS + _NJ + N_SCRATCH]
    for i in range(n):
        if status[i] != RUNNING:
            continue
        o = obs[i]
        th, om, ts, bt, bnd, pt = theta_e[i], omega_hat[i], theta_s[i], beta[i], bounds[i], parts[i]
        for j in range(steps):
            for m in range(_OBS):
                seen[m] = o[m]
            if noise.shape[0] > 0:
                nz = noise[i, j]
                for m in range(_NX):
                    seen[_X0 + m] = seen[_X0 + m] + nz[m]
                for m in range(_NJ):  # e = y_d - q and de = dy_d - dq: the noise of q_m and dq_m, negated
                    seen[_E0 + m] = seen[_E0 + m] - nz[2 * m]
                    seen[_DE0 + m] = seen[_DE0 + m] - nz[2 * m + 1]
            _law(kind, seen, p, th, om, ts, bt, bnd, uc, pt, w, idx)
            if not (math.isfinite(uc[0]) and math.isfinite(uc[1])):
                status[i] = NON_FINITE_TORQUE
                when[i] = step0 + j
                break
            for m in range(_NJ):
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
                    for m in range(_NJ):
                        row[m] = iae[i, m]
                        row[_NJ + m] = itae[i, m]
                        row[2 * _NJ + m] = isv[i, m]
            if record:
                for m in range(_OBS):
                    rec_obs[i, j, m] = o[m]
                for m in range(_NJ):
                    rec_u[i, j, m] = u[i, m]


def _loop_kernel(name: str, law: Any, kinds: tuple[int, int]) -> Any:
    """:func:`_loop_body` compiled as the kernel ``name`` with the law ``law`` for the kinds ``kinds``: a copy of
    the function with its own globals (this module's, with ``_law`` and ``_KINDS`` bound) and its own name (numba
    keeps a cache file per name)."""
    scope = {**globals(), "_law": law, "_KINDS": kinds}
    fn = types.FunctionType(_loop_body.__code__, scope, name, _loop_body.__defaults__, _loop_body.__closure__)
    fn.__qualname__ = name
    fn.__module__ = __name__
    fn.__doc__ = _loop_body.__doc__
    fn.__annotations__ = dict(_loop_body.__annotations__)
    return jit(**KERNEL_OPTIONS, error_model="numpy")(fn)


#: The closed loop of the paper's controllers (CSW, FSW, VUFSW): :func:`_loop_body` with their laws.
closed_loop = _loop_kernel("closed_loop", fuzzy_env, (0, REFERENCE_KIND0))
#: The closed loop of the model-based references (PD, CTC): :func:`_loop_body` with their laws.
closed_loop_references = _loop_kernel("closed_loop_references", reference_law, (REFERENCE_KIND0, 1 << 30))


def loop_kernel(kind: int) -> Any:
    """The closed-loop kernel that runs controller ``kind``: :data:`closed_loop` or :data:`closed_loop_references`."""
    return closed_loop_references if kind >= REFERENCE_KIND0 else closed_loop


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
        self._noise = np.empty((0, 0, _NX))
        self._marks = np.empty(0, dtype=np.int64)
        outputs = LoopOutputs(
            rsum=self.rsum,
            peak=np.zeros((n, _NJ)),
            status=self.status,
            when=self.when,
            out=np.empty((0, 1, 3 * _NJ)),
            rec_obs=np.empty((0, 0, _OBS)),
            rec_u=np.empty((0, 0, _NJ)),
        )
        # the records' tuples, built once (closed_loop takes plain tuples)
        self._outputs = tuple(outputs)
        self._scratch = tuple(LoopScratch.allocate(n))

    def run(
        self,
        controller: KernelController,
        plant: PlantArrays,
        a: FloatArray,
        lim: FloatArray,
        signals: tuple[FloatArray, FloatArray],
        extra: FloatArray,
        steps: int,
        active: BoolArray | None = None,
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
        inputs = (a, dist, ref, lim, self._noise, extra, self._marks)  # LoopInputs, as a plain tuple
        loop_kernel(controller.kind)(
            controller.kind,
            tuple(controller.kernel_state()),
            tuple(plant),
            inputs,
            self._outputs,
            self._scratch,
            0,
            steps,
        )
