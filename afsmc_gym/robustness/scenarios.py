"""Perturbed scenarios of the tracking task: :class:`Scenario`, drawn from a :class:`RobustnessConfig` and its seed.

A scenario fixes everything a run depends on: the plant (:class:`~afsmc_gym.dynamics.PlantParams`, payload
included), the disturbance (shape, amplitude, period, step time, noise seed), the reference ``y_d = A sin(w t)``
on both joints, the initial state, the measurement noise (std of the angle and rate noise, seed) and the actuator
effects of :mod:`afsmc_gym.wrappers.effects` (action and observation delays, a first-order torque response, torque
noise held over an interval, its seed). It is the one record of a run for both protocols: the Monte Carlo and
sweeps drawn here, and the leaderboard's points (:func:`afsmc_gym.robustness.leaderboard.runner.point_scenario`),
which set the actuator effects and their own reset ``seed``.
:func:`generate_scenarios` returns, in this order,

1. the nominal scenario (the paper's, section 5) with id 0;
2. the one-factor sweeps: one scenario per level of each factor, every other factor nominal;
3. the Monte-Carlo scenarios: every factor drawn at once.

The Monte-Carlo draws come from ``default_rng([seed, 1])`` in a fixed order, vectorised over the ``n``
scenarios, and the noise seeds of scenario ``i`` of a part from ``SeedSequence([seed, part, i])``: the set is
a function of the seed and of its own section of the config only. Times (periods, noise intervals, step times)
are rounded to the plant step so that every edge falls on a step boundary.

:func:`batch_signals` builds the reference and the disturbance of a batch of scenarios as signals with
parameters of shape ``(N, 2)``, for the native vector env.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs.task import PAPER_INITIAL_STATE
from afsmc_gym.robustness.config import PLANT_FIELDS, RobustnessConfig
from afsmc_gym.signals import NoiseSignal, Signal, Sinusoid, SquareWave, Step, Zero
from afsmc_gym.typing import FloatArray

__all__ = [
    "PIECEWISE_SHAPES",
    "HeldSine",
    "MixedDisturbance",
    "Scenario",
    "batch_signals",
    "generate_scenarios",
    "nominal_scenario",
]


#: Shapes the env samples once per plant step, at its midpoint (all of them: the sinusoid is held, see HeldSine).
PIECEWISE_SHAPES: frozenset[str] = frozenset({"square", "sine", "noise", "step", "none"})
_SHAPE_CODE = {"square": 0, "sine": 1, "noise": 2, "step": 3, "none": 4}


def _num(v: Any) -> float:
    """A number of a results file: ``null`` (schema 2) and ``NaN`` (schema 1) are both NaN."""
    return math.nan if v is None else float(v)


def _seed(*entropy: int) -> int:
    return int(np.random.SeedSequence([int(e) for e in entropy]).generate_state(1)[0])


@dataclass(frozen=True)
class Scenario:
    """One perturbed episode. ``group`` is "nominal", "sweep" or "monte_carlo" (a leaderboard point: its group);
    ``factor`` the swept factor ("nominal" or "all" otherwise) and ``level`` its value as written in the config.

    The actuator effects (all zero by default: none) act in the order command -> ``action_delay`` -> first-order
    response of time constant ``torque_tau`` -> Gaussian torque noise of std ``torque_noise`` N*m per joint, each
    draw held ``torque_noise_interval`` s (0: one control period), from the stream seeded ``torque_noise_seed`` ->
    plant -> measurement noise -> ``observation_delay`` -> policy; delays and the hold are whole control periods of
    the policy. ``seed`` is the env's reset seed (None: the run settings' seed)."""

    id: int
    group: str
    factor: str
    level: Any
    params: PlantParams
    disturbance_shape: str = "square"
    disturbance_amplitude: float = 1.0
    disturbance_period: float = 1.0
    step_time: float = 0.0
    disturbance_seed: int = 0
    reference_amplitude: float = 1.0
    reference_frequency: float = 1.0
    initial_state: tuple[float, float, float, float] = PAPER_INITIAL_STATE
    noise_q: float = 0.0
    noise_dq: float = 0.0
    noise_seed: int = 0
    action_delay: float = 0.0
    observation_delay: float = 0.0
    torque_tau: float = 0.0
    torque_noise: float = 0.0
    torque_noise_interval: float = 0.0
    torque_noise_seed: int = 0
    seed: int | None = None

    @property
    def measurement_std(self) -> tuple[float, float, float, float]:
        """Std of the noise on ``[q1, dq1, q2, dq2]``."""
        return (self.noise_q, self.noise_dq, self.noise_q, self.noise_dq)

    @property
    def has_actuator_effects(self) -> bool:
        """Whether any actuator effect (a delay, the torque response, torque noise) is on."""
        return any(v != 0 for v in (self.action_delay, self.observation_delay, self.torque_tau, self.torque_noise))

    def effect_settings(self, period: float) -> dict[str, Any]:
        """The keyword arguments of :func:`afsmc_gym.wrappers.effects.apply_actuator` for a policy acting every
        ``period`` s: the delays and the torque noise's hold in its control periods (``ValueError`` if one is not a
        whole number of them), the measurement noise on ``[q1, dq1, q2, dq2]``."""
        from afsmc_gym.wrappers.effects import periods

        action_delay = periods(self.action_delay, period, name="action delay")
        observation_delay = periods(self.observation_delay, period, name="observation delay")
        hold = periods(self.torque_noise_interval, period, name="torque noise interval")
        return {
            "action_delay": action_delay,
            "observation_delay": observation_delay,
            "torque_noise": self.torque_noise,
            "torque_noise_hold": max(1, hold),
            "torque_tau": self.torque_tau,
            "sensor_noise": list(self.measurement_std),
        }

    def disturbance(self) -> Signal:
        """This scenario's disturbance for a single env (parameters of shape (2,))."""
        a, p = self.disturbance_amplitude, self.disturbance_period
        shape = self.disturbance_shape
        if shape == "square":
            return SquareWave(amplitude=a, period=p)
        if shape == "sine":
            return HeldSine(amplitude=a, period=p)
        if shape == "noise":
            return NoiseSignal(amplitude=a, interval=0.5 * p, seed=self.disturbance_seed)
        if shape == "step":
            return Step(amplitude=a, time=self.step_time)
        return Zero()

    def reference(self) -> Sinusoid:
        """``y_d1 = y_d2 = A sin(w t)``."""
        return Sinusoid(amplitude=self.reference_amplitude, frequency=self.reference_frequency)

    def reset_options(self) -> dict[str, Any]:
        """``reset(options=...)`` for a single env: plant, disturbance, reference and initial state exactly."""
        return {
            "params": self.params,
            "disturbance": self.disturbance(),
            "reference": self.reference(),
            "state": np.array(self.initial_state),
        }

    def to_row(self) -> dict[str, Any]:
        """A flat record (for CSV/JSON): every field, the plant's fields expanded."""
        row: dict[str, Any] = {"id": self.id, "group": self.group, "factor": self.factor, "level": self.level}
        row.update({f"plant_{k}": v for k, v in self.params.to_dict().items()})
        row.update(
            disturbance_shape=self.disturbance_shape,
            disturbance_amplitude=self.disturbance_amplitude,
            disturbance_period=self.disturbance_period,
            step_time=self.step_time,
            disturbance_seed=self.disturbance_seed,
            reference_amplitude=self.reference_amplitude,
            reference_frequency=self.reference_frequency,
            q1_0=self.initial_state[0],
            dq1_0=self.initial_state[1],
            q2_0=self.initial_state[2],
            dq2_0=self.initial_state[3],
            noise_q=self.noise_q,
            noise_dq=self.noise_dq,
            noise_seed=self.noise_seed,
        )
        # the actuator effects and the reset seed only when set: the rows of the Monte Carlo and the sweeps (which
        # set none of them) are the rows they always were
        for name, default in _EFFECT_DEFAULTS.items():
            if getattr(self, name) != default:
                row[name] = getattr(self, name)
        return row

    @classmethod
    def from_row(cls, row: dict[str, Any]) -> Scenario:
        """The inverse of :meth:`to_row`: a scenario back from its flat record (as read from ``results.json``).

        A number written as ``null`` (schema 2) or ``NaN`` (schema 1) is NaN; a missing field raises
        ``KeyError``, an unknown plant field ``ValueError``.
        """
        return cls(
            id=int(row["id"]),
            group=row["group"],
            factor=row["factor"],
            level=row["level"],
            params=PlantParams.from_dict({k[6:]: v for k, v in row.items() if k.startswith("plant_")}),
            disturbance_shape=row["disturbance_shape"],
            disturbance_amplitude=_num(row["disturbance_amplitude"]),
            disturbance_period=_num(row["disturbance_period"]),
            step_time=_num(row["step_time"]),
            disturbance_seed=int(row["disturbance_seed"]),
            reference_amplitude=_num(row["reference_amplitude"]),
            reference_frequency=_num(row["reference_frequency"]),
            initial_state=(_num(row["q1_0"]), _num(row["dq1_0"]), _num(row["q2_0"]), _num(row["dq2_0"])),
            noise_q=_num(row["noise_q"]),
            noise_dq=_num(row["noise_dq"]),
            noise_seed=int(row["noise_seed"]),
            action_delay=_num(row.get("action_delay", 0.0)),
            observation_delay=_num(row.get("observation_delay", 0.0)),
            torque_tau=_num(row.get("torque_tau", 0.0)),
            torque_noise=_num(row.get("torque_noise", 0.0)),
            torque_noise_interval=_num(row.get("torque_noise_interval", 0.0)),
            torque_noise_seed=int(row.get("torque_noise_seed", 0)),
            seed=None if row.get("seed") is None else int(row["seed"]),
        )


