"""Typed, frozen configurations of the three controllers and of the model-based references, loaded from YAML.

The dataclass defaults are the single source of truth for the paper's parameters (section 5);
``configs/paper.yaml`` in the repository writes the same values out (``tests/core/test_config.py`` holds the two
equal) and :func:`paper_yaml` regenerates it.

YAML layout: one mapping per controller, keyed by its name::

    CSW:   {lam: [5.0, 5.0], gamma1: 1.0, ..., eta: [13.0, 6.0], k0: 0.0, csw_omega_hat: false}
    FSW:   {...}
    VUFSW: {...}

A controller section may omit keys (their defaults apply); unknown keys, wrong lengths, negative gains or
bounds and non-finite values raise ``ValueError`` naming the key. The time step is not a setting of the laws: a
controller integrates its adaptation laws at the control period of the env it runs in, which whoever builds it
passes (``make_controller(name, dt=...)``; the harness, the envs and the runners pass the env's period), so a
``dt`` key is refused with that explanation. Numbers written like ``1e6`` (which PyYAML
reads as a string) are converted explicitly.

Every reading of the paper that ``docs/readings.md`` lists has a named switch here:

- ``fsw_contracted_input`` (FSW): evaluate FSW's switching basis at ``s / alpha(s)`` as (4.11) literally writes;
  default False (fixed universe, alpha = 1).
- ``k0`` and ``csw_omega_hat`` (CSW): the extra ``k0 s_i`` term and the ``omega_hat`` compensation of the
  reconstructed law of ref. [21]; defaults 0 and False.
- ``projection`` (all): apply the projection operators of (4.18)/(4.29); default True (False: raw laws, for the
  sensitivity study only).
- The references (``PD``, ``CTC``, ``NMPC``, ``CTC-oracle``; :data:`REFERENCE_CONFIG_CLASSES`) have configs of
  their own (:class:`PDConfig`, :class:`CTCConfig`, :class:`NMPCConfig`, :class:`CTCOracleConfig`), with the
  plain forms ``CTC-plain`` and ``NMPC-plain`` as presets (:data:`REFERENCE_PRESETS`); ``configs/references.yaml``
  writes them out (:func:`references_yaml`).
- The bounds ``Me``, ``Ms``, ``M`` and the initial values ``beta0`` (beta_1(0) = 5 > M_1 = 2 is the published
  default and is kept) are plain fields, so that the bound sweep of the reproduction report is a config
  change.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, ClassVar, Self

import yaml

from afsmc_gym.dynamics import PlantParams
from afsmc_gym.validation import check_number
from afsmc_gym.vocabulary import CONTROLLER_NAMES, canonical_name

__all__ = [
    "CONFIG_CLASSES",
    "NOMINAL_MODEL",
    "POLICY_NAMES",
    "PRESETS",
    "REFERENCE_CONFIG_CLASSES",
    "REFERENCE_PRESETS",
    "VUFSW_FIT",
    "CSWConfig",
    "CTCConfig",
    "CTCOracleConfig",
    "ConfigBase",
    "ControllerConfig",
    "FSWConfig",
    "NMPCConfig",
    "PDConfig",
    "Preset",
    "ReferenceConfig",
    "VUFSWConfig",
    "base_controller_name",
    "canonical_name",
    "config_class",
    "config_from_dict",
    "default_config",
    "load_configs",
    "paper_row",
    "paper_yaml",
    "preset_yaml",
    "real_number",
    "references_yaml",
]

Pair = tuple[float, float]


def real_number(where: str, value: Any) -> float:
    """A finite real number from a config value; ``where`` names it in the error (e.g. ``"VUFSWConfig.M"``).

    Strings are converted explicitly: PyYAML reads ``1e6`` (no dot, no sign in the exponent) as a string.
    Every bad value, of the wrong type too, raises ``ValueError`` (:func:`~afsmc_gym.validation.check_number`).
    """
    return float(check_number(value, where, type_error=ValueError))


def _to_float(cls_name: str, key: str, value: Any, **rules: bool) -> float:
    return float(check_number(value, f"{cls_name}.{key}", type_error=ValueError, **rules))


def _to_vector(cls_name: str, key: str, value: Any, length: int, **rules: bool) -> tuple[float, ...]:
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__"):
        raise ValueError(f"{cls_name}.{key} must be a list of {length} numbers, got {value!r}")
    if len(value) != length:
        raise ValueError(f"{cls_name}.{key} must have length {length}, got {len(value)}: {list(value)!r}")
    return tuple(_to_float(cls_name, key, v, **rules) for v in value)


@dataclass(frozen=True)
class ConfigBase:
    """The validation every controller config shares: numbers to ``float``, sequences to tuples of the declared
    length, booleans, integers, choices, signs; unknown keys refused by name. A config declares its fields and
    the class variables below that say how each is checked."""

    name: ClassVar[str] = "base"
    _pairs: ClassVar[tuple[str, ...]] = ()
    _vectors: ClassVar[dict[str, int]] = {}
    _bools: ClassVar[tuple[str, ...]] = ()
    _ints: ClassVar[tuple[str, ...]] = ()
    #: The least value of each integer field (2 when not listed).
    _int_minimum: ClassVar[dict[str, int]] = {}
    #: String fields and their valid values.
    _choices: ClassVar[dict[str, tuple[str, ...]]] = {}
    _positive: ClassVar[tuple[str, ...]] = ()
    _nonnegative: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        cls = type(self).__name__
        for f in fields(self):
            key = f.name
            value = getattr(self, key)
            if key in self._bools:
                if not isinstance(value, bool):
                    raise ValueError(f"{cls}.{key} must be true or false, got {value!r}")
                continue
            if key in self._choices:
                if not isinstance(value, str) or value not in self._choices[key]:
                    raise ValueError(f"{cls}.{key} must be one of {list(self._choices[key])}, got {value!r}")
                continue
            if key in self._ints:
                least = self._int_minimum.get(key, 2)
                check_number(value, f"{cls}.{key}", integer=True, minimum=least, allow_str=False, type_error=ValueError)
                continue
            rules = {"positive": key in self._positive, "nonnegative": key in self._nonnegative}
            if key in self._pairs:
                norm: Any = _to_vector(cls, key, value, 2, **rules)
            elif key in self._vectors:
                norm = _to_vector(cls, key, value, self._vectors[key], **rules)
            else:
                norm = _to_float(cls, key, value, **rules)
            object.__setattr__(self, key, norm)
        self._check_extra()

    def _check_extra(self) -> None:
        """Cross-field checks of subclasses."""

    @classmethod
    def field_names(cls) -> list[str]:
        """The valid keys of this config, in declaration order."""
        return [f.name for f in fields(cls)]

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Self:
        """Build from a mapping; unknown keys raise ``ValueError`` naming them and listing the valid ones."""
        if not isinstance(values, Mapping):
            raise ValueError(f"a {cls.__name__} must be built from a mapping, got {values!r}")
        cls._check_keys(values)
        return cls(**dict(values))

    @classmethod
    def _check_keys(cls, keys: Iterable[str]) -> None:
        valid = cls.field_names()
        unknown = [k for k in keys if k not in valid]
        if "dt" in unknown:
            raise ValueError(
                f"dt is not a {cls.__name__} key: a controller integrates its laws at the control period of the env "
                "it runs in, set by whoever builds it (make_controller(name, dt=...); the harness and the envs pass "
                "their control period); remove dt from the controller's settings"
            )
        if unknown:
            raise ValueError(f"unknown {cls.__name__} key(s) {unknown}; valid keys are {valid}")

    def to_dict(self) -> dict[str, Any]:
        """Plain YAML-ready values (tuples become lists)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    def replace(self, **changes: Any) -> Self:
        """A validated copy with some fields changed (unknown keys raise ``ValueError``)."""
        self._check_keys(changes)
        merged = self.to_dict()
        merged.update(changes)
        return type(self)(**merged)


