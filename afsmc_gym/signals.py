"""Reference trajectories and disturbances: small, vectorised objects the env is configured with.

The paper's scenario (section 5) uses ``y_d1 = y_d2 = sin t`` (:class:`Sinusoid`) and ``d1 = d2 = square(2 pi t)``
(:class:`SquareWave`, MATLAB's ``square``: +1 on ``[k, k + 1/2)``, -1 on ``[k + 1/2, k + 1)``, never 0).

Every signal has two joints. Parameters broadcast: a scalar applies to both joints, a length-2 sequence gives one
value per joint, and an array of shape ``(N, 2)`` gives one signal per environment of a batch. ``value(t)`` takes
a time (or an array of times) and returns shape ``t.shape + (2,)`` (or ``(N, 2)`` for batched parameters).

Disturbances: :class:`SquareWave`, :class:`Sinusoid`, :class:`Step`, :class:`NoiseSignal` (seeded uniform noise held
over intervals), :class:`Zero`, :class:`CallableSignal`; by config with :func:`signal_from_config` (kinds "square",
"sine", "step", "noise", "zero").

Sines and cosines come from :func:`afsmc_gym.dynamics.sincos` (fdlibm's algorithm as plain IEEE arithmetic, the
plant's own sine), not from ``np.sin``/``np.cos``: numpy's float64 sine calls the C library, and glibc picks its
implementation by CPU (an FMA variant where FMA and AVX2 are usable, an SSE2 one elsewhere) that differ in the last
bit on about 0.07 % of the paper's grid, which CSW's ``sign(s)`` switching carries to 1e-10 of its 100 s indices.
With ``sincos`` the reference tables are the same bits on every x86-64 machine (``docs/reproducibility.md``).

Piecewise-constant signals (square wave, step, noise) are evaluated by the env at the midpoint of each plant step,
computed from the integer step index, so a step never straddles an edge by round-off: see
:meth:`Signal.edges_aligned`.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike

from afsmc_gym.dynamics import sincos
from afsmc_gym.typing import FloatArray, IntArray
from afsmc_gym.validation import is_whole_multiple

__all__ = [
    "BLOCK",
    "CallableReference",
    "CallableSignal",
    "NoiseSignal",
    "Reference",
    "Signal",
    "Sinusoid",
    "SquareWave",
    "Step",
    "Zero",
    "as_seeds",
    "block_uniform",
    "paper_disturbance",
    "paper_reference",
    "reference_from_config",
    "signal_from_config",
    "sin_cos",
]


def _per_joint(name: str, value: ArrayLike, *, positive: bool = False, nonnegative: bool = False) -> FloatArray:
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be a number, a pair (one per joint) or shape (N, 2) of numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a number, a pair (one per joint) or shape (N, 2) of numbers, got {value!r}"
        ) from None
    if arr.ndim == 0:
        arr = np.full(2, float(arr))
    elif arr.shape[-1] != 2 or arr.ndim > 2:
        raise ValueError(f"{name} must be a scalar, a pair (one per joint) or shape (N, 2); got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{name} must be > 0, got {arr.tolist()}")
    if nonnegative and np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0, got {arr.tolist()}")
    return arr


def _sincos_kernel(x: FloatArray, s: FloatArray, c: FloatArray) -> None:
    for i in range(x.size):
        s[i], c[i] = sincos(x[i])


try:  # compiled once into the package's cache (the same bits as sincos's numpy form, about 8x np.sin's speed)
    _sincos_loop = numba.njit(cache=True, error_model="numpy")(_sincos_kernel)
except RuntimeError:  # no cache location (a read-only install without NUMBA_CACHE_DIR): compiled in memory
    _sincos_loop = numba.njit(error_model="numpy")(_sincos_kernel)


def sin_cos(arg: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``(sin arg, cos arg)`` element by element, by :func:`afsmc_gym.dynamics.sincos` compiled over the flattened
    array: the same bits as ``sincos``'s numpy form on every machine (no libm call), each of ``arg``'s shape."""
    a = np.asarray(arg, dtype=np.float64)
    flat = np.ascontiguousarray(a).reshape(-1)
    s, c = np.empty_like(flat), np.empty_like(flat)
    _sincos_loop(flat, s, c)
    return s.reshape(a.shape), c.reshape(a.shape)


def _times(t: ArrayLike) -> FloatArray:
    return np.asarray(t, dtype=np.float64)[..., None]


