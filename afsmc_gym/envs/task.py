"""The tracking task's settings, shared by the single env and the native vector env (one place validates them)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import logger, spaces
from numpy.typing import ArrayLike, NDArray

from afsmc_gym.dynamics import PlantParams
from afsmc_gym.kernels.plant import limit_vector
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.signals import (
    Reference,
    Signal,
    paper_disturbance,
    paper_reference,
    reference_from_config,
    signal_from_config,
)
from afsmc_gym.validation import check_number, whole_steps

__all__ = ["PAPER_INITIAL_STATE", "RESET_OPTION_KEYS", "TaskSpec", "as_params"]

#: x0 = [q1, dq1, q2, dq2] of section 5.
PAPER_INITIAL_STATE = (1.0, 0.0, 1.0, 0.0)
#: Keys accepted by ``reset(options=...)``.
RESET_OPTION_KEYS = frozenset({"state", "params", "disturbance", "reference"})


def _reals(name: str, value: Any, length: int, what: str) -> tuple[float, ...]:
    """``length`` real numbers, or ``TypeError`` / ``ValueError`` naming ``name``: anything that is not a real
    number (a bool, a non-numeric string, a list, None) raises ``TypeError``; a numeric string ("1e-3", as
    PyYAML reads it) is converted; non-finite values pass (the callers check them)."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TypeError(f"{name} must be a sequence of {length} real numbers ({what}), got {value!r}")
    items = list(np.asarray(value, dtype=object).ravel()) if isinstance(value, np.ndarray) else list(value)
    if len(items) != length or (isinstance(value, np.ndarray) and value.ndim != 1):
        raise ValueError(f"{name} must have shape ({length},) ({what}), got {value!r}")
    return tuple(float(check_number(v, f"{name}[{i}]", finite=False)) for i, v in enumerate(items))


def _positive(name: str, value: Any) -> float:
    return float(check_number(value, name, positive=True))


def _nonnegative(name: str, value: Any) -> float:
    return float(check_number(value, name, nonnegative=True))


def as_params(value: PlantParams | Mapping[str, Any] | None) -> PlantParams:
    """A :class:`PlantParams` from itself, a mapping of its fields, or ``None`` (the paper's)."""
    if value is None:
        return PlantParams()
    if isinstance(value, PlantParams):
        return value
    if isinstance(value, Mapping):
        return PlantParams.from_dict(dict(value))
    raise TypeError(f"params must be a PlantParams or a mapping of its fields, got {value!r}")