@dataclass(frozen=True)
class ControllerConfig(ConfigBase):
    """Parameters shared by the three controllers (section 5); the defaults are the paper's.

    Fields are validated and normalised (numbers to ``float``, sequences to tuples) on construction.
    """

    #: Sliding-surface slopes lambda_i of ``s_i = de_i + lambda_i e_i`` (2.5), one per joint.
    lam: Pair = (5.0, 5.0)
    #: Adaptation gain gamma_1 of the equivalent-control parameters theta_e (4.18), (4.29).
    gamma1: float = 1.0
    #: Adaptation gain gamma of the compensation term omega_hat (4.18), (4.29).
    gamma: float = 1.0
    #: Bounds M_ei on ||theta_ei|| (4.8), one per joint.
    Me: Pair = (2.0, 1.0)
    #: Initial value of every one of the 81 entries of theta_ei (Design procedure, step 3: 0).
    theta_e0: float = 0.0
    #: Initial value of omega_hat_i, one per joint.
    omega_hat0: Pair = (0.0, 0.0)
    #: Half-width E of the universe [-E, E] of every input of the equivalent-control system (section 5: 1).
    eq_universe: float = 1.0
    #: Number of triangular sets per input of the equivalent-control system (section 5: 3, so 81 rules).
    eq_sets: int = 3
    #: Apply the projection operators of (4.18)/(4.29) (False: the raw laws; sensitivity study only).
    projection: bool = True

    name: ClassVar[str] = "base"
    _pairs: ClassVar[tuple[str, ...]] = ("lam", "Me", "omega_hat0")
    _vectors: ClassVar[dict[str, int]] = {}
    _bools: ClassVar[tuple[str, ...]] = ("projection",)
    _ints: ClassVar[tuple[str, ...]] = ("eq_sets",)
    _positive: ClassVar[tuple[str, ...]] = ("lam", "eq_universe")
    _nonnegative: ClassVar[tuple[str, ...]] = ("gamma1", "gamma", "Me")


