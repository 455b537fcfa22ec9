"""Layout of the ``TwoLinkTracking`` observation: what a controller may know, and nothing else.

Index | name  | meaning                               | unit
----- | ----- | ------------------------------------- | -----
0     | q1    | joint 1 angle                         | rad
1     | dq1   | joint 1 velocity                      | rad/s
2     | q2    | joint 2 angle                         | rad
3     | dq2   | joint 2 velocity                      | rad/s
4, 5  | e     | tracking error ``e = y_d - y``  (2.4) | rad
6, 7  | de    | error rate ``de = dy_d - dy``         | rad/s
8, 9  | y_d   | reference                             | rad
10, 11| dy_d  | reference rate                        | rad/s
12, 13| ddy_d | reference acceleration                | rad/s^2

The plant parameters, the disturbance and the time are not observed.

:data:`LAYOUT` is the same layout as one object of integers (the joint count, the state's length and every
block's first index): what the compiled kernels index with (:mod:`afsmc_gym.kernels`), so that no kernel writes
an offset as a literal.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = [
    "DDYD",
    "DE",
    "DYD",
    "LAYOUT",
    "N_JOINTS",
    "N_STATE",
    "OBS_DIM",
    "OBS_NAMES",
    "STATE",
    "YD",
    "E",
    "ObservationLayout",
]

#: The arm's joints (``y = [q1, q2]``, one torque each).
N_JOINTS = 2
#: The plant state's length, ``x = [q1, dq1, q2, dq2]``.
N_STATE = 2 * N_JOINTS

OBS_NAMES: tuple[str, ...] = (
    "q1", "dq1", "q2", "dq2", "e1", "e2", "de1", "de2",
    "yd1", "yd2", "dyd1", "dyd2", "ddyd1", "ddyd2",
)  # fmt: skip
OBS_DIM = len(OBS_NAMES)
STATE = slice(0, N_STATE)
E = slice(4, 6)
DE = slice(6, 8)
YD = slice(8, 10)
DYD = slice(10, 12)
DDYD = slice(12, 14)


class ObservationLayout(NamedTuple):
    """The observation's layout as integers: ``n_joints``, ``n_state`` (the state's length), ``dim`` (the
    observation's), and the first index of each block (``state``, ``e``, ``de``, ``yd``, ``dyd``, ``ddyd``; a
    joint block holds ``n_joints`` entries, joint ``j`` at ``first + j``)."""

    n_joints: int
    n_state: int
    dim: int
    state: int
    e: int
    de: int
    yd: int
    dyd: int
    ddyd: int


#: The layout of the observation (the slices above, as one object).
LAYOUT = ObservationLayout(
    n_joints=N_JOINTS,
    n_state=N_STATE,
    dim=OBS_DIM,
    state=STATE.start,
    e=E.start,
    de=DE.start,
    yd=YD.start,
    dyd=DYD.start,
    ddyd=DDYD.start,
)
