"""The robustness benchmark's configuration: typed, frozen dataclasses loaded from YAML.

Layout (``configs/robustness.yaml`` writes every key with its default)::

    seed: 2026                # every scenario is drawn from this seed
    horizon: 20.0             # s per run
    control_period: 0.001     # s; substeps: plant RK4 steps per control period
    torque_bound: 50.0        # N*m: a run "exceeds the torque bound" if |u_i| ever goes above it
    policies: [CSW, FSW, VUFSW]
    agents: []                # paths of trained agents (afsmc_gym.sim.policies.load_agent)
    monte_carlo: {n: 1000, plant_relative: 0.2, ...}   # all factors at once (null: none)
    sweeps: {m1: [-0.5, ..., 0.5], payload: [...], ...} # one factor at a time, levels per factor

A section may omit keys (their defaults apply); unknown keys, wrong types, empty or reversed ranges and
non-finite values raise ``ValueError`` naming the key. Numbers written like ``1e-3`` (a string to PyYAML) are
converted explicitly. Ranges ``[lo, hi]`` are drawn uniformly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from afsmc_gym.config import real_number as _number
from afsmc_gym.validation import check_number, whole_steps
from afsmc_gym.vocabulary import CONTROLLER_NAMES, canonical_name

__all__ = [
    "DISTURBANCE_SHAPES",
    "PLANT_FIELDS",
    "SWEEP_FACTORS",
    "MonteCarloConfig",
    "RobustnessConfig",
    "load_config",
]

#: Physical parameters perturbed by a relative factor (PlantParams fields).
PLANT_FIELDS: tuple[str, ...] = ("m1", "me", "l1", "lc1", "lce", "I1", "Ie", "delta_e")
#: Disturbance shapes: MATLAB square wave, sinusoid, held uniform noise, a step, and none.
DISTURBANCE_SHAPES: tuple[str, ...] = ("square", "sine", "noise", "step", "none")

#: Sweep factor -> (what a level means, nominal level).
SWEEP_FACTORS: dict[str, tuple[str, Any]] = {
    **{name: (f"relative change of {name} (level x: {name} * (1 + x))", 0.0) for name in PLANT_FIELDS},
    "payload": ("point mass (kg) on the end effector, 1.2 m from joint 2", 0.0),
    "disturbance_amplitude": ("amplitude of the square-wave disturbance (rad/s^2; paper: 1)", 1.0),
    "disturbance_period": ("period of the square-wave disturbance (s; paper: 1)", 1.0),
    "disturbance_shape": (
        f"shape of the disturbance, amplitude 1, period 1 s: one of {list(DISTURBANCE_SHAPES)}",
        "square",
    ),
    "reference_amplitude": ("amplitude of the reference y_d = A sin(w t) (rad; paper: 1)", 1.0),
    "reference_frequency": ("frequency w of the reference (rad/s; paper: 1)", 1.0),
    "initial_angle": ("initial angles q1(0) = q2(0) (rad; paper: 1)", 1.0),
    "initial_velocity": ("initial rates dq1(0) = dq2(0) (rad/s; paper: 0)", 0.0),
    "measurement_noise": ("std of the angle measurement noise (rad); the rates get 10x that (rad/s)", 0.0),
}

Range = tuple[float, float]


def _integer(where: str, value: Any, minimum: int) -> int:
    """An integer >= ``minimum`` (a whole float such as ``3.0`` counts), else ``ValueError`` naming ``where``."""
    out = check_number(
        value, where, integer=True, minimum=minimum, whole_floats=True, allow_str=False, type_error=ValueError
    )
    return int(out)


def _range(where: str, value: Any, *, lo: float | None = None, hi: float | None = None) -> Range:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence) or len(value) != 2:
        raise ValueError(f"{where} must be a range [lo, hi] of two numbers, got {value!r}")
    a, b = _number(where, value[0]), _number(where, value[1])
    if a > b:
        raise ValueError(f"{where} must have lo <= hi, got {list(value)!r}")
    if (lo is not None and a < lo) or (hi is not None and b > hi):
        raise ValueError(f"{where} must lie within [{lo}, {hi}], got {list(value)!r}")
    return (a, b)


def _unknown(where: str, values: Mapping[str, Any], known: Sequence[str]) -> None:
    bad = sorted(set(values) - set(known))
    if bad:
        raise ValueError(f"unknown key(s) {bad} in {where}; expected a subset of {sorted(known)}")


@dataclass(frozen=True)
class MonteCarloConfig:
    """All factors at once: ``n`` scenarios, each factor drawn independently from its range."""

    #: Number of perturbed scenarios.
    n: int = 1000
    #: Each of m1, me, l1, lc1, lce, I1, Ie, delta_e is multiplied by U(1 - r, 1 + r), independently.
    plant_relative: float = 0.2
    #: Payload mass (kg) on the end effector, U(lo, hi).
    payload: Range = (0.0, 0.5)
    #: Disturbance shapes, drawn with equal probability.
    disturbance_shapes: tuple[str, ...] = ("square", "sine", "noise", "step")
    #: Disturbance amplitude (rad/s^2, the same on both joints), U(lo, hi).
    disturbance_amplitude: Range = (0.5, 2.0)
    #: Disturbance period (s): of the square wave and the sinusoid; the noise is held over half a period.
    disturbance_period: Range = (0.5, 2.0)
    #: Time (s) of the step disturbance, U(lo, hi).
    step_time: Range = (0.0, 10.0)
    #: Reference amplitude A (rad) in ``y_d = A sin(w t)``, U(lo, hi).
    reference_amplitude: Range = (0.5, 1.5)
    #: Reference frequency w (rad/s), U(lo, hi).
    reference_frequency: Range = (0.5, 1.5)
    #: Initial angles ``q_i(0) = 1 + U(-a, a)`` (rad), independently per joint.
    initial_angle_offset: float = 0.5
    #: Initial rates ``dq_i(0) = U(-a, a)`` (rad/s), independently per joint.
    initial_velocity_offset: float = 0.5
    #: Std (rad) of the angle measurement noise, U(lo, hi) per scenario.
    measurement_noise_q: Range = (0.0, 1.0e-3)
    #: Std (rad/s) of the rate measurement noise, U(lo, hi) per scenario.
    measurement_noise_dq: Range = (0.0, 1.0e-2)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> MonteCarloConfig:
        where = "monte_carlo"
        if not isinstance(values, Mapping):
            raise ValueError(f"{where} must be a mapping (or null), got {values!r}")
        _unknown(where, values, [f.name for f in fields(cls)])
        kw: dict[str, Any] = {}
        for key, v in values.items():
            name = f"{where}.{key}"
            if key == "n":
                kw[key] = _integer(name, v, 1)
            elif key == "plant_relative":
                r = _number(name, v)
                if not 0.0 <= r < 1.0:
                    raise ValueError(f"{name} is a relative range and must be in [0, 1), got {v!r}")
                kw[key] = r
            elif key in ("initial_angle_offset", "initial_velocity_offset"):
                r = _number(name, v)
                if r < 0:
                    raise ValueError(f"{name} must be >= 0, got {v!r}")
                kw[key] = r
            elif key == "disturbance_shapes":
                if isinstance(v, str) or not isinstance(v, Sequence) or not v:
                    raise ValueError(f"{name} must be a non-empty list of shapes, got {v!r}")
                bad = [s for s in v if s not in DISTURBANCE_SHAPES]
                if bad:
                    raise ValueError(f"{name}: unknown shape(s) {bad}; expected some of {list(DISTURBANCE_SHAPES)}")
                kw[key] = tuple(str(s) for s in v)
            elif key in ("disturbance_period", "reference_frequency"):
                kw[key] = _range(name, v, lo=0.0)
                if kw[key][0] <= 0:
                    raise ValueError(f"{name} must be > 0, got {list(v)!r}")
            else:
                kw[key] = _range(name, v, lo=0.0 if key != "disturbance_amplitude" else None)
        return cls(**kw)


def _sweep_levels(factor: str, levels: Any) -> tuple[Any, ...]:
    where = f"sweeps.{factor}"
    if isinstance(levels, (str, bytes, Mapping)) or not isinstance(levels, Sequence) or not levels:
        raise ValueError(f"{where} must be a non-empty list of levels, got {levels!r}")
    if factor == "disturbance_shape":
        bad = [s for s in levels if s not in DISTURBANCE_SHAPES]
        if bad:
            raise ValueError(f"{where}: unknown shape(s) {bad}; expected some of {list(DISTURBANCE_SHAPES)}")
        return tuple(str(s) for s in levels)
    out = tuple(_number(where, v) for v in levels)
    if factor in PLANT_FIELDS and any(v <= -1.0 for v in out):
        raise ValueError(f"{where}: a relative change must be > -1 (the parameter stays positive), got {list(out)}")
    if factor in ("payload", "measurement_noise") and any(v < 0 for v in out):
        raise ValueError(f"{where}: levels must be >= 0, got {list(out)}")
    if factor in ("disturbance_period", "reference_frequency") and any(v <= 0 for v in out):
        raise ValueError(f"{where}: levels must be > 0, got {list(out)}")
    return out


def _default_sweeps() -> dict[str, tuple[Any, ...]]:
    rel = (-0.5, -0.25, 0.0, 0.25, 0.5)
    return {
        **dict.fromkeys(PLANT_FIELDS, rel),
        "payload": (0.0, 0.25, 0.5, 1.0, 2.0),
        "disturbance_amplitude": (0.0, 0.5, 1.0, 2.0, 4.0, 8.0),
        "disturbance_period": (0.25, 0.5, 1.0, 2.0, 4.0),
        "disturbance_shape": ("none", "square", "sine", "noise", "step"),
        "reference_amplitude": (0.25, 0.5, 1.0, 1.5, 2.0),
        "reference_frequency": (0.25, 0.5, 1.0, 2.0, 4.0),
        "initial_angle": (-1.0, 0.0, 0.5, 1.0, 1.5, 2.0),
        "initial_velocity": (-2.0, -1.0, 0.0, 1.0, 2.0),
        "measurement_noise": (0.0, 1.0e-4, 3.0e-4, 1.0e-3, 3.0e-3),
    }


@dataclass(frozen=True)
class RobustnessConfig:
    """The whole benchmark: settings, policies, the Monte-Carlo section and the one-factor sweeps."""

    #: Master seed: the scenario set (and every noise stream) is a function of it.
    seed: int = 2026
    #: Length of each run (s).
    horizon: float = 20.0
    #: Control period (s) of the controllers (agents keep their own).
    control_period: float = 1.0e-3
    #: Plant RK4 steps per control period.
    substeps: int = 1
    #: Torque bound (N*m): a run whose applied |u_i| ever exceeds it counts as exceeding it.
    torque_bound: float = 50.0
    #: Controllers to evaluate ("CSW", "FSW", "VUFSW", "VUFSW-fit").
    policies: tuple[str, ...] = CONTROLLER_NAMES
    #: Trained agents to evaluate (paths for afsmc_gym.sim.policies.load_agent).
    agents: tuple[str, ...] = ()
    #: Monte-Carlo scenarios an agent runs (the first ones; the rest are skipped): agents step one scenario at a
    #: time, about 0.5-1 s each for 20 s. None: all.
    agent_monte_carlo: int | None = None
    #: A controller config YAML (afsmc_gym.config.load_configs layout); None: the paper's parameters.
    controller_config: str | None = None
    #: All factors at once; None: no Monte-Carlo part.
    monte_carlo: MonteCarloConfig | None = field(default_factory=MonteCarloConfig)
    #: One factor at a time: factor -> levels (see SWEEP_FACTORS); the other factors stay nominal.
    sweeps: dict[str, tuple[Any, ...]] = field(default_factory=_default_sweeps)

    @property
    def plant_step(self) -> float:
        return self.control_period / self.substeps

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> RobustnessConfig:
        """Validate a mapping (the YAML's content); every bad value raises ``ValueError`` naming its key."""
        if not isinstance(values, Mapping):
            raise ValueError(f"a robustness config must be a mapping, got {values!r}")
        _unknown("the robustness config", values, [f.name for f in fields(cls)])
        kw: dict[str, Any] = {}
        for key, v in values.items():
            if key == "seed":
                kw[key] = _integer("seed", v, 0)
            elif key == "substeps":
                kw[key] = _integer("substeps", v, 1)
            elif key in ("horizon", "control_period", "torque_bound"):
                kw[key] = float(check_number(v, key, positive=True, type_error=ValueError))
            elif key == "policies":
                if isinstance(v, str) or not isinstance(v, Sequence):
                    raise ValueError(f"policies must be a list of controller names, got {v!r}")
                try:
                    names = [canonical_name(p, "policy") for p in v]
                except ValueError as exc:
                    raise ValueError(f"policies: {exc}") from None
                if len(set(names)) != len(names):
                    raise ValueError(f"policies lists a controller twice: {names}")
                kw[key] = tuple(names)
            elif key == "agents":
                if isinstance(v, str) or not isinstance(v, Sequence) or not all(isinstance(p, str) for p in v):
                    raise ValueError(f"agents must be a list of paths, got {v!r}")
                kw[key] = tuple(v)
            elif key == "agent_monte_carlo":
                kw[key] = None if v is None else _integer(key, v, 0)
            elif key == "controller_config":
                if v is not None and not isinstance(v, str):
                    raise ValueError(f"controller_config must be a path or null, got {v!r}")
                kw[key] = v
            elif key == "monte_carlo":
                kw[key] = None if v is None else MonteCarloConfig.from_dict(v)
            elif key == "sweeps":
                if v is None:
                    kw[key] = {}
                    continue
                if not isinstance(v, Mapping):
                    raise ValueError(f"sweeps must map factors to lists of levels, got {v!r}")
                _unknown("sweeps", v, list(SWEEP_FACTORS))
                kw[key] = {str(f): _sweep_levels(str(f), lv) for f, lv in v.items()}
        cfg = cls(**kw)
        whole_steps(cfg.horizon, cfg.control_period, what="horizon")
        if not cfg.policies and not cfg.agents:
            raise ValueError("the robustness config names no policy: give policies or agents")
        return cfg

    def replace(self, **changes: Any) -> RobustnessConfig:
        """A validated copy with some top-level keys changed (values in the YAML's form)."""
        data = self.to_dict()
        data.update(changes)
        return RobustnessConfig.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        """The YAML layout, as plain lists and dicts."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, MonteCarloConfig):
                v = {k: list(x) if isinstance(x, tuple) else x for k, x in asdict(v).items()}
            elif isinstance(v, dict):
                v = {k: list(x) for k, x in v.items()}
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out


def load_config(path: str | Path) -> RobustnessConfig:
    """Read a robustness YAML; a missing file raises ``FileNotFoundError``, bad content ``ValueError``."""
    from afsmc_gym.validation import read_yaml

    p = Path(path)
    data = read_yaml(p, "robustness config")  # a malformed file names its line
    try:
        return RobustnessConfig.from_dict({} if data is None else data)
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