@dataclass(frozen=True)
class CSWConfig(ControllerConfig):
    """DAFSMC with a classical switching term (ref. [21], the paper's comparison controller).

    ``u_i = theta_ei' xi(x) + eta_i sign(s_i) [+ k0 s_i] [+ omega_hat_i]``.
    """

    #: Switching gains eta_i (section 5: 13, 6).
    eta: Pair = (13.0, 6.0)
    #: Gain of an extra linear term ``k0 s_i`` (reading of [21]; default 0: absent).
    k0: float = 0.0
    #: Add the adaptive compensation ``omega_hat_i`` with ``d omega_hat_i / dt = gamma s_i`` (default False).
    csw_omega_hat: bool = False

    name: ClassVar[str] = "CSW"
    _pairs = (*ControllerConfig._pairs, "eta")
    _bools = (*ControllerConfig._bools, "csw_omega_hat")
    _nonnegative = (*ControllerConfig._nonnegative, "eta", "k0")


@dataclass(frozen=True)
class _SwitchingFuzzyConfig(ControllerConfig):
    """Fields shared by FSW and VUFSW: the switching fuzzy system (4.10)-(4.11), Table 1, and the universe."""

    #: Consequents theta_si of the 7 rules NB..PB, initial (FSW) or fixed (VUFSW) values (section 5).
    theta_s0: tuple[float, ...] = (-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0)
    #: Half-width E of the switching system's input universe [-E, E] (section 5: 2).
    sw_universe: float = 2.0
    #: lambda of the contraction-expansion factor alpha(s) = 1 - lambda exp(-k s^2) (section 5: 0.95).
    vu_lambda: float = 0.95
    #: k of the contraction-expansion factor (section 5: 1).
    vu_k: float = 1.0

    _vectors: ClassVar[dict[str, int]] = {"theta_s0": 7}
    _positive = (*ControllerConfig._positive, "sw_universe")
    _nonnegative = (*ControllerConfig._nonnegative, "vu_k", "vu_lambda")

    def _check_extra(self) -> None:
        if not self.vu_lambda < 1.0:
            raise ValueError(f"{type(self).__name__}.vu_lambda must be < 1 so that alpha > 0, got {self.vu_lambda}")


@dataclass(frozen=True)
class FSWConfig(_SwitchingFuzzyConfig):
    """DAFSMC with a fuzzy switching term (section 4.2): control law (4.13), adaptation laws (4.18)."""

    #: Adaptation gain gamma_2 of theta_s (4.18).
    gamma2: float = 8.0
    #: Bounds M_si on ||theta_si|| (4.12), one per joint.
    Ms: Pair = (50.0, 20.0)
    #: Evaluate the switching basis at s / alpha(s), as (4.11) literally writes (default False: alpha = 1).
    fsw_contracted_input: bool = False

    name: ClassVar[str] = "FSW"
    _pairs = (*ControllerConfig._pairs, "Ms")
    _bools = (*ControllerConfig._bools, "fsw_contracted_input")
    _nonnegative = (*_SwitchingFuzzyConfig._nonnegative, "gamma2", "Ms")