def _grid(values: ArrayLike, b: int) -> FloatArray:
    """Values at ``b`` times queried as shape ``(b, 1)``, as ``(b, R, 2)``."""
    arr = np.asarray(values, dtype=np.float64)
    return arr.reshape(b, -1, 2)


class Signal(ABC):
    """A two-joint signal of time. Subclasses implement :meth:`value`."""

    #: True when the signal is constant between edges; the env then samples it at plant-step midpoints.
    piecewise_constant: bool = False

    @abstractmethod
    def value(self, t: ArrayLike) -> FloatArray:
        """The signal at time(s) ``t`` (s), shape ``t.shape + (2,)``."""

    def edges_aligned(self, h: float) -> bool:
        """Whether every discontinuity falls on a multiple of the plant step ``h`` (always true if smooth)."""
        return True

    def grid_value(self, times: FloatArray) -> FloatArray:
        """Every parameter row at each of the 1-D ``times``: shape ``(B, R, 2)`` (``R = 1`` for a shared signal,
        ``N`` for one per env). Element for element the numbers of :meth:`value`; the envs' tables use it."""
        return _grid(self.value(np.asarray(times, dtype=np.float64)[:, None]), len(times))

    def __call__(self, t: ArrayLike) -> FloatArray:
        return self.value(t)


class Reference(ABC):
    """A reference trajectory with its first two derivatives (the sliding surface needs dy_d; eq. 2.7 ddy_d)."""

    @abstractmethod
    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y_d, dy_d, ddy_d)`` at time(s) ``t``, each of shape ``t.shape + (2,)``."""

    def grid_evaluate(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`evaluate` for every parameter row at each of the 1-D ``times``, each ``(B, R, 2)`` (see
        :meth:`Signal.grid_value`)."""
        b = len(times)
        yd, dyd, ddyd = self.evaluate(np.asarray(times, dtype=np.float64)[:, None])
        return _grid(yd, b), _grid(dyd, b), _grid(ddyd, b)


class Sinusoid(Signal, Reference):
    """``A sin(w t + phi) + c`` per joint; ``frequency`` w in rad/s. Also usable as a reference.

    The sine and cosine are :func:`~afsmc_gym.dynamics.sincos` (at most 1 ulp from glibc's for ``|w t + phi| <
    1.6e6``; the same bits on every machine), compiled by :func:`sin_cos`, so the tables do not depend on the C
    library the process loaded.
    """

    def __init__(
        self,
        amplitude: ArrayLike = 1.0,
        frequency: ArrayLike = 1.0,
        phase: ArrayLike = 0.0,
        offset: ArrayLike = 0.0,
    ) -> None:
        self.amplitude = _per_joint("amplitude", amplitude)
        self.frequency = _per_joint("frequency", frequency, nonnegative=True)
        self.phase = _per_joint("phase", phase)
        self.offset = _per_joint("offset", offset)

    def value(self, t: ArrayLike) -> FloatArray:
        return self.amplitude * sin_cos(self.frequency * _times(t) + self.phase)[0] + self.offset

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        arg = self.frequency * _times(t) + self.phase
        s, c = sin_cos(arg)
        w = self.frequency
        return self.amplitude * s + self.offset, self.amplitude * w * c, -self.amplitude * w * w * s

    def __repr__(self) -> str:
        return (
            f"Sinusoid(amplitude={self.amplitude.tolist()}, frequency={self.frequency.tolist()}, "
            f"phase={self.phase.tolist()}, offset={self.offset.tolist()})"
        )


class SquareWave(Signal):
    """MATLAB's ``A * square(2 pi (t - shift) / period, 100 * duty)``.

    +A on ``[shift + k P, shift + k P + duty P)`` and -A on the rest of each period, never 0. The paper's
    disturbance is ``SquareWave(amplitude=1, period=1)``.
    """

    piecewise_constant = True

    def __init__(
        self, amplitude: ArrayLike = 1.0, period: ArrayLike = 1.0, shift: ArrayLike = 0.0, duty: float = 0.5
    ) -> None:
        self.amplitude = _per_joint("amplitude", amplitude)
        self.period = _per_joint("period", period, positive=True)
        self.shift = _per_joint("shift", shift)
        if not 0.0 < float(duty) < 1.0:
            raise ValueError(f"duty must be in (0, 1), got {duty!r}")
        self.duty = float(duty)

    def value(self, t: ArrayLike) -> FloatArray:
        cycles = (_times(t) - self.shift) / self.period
        frac = cycles - np.floor(cycles)
        return np.where(frac < self.duty, self.amplitude, -self.amplitude)

    def edges_aligned(self, h: float) -> bool:
        return all(
            is_whole_multiple(float(p), h)
            and is_whole_multiple(float(p) * self.duty, h)
            and is_whole_multiple(float(s), h)
            for p, s in zip(*(x.ravel() for x in np.broadcast_arrays(self.period, self.shift)), strict=True)
        )

    def __repr__(self) -> str:
        return (
            f"SquareWave(amplitude={self.amplitude.tolist()}, period={self.period.tolist()}, "
            f"shift={self.shift.tolist()}, duty={self.duty})"
        )