#: The fields of :class:`Scenario` that a row holds only when they differ from these defaults.
_EFFECT_DEFAULTS: dict[str, Any] = {
    "action_delay": 0.0,
    "observation_delay": 0.0,
    "torque_tau": 0.0,
    "torque_noise": 0.0,
    "torque_noise_interval": 0.0,
    "torque_noise_seed": 0,
    "seed": None,
}


def _snap(t: float, h: float, minimum: int = 0) -> float:
    """``t`` rounded to a whole number (at least ``minimum``) of plant steps ``h``."""
    return max(round(t / h), minimum) * h


def _period(p: float, h: float) -> float:
    # a whole number of double steps: both half periods (and the noise interval) fall on step boundaries
    return _snap(p, 2.0 * h, 1)


def nominal_scenario(config: RobustnessConfig | None = None) -> Scenario:
    """The paper's scenario (section 5) as scenario 0."""
    cfg = config or RobustnessConfig()
    return Scenario(0, "nominal", "nominal", None, PlantParams(), disturbance_seed=_seed(cfg.seed, 3, 0))


def _sweep_scenario(config: RobustnessConfig, sid: int, index: int, factor: str, level: Any) -> Scenario:
    h = config.plant_step
    base = nominal_scenario(config)
    kw: dict[str, Any] = {
        "disturbance_seed": _seed(config.seed, 3, index + 1),
        "noise_seed": _seed(config.seed, 4, index + 1),
    }
    if factor in PLANT_FIELDS:
        p = PlantParams()
        kw["params"] = p.replace(**{factor: getattr(p, factor) * (1.0 + float(level))})
    elif factor == "payload":
        kw["params"] = PlantParams(payload=float(level))
    elif factor == "disturbance_amplitude":
        kw["disturbance_amplitude"] = float(level)
    elif factor == "disturbance_period":
        kw["disturbance_period"] = _period(float(level), h)
    elif factor == "disturbance_shape":
        kw["disturbance_shape"] = str(level)
        kw["step_time"] = _snap(1.0, h)
    elif factor == "reference_amplitude":
        kw["reference_amplitude"] = float(level)
    elif factor == "reference_frequency":
        kw["reference_frequency"] = float(level)
    elif factor == "initial_angle":
        q = float(level)
        kw["initial_state"] = (q, 0.0, q, 0.0)
    elif factor == "initial_velocity":
        v = float(level)
        kw["initial_state"] = (1.0, v, 1.0, v)
    elif factor == "measurement_noise":
        kw["noise_q"] = float(level)
        kw["noise_dq"] = 10.0 * float(level)
    else:  # pragma: no cover - the config rejects unknown factors
        raise ValueError(f"unknown sweep factor {factor!r}")
    fields = {**base.__dict__, **kw, "id": sid, "group": "sweep", "factor": factor, "level": level}
    return Scenario(**fields)


