"""``jit``: numba's ``njit`` with its on-disk cache when there is somewhere to keep it, in memory otherwise.

``cache=True`` keeps the compiled code next to the source (``__pycache__``) or, where that is not writable (a
read-only install), in numba's user-wide cache directory (``NUMBA_CACHE_DIR`` overrides both). Where no cache
location can be used at all, numba refuses to decorate the function; :func:`jit` then compiles it without a
cache (every process compiles again, about a minute of the first call) and says so once.

numba checks a cached kernel against its own file only, not against the files whose functions it inlines (the
plant's :mod:`afsmc_gym.dynamics` in the plant and loop kernels, the plant and the controllers in the loop), so a
change of :mod:`afsmc_gym.dynamics` alone would leave the old compiled plant in use, silently. The cache locators
below give the package's kernels a source stamp that covers every file a kernel can inline (:data:`KERNEL_SOURCES`,
by content): a change of any of them recompiles every kernel.
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any, TypeVar

import numba
from numba.core import caching

__all__ = ["jit"]

F = TypeVar("F", bound=Callable[..., Any])

_warned = False

_PACKAGE = Path(__file__).resolve().parents[1]
#: The files whose functions the package's kernels compile in (inlined or called), relative to the package.
KERNEL_SOURCES: tuple[str, ...] = (
    "dynamics.py",
    "kernels/controllers.py",
    "kernels/jit.py",
    "kernels/loop.py",
    "kernels/plant.py",
    "kernels/references.py",
)


@lru_cache(maxsize=1)
def sources_stamp() -> str:
    """The SHA-256 of :data:`KERNEL_SOURCES`' contents: part of every package kernel's cache stamp."""
    digest = hashlib.sha256()
    for name in KERNEL_SOURCES:
        digest.update(name.encode())
        digest.update((_PACKAGE / name).read_bytes())
    return digest.hexdigest()


def _ours(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(_PACKAGE)
    except OSError:
        return False


class _KernelSourcesStamp:
    """Mixin of a numba cache locator: the file's own stamp plus :func:`sources_stamp`, for the package's files."""

    def get_source_stamp(self) -> Any:
        return (super().get_source_stamp(), sources_stamp())  # type: ignore[misc]

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not _ours(py_file):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


class _UserProvided(_KernelSourcesStamp, caching.UserProvidedCacheLocator):
    pass


class _InTree(_KernelSourcesStamp, caching.InTreeCacheLocator):
    pass


class _UserWide(_KernelSourcesStamp, caching.UserWideCacheLocator):
    pass


# numba tries its locators in order (NUMBA_CACHE_DIR, then next to the source, then user-wide); ours go first, in
# the same order, and decline every file outside the package.
if _UserProvided not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes[0:0] = [_UserProvided, _InTree, _UserWide]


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