class Step(Signal):
    """``0`` before ``time`` and ``amplitude`` from ``time`` on."""

    piecewise_constant = True

    def __init__(self, amplitude: ArrayLike = 1.0, time: ArrayLike = 0.0) -> None:
        self.amplitude = _per_joint("amplitude", amplitude)
        self.time = _per_joint("time", time)

    def value(self, t: ArrayLike) -> FloatArray:
        return np.where(_times(t) >= self.time, self.amplitude, 0.0 * self.amplitude)

    def edges_aligned(self, h: float) -> bool:
        return all(is_whole_multiple(float(x), h) for x in self.time.ravel())

    def __repr__(self) -> str:
        return f"Step(amplitude={self.amplitude.tolist()}, time={self.time.tolist()})"


#: Intervals (or control steps) per generator block.
BLOCK = 4096


def as_seeds(name: str, seed: Any) -> IntArray:
    """``seed`` as int64: an integer >= 0 or one per env (shape ``(N,)``); errors name ``name``."""
    arr = np.asarray(seed)
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
        raise TypeError(f"{name} must be an integer or an array of integers, got {seed!r}")
    if arr.ndim > 1:
        raise ValueError(f"{name} must be a scalar or have shape (N,), got shape {arr.shape}")
    if np.any(arr < 0):
        raise ValueError(f"{name} must be >= 0, got {arr.tolist()}")
    return arr.astype(np.int64)


def block_uniform(seed: int, stream: int, block: int, size: int = BLOCK) -> FloatArray:
    """``size`` uniform draws on [0, 1) of block ``block`` of stream ``stream`` of ``seed`` (deterministic)."""
    return np.random.default_rng([int(seed), int(stream), int(block)]).random(size)