@dataclass(frozen=True)
class VUFSWConfig(_SwitchingFuzzyConfig):
    """DAFSMC with a variable-universe fuzzy switching term (section 4.3): law (4.24), adaptation laws
    (4.29)."""

    #: Adaptation gain gamma_3 of beta (4.29).
    gamma3: float = 8.0
    #: Bounds M_i on |beta_i| (4.23), one per joint.
    M: Pair = (2.0, 2.0)
    #: Initial output scaling beta_i(0) (section 5: diag(5, 1); beta_1(0) > M_1 is kept as published).
    beta0: Pair = (5.0, 1.0)

    name: ClassVar[str] = "VUFSW"
    _pairs = (*ControllerConfig._pairs, "M", "beta0")
    _nonnegative = (*_SwitchingFuzzyConfig._nonnegative, "gamma3", "M")


CONFIG_CLASSES: dict[str, type[ControllerConfig]] = {"CSW": CSWConfig, "FSW": FSWConfig, "VUFSW": VUFSWConfig}

#: The coefficients a1..a4 (5.3) of the paper's plant (section 5): the nominal model of every reference.
NOMINAL_MODEL: tuple[float, float, float, float] = tuple(float(v) for v in PlantParams().coefficients())  # type: ignore[assignment]


@dataclass(frozen=True)
class ReferenceConfig(ConfigBase):
    """Fields shared by the model-based references (:mod:`afsmc_gym.controllers.references`): the nominal model
    they are designed on. It is the paper's plant and stays so on whatever plant the controller runs: under a
    perturbed plant a reference knows only the nominal model, like the paper's controllers know nothing."""

    #: Nominal model coefficients ``[a1, a2, a3, a4]`` of (5.3) (default: the paper's plant, section 5).
    model: tuple[float, ...] = NOMINAL_MODEL

    _vectors: ClassVar[dict[str, int]] = {"model": 4}


@dataclass(frozen=True)
class PDConfig(ReferenceConfig):
    """Joint-space PD ``u = K_P e + K_D de`` with ``K_P = M_n(q_lin) wn^2``, ``K_D = M_n(q_lin) 2 zeta wn``: the
    linearisation of the nominal model at rest at ``q2 = q2_lin`` (``qdd = M_n^{-1} u``) then has the error
    dynamics ``dde + 2 zeta wn de + wn^2 e = 0`` on both joints."""

    #: Natural frequency wn (rad/s) of the linearised closed loop: the trade-off knob (higher: less error, more ISV).
    wn: float = 10.0
    #: Damping ratio zeta (1: critically damped).
    zeta: float = 1.0
    #: The joint-2 angle (rad) at which the nominal model is linearised (the mass matrix depends on q2 only).
    q2_lin: float = 0.0

    name: ClassVar[str] = "PD"
    _positive: ClassVar[tuple[str, ...]] = ("wn", "zeta")


@dataclass(frozen=True)
class CTCConfig(ReferenceConfig):
    """Computed torque with the nominal model: ``u = M_n(q) (ddy_d + K_D de + K_P e + K_I int e - d_hat) +
    C_n(q, dq) dq``, every pole of the error dynamics at ``-wn``, and a disturbance observer for ``d_hat``."""

    #: Natural frequency wn (rad/s): every pole of the linear error dynamics at -wn (the trade-off knob).
    wn: float = 10.0
    #: Integral action on the error (gains of (s + wn)^3 instead of (s + wn)^2).
    integral: bool = False
    #: Bandwidth L (rad/s) of the disturbance observer's first-order filter (0: no observer).
    observer_bandwidth: float = 200.0
    #: The torque bound (N*m) the env applies (its max_torque): the observer models the clipped torque.
    torque_limit: float = 100.0

    name: ClassVar[str] = "CTC"
    _bools: ClassVar[tuple[str, ...]] = ("integral",)
    _positive: ClassVar[tuple[str, ...]] = ("wn", "torque_limit")
    _nonnegative: ClassVar[tuple[str, ...]] = ("observer_bandwidth",)