def as_state(value: ArrayLike, name: str = "initial state") -> NDArray[np.float64]:
    """Validate a plant state ``[q1, dq1, q2, dq2]``."""
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "fiu":
        value = _reals(name, value, 4, "[q1, dq1, q2, dq2]")
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (4,):
        raise ValueError(f"{name} must have shape (4,) [q1, dq1, q2, dq2], got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class TaskSpec:
    """Everything that defines an episode of the tracking task; built from the env's keyword arguments."""

    control_period: float = 1e-3
    substeps: int = 1
    horizon: float | None = 20.0
    params: PlantParams = field(default_factory=PlantParams)
    reference: Reference = field(default_factory=paper_reference)
    disturbance: Signal = field(default_factory=paper_disturbance)
    initial_state: tuple[float, float, float, float] = PAPER_INITIAL_STATE
    init_noise: float = 0.0
    param_noise: float = 0.0
    max_torque: float = 100.0
    error_weight: float = 1.0
    torque_weight: float = 1e-4
    max_angle: float = 100.0
    max_velocity: float = 1000.0
    divergence_penalty: float = 10.0

    @classmethod
    def build(
        cls,
        control_period: float = 1e-3,
        substeps: int = 1,
        horizon: float | None = 20.0,
        params: PlantParams | Mapping[str, Any] | None = None,
        reference: Reference | Mapping[str, Any] | None = None,
        disturbance: Signal | Mapping[str, Any] | str | None = "paper",
        initial_state: Sequence[float] = PAPER_INITIAL_STATE,
        init_noise: float = 0.0,
        param_noise: float = 0.0,
        max_torque: float = 100.0,
        reward_weights: Sequence[float] = (1.0, 1e-4),
        max_angle: float = 100.0,
        max_velocity: float = 1000.0,
        divergence_penalty: float = 10.0,
    ) -> TaskSpec:
        """Validate the env's keyword arguments; every bad value raises an error that names it."""
        control_period = _positive("control_period", control_period)
        check_number(substeps, "substeps", integer=True, minimum=1, allow_str=False)
        if horizon is not None:
            horizon = _positive("horizon", horizon)
            whole_steps(horizon, control_period, what="horizon")
        if isinstance(disturbance, str):
            if disturbance != "paper":
                raise ValueError(f"disturbance must be a Signal, a mapping, None or 'paper', got {disturbance!r}")
            dist: Signal = paper_disturbance()
        else:
            dist = signal_from_config(disturbance)
        weights = _reals("reward_weights", reward_weights, 2, "error weight, torque weight")
        if not all(math.isfinite(w) and w >= 0 for w in weights):
            raise ValueError(f"reward_weights must be two finite values >= 0 (error, torque), got {reward_weights!r}")
        spec = cls(
            control_period=control_period,
            substeps=int(substeps),
            horizon=horizon,
            params=as_params(params),
            reference=reference_from_config(reference),
            disturbance=dist,
            initial_state=tuple(as_state(initial_state).tolist()),  # type: ignore[arg-type]
            init_noise=_nonnegative("init_noise", init_noise),
            param_noise=_nonnegative("param_noise", param_noise),
            max_torque=_positive("max_torque", max_torque),
            error_weight=weights[0],
            torque_weight=weights[1],
            max_angle=_positive("max_angle", max_angle),
            max_velocity=_positive("max_velocity", max_velocity),
            divergence_penalty=_nonnegative("divergence_penalty", divergence_penalty),
        )
        if spec.param_noise >= 1.0:
            raise ValueError(f"param_noise is a relative range and must be < 1, got {param_noise!r}")
        spec.check_disturbance(spec.disturbance)
        return spec

    @property
    def plant_step(self) -> float:
        """The plant's integration step ``h = control_period / substeps`` (s)."""
        return self.control_period / self.substeps

    def kernel_limits(self) -> NDArray[np.float64]:
        """The plant kernels' limit vector (:func:`afsmc_gym.kernels.plant.limit_vector`): ``[h, substeps,
        max_angle, max_velocity, error_weight, torque_weight, control_period, max_torque]``."""
        return limit_vector(
            self.plant_step,
            self.substeps,
            self.max_angle,
            self.max_velocity,
            self.error_weight,
            self.torque_weight,
            self.control_period,
            self.max_torque,
        )

    @property
    def max_steps(self) -> int | None:
        """Control steps per episode (``None``: no time limit)."""
        if self.horizon is None:
            return None
        return round(self.horizon / self.control_period)

    def spaces(self) -> tuple[spaces.Box, spaces.Box]:
        """``(action_space, observation_space)`` of one env: torques in N*m (a float32 Box, the ecosystem's
        convention; any float action is taken and the physics stays float64), and the 14 observations."""
        high = np.full(2, self.max_torque, dtype=np.float32)
        return (
            spaces.Box(-high, high, dtype=np.float32),
            spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float64),
        )

    def episode_signals(self, opts: Mapping[str, Any]) -> tuple[Reference, Signal]:
        """The reference and disturbance of an episode: from validated reset options, else the task's."""
        reference = reference_from_config(opts["reference"]) if "reference" in opts else self.reference
        if "disturbance" in opts:
            disturbance = signal_from_config(opts["disturbance"])
            self.check_disturbance(disturbance)
        else:
            disturbance = self.disturbance
        return reference, disturbance

    def check_disturbance(self, disturbance: Signal) -> None:
        if not disturbance.edges_aligned(self.plant_step):
            logger.warn(
                f"the edges of {disturbance!r} do not all fall on plant-step boundaries (h = {self.plant_step} s); "
                "steps that straddle an edge see the value at their midpoint"
            )

    def draw_params(self, base: PlantParams, rng: np.random.Generator) -> PlantParams:
        """Perturb each physical parameter by a relative uniform draw in ``+-param_noise`` (if configured)."""
        if self.param_noise == 0.0:
            return base
        names = ("m1", "me", "l1", "lc1", "lce", "I1", "Ie", "delta_e")
        factors = rng.uniform(1.0 - self.param_noise, 1.0 + self.param_noise, size=len(names))
        return base.replace(**{n: getattr(base, n) * f for n, f in zip(names, factors, strict=True)})

    def draw_state(self, base: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
        """Add a uniform draw in ``+-init_noise`` to each state component (if configured)."""
        if self.init_noise == 0.0:
            return base.copy()
        return base + rng.uniform(-self.init_noise, self.init_noise, size=4)


def check_options(options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Reject unknown ``reset`` options with an error that lists the valid keys."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(f"reset options must be a mapping, got {options!r}")
    unknown = sorted(set(options) - RESET_OPTION_KEYS)
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; expected a subset of {sorted(RESET_OPTION_KEYS)}")
    return dict(options)
