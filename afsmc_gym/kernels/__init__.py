"""Compiled kernels (numba): the one implementation of the controllers' laws, the plant and the closed loop.

- :mod:`afsmc_gym.kernels.controllers`: one step of CSW, FSW and VUFSW over a batch of envs.

Every kernel works on contiguous float64 arrays with an explicit batch axis and is compiled on first use, with
``cache=True`` so that a fresh process loads the compiled code from ``__pycache__`` instead of recompiling (where
that directory cannot be written numba compiles in memory, every process again).
"""

from __future__ import annotations

from afsmc_gym.kernels.controllers import CSW, FSW, VUFSW, controller_step

__all__ = ["CSW", "FSW", "VUFSW", "controller_step"]