@dataclass(frozen=True)
class CTCOracleConfig(ConfigBase):
    """Computed torque with the scenario's true plant and the disturbance of the coming control period
    (a reference that is not a fair entry): ``u = M(q) (ddy_d + 2 wn de + wn^2 e - D) + C(q, dq) dq``."""

    #: Natural frequency wn (rad/s): both poles of the error dynamics at -wn.
    wn: float = 10.0

    name: ClassVar[str] = "CTC-oracle"
    _positive: ClassVar[tuple[str, ...]] = ("wn",)


@dataclass(frozen=True)
class NMPCConfig(ReferenceConfig):
    """Nonlinear MPC on the nominal model (RK4, the torque held over each of its periods), CasADi; see
    :mod:`afsmc_gym.controllers.nmpc` for the problem it solves."""

    #: The MPC's control period (s): it solves and acts every ``period`` and holds its torque in between.
    period: float = 0.01
    #: Prediction horizon, in MPC periods.
    horizon: int = 20
    #: RK4 steps of the prediction model per MPC period.
    model_substeps: int = 1
    #: Weights of the squared position errors e_1^2, e_2^2 in the stage cost.
    q: Pair = (1.0e4, 1.0e4)
    #: Weights of the squared velocity errors de_1^2, de_2^2 in the stage cost.
    qd: Pair = (1.0e1, 1.0e1)
    #: Weight of the squared torque u_1^2 + u_2^2 in the stage cost: the trade-off knob (higher: less ISV).
    r: float = 1.0e-2
    #: Multiplier of the stage weights q, qd on the terminal state.
    terminal: float = 10.0
    #: Torque bounds |u_i| <= u_max (N*m), the env's max_torque.
    u_max: float = 100.0
    #: Offset-free MPC: estimate the acceleration disturbance (an augmented state, held over the horizon) with an
    #: observer of bandwidth ``observer_bandwidth`` (False: the plain NMPC, no estimate).
    observer: bool = True
    #: Bandwidth L (rad/s) of the disturbance observer's first-order filter.
    observer_bandwidth: float = 100.0
    #: Solver set-up: "gn-active" (Gauss-Newton SQP, its box QPs by an active-set method in numpy), "gn-qrqp" and
    #: "gn-osqp" (the same QPs by qrqp, OSQP), "sqp-qrqp" and "sqp-osqp" (CasADi's sqpmethod, exact Hessian),
    #: "ipopt" (afsmc_gym.controllers.nmpc).
    solver: str = "gn-active"
    #: Iteration limit of the solver per solve (SQP iterations or Ipopt iterations).
    max_iter: int = 1
    #: Compile the solver's functions to C with gcc (CasADi code generation) before the first solve, cached by content
    #: (a first build takes minutes; without gcc, CasADi's virtual machine with a warning).
    codegen: bool = True

    name: ClassVar[str] = "NMPC"
    _pairs: ClassVar[tuple[str, ...]] = ("q", "qd")
    _bools: ClassVar[tuple[str, ...]] = ("observer", "codegen")
    _ints: ClassVar[tuple[str, ...]] = ("horizon", "model_substeps", "max_iter")
    _int_minimum: ClassVar[dict[str, int]] = {"horizon": 1, "model_substeps": 1, "max_iter": 1}
    _choices: ClassVar[dict[str, tuple[str, ...]]] = {
        "solver": ("gn-active", "gn-qrqp", "gn-osqp", "sqp-qrqp", "sqp-osqp", "ipopt")
    }
    _positive: ClassVar[tuple[str, ...]] = ("period", "u_max")
    _nonnegative: ClassVar[tuple[str, ...]] = ("q", "qd", "r", "terminal", "observer_bandwidth")


#: The model-based references' config classes by canonical name (:data:`afsmc_gym.vocabulary.REFERENCE_NAMES`
#: without the presets).
REFERENCE_CONFIG_CLASSES: dict[str, type[ConfigBase]] = {
    "PD": PDConfig,
    "CTC": CTCConfig,
    "NMPC": NMPCConfig,
    "CTC-oracle": CTCOracleConfig,
}


