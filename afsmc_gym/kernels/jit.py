"""``jit``: numba's ``njit`` for the package's kernels: where their compiled code is kept, what CPU it is for, and
compiled twins of the numpy forms of the physics.

**Where the compiled code is kept.** ``cache=True`` keeps it, in order of preference, in ``NUMBA_CACHE_DIR`` (when
set), next to the source (``__pycache__``), or, where that is not writable (a wheel installed system-wide), in
:func:`user_cache_dir` (``$XDG_CACHE_HOME/afsmc-gym/numba``, by default ``~/.cache/afsmc-gym/numba``). Where no
location can be used at all, numba refuses to decorate the function; :func:`jit` then compiles it without a cache
(every process compiles again) and says so once.

numba checks a cached kernel against its own file only, not against the files whose functions it inlines (the
plant's :mod:`afsmc_gym.dynamics` in the plant and loop kernels, the plant and the controllers in the loop), so a
change of :mod:`afsmc_gym.dynamics` alone would leave the old compiled plant in use, silently. The cache locators
below give the package's kernels a source stamp that covers every file a kernel can inline (:data:`KERNEL_SOURCES`,
by content): a change of any of them recompiles every kernel.

**What CPU.** numba compiles for the host CPU (here AVX-512). Without ``fastmath`` it emits no fused multiply-add,
and the kernels' arithmetic is element by element, so the target changes the speed, not the bits: compiled for
numba's generic x86-64 target (``NUMBA_CPU_NAME=generic``, SSE2) the regression references come out bit for bit
the same (``docs/performance.md``). What does differ between x86-64 machines is the C library's ``exp``, ``sin``
and ``cos`` (glibc picks an FMA or a plain variant by CPU): here, the kernels' ``exp`` (the variable universe).
numba keys every cache entry by the CPU name and features it
was compiled for, so code for two targets never mixes in one cache.

**The first compilation** of a kernel in a process (not a load from the cache) logs one line, once per process:
``afsmc-gym: compiling kernels once (cached in ...)`` (logger ``afsmc_gym.kernels``, level WARNING, so that it
shows without any logging set up).

**Compiled twins.** The physics is written once, as numpy forms in :mod:`afsmc_gym.dynamics` (``sincos``, the
accelerations, RK4 by components). :func:`twin` compiles the same code for the kernels as numba functions inlined
at numba's IR level (``inline="always"``): inlining ``register_jitable`` overloads instead (numba's generic
route) retypes every inlined copy and made the plant kernel take 25 s to compile, against about 1 s this way
(``docs/performance.md``). A twin reads its globals from its module at compile time, with every function that has
a twin replaced by its twin, so a function swapped into :mod:`afsmc_gym.dynamics` before the kernels compile (as
``tests/sim/test_regression.py`` does with libm's sine) is the one they compile.
"""

from __future__ import annotations

import hashlib
import logging
import os
import types
import warnings
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any, TypeVar

import numba
from numba.core import caching, event

__all__ = ["KERNEL_SOURCES", "jit", "twin", "user_cache_dir"]

F = TypeVar("F", bound=Callable[..., Any])

log = logging.getLogger("afsmc_gym.kernels")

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
    "kernels/warmup.py",
    "observation.py",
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


def user_cache_dir() -> Path:
    """The cache of a read-only install: ``$XDG_CACHE_HOME/afsmc-gym/numba`` (``~/.cache/afsmc-gym/numba``)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "afsmc-gym" / "numba"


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
    """The package's own user-wide folder (:func:`user_cache_dir`), for a package directory that is read-only."""

    def __init__(self, py_func: Any, py_file: str) -> None:
        super().__init__(py_func, py_file)
        self._cache_path = str(user_cache_dir() / self.get_suitable_cache_subpath(py_file))


# numba tries its locators in order (NUMBA_CACHE_DIR, then next to the source, then user-wide); ours go first, in
# the same order, and decline every file outside the package.
if _UserProvided not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes[0:0] = [_UserProvided, _InTree, _UserWide]


# ---------------------------------------------------------------------------------------------- first compilation
_announced = False


def _cache_path(dispatcher: Any) -> str | None:
    impl = getattr(getattr(dispatcher, "_cache", None), "_impl", None)
    locator = getattr(impl, "locator", None)
    return None if locator is None else str(locator.get_cache_path())


class _FirstCompile(event.Listener):
    """Logs one line at the first compilation of one of the package's kernels in the process."""

    def on_start(self, ev: event.Event) -> None:
        global _announced
        if _announced:
            return
        dispatcher = ev.data["dispatcher"]
        code = getattr(getattr(dispatcher, "py_func", None), "__code__", None)
        if code is None or not _ours(code.co_filename):
            return
        _announced = True
        where = _cache_path(dispatcher)
        log.warning(
            "afsmc-gym: compiling kernels once (%s)",
            f"cached in {where}" if where else "no cache location: compiled in memory, in every process",
        )

    def on_end(self, ev: event.Event) -> None:
        pass


event.register("numba:compile", _FirstCompile())


# -------------------------------------------------------------------------------------------------------- jit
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


# -------------------------------------------------------------------------------------------------------- twins
#: ``id(original) -> (original, twin)`` of every compiled twin.
_TWINS: dict[int, tuple[Any, Any]] = {}


class _TwinGlobals(dict[str, Any]):
    """The globals of a twin: its module's, read when numba reads them (at compile time), with every function that
    has a twin replaced by its twin."""

    def __init__(self, module_globals: dict[str, Any]) -> None:
        super().__init__()
        self._module = module_globals

    def __missing__(self, name: str) -> Any:
        value = self._module[name]
        hit = _TWINS.get(id(value))
        return hit[1] if hit is not None and hit[0] is value else value


def twin(fn: Callable[..., Any]) -> Any:
    """The compiled twin of the numpy-form function ``fn``: numba's ``njit(inline="always", error_model="numpy")``
    of the same code, whose calls of other twinned functions go to their twins (twin the callees first). Use it
    from compiled code only (inlined there; it has no cache of its own)."""
    hit = _TWINS.get(id(fn))
    if hit is not None and hit[0] is fn:
        return hit[1]
    py = types.FunctionType(fn.__code__, _TwinGlobals(fn.__globals__), fn.__name__, fn.__defaults__, fn.__closure__)
    py.__qualname__ = fn.__qualname__
    py.__module__ = fn.__module__
    py.__doc__ = fn.__doc__
    compiled = numba.njit(inline="always", error_model="numpy")(py)
    _TWINS[id(fn)] = (fn, compiled)
    return compiled
