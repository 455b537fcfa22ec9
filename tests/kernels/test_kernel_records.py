"""The kernels' records and layout (afsmc_gym/kernels/, afsmc_gym/observation.py): NamedTuples that the kernels take
as plain tuples, the observation layout from one object, and the closed loop split by law (the paper's controllers,
the references)."""

from __future__ import annotations

import numpy as np
import pytest

from afsmc_gym.controllers import make_controller
from afsmc_gym.kernels import controllers as kc
from afsmc_gym.kernels import loop, plant
from afsmc_gym.kernels.references import CTC, PD
from afsmc_gym.observation import DDYD, DE, DYD, LAYOUT, OBS_DIM, OBS_NAMES, STATE, YD, E


def test_the_layout_object_is_the_observation_slices() -> None:
    assert LAYOUT.dim == OBS_DIM == len(OBS_NAMES) == 14
    assert (LAYOUT.n_joints, LAYOUT.n_state) == (2, 4)
    for first, block in ((LAYOUT.state, STATE), (LAYOUT.e, E), (LAYOUT.de, DE), (LAYOUT.yd, YD)):
        assert first == block.start
    assert (LAYOUT.dyd, LAYOUT.ddyd) == (DYD.start, DDYD.start)
    assert OBS_NAMES[LAYOUT.e : LAYOUT.e + LAYOUT.n_joints] == ("e1", "e2")
    assert OBS_NAMES[LAYOUT.ddyd : LAYOUT.ddyd + LAYOUT.n_joints] == ("ddyd1", "ddyd2")
    assert OBS_NAMES[LAYOUT.state : LAYOUT.state + LAYOUT.n_state] == ("q1", "dq1", "q2", "dq2")


@pytest.mark.parametrize("name", ["CSW", "FSW", "VUFSW", "PD", "CTC"])
def test_kernel_state_is_a_named_record_of_the_controllers_own_arrays(name: str) -> None:
    ctrl = make_controller(name)
    ctrl.reset(num_envs=3)
    state = ctrl.kernel_state()
    assert isinstance(state, kc.ControllerState)
    assert state._fields == ("p", "theta_e", "omega_hat", "theta_s", "beta", "bounds", "parts")
    # the arrays themselves, not copies: a kernel advances them in place
    assert all(a is b for a, b in zip(state, ctrl.kernel_state(), strict=True))
    assert state.parts.shape == (3, 4, 2)


def test_plant_step_takes_the_record_or_a_plain_tuple_with_the_same_bits() -> None:
    rng = np.random.default_rng(2)
    n = 3

    def arrays() -> plant.PlantArrays:
        x = np.tile([1.0, 0.0, 1.0, 0.0], (n, 1)) + rng.uniform(-0.1, 0.1, (n, 4))
        two = [np.zeros((n, 2)) for _ in range(5)]
        two[0][:] = rng.uniform(-5, 5, (n, 2))  # the held torque
        return plant.PlantArrays(x, two[0], np.zeros(n, dtype=np.int64), *two[1:], np.zeros((n, 2)), np.zeros((n, 14)))

    rec = arrays()
    rng = np.random.default_rng(2)
    tup = tuple(arrays())
    dist = rng.uniform(-1, 1, (1, 6, 1))
    ref = rng.uniform(-1, 1, (2, 6, 1))
    lim = plant.limit_vector(1e-3, 1, 100.0, 1000.0, 1.0, 1e-4, 1e-3, 100.0)
    outs = []
    for st in (rec, tup):
        div, rew = np.zeros(n, dtype=bool), np.zeros(n)
        plant.plant_step(st, np.array([[3.1, 1.2, 0.9, 0.2]]), dist, ref, np.zeros(1, dtype=np.int64), lim,
                         np.ones(n, dtype=bool), div, rew)  # fmt: skip
        outs.append((st, rew))
    for a, b in zip(outs[0][0], outs[1][0], strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(outs[0][1], outs[1][1])
    assert outs[0][0].k.tolist() == [1, 1, 1]


def test_each_closed_loop_kernel_runs_its_own_laws() -> None:
    """``loop_kernel`` picks the paper's loop for CSW, FSW and VUFSW and the references' for PD and CTC; a kernel
    given a kind it does not hold raises instead of running another law."""
    for kind in (kc.CSW, kc.FSW, kc.VUFSW):
        assert loop.loop_kernel(kind) is loop.closed_loop
    for kind in (PD, CTC):
        assert loop.loop_kernel(kind) is loop.closed_loop_references
    ctrl = make_controller("CTC")
    ctrl.reset(num_envs=1)
    n = 1
    state = plant.PlantArrays(
        np.zeros((n, 4)), np.zeros((n, 2)), np.zeros(n, dtype=np.int64), *(np.zeros((n, 2)) for _ in range(5)),
        np.zeros((n, 14)),
    )  # fmt: skip
    inputs = loop.LoopInputs(
        np.zeros((1, 4)), np.zeros((1, 6, 1)), np.zeros((2, 6, 1)),
        plant.limit_vector(1e-3, 1, 100.0, 1000.0, 1.0, 1e-4, 1e-3, 100.0), np.empty((0, 0, 4)), np.empty((0, 2)),
        np.empty(0, dtype=np.int64),
    )  # fmt: skip
    outputs = loop.LoopOutputs(
        np.empty(0), np.zeros((n, 2)), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
        np.empty((0, n, 6)), np.empty((0, 0, 14)), np.empty((0, 0, 2)),
    )  # fmt: skip
    args = (
        tuple(ctrl.kernel_state()),
        tuple(state),
        tuple(inputs),
        tuple(outputs),
        tuple(loop.LoopScratch.allocate(n)),
    )
    with pytest.raises(ValueError, match="does not run that controller kind"):
        loop.closed_loop(ctrl.kind, *args, 0, 1)
    with pytest.raises(ValueError, match="does not run that controller kind"):
        loop.closed_loop_references(kc.VUFSW, *args, 0, 1)