@dataclass(frozen=True)
class Preset:
    """A named controller configuration that is not the paper's section 5: the controller it configures, the
    fields it changes, and where the values come from (said wherever the preset is reported)."""

    name: str
    controller: str
    values: Mapping[str, Any]
    source: str

    def config(self) -> Any:
        """The preset's full config: the controller's defaults (section 5's) with :attr:`values` changed."""
        return config_class(self.controller).from_dict(dict(self.values))


#: VUFSW with the bound on beta fitted to Tables 2-3. Section 5 prints M_1 = M_2 = 2 and beta(0) = diag(5, 1):
#: beta_1 starts outside its bound, so the published M cannot be what the paper ran. ``afsmc-gym fit`` runs
#: every (M_1, M_2) of the grid M_1 = 2..30, M_2 = 2..20 (step 1) over 100 s on the paper's scenario (best cell
#: (22, 7), x1.134), then a finer grid around it (M_1 16..28 step 0.5, M_2 6..8 step 0.1); the values below are
#: the fine grid's best cell: distance to the paper's VUFSW rows x1.111, against x2.92 for the published bound
#: (docs/reproduction.md, section "VUFSW-fit"). Everything else is section 5.
VUFSW_FIT = Preset(
    name="VUFSW-fit",
    controller="VUFSW",
    values={"M": (20.0, 7.3)},
    source=(
        "fitted: the best cell of `afsmc-gym fit` (the (M_1, M_2) grid 2..30 x 2..20 in steps of 1, then "
        "16..28 x 6..8 in steps of 0.5 x 0.1) against Tables 2-3, distance x1.111; every other parameter is "
        "section 5's"
    ),
)

#: Presets by canonical name.
PRESETS: dict[str, Preset] = {VUFSW_FIT.name: VUFSW_FIT}

#: The plain forms of the references, as labelled variants: computed torque without integral action or
#: disturbance observer, NMPC without the disturbance estimate.
REFERENCE_PRESETS: dict[str, Preset] = {
    "CTC-plain": Preset(
        name="CTC-plain",
        controller="CTC",
        values={"integral": False, "observer_bandwidth": 0.0},
        source="the plain computed-torque law: no integral action, no disturbance observer",
    ),
    "NMPC-plain": Preset(
        name="NMPC-plain",
        controller="NMPC",
        values={"observer": False},
        source="the plain NMPC: no disturbance estimate (not offset-free)",
    ),
}
_ALL_PRESETS: dict[str, Preset] = {**PRESETS, **REFERENCE_PRESETS}


def config_class(name: str) -> type[ConfigBase]:
    """The config class of controller ``name`` (a paper controller, a reference, or a preset of either)."""
    key = base_controller_name(name)
    return CONFIG_CLASSES[key] if key in CONFIG_CLASSES else REFERENCE_CONFIG_CLASSES[key]


#: Every controller policy name, in table order (:data:`afsmc_gym.vocabulary.CONTROLLER_NAMES`, the names of
#: :data:`CONFIG_CLASSES` and then of :data:`PRESETS`).
POLICY_NAMES: tuple[str, ...] = CONTROLLER_NAMES


def base_controller_name(name: str) -> str:
    """The controller class behind a policy name: "VUFSW-fit" -> "VUFSW"; "csw" -> "CSW"."""
    key = canonical_name(name)
    return _ALL_PRESETS[key].controller if key in _ALL_PRESETS else key


def paper_row(name: str) -> str:
    """The paper's row a policy is compared with: its own for the paper's controllers, the controller it
    configures for a preset ("VUFSW-fit" -> "VUFSW"); any other name (an agent) is returned as it is."""
    try:
        return base_controller_name(name)
    except ValueError:
        return name


def default_config(name: str) -> Any:
    """The configuration of controller ``name`` ("CSW", "FSW", "VUFSW": the paper's, section 5; "VUFSW-fit":
    the fitted preset; a reference's defaults, "CTC-plain" and "NMPC-plain" their plain forms; case-insensitive)."""
    key = canonical_name(name)
    return _ALL_PRESETS[key].config() if key in _ALL_PRESETS else config_class(key)()