class NoiseSignal(Signal):
    """Piecewise-constant noise: on ``[j T, (j + 1) T)`` joint ``c`` holds ``A_c (2 U_j - 1)``, ``U_j ~ U[0, 1)``.

    ``amplitude`` A and ``interval`` T broadcast like every signal's parameters (a scalar, one per joint, or
    shape ``(N, 2)`` for one signal per env); ``seed`` is an integer or one per env (shape ``(N,)``). ``U_j`` is
    the ``j mod BLOCK``-th draw of :func:`block_uniform` ``(seed, joint, j // BLOCK)``, so the value at a time
    depends only on the seed, the joint and the interval index. Times before 0 take the first interval's value.
    """

    piecewise_constant = True

    def __init__(self, amplitude: ArrayLike = 1.0, interval: ArrayLike = 0.5, seed: Any = 0) -> None:
        self.amplitude = _per_joint("amplitude", amplitude)
        self.interval = _per_joint("interval", interval, positive=True)
        self.seed = as_seeds("seed", seed)
        rows = {a.shape[0] for a in (self.amplitude, self.interval) if a.ndim == 2}
        if self.seed.ndim == 1:
            rows.add(self.seed.shape[0])
        if len(rows) > 1:
            raise ValueError(f"amplitude, interval and seed must agree on the number of envs, got {sorted(rows)}")
        self.rows = rows.pop() if rows else 0  # 0: one shared signal
        n = max(self.rows, 1)
        self._seed_rows = np.broadcast_to(self.seed, (n,)) if self.seed.ndim else np.full(n, int(self.seed))
        # Hot path (the vector env: one time per env): the current block of every (env, joint).
        self._blk = np.full((n, 2), -1, dtype=np.int64)
        self._vals = np.zeros((n, 2, BLOCK))
        self._cache: dict[tuple[int, int, int], FloatArray] = {}

    def _uniform_grid(self, j: IntArray) -> FloatArray:
        """Draws for ``j`` of shape ``(n, 2)``: row r is env r (or the shared signal), column c is joint c."""
        blk = j // BLOCK
        stale = blk != self._blk
        if stale.any():
            for r, c in np.argwhere(stale).tolist():
                self._vals[r, c] = block_uniform(self._seed_rows[r], c, blk[r, c])
                self._blk[r, c] = blk[r, c]
        n = j.shape[0]
        return self._vals[np.arange(n)[:, None], np.arange(2)[None, :], j - blk * BLOCK]

    def _uniform_any(self, j: IntArray, rows: IntArray, cols: IntArray) -> FloatArray:
        blk = j // BLOCK
        out = np.empty(j.shape)
        keys = np.stack([rows.ravel(), cols.ravel(), blk.ravel()], axis=1)
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        flat_off = (j - blk * BLOCK).ravel()
        flat = out.reshape(-1)
        for u, (r, c, b) in enumerate(uniq.tolist()):
            key = (int(self._seed_rows[r]), c, b)
            vals = self._cache.get(key)
            if vals is None:
                if len(self._cache) > 64:
                    self._cache.clear()
                vals = self._cache[key] = block_uniform(*key)
            sel = inverse == u
            flat[sel] = vals[flat_off[sel]]
        return out

    def value(self, t: ArrayLike) -> FloatArray:
        tt = np.asarray(t, dtype=np.float64)[..., None]
        j = np.maximum(np.floor(tt / self.interval), 0.0).astype(np.int64)
        if self.rows:
            j = np.broadcast_to(j, np.broadcast_shapes(j.shape, (self.rows, 2)))
        else:
            j = np.broadcast_to(j, np.broadcast_shapes(j.shape, (2,)))
        if self.rows and j.shape == (self.rows, 2):
            u = self._uniform_grid(j)
        elif not self.rows and j.shape == (2,):
            u = self._uniform_grid(j[None])[0]
        else:
            rows = np.broadcast_to(np.arange(max(self.rows, 1))[:, None], (max(self.rows, 1), 2))
            if not self.rows:
                rows = rows[0]
            cols = np.broadcast_to(np.arange(2), j.shape)
            u = self._uniform_any(j, np.broadcast_to(rows, j.shape), cols)
        return np.asarray(self.amplitude * (2.0 * u - 1.0), dtype=np.float64)

    def grid_value(self, times: FloatArray) -> FloatArray:
        """Every env (or the shared signal) at each of the 1-D ``times``, shape ``(B, R, 2)``: one gather when the
        times stay in the generator blocks held for each (env, joint), else one time after another."""
        tt = np.asarray(times, dtype=np.float64)
        j = np.maximum(np.floor(tt[:, None, None] / self.interval), 0.0).astype(np.int64)
        n = max(self.rows, 1)
        j = np.broadcast_to(j, (tt.size, n, 2))
        blk = j // BLOCK
        if tt.size and np.array_equal(blk[0], blk[-1]):  # j is monotonic in t: one block per (env, joint)
            self._uniform_grid(j[0])  # make the held blocks those of j
            u = self._vals[np.arange(n)[:, None], np.arange(2)[None, :], j - blk * BLOCK]
        else:
            u = np.stack([self._uniform_grid(row) for row in j]) if tt.size else np.zeros((0, n, 2))
        return np.asarray(self.amplitude * (2.0 * u - 1.0), dtype=np.float64).reshape(tt.size, n, 2)

    def edges_aligned(self, h: float) -> bool:
        return all(is_whole_multiple(float(p), h) for p in self.interval.ravel())

    def __repr__(self) -> str:
        return (
            f"NoiseSignal(amplitude={self.amplitude.tolist()}, interval={self.interval.tolist()}, "
            f"seed={self.seed.tolist()})"
        )


class Zero(Signal, Reference):
    """Identically zero (no disturbance, or regulation to the origin)."""

    piecewise_constant = True

    def value(self, t: ArrayLike) -> FloatArray:
        return np.zeros((*np.shape(t), 2))

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        z = self.value(t)
        return z, z.copy(), z.copy()

    def __repr__(self) -> str:
        return "Zero()"


