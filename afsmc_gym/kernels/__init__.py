"""Compiled kernels (numba): the one implementation of the controllers' laws, the plant and the closed loop.

- :mod:`afsmc_gym.kernels.controllers`: one step of CSW, FSW and VUFSW over a batch of envs;
- :mod:`afsmc_gym.kernels.plant`: one control period of the plant (RK4) and the indices, for N envs;
- :mod:`afsmc_gym.kernels.loop`: a controller and the plant in closed loop for K steps.

Every kernel works on contiguous float64 arrays with an explicit batch axis and is compiled on first use, with
``cache=True`` so that a fresh process loads the compiled code from ``__pycache__`` (or numba's user-wide cache
for a read-only install) instead of recompiling; with no cache location at all the kernels compile in memory,
in every process (:mod:`afsmc_gym.kernels.jit`). numba alone checks a cached kernel against its own file only,
not against the files whose functions it inlines (the plant's :mod:`afsmc_gym.dynamics` in
:mod:`~afsmc_gym.kernels.plant` and :mod:`~afsmc_gym.kernels.loop`, the plant and the controllers in the loop);
:mod:`afsmc_gym.kernels.jit` stamps every kernel's cache with the contents of all of them.
"""

from __future__ import annotations

from afsmc_gym.kernels.controllers import CSW, FSW, VUFSW, controller_step

__all__ = ["CSW", "FSW", "VUFSW", "controller_step"]
