"""The effects between a policy and the plant, implemented once: delays, torque noise, a first-order torque
response, measurement noise.

Each effect is a small class over arrays with a batch axis (``(N, 2)`` torques, ``(N, 14)`` observations) and
explicit state, used by the Gymnasium wrappers below (``N = 1``), by the leaderboard's batched runner
(:mod:`afsmc_gym.leaderboard.runner`, ``N`` envs of the native vector env) and by the robustness benchmark's
batched runs (:mod:`afsmc_gym.robustness.runner`, measurement noise through :class:`MeasurementNoise`).
``afsmc_gym.wrappers.actuator`` is the old name of this module and re-exports it.

- :class:`Delay`: a delay line of ``k >= 0`` control periods (a ring buffer of the last inputs); ``k`` may
  differ per env.
- :class:`FirstOrderLag`: ``u`` follows ``u_cmd`` with time constant ``tau`` (s), exactly discretised over a
  control period ``dt`` of held command: ``u <- u + (1 - exp(-dt / tau)) (u_cmd - u)``; ``tau = 0`` is the
  identity.
- :class:`GaussianNoise`: seeded Gaussian noise, one stream per env, each value held over ``hold`` control
  periods, drawn in blocks from ``numpy.random.default_rng([seed, stream, block])``.
- :class:`MeasurementNoise`: :class:`GaussianNoise` on the measured state ``[q1, dq1, q2, dq2]``
  (``stream=MEASUREMENT_STREAM``), with :meth:`GaussianNoise.series` for the compiled closed loop;
  :func:`sensor_observation` (also :func:`noisy_observation`) turns a noisy measurement into the observation.

The wrappers act at the plant's physical interface, whatever sits between them and it: the torque in N*m and
the 14-entry observation of ``TwoLinkTrackingEnv`` (:func:`physical_env`). On ``TwoLinkTracking-v0`` that is
the base env, so ``RescaleAction``, ``ScaleObservation`` or ``TrackingTraining`` in the chain change nothing
(a torque noise is in N*m, a measurement noise in rad and rad/s, whatever the agent's scaling); on
``TwoLinkTrackingResidual-v0`` it is the inner plant env, so the base controller's torque and measurements go
through the same actuator and sensors as the agent's residual. The wrapper installs its effect with that env's
``add_effect`` hook (:class:`afsmc_gym.envs.core.PortEffect`) and passes its own calls through; effects
stack in the order the wrappers are applied (the first applied is nearest the plant). Delays count control
periods of that env (the inner plant step, 1 ms, for the residual env: :func:`effect_period`).

- :class:`ActionDelay` (``steps = k``): the torque applied at period ``j`` is the command of period ``j - k``
  (zero before); zero setting ``k = 0``.
- :class:`ObservationDelay` (``steps = k``): the observation seen at period ``j`` is that of ``j - k`` (the
  first one before); zero setting ``k = 0``.
- :class:`TorqueNoise` (``std``, ``hold``): ``u + n``, ``n ~ N(0, std^2)`` per joint (N*m), each draw held
  ``hold`` periods; zero setting ``std = 0``.
- :class:`TorqueResponse` (``tau``): a first-order lag of the torque, starting at 0; zero setting ``tau = 0``.
- :class:`SensorNoise` (``std``): ``q, dq`` measured with ``N(0, std^2)`` noise (``e``, ``de`` follow);
  zero setting ``std = 0``.

The plant and the indices always use the true state; a zero setting is the identity bit for bit. The noise
streams are seeded at every ``reset`` from the plant env's generator (``np_random``): the same reset seed
gives the same noise, another seed other noise.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.signals import BLOCK
from afsmc_gym.typing import FloatArray, IntArray
from afsmc_gym.validation import check_number, whole_steps

__all__ = [
    "MAX_DELAY_BYTES",
    "MAX_DELAY_STEPS",
    "MEASUREMENT_STREAM",
    "RANDOMIZED_SETTINGS",
    "TORQUE_STREAM",
    "ActionDelay",
    "Delay",
    "FirstOrderLag",
    "GaussianNoise",
    "MeasurementNoise",
    "ObservationDelay",
    "RandomizedActuator",
    "SensorNoise",
    "TorqueNoise",
    "TorqueResponse",
    "apply_actuator",
    "effect_period",
    "noise_seed",
    "noisy_observation",
    "periods",
    "physical_env",
    "sensor_observation",
]


#: The longest delay line, in control periods (100 s at 1 ms): a longer delay is a mistake, not a plant, and its
#: ring buffer would take memory without bound (a delay of 1e12 periods asked for terabytes).
MAX_DELAY_STEPS = 100_000
#: The most memory (bytes) a delay line of a batch may take.
MAX_DELAY_BYTES = 2**31

#: Stream tags of :class:`GaussianNoise` (part of the seed sequence, so that two effects seeded alike differ).
MEASUREMENT_STREAM = 1_000_003
TORQUE_STREAM = 2_000_003


def _steps(name: str, value: Any, n: int) -> IntArray:
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an integer number of control periods (or one per env), got {value!r}")
    arr = np.asarray(value)
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.integer) or arr.dtype.kind == "f"):
        raise TypeError(f"{name} must be an integer number of control periods (or one per env), got {value!r}")
    if arr.dtype.kind == "f":
        what = f"{name} (whole numbers of control periods)"
        ints = [check_number(x, what, integer=True, whole_floats=True, type_error=ValueError) for x in arr.flat]
        arr = np.array(ints, dtype=np.int64).reshape(arr.shape)
    arr = arr.astype(np.int64)
    if arr.ndim == 0:
        arr = np.full(n, int(arr), dtype=np.int64)
    if arr.shape != (n,) or np.any(arr < 0):
        raise ValueError(f"{name} must be an integer >= 0 or one per env (shape ({n},)), got {np.asarray(value)!r}")
    if np.any(arr > MAX_DELAY_STEPS):
        raise ValueError(
            f"{name} must be at most {MAX_DELAY_STEPS} control periods, got {int(arr.max())} (a delay line that "
            "long is not an actuator; check the units: delays count control periods, not seconds or plant steps)"
        )
    return arr


def _nonneg(name: str, value: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be numbers, got {value!r}") from None
    try:
        arr = np.array(np.broadcast_to(arr, shape))
    except ValueError:
        raise ValueError(f"{name} must broadcast to shape {shape}, got shape {arr.shape}: {value!r}") from None
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be finite and >= 0, got {arr.tolist()}")
    return arr


# ---------------------------------------------------------------------- effects (batched, explicit state)
class Delay:
    """A delay line of ``steps`` control periods on ``(N, width)`` arrays (``steps``: an int or one per env).

    A ring buffer holds the last ``max(steps) + 1`` inputs; :meth:`reset` fills it with ``initial``, so the
    output before ``k`` inputs have gone in is ``initial``. ``delay(x_j) = x_{j-k}``. Envs with ``k = 0`` get
    their input back unchanged (a delay of 0 everywhere returns the input array itself).
    """

    def __init__(self, steps: Any, num_envs: int, width: int, *, name: str = "delay steps") -> None:
        self.num_envs, self.width = int(num_envs), int(width)
        self.steps = _steps(name, steps, self.num_envs)
        self.size = int(self.steps.max(initial=0)) + 1
        need = self.size * self.num_envs * self.width * 8
        if need > MAX_DELAY_BYTES:
            raise ValueError(
                f"{name} of {self.size - 1} control periods over {self.num_envs} envs would hold "
                f"{need / 2**30:.1f} GiB of history (at most {MAX_DELAY_BYTES / 2**30:.0f} GiB): shorten the delay or "
                "split the batch"
            )
        self._buf = np.zeros((self.size, self.num_envs, self.width))
        self._pos = 0
        self._rows = np.arange(self.num_envs)

    @property
    def active(self) -> bool:
        return self.size > 1

    def reset(self, initial: ArrayLike = 0.0, mask: NDArray[np.bool_] | None = None) -> None:
        """Fill the line of every env (or of the envs of ``mask``) with ``initial`` (broadcast to ``(N, width)``)."""
        init = np.broadcast_to(np.asarray(initial, dtype=np.float64), (self.num_envs, self.width))
        if mask is None:
            self._buf[:] = init
            self._pos = 0
        else:
            self._buf[:, mask] = init[mask]

    def __call__(self, x: FloatArray) -> FloatArray:
        """Push ``x`` (shape ``(N, width)``) and return what goes out: the input of ``k`` calls ago."""
        if not self.active:
            return x
        self._buf[self._pos] = x
        out = self._buf[(self._pos - self.steps) % self.size, self._rows]
        self._pos = (self._pos + 1) % self.size
        return out


class FirstOrderLag:
    """A first-order response ``tau du/dt = u_cmd - u`` per entry of ``(N, width)`` arrays, the command held over
    each control period ``dt`` and discretised exactly: ``u <- u + (1 - exp(-dt / tau)) (u_cmd - u)``.

    ``tau`` (s, >= 0) is a number or one per env; the response starts from ``initial`` (0: no torque before the
    first command) at :meth:`reset`. Envs with ``tau = 0`` get the command unchanged (the identity).
    """

    def __init__(self, tau: ArrayLike, dt: float, num_envs: int, width: int = 2) -> None:
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        self.num_envs, self.width, self.dt = int(num_envs), int(width), float(dt)
        self.tau = _nonneg("tau", tau, (self.num_envs,))
        lagged = self.tau > 0
        alpha = np.ones(self.num_envs)
        alpha[lagged] = -np.expm1(-self.dt / self.tau[lagged])
        self.alpha = alpha[:, None]
        self._lagged = lagged
        self._all = bool(lagged.all())
        self.u = np.zeros((self.num_envs, self.width))

    @property
    def active(self) -> bool:
        return bool(self._lagged.any())

    def reset(self, initial: ArrayLike = 0.0, mask: NDArray[np.bool_] | None = None) -> None:
        init = np.broadcast_to(np.asarray(initial, dtype=np.float64), (self.num_envs, self.width))
        if mask is None:
            self.u[:] = init
        else:
            self.u[mask] = init[mask]

    def __call__(self, u_cmd: FloatArray) -> FloatArray:
        """The response over the coming period to the command ``u_cmd`` (shape ``(N, width)``), a new array."""
        if not self.active:
            return u_cmd
        self.u += self.alpha * (u_cmd - self.u)
        if self._all:
            return self.u.copy()
        return np.where(self._lagged[:, None], self.u, u_cmd)


class GaussianNoise:
    """Seeded Gaussian noise ``(N, width)``, one stream per env, each value held over ``hold`` control periods.

    ``std`` has shape ``(width,)`` or ``(N, width)``; ``seeds`` one integer per env. Sample ``j`` of env ``i``
    (used over periods ``j hold`` to ``(j + 1) hold - 1``) is row ``j mod BLOCK`` of the standard-normal block
    ``default_rng([seeds[i], stream, j // BLOCK]).standard_normal((BLOCK, width))``, times ``std``: it depends on
    the env's seed, the stream and ``j`` only, never on the batch. Envs whose std is 0 draw nothing.
    """

    def __init__(
        self,
        std: ArrayLike,
        seeds: ArrayLike,
        *,
        width: int,
        stream: int = TORQUE_STREAM,
        hold: int = 1,
        name: str = "noise std",
    ) -> None:
        sd = np.asarray(seeds)
        if sd.dtype == bool or not np.issubdtype(sd.dtype, np.integer) or sd.ndim != 1 or np.any(sd < 0):
            raise ValueError(f"seeds must be integers >= 0 of shape (N,), got {seeds!r}")
        self.seeds = sd.astype(np.int64)
        self.num_envs, self.width = int(sd.shape[0]), int(width)
        if isinstance(hold, bool) or not isinstance(hold, (int, np.integer)) or hold < 1:
            raise ValueError(f"hold must be an integer >= 1 (control periods), got {hold!r}")
        self.hold, self.stream = int(hold), int(stream)
        self.std = _nonneg(name, std, (self.num_envs, self.width))
        self._noisy = np.flatnonzero(np.any(self.std > 0, axis=1))
        self._block = -1
        self._table = np.zeros((0, self.num_envs, self.width))
        self._k = 0

    @property
    def active(self) -> bool:
        return bool(self._noisy.size)

    def reset(self, seeds: ArrayLike | None = None) -> None:
        """Start again at period 0 (with new ``seeds`` if given)."""
        if seeds is not None:
            sd = np.asarray(seeds, dtype=np.int64).reshape(self.num_envs)
            if np.any(sd < 0):
                raise ValueError(f"seeds must be >= 0, got {sd.tolist()}")
            self.seeds = sd
            self._block = -1
        self._k = 0

    def sample(self, k: int) -> FloatArray:
        """The noise at control period ``k`` (shape ``(N, width)``, a new array)."""
        if not self.active:
            return np.zeros((self.num_envs, self.width))
        b, i = divmod(int(k) // self.hold, BLOCK)
        if b != self._block:
            if self._table.shape[0] != BLOCK:
                self._table = np.zeros((BLOCK, self.num_envs, self.width))
            for env in self._noisy.tolist():
                rng = np.random.default_rng([int(self.seeds[env]), self.stream, b])
                self._table[:, env] = rng.standard_normal((BLOCK, self.width)) * self.std[env]
            self._block = b
        return self._table[i].copy()

    def series(self, k0: int, n: int) -> FloatArray:
        """The noise of control periods ``k0 .. k0 + n - 1`` env-major, ``(N, n, width)`` (a new array), as the
        compiled closed loop reads it; with ``hold = 1`` the periods must lie in one block of :data:`BLOCK`."""
        if self.hold != 1:
            raise ValueError(f"series needs hold = 1, got hold = {self.hold}")
        if (k0 % BLOCK) + n > BLOCK:
            raise ValueError(f"steps {k0}..{k0 + n - 1} straddle a noise block of {BLOCK} steps")
        if not self.active:
            return np.zeros((self.num_envs, n, self.width))
        self.sample(k0)  # fills the table of k0's block
        i = k0 % BLOCK
        return self._table[i : i + n].transpose(1, 0, 2).copy()

    def __call__(self, x: FloatArray) -> FloatArray:
        """``x`` plus the noise of the next period (``x`` itself when no env has noise)."""
        if not self.active:
            return x
        out = x + self.sample(self._k)
        self._k += 1
        return out


class MeasurementNoise(GaussianNoise):
    """Gaussian noise on the measured state ``[q1, dq1, q2, dq2]`` of ``N`` envs, one seeded stream per env: a
    :class:`GaussianNoise` of width 4 on :data:`MEASUREMENT_STREAM`, each value held one control period.

    ``std`` has shape ``(4,)`` or ``(N, 4)`` (rad for angles, rad/s for rates); ``seeds`` shape ``(N,)``.
    :meth:`sample` gives the noise at control step ``k`` (shape ``(N, 4)``): the ``k mod BLOCK``-th row of a
    standard-normal block drawn from ``default_rng([seed, 1000003, k // BLOCK])``, times ``std``; :meth:`series`
    the steps of one block env-major. Envs whose std is 0 draw nothing.
    """

    def __init__(self, std: ArrayLike, seeds: Any) -> None:
        from afsmc_gym.signals import as_seeds

        sd = as_seeds("seeds", seeds)
        if sd.ndim != 1:
            raise ValueError(f"seeds must have shape (N,), got {sd.shape}")
        n = sd.shape[0]
        arr = np.asarray(std, dtype=np.float64)
        if arr.shape == (4,):
            arr = np.broadcast_to(arr, (n, 4))
        if arr.shape != (n, 4):
            raise ValueError(f"measurement noise std must have shape (4,) or ({n}, 4), got {arr.shape}")
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"measurement noise std must be finite and >= 0, got {arr.tolist()}")
        super().__init__(arr, sd, width=4, stream=MEASUREMENT_STREAM, name="measurement noise std")


def sensor_observation(obs: FloatArray, noise: FloatArray) -> FloatArray:
    """The observation ``(N, 14)`` computed from a state measured as ``x + n`` (``noise`` shape ``(N, 4)``): the
    state entries get ``n``, the errors ``e = y_d - q`` get ``-n_q``, ``de = dy_d - dq`` get ``-n_dq``; the
    reference entries are exact."""
    out = np.array(obs, dtype=np.float64)
    out[:, 0:4] += noise
    out[:, 4:6] -= noise[:, 0::2]
    out[:, 6:8] -= noise[:, 1::2]
    return out


#: The robustness benchmark's name of :func:`sensor_observation`.
noisy_observation = sensor_observation


def noise_seed(rng: np.random.Generator) -> int:
    """A noise stream's seed drawn from a generator (the plant env's ``np_random`` at reset)."""
    return int(rng.integers(0, 2**62))


# ---------------------------------------------------------------------- where the effects act
def physical_env(env: gym.Env[Any, Any]) -> Any:
    """The ``TwoLinkTrackingEnv`` whose ``step`` takes the applied torque (N*m) and whose observation is the
    14-entry physical one: ``env.unwrapped``, or its ``inner`` plant env for ``TwoLinkTrackingResidual-v0``."""
    from afsmc_gym.envs.residual import TwoLinkTrackingResidualEnv
    from afsmc_gym.envs.tracking import TwoLinkTrackingEnv

    base = env.unwrapped
    if isinstance(base, TwoLinkTrackingResidualEnv):
        return base.inner
    if isinstance(base, TwoLinkTrackingEnv):
        return base
    raise TypeError(f"actuator wrappers need a TwoLinkTracking env underneath, got {type(base).__name__}")


def effect_period(env: gym.Env[Any, Any]) -> float:
    """The control period (s) in which the effects on ``env`` count delays and holds."""
    return float(physical_env(env).control_period)


def periods(seconds: float, period: float, *, name: str = "delay") -> int:
    """``seconds`` as a whole number of control periods of ``period`` s (raises if it is not one)."""
    return whole_steps(seconds, period, what=name, minimum=0)


class _PortWrapper(gym.Wrapper[Any, Any, Any, Any]):
    """Installs its effect at the physical env's interface through the env's explicit hook,
    ``add_effect`` (:class:`afsmc_gym.envs.core.PortEffect`: ``on_reset``, ``on_action``, ``on_obs``, which call
    the subclass's ``_on_reset``, ``_on_action``, ``_on_obs``)."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        port = physical_env(env)
        self.port = port
        port.add_effect(self)

    def on_reset(self, obs: Any) -> Any:
        return self._on_reset(obs)

    def on_action(self, action: Any) -> Any:
        return self._on_action(action)

    def on_obs(self, obs: Any) -> Any:
        return self._on_obs(obs)

    def _on_reset(self, obs: Any) -> Any:
        return obs

    def _on_action(self, action: Any) -> Any:
        return action

    def _on_obs(self, obs: Any) -> Any:
        return obs


def _row(x: Any) -> FloatArray:
    return np.asarray(x, dtype=np.float64).reshape(1, -1)


class ActionDelay(_PortWrapper):
    """The torque applied at control period ``j`` is the one commanded at ``j - steps`` (zero before)."""

    def __init__(self, env: gym.Env[Any, Any], steps: int) -> None:
        delay = Delay(steps, 1, 2, name="action delay")  # checked before the env is touched
        super().__init__(env)
        self.delay = delay

    def _on_reset(self, obs: Any) -> Any:
        self.delay.reset(0.0)
        return obs

    def _on_action(self, action: Any) -> Any:
        if not self.delay.active:
            return action
        return self.delay(_row(action))[0]


class ObservationDelay(_PortWrapper):
    """The observation seen after control period ``j`` is the one of ``j - steps`` (the first one before)."""

    def __init__(self, env: gym.Env[Any, Any], steps: int) -> None:
        _steps("observation delay", steps, 1)  # checked before the env is touched
        super().__init__(env)
        self.delay = Delay(steps, 1, int(np.prod(self.port.observation_space.shape)), name="observation delay")

    def _on_reset(self, obs: Any) -> Any:
        self.delay.reset(_row(obs))
        return obs

    def _on_obs(self, obs: Any) -> Any:
        if not self.delay.active:
            return obs
        return self.delay(_row(obs))[0].astype(np.asarray(obs).dtype)


class TorqueResponse(_PortWrapper):
    """First-order torque response of time constant ``tau`` s (exact over each control period; 0 at reset)."""

    def __init__(self, env: gym.Env[Any, Any], tau: float) -> None:
        _nonneg("torque response tau (s)", tau, (1,))  # checked before the env is touched
        super().__init__(env)
        self.lag = FirstOrderLag(tau, float(self.port.control_period), 1, 2)

    def _on_reset(self, obs: Any) -> Any:
        self.lag.reset(0.0)
        return obs

    def _on_action(self, action: Any) -> Any:
        if not self.lag.active:
            return action
        return self.lag(_row(action))[0]


class TorqueNoise(_PortWrapper):
    """Gaussian torque noise of ``std`` N*m per joint (a number or two), each draw held ``hold`` control periods,
    seeded at every reset from the plant env's ``np_random``."""

    def __init__(self, env: gym.Env[Any, Any], std: ArrayLike, hold: int = 1) -> None:
        # checked before the env is touched
        noise = GaussianNoise(std, [0], width=2, stream=TORQUE_STREAM, hold=hold, name="torque noise std (N*m)")
        super().__init__(env)
        self.noise = noise

    def _on_reset(self, obs: Any) -> Any:
        self.noise.reset([noise_seed(self.port.np_random)] if self.noise.active else None)
        return obs

    def _on_action(self, action: Any) -> Any:
        if not self.noise.active:
            return action
        return self.noise(_row(action))[0]


class SensorNoise(_PortWrapper):
    """Gaussian noise on the measured ``[q1, dq1, q2, dq2]`` (``std`` rad, rad/s: one number, or four), the
    errors in the observation computed from the noisy measurement; seeded at every reset from the plant env's
    ``np_random``. The first observation (at reset) is measured too."""

    def __init__(self, env: gym.Env[Any, Any], std: ArrayLike) -> None:
        # checked before the env is touched
        noise = GaussianNoise(std, [0], width=4, stream=MEASUREMENT_STREAM, name="sensor noise std (rad, rad/s)")
        super().__init__(env)
        self.noise = noise

    def _measure(self, obs: Any) -> Any:
        out = sensor_observation(_row(obs), self.noise.sample(self._k))[0]
        self._k += 1
        return out.astype(np.asarray(obs).dtype)

    def _on_reset(self, obs: Any) -> Any:
        self._k = 0
        if not self.noise.active:
            return obs
        self.noise.reset([noise_seed(self.port.np_random)])
        return self._measure(obs)

    def _on_obs(self, obs: Any) -> Any:
        if not self.noise.active:
            return obs
        return self._measure(obs)


#: The settings of :class:`RandomizedActuator` (ranges in s, N*m, rad, rad/s).
RANDOMIZED_SETTINGS: tuple[str, ...] = (
    "action_delay",
    "observation_delay",
    "torque_noise",
    "torque_tau",
    "q_noise",
    "dq_noise",
)


def _range(name: str, value: Any) -> tuple[float, float]:
    arr = _nonneg(name, value, (2,)) if np.ndim(value) else _nonneg(name, [value, value], (2,))
    if arr[0] > arr[1]:
        raise ValueError(f"{name} must be a range (lo, hi) with lo <= hi, got {value!r}")
    return float(arr[0]), float(arr[1])


class RandomizedActuator(_PortWrapper):
    """Every effect at once, its setting drawn at every reset from a range (domain randomisation for training).

    Ranges ``(lo, hi)`` (or one number: fixed) in physical units: ``action_delay`` and ``observation_delay`` in s
    (a whole number of control periods drawn uniformly between ``ceil(lo / T)`` and ``floor(hi / T)``),
    ``torque_noise`` (N*m, each draw held ``torque_noise_interval`` s), ``torque_tau`` (s), ``q_noise`` (rad),
    ``dq_noise`` (rad/s), each drawn uniformly, from the plant env's ``np_random`` after its reset (so a reset
    seed fixes the settings and the noise). The effects act in the order of :func:`apply_actuator`;
    ``settings`` holds the episode's draw.
    """

    def __init__(self, env: gym.Env[Any, Any], *, torque_noise_interval: float = 0.01, **ranges: Any) -> None:
        # every setting is checked before the env is touched
        unknown = sorted(set(ranges) - set(RANDOMIZED_SETTINGS))
        if unknown:
            raise ValueError(f"unknown actuator setting(s) {unknown}; valid: {list(RANDOMIZED_SETTINGS)}")
        checked = {k: _range(k, ranges.get(k, 0.0)) for k in RANDOMIZED_SETTINGS}
        period = float(physical_env(env).control_period)
        interval = check_number(torque_noise_interval, "torque_noise_interval (s)", positive=True, allow_str=False)
        hold = whole_steps(interval, period, what="torque_noise_interval", minimum=1)
        for name in ("action_delay", "observation_delay"):
            longest = math.floor(checked[name][1] / period + 1e-9)
            if longest > MAX_DELAY_STEPS:
                raise ValueError(
                    f"{name} range {checked[name]} s reaches {longest} control periods of {period} s; "
                    f"at most {MAX_DELAY_STEPS} (check the units: seconds)"
                )
        super().__init__(env)
        self.ranges = checked
        self.period = period
        self.hold = hold
        self.settings: dict[str, float] = {}
        self._effects: tuple[Any, ...] = ()

    def _delay_steps(self, rng: np.random.Generator, name: str) -> int:
        lo, hi = self.ranges[name]
        a, b = math.ceil(lo / self.period - 1e-9), math.floor(hi / self.period + 1e-9)
        if b < a:
            raise ValueError(f"{name} range {self.ranges[name]} holds no whole control period of {self.period} s")
        return int(rng.integers(a, b + 1))

    def _on_reset(self, obs: Any) -> Any:
        rng = self.port.np_random
        u = {k: float(rng.uniform(*self.ranges[k])) for k in ("torque_noise", "torque_tau", "q_noise", "dq_noise")}
        ka, ko = self._delay_steps(rng, "action_delay"), self._delay_steps(rng, "observation_delay")
        self.settings = {**u, "action_delay": ka * self.period, "observation_delay": ko * self.period}
        sq, sdq = u["q_noise"], u["dq_noise"]
        tnoise = GaussianNoise(u["torque_noise"], [noise_seed(rng)], width=2, stream=TORQUE_STREAM, hold=self.hold)
        snoise = GaussianNoise([sq, sdq, sq, sdq], [noise_seed(rng)], width=4, stream=MEASUREMENT_STREAM)
        lag = FirstOrderLag(u["torque_tau"], self.period, 1, 2)
        adelay = Delay(ka, 1, 2, name="action_delay")
        odelay = Delay(ko, 1, int(np.prod(self.port.observation_space.shape)), name="observation_delay")
        adelay.reset(0.0)
        row = _row(obs)
        seen = sensor_observation(row, snoise.sample(0)) if snoise.active else row
        odelay.reset(seen)
        self._k = 0
        self._effects = (adelay, lag, tnoise, snoise, odelay)
        return seen[0].astype(np.asarray(obs).dtype)

    def _on_action(self, action: Any) -> Any:
        adelay, lag, tnoise, _, _ = self._effects
        return tnoise(lag(adelay(_row(action))))[0]

    def _on_obs(self, obs: Any) -> Any:
        _, _, _, snoise, odelay = self._effects
        self._k += 1
        row = _row(obs)
        if snoise.active:
            row = sensor_observation(row, snoise.sample(self._k))
        return odelay(row)[0].astype(np.asarray(obs).dtype)


def apply_actuator(
    env: gym.Env[Any, Any],
    *,
    action_delay: int = 0,
    observation_delay: int = 0,
    torque_noise: ArrayLike = 0.0,
    torque_noise_hold: int = 1,
    torque_tau: float = 0.0,
    sensor_noise: ArrayLike = 0.0,
) -> gym.Env[Any, Any]:
    """``env`` with every effect whose setting is not zero, in the physical order (delays in control periods of
    :func:`effect_period`): command -> delay -> first-order response -> torque noise -> plant -> measurement
    noise -> observation delay -> policy."""
    if np.any(np.asarray(torque_noise) != 0):
        env = TorqueNoise(env, torque_noise, hold=torque_noise_hold)
    if torque_tau != 0:
        env = TorqueResponse(env, torque_tau)
    if action_delay != 0:
        env = ActionDelay(env, action_delay)
    if np.any(np.asarray(sensor_noise) != 0):
        env = SensorNoise(env, sensor_noise)
    if observation_delay != 0:
        env = ObservationDelay(env, observation_delay)
    return env
