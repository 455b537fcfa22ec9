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
"""

from __future__ import annotations

__all__ = ["DDYD", "DE", "DYD", "OBS_DIM", "OBS_NAMES", "STATE", "YD", "E"]

OBS_NAMES: tuple[str, ...] = (
    "q1", "dq1", "q2", "dq2", "e1", "e2", "de1", "de2",
    "yd1", "yd2", "dyd1", "dyd2", "ddyd1", "ddyd2",
)  # fmt: skip
OBS_DIM = len(OBS_NAMES)
STATE = slice(0, 4)
E = slice(4, 6)
DE = slice(6, 8)
YD = slice(8, 10)
DYD = slice(10, 12)
DDYD = slice(12, 14)