def _monte_carlo(config: RobustnessConfig, first_id: int) -> list[Scenario]:
    mc = config.monte_carlo
    if mc is None:
        return []
    n, h = mc.n, config.plant_step
    rng = np.random.default_rng([config.seed, 1])
    r = mc.plant_relative
    factors = rng.uniform(1.0 - r, 1.0 + r, size=(n, len(PLANT_FIELDS)))
    payload = rng.uniform(*mc.payload, size=n)
    shapes = rng.integers(0, len(mc.disturbance_shapes), size=n)
    d_amp = rng.uniform(*mc.disturbance_amplitude, size=n)
    d_per = rng.uniform(*mc.disturbance_period, size=n)
    t_step = rng.uniform(*mc.step_time, size=n)
    r_amp = rng.uniform(*mc.reference_amplitude, size=n)
    r_freq = rng.uniform(*mc.reference_frequency, size=n)
    dq0 = rng.uniform(-mc.initial_angle_offset, mc.initial_angle_offset, size=(n, 2))
    dv0 = rng.uniform(-mc.initial_velocity_offset, mc.initial_velocity_offset, size=(n, 2))
    n_q = rng.uniform(*mc.measurement_noise_q, size=n)
    n_dq = rng.uniform(*mc.measurement_noise_dq, size=n)
    nominal = PlantParams()
    out = []
    for i in range(n):
        params = nominal.replace(
            payload=float(payload[i]),
            **{f: getattr(nominal, f) * float(factors[i, j]) for j, f in enumerate(PLANT_FIELDS)},
        )
        x0 = PAPER_INITIAL_STATE
        state = (x0[0] + float(dq0[i, 0]), x0[1] + float(dv0[i, 0]), x0[2] + float(dq0[i, 1]), x0[3] + float(dv0[i, 1]))
        out.append(
            Scenario(
                id=first_id + i,
                group="monte_carlo",
                factor="all",
                level=i,
                params=params,
                disturbance_shape=mc.disturbance_shapes[int(shapes[i])],
                disturbance_amplitude=float(d_amp[i]),
                disturbance_period=_period(float(d_per[i]), h),
                step_time=_snap(float(t_step[i]), h),
                disturbance_seed=_seed(config.seed, 5, i),
                reference_amplitude=float(r_amp[i]),
                reference_frequency=float(r_freq[i]),
                initial_state=state,
                noise_q=float(n_q[i]),
                noise_dq=float(n_dq[i]),
                noise_seed=_seed(config.seed, 6, i),
            )
        )
    return out