class CallableSignal(Signal):
    """Wraps a user function ``fn(t) -> (d1, d2)``; evaluated per time, so slower than the built-in signals."""

    def __init__(self, fn: Callable[[float], ArrayLike], piecewise_constant: bool = False) -> None:
        if not callable(fn):
            raise TypeError(f"CallableSignal needs a callable, got {fn!r}")
        self.fn = fn
        self.piecewise_constant = bool(piecewise_constant)

    def value(self, t: ArrayLike) -> FloatArray:
        times = np.asarray(t, dtype=np.float64)
        out = np.empty((*times.shape, 2))
        for idx in np.ndindex(times.shape):
            v = np.asarray(self.fn(float(times[idx])), dtype=np.float64)
            if v.shape != (2,):
                raise ValueError(f"the signal function must return 2 values, got shape {v.shape} at t={times[idx]}")
            out[idx] = v
        return out

    def edges_aligned(self, h: float) -> bool:
        return True

    def __repr__(self) -> str:
        return f"CallableSignal({self.fn!r})"


class CallableReference(Reference):
    """Wraps a user function ``fn(t) -> (y_d, dy_d, ddy_d)``, each a pair."""

    def __init__(self, fn: Callable[[float], tuple[ArrayLike, ArrayLike, ArrayLike]]) -> None:
        if not callable(fn):
            raise TypeError(f"CallableReference needs a callable, got {fn!r}")
        self.fn = fn

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        times = np.asarray(t, dtype=np.float64)
        out = np.empty((3, *times.shape, 2))
        for idx in np.ndindex(times.shape):
            parts = self.fn(float(times[idx]))
            if len(parts) != 3:
                raise ValueError("the reference function must return (y_d, dy_d, ddy_d)")
            for j, p in enumerate(parts):
                v = np.asarray(p, dtype=np.float64)
                if v.shape != (2,):
                    raise ValueError(f"each part of the reference must be a pair, got shape {v.shape}")
                out[(j, *idx)] = v
        return out[0], out[1], out[2]


_SIGNALS: dict[str, type[Signal]] = {
    "noise": NoiseSignal,
    "sine": Sinusoid,
    "square": SquareWave,
    "step": Step,
    "zero": Zero,
}


def _check_parameters(cls: type, params: Mapping[str, Any], what: str) -> None:
    """Unknown parameter names of a signal config raise ``ValueError`` listing the valid ones."""
    valid = list(inspect.signature(cls).parameters)
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for {what}; valid parameters are {valid}")


def signal_from_config(config: Mapping[str, Any] | Signal | None) -> Signal:
    """Build a disturbance from ``{"kind": "square" | "sine" | "step" | "noise" | "zero", **parameters}``."""
    if config is None:
        return Zero()
    if isinstance(config, Signal):
        return config
    if not isinstance(config, Mapping):
        raise TypeError(f"a signal config must be a mapping with a 'kind' key or a Signal, got {config!r}")
    params = dict(config)
    kind = params.pop("kind", None)
    if kind not in _SIGNALS:
        raise ValueError(f"unknown signal kind {kind!r}; expected one of {sorted(_SIGNALS)}")
    _check_parameters(_SIGNALS[kind], params, f"signal kind {kind!r}")
    try:
        return _SIGNALS[kind](**params)
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"signal kind {kind!r} with parameters {sorted(params)}: {exc}") from None


def reference_from_config(config: Mapping[str, Any] | Reference | None) -> Reference:
    """Build a reference from ``{"kind": "sine" | "zero", **parameters}`` (default: the paper's ``sin t``)."""
    if config is None:
        return Sinusoid()
    if isinstance(config, Reference):
        return config
    if not isinstance(config, Mapping):
        raise TypeError(f"a reference config must be a mapping with a 'kind' key or a Reference, got {config!r}")
    params = dict(config)
    kind = params.pop("kind", None)
    if kind == "zero":
        if params:
            raise ValueError(f"reference kind 'zero' takes no parameters, got {sorted(params)}")
        return Zero()
    if kind != "sine":
        raise ValueError(f"unknown reference kind {kind!r}; expected 'sine' or 'zero'")
    _check_parameters(Sinusoid, params, "reference kind 'sine'")
    try:
        return Sinusoid(**params)
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"reference kind 'sine' with parameters {sorted(params)}: {exc}") from None


def paper_disturbance() -> SquareWave:
    """``d1 = d2 = square(2 pi t)``, section 5."""
    return SquareWave(amplitude=1.0, period=1.0)


def paper_reference() -> Sinusoid:
    """``y_d1 = y_d2 = sin t``, section 5."""
    return Sinusoid(amplitude=1.0, frequency=1.0)
