"""The single envs' ``info``: a ``dict`` that deep-copies its float64 arrays with one ``ndarray.copy`` each.

SB3's ``DummyVecEnv`` deep-copies every step's ``info`` (``copy.deepcopy``). Through the generic protocol a small
numpy array costs about six times its ``copy`` there, so the seven arrays of the residual env's ``info`` cost
more to deep-copy than its compiled agent period takes to run. :class:`StepInfo` is a plain ``dict`` in every
other respect (same keys, same values) and its deep copy is the same as ``copy.deepcopy`` of that dict: immutable
values shared, float64 arrays copied with ``ndarray.copy`` (what ``ndarray.__deepcopy__`` does for them), the same
object twice copied once (the memo), anything else deep-copied as usual.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

__all__ = ["StepInfo"]

#: Values a deep copy shares: immutable.
_IMMUTABLE = frozenset({bool, int, float, str, type(None)})
_FLOAT64 = np.dtype(np.float64)


class StepInfo(dict[str, Any]):
    """An ``info`` dict with a fast deep copy (see the module); pickled as a plain ``dict``."""

    __slots__ = ()

    def __deepcopy__(self, memo: dict[int, Any]) -> StepInfo:
        out = StepInfo(self)  # immutable values shared; the others replaced below
        memo[id(self)] = out
        for key, value in self.items():
            cls = type(value)
            if cls is np.ndarray and value.dtype is _FLOAT64:
                new = memo.get(id(value))
                if new is None:
                    new = memo[id(value)] = value.copy()
                out[key] = new
            elif cls not in _IMMUTABLE:
                out[key] = copy.deepcopy(value, memo)
        return out

    def __reduce__(self) -> tuple[Any, ...]:
        return (dict, (dict(self),))
