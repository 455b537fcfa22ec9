"""``jit``: numba's ``njit`` with its on-disk cache when there is somewhere to keep it, in memory otherwise.

``cache=True`` keeps the compiled code next to the source (``__pycache__``) or, where that is not writable (a
read-only install), in numba's user-wide cache directory (``NUMBA_CACHE_DIR`` overrides both). Where no cache
location can be used at all, numba refuses to decorate the function; :func:`jit` then compiles it without a
cache (every process compiles again, about a minute of the first call) and says so once.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numba

__all__ = ["jit"]

F = TypeVar("F", bound=Callable[..., Any])

_warned = False


def jit(**options: Any) -> Callable[[F], F]:
    """``numba.njit(**options)``, falling back to ``cache=False`` when no cache location is available."""

    def wrap(fn: F) -> F:
        global _warned
        try:
            return numba.njit(**options)(fn)  # type: ignore[no-any-return]
        except RuntimeError as exc:
            if not options.get("cache") or "cannot cache" not in str(exc):
                raise
            if not _warned:
                warnings.warn(
                    f"numba has nowhere to cache the compiled kernels ({exc}); they are compiled in memory, in every "
                    "process (set NUMBA_CACHE_DIR to a writable folder to keep them)",
                    RuntimeWarning,
                    stacklevel=2,
                )
                _warned = True
            return numba.njit(**{**options, "cache": False})(fn)  # type: ignore[no-any-return]

    return wrap