def generate_scenarios(config: RobustnessConfig, *, parts: Sequence[str] = ("sweep", "monte_carlo")) -> list[Scenario]:
    """The nominal scenario, then the sweeps and the Monte-Carlo scenarios of ``config`` (see the module doc).

    ``parts`` selects which of "sweep" and "monte_carlo" to include (the nominal scenario is always first).
    """
    bad = sorted(set(parts) - {"sweep", "monte_carlo"})
    if bad:
        raise ValueError(f"unknown scenario part(s) {bad}; expected 'sweep' and/or 'monte_carlo'")
    out = [nominal_scenario(config)]
    if "sweep" in parts:
        index = 0
        for factor, levels in config.sweeps.items():
            for level in levels:
                out.append(_sweep_scenario(config, len(out), index, factor, level))
                index += 1
    if "monte_carlo" in parts:
        out.extend(_monte_carlo(config, len(out)))
    return out


class HeldSine(Signal):
    """``A sin(2 pi t / P)`` per joint, marked piecewise constant: the env samples it at the midpoint of each
    plant step and holds it over the step (the midpoint rule, within O(h^2) of the continuous sinusoid), like
    every other disturbance here, so that one batch can hold every shape."""

    piecewise_constant = True

    def __init__(self, amplitude: ArrayLike = 1.0, period: ArrayLike = 1.0) -> None:
        self._sine = Sinusoid(amplitude=amplitude, frequency=2.0 * math.pi / np.asarray(period, dtype=np.float64))
        self.amplitude = self._sine.amplitude
        self.period = 2.0 * math.pi / self._sine.frequency

    def value(self, t: ArrayLike) -> FloatArray:
        return self._sine.value(t)

    def __repr__(self) -> str:
        return f"HeldSine(amplitude={self.amplitude.tolist()}, period={self.period.tolist()})"