def config_from_dict(name: str, values: Mapping[str, Any] | None = None) -> Any:
    """The config of controller ``name`` from a mapping of overrides of its defaults (:func:`default_config`)."""
    key = canonical_name(name)
    if key not in _ALL_PRESETS:
        return config_class(key).from_dict(values or {})
    base = _ALL_PRESETS[key].config()
    return base.replace(**dict(values)) if values else base


def load_configs(path: str | Path) -> dict[str, ControllerConfig]:
    """Read a YAML file of controller sections (see the module docstring) into configs, keyed by canonical
    name.

    Controllers absent from the file are absent from the result; unknown sections and malformed YAML raise
    ``ValueError`` (naming the file, and the line of a syntax error); a missing file ``FileNotFoundError``.
    """
    from afsmc_gym.validation import read_yaml

    data = read_yaml(path, "controller config")  # a malformed file names its line
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: the top level must map controller names to sections, got {type(data).__name__}")
    out: dict[str, ControllerConfig] = {}
    written: dict[str, Any] = {}
    for key, section in data.items():
        name = canonical_name(str(key))
        if name in written:  # e.g. VUFSW: and vufsw: (the YAML reader refuses the same key twice already)
            raise ValueError(
                f"{path}: sections {written[name]!r} and {key!r} both set {name}: write its parameters in one section"
            )
        written[name] = key
        if section is not None and not isinstance(section, Mapping):
            raise ValueError(f"{path}: section {key!r} must be a mapping of parameters, got {section!r}")
        try:
            out[name] = config_from_dict(name, section)
        except ValueError as exc:
            raise ValueError(f"{path}: section {key!r}: {exc}") from None
    return out


def paper_yaml() -> str:
    """The paper's configurations of all three controllers as YAML text (the content of
    configs/paper.yaml)."""
    header = (
        "# Controller parameters of the paper, section 5 (generated from afsmc_gym.config.paper_yaml();\n"
        "# the dataclass defaults in afsmc_gym/config.py are the source of truth;\n"
        "# tests/core/test_config.py checks that this file equals them).\n"
    )
    body = {name: cls().to_dict() for name, cls in CONFIG_CLASSES.items()}
    return header + yaml.safe_dump(body, sort_keys=False, default_flow_style=None)


def preset_yaml(name: str) -> str:
    """The full config of a preset as YAML text, with where its values came from (the content of
    ``configs/vufsw_fit.yaml`` for "VUFSW-fit")."""
    key = canonical_name(name)
    if key not in PRESETS:
        raise ValueError(f"{key} is not a preset; presets are {list(PRESETS)}")
    preset = PRESETS[key]
    changed = ", ".join(f"{k} = {list(v) if isinstance(v, tuple) else v}" for k, v in preset.values.items())
    header = (
        f"# {key}: {preset.controller} with {changed}; everything else is the paper's section 5.\n"
        f"# Source: {preset.source}.\n"
        "# Generated from afsmc_gym.config.preset_yaml(); the preset in afsmc_gym/config.py is the source of truth\n"
        "# (tests/core/test_config.py checks that this file equals it). Load with afsmc_gym.config.load_configs.\n"
    )
    return header + yaml.safe_dump({key: preset.config().to_dict()}, sort_keys=False, default_flow_style=None)


def references_yaml() -> str:
    """The configurations of the model-based references and their plain forms as YAML text (the content of
    ``configs/references.yaml``)."""
    header = (
        "# The model-based references beside the paper's controllers (docs/references.md): their defaults and the\n"
        "# plain forms CTC-plain and NMPC-plain (generated from afsmc_gym.config.references_yaml(); the dataclasses\n"
        "# in afsmc_gym/config.py are the source of truth; tests/controllers/test_references.py checks that this\n"
        "# file equals them). model = [a1, a2, a3, a4] of (5.3) is the paper's plant: the nominal model, kept on\n"
        "# every plant.\n"
    )
    names = ["PD", "CTC", "CTC-plain", "NMPC", "NMPC-plain", "CTC-oracle"]
    body = {name: default_config(name).to_dict() for name in names}
    return header + yaml.safe_dump(body, sort_keys=False, default_flow_style=None)