class MixedDisturbance(Signal):
    """Disturbances of several shapes, one per env (square, sine, noise, step or none), all held per step.

    ``shapes`` has one entry per env; each env's value is that of its own :class:`SquareWave`,
    :class:`HeldSine`, :class:`NoiseSignal` or :class:`Step` (built on the rows of that shape only), or 0 for
    "none".
    """

    piecewise_constant = True

    def __init__(
        self,
        shapes: Sequence[str],
        amplitude: ArrayLike,
        period: ArrayLike,
        step_time: ArrayLike,
        seeds: ArrayLike,
    ) -> None:
        bad = sorted(set(shapes) - PIECEWISE_SHAPES)
        if bad:
            raise ValueError(f"unknown disturbance shape(s) {bad}; expected some of {sorted(PIECEWISE_SHAPES)}")
        self.shapes = tuple(shapes)
        n = len(self.shapes)
        a = np.broadcast_to(np.asarray(amplitude, dtype=np.float64).reshape(n, -1), (n, 2))
        p = np.broadcast_to(np.asarray(period, dtype=np.float64).reshape(n, -1), (n, 2))
        ts = np.broadcast_to(np.asarray(step_time, dtype=np.float64).reshape(n, -1), (n, 2))
        sd = np.asarray(seeds, dtype=np.int64).reshape(n)
        codes = np.array([_SHAPE_CODE[s] for s in self.shapes])
        self.num_envs = n
        self._parts: list[tuple[NDArray[np.intp], Signal]] = []
        for shape in ("square", "sine", "noise", "step"):
            idx = np.flatnonzero(codes == _SHAPE_CODE[shape])
            if not idx.size:
                continue
            sig: Signal
            if shape == "square":
                sig = SquareWave(amplitude=a[idx], period=p[idx])
            elif shape == "sine":
                sig = HeldSine(amplitude=a[idx], period=p[idx])
            elif shape == "noise":
                sig = NoiseSignal(amplitude=a[idx], interval=0.5 * p[idx], seed=sd[idx])
            else:
                sig = Step(amplitude=a[idx], time=ts[idx])
            self._parts.append((idx, sig))
        self._all = len(self._parts) == 1 and self._parts[0][0].size == n

    def grid_value(self, times: FloatArray) -> FloatArray:
        """Every env at each of the 1-D ``times`` (one time for the whole batch each): shape ``(B, N, 2)``."""
        tt = np.asarray(times, dtype=np.float64)
        out = np.zeros((tt.size, self.num_envs, 2))
        for idx, sig in self._parts:
            out[:, idx] = sig.grid_value(tt)
        return out

    def value(self, t: ArrayLike) -> FloatArray:
        tt = np.asarray(t, dtype=np.float64)
        if self._all:
            return np.asarray(self._parts[0][1].value(np.broadcast_to(tt, (self.num_envs,))))
        if tt.shape not in ((), (self.num_envs,)):
            raise ValueError(f"MixedDisturbance takes one time or one per env ({self.num_envs}), got shape {tt.shape}")
        tt = np.broadcast_to(tt, (self.num_envs,))
        out = np.zeros((self.num_envs, 2))
        for idx, sig in self._parts:
            out[idx] = sig.value(tt[idx])
        return out

    def edges_aligned(self, h: float) -> bool:
        return all(sig.edges_aligned(h) for _, sig in self._parts)

    def __repr__(self) -> str:
        counts = {s: self.shapes.count(s) for s in sorted(set(self.shapes))}
        return f"MixedDisturbance({self.num_envs} envs: {counts})"


def batch_signals(scenarios: Sequence[Scenario]) -> tuple[Sinusoid, MixedDisturbance]:
    """Reference and disturbance of a batch (parameters of shape ``(N, 2)``, one row per scenario) for the native
    vector env, which samples them for blocks of plant steps at once (:class:`~afsmc_gym.envs.tables.SignalTable`)."""
    if not scenarios:
        raise ValueError("batch_signals needs at least one scenario")
    n = len(scenarios)
    col = np.ones((n, 2))
    ref = Sinusoid(
        amplitude=col * np.array([[s.reference_amplitude] for s in scenarios]),
        frequency=col * np.array([[s.reference_frequency] for s in scenarios]),
    )
    dist = MixedDisturbance(
        [s.disturbance_shape for s in scenarios],
        col * np.array([[s.disturbance_amplitude] for s in scenarios]),
        col * np.array([[s.disturbance_period] for s in scenarios]),
        col * np.array([[s.step_time] for s in scenarios]),
        [s.disturbance_seed for s in scenarios],
    )
    return ref, dist
