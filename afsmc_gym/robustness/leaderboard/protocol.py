"""The leaderboard's protocol: evaluation points, success criterion, scores, and what an entry may train on.

The protocol is fixed before anything is trained on it. It lives here as a frozen dataclass
(:data:`PROTOCOL`); ``docs/protocol.md`` is generated from it (:func:`protocol_markdown`) and a test holds the
two equal. A change to any number is a new ``version``; the leaderboard records the version that scored each
entry.

Every evaluation point is the paper's scenario (section 5: plant, reference ``sin t``, square-wave
disturbance, initial state ``[1, 0, 1, 0]``) with one :class:`Perturbation`. The points are the nominal one,
the sweep points of each :class:`Axis` (one factor at a time), and a fixed set of random perturbations (all
axes at once) drawn from :attr:`Protocol.random_seed`. A point succeeds when the run does not diverge over the
horizon and the mean ``|e_i|`` over the last ``window`` seconds, ``(IAE_i(T) - IAE_i(T - window)) / window``
on the plant's 1 ms grid, is below ``threshold`` rad on both joints. An axis's score is the share of its points
that succeed; the overall score is the mean of the axis scores (the random set counts as one axis).

From version 2.0 a point is scored by its *credit* (:meth:`Criterion.credit`) instead of its success: 1 below
the margin band ``threshold * (1 - margin)``, 0 above ``threshold * (1 + margin)`` (and when the run diverges),
and linear in between, the worse joint deciding. A score is then a Lipschitz function of the measured tail
errors (a change of ``d`` rad in one point's tail error moves that point's credit by at most
``d / (2 margin threshold)``), so a perturbation far below the protocol's resolution, such as the ``1e-10``
differences of the agents' indices between machines, can no longer flip a point between 0 and 1. Version 1.0
(:data:`PROTOCOL_1`, ``margin = 0``) is kept to reproduce the board it scored.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

from afsmc_gym.dynamics import PlantParams
from afsmc_gym.validation import check_number, is_whole_multiple

__all__ = [
    "PROTOCOL",
    "PROTOCOL_1",
    "Axis",
    "Criterion",
    "Perturbation",
    "Point",
    "Protocol",
    "evaluation_points",
    "protocol_markdown",
    "quick_protocol",
]


@dataclass(frozen=True)
class Perturbation:
    """What one evaluation point changes from the paper's scenario (all zero / one: the nominal point)."""

    #: Link 2's mass ``me`` and inertia ``Ie`` times this factor (the plant the controllers were designed on: 1).
    link2_scale: float = 1.0
    #: A point mass (kg) at the end effector (1.2 m from joint 2, on link 2's centre-of-mass line).
    payload: float = 0.0
    #: Measurement noise std on ``q1, q2`` (rad), drawn per control period of the policy.
    q_noise: float = 0.0
    #: Measurement noise std on ``dq1, dq2`` (rad/s), drawn per control period of the policy.
    dq_noise: float = 0.0
    #: Torque noise std per joint (N*m), each draw held over :attr:`Protocol.torque_noise_interval`.
    torque_noise: float = 0.0
    #: Time constant (s) of the first-order torque response.
    torque_tau: float = 0.0
    #: Delay (s) between the command and the actuator, a multiple of :attr:`Protocol.delay_unit`.
    action_delay: float = 0.0
    #: Delay (s) between the measurement and the policy, a multiple of :attr:`Protocol.delay_unit`.
    observation_delay: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            name = f"Perturbation.{f.name}"
            positive = f.name == "link2_scale"
            check_number(
                getattr(self, f.name), name, positive=positive, nonnegative=True, allow_str=False, type_error=ValueError
            )

    def params(self) -> PlantParams:
        """The plant of this point."""
        p = PlantParams()
        return p.replace(me=p.me * self.link2_scale, Ie=p.Ie * self.link2_scale, payload=self.payload)

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


#: The fields of :class:`Perturbation`, in order: the axis names.
AXIS_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Perturbation))


@dataclass(frozen=True)
class Axis:
    """One factor swept on its own: ``name`` is a :class:`Perturbation` field, ``points`` its values (the
    nominal value included), ``random`` the range ``(lo, hi)`` the random perturbations draw it from."""

    name: str
    unit: str
    points: tuple[float, ...]
    random: tuple[float, float]
    description: str = ""

    def __post_init__(self) -> None:
        if self.name not in AXIS_FIELDS:
            raise ValueError(f"unknown axis {self.name!r}; expected one of {list(AXIS_FIELDS)}")
        if len(self.points) < 2:
            raise ValueError(f"axis {self.name!r} needs at least 2 points, got {list(self.points)}")
        for v in (*self.points, *self.random):
            Perturbation(**{self.name: float(v)})
        if len(self.random) != 2 or self.random[0] > self.random[1]:
            raise ValueError(f"axis {self.name!r}: random must be (lo, hi) with lo <= hi, got {self.random!r}")


@dataclass(frozen=True)
class Criterion:
    """Success: no divergence over the horizon, and the mean ``|e_i|`` over the last ``window`` s below
    ``threshold`` rad on both joints. ``margin`` (relative, in ``[0, 1)``) is the half-width of the band around
    the threshold in which a point earns partial credit (:meth:`credit`); 0 is the all-or-nothing rule of
    version 1.0."""

    horizon: float = 20.0
    window: float = 5.0
    threshold: float = 0.1
    margin: float = 0.0

    def __post_init__(self) -> None:
        if not (0 < self.window <= self.horizon) or not (self.threshold > 0):
            raise ValueError(f"criterion needs 0 < window <= horizon and threshold > 0, got {self!r}")
        if not (isinstance(self.margin, (int, float)) and 0 <= self.margin < 1):
            raise ValueError(f"criterion margin must be a number in [0, 1), got {self.margin!r}")

    @property
    def band(self) -> tuple[float, float]:
        """The tail errors (rad) between which a point earns partial credit: ``threshold * (1 -+ margin)``."""
        return self.threshold * (1 - self.margin), self.threshold * (1 + self.margin)

    def credit(self, diverged: bool, tail_error: tuple[float, ...]) -> float:
        """A point's credit in [0, 1] from its run: 0 if it diverged (or a tail error is not finite); otherwise,
        with ``e`` the larger tail error of the joints, 1 for ``e < lo``, 0 for ``e >= hi`` and
        ``(hi - e) / (hi - lo)`` between, where ``(lo, hi)`` is :attr:`band`. With ``margin = 0`` it is 1 for
        ``e < threshold`` and 0 otherwise: the success of version 1.0 exactly."""
        if diverged or not all(math.isfinite(e) for e in tail_error):
            return 0.0
        e = max(tail_error)
        if self.margin == 0:
            return 1.0 if e < self.threshold else 0.0
        lo, hi = self.band
        if e < lo:
            return 1.0
        if e >= hi:
            return 0.0
        return (hi - e) / (hi - lo)


@dataclass(frozen=True)
class Point:
    """One evaluation point: its group ("nominal", an axis name, or "random"), index in the group, value on the
    axis (NaN for the nominal and random points), perturbation and seed (noise streams and reset)."""

    group: str
    index: int
    value: float
    perturbation: Perturbation
    seed: int

    @property
    def label(self) -> str:
        return f"{self.group}[{self.index}]"


@dataclass(frozen=True)
class Protocol:
    """The whole protocol (see the module docstring); :data:`PROTOCOL` is the current version."""

    version: str
    criterion: Criterion
    axes: tuple[Axis, ...]
    #: Number of random perturbations (all axes at once) and the seed they are drawn from.
    random_points: int
    random_seed: int
    #: Seed of the evaluation points' noise and reset (point ``i`` uses ``eval_seed + i``). Entries may not
    #: train on these seeds.
    eval_seed: int
    #: Torque noise draws are held over this interval (s): the same actuator for a 1 ms and a 10 ms policy.
    torque_noise_interval: float = 0.01
    #: Delays are multiples of this (s): every policy's control period divides it (controllers 1 ms, agents 10 ms).
    delay_unit: float = 0.01
    #: Training rules: seeds per entry and the training seeds (documented; checked by the entry's config).
    seeds_per_entry: int = 1
    training_seeds: tuple[int, ...] = (0, 1, 2)
    training_rules: str = ""
    #: Controllers' control period (s); agents run at their own env's period.
    controller_period: float = 1e-3
    notes: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.version, str) or not self.version:
            raise ValueError(f"protocol version must be a non-empty string, got {self.version!r}")
        names = [a.name for a in self.axes]
        if len(set(names)) != len(names):
            raise ValueError(f"protocol axes repeat a name: {names}")
        for a in self.axes:
            if a.name.endswith("delay"):
                for v in (*a.points, *a.random):
                    if not is_whole_multiple(v, self.delay_unit):
                        raise ValueError(f"axis {a.name}: {v} s is not a multiple of delay_unit {self.delay_unit} s")
        for name in ("torque_noise_interval", "delay_unit", "controller_period"):
            check_number(getattr(self, name), f"Protocol.{name}", positive=True, allow_str=False, type_error=ValueError)
        if self.random_points < 0:
            raise ValueError(f"random_points must be >= 0, got {self.random_points}")
        if set(self.training_seeds) & set(range(self.eval_seed, self.eval_seed + 10_000)):
            raise ValueError("training seeds overlap the evaluation seeds")

    @property
    def groups(self) -> tuple[str, ...]:
        """The scored groups: the axes in order, then "random" (if any)."""
        return (*(a.name for a in self.axes), *(("random",) if self.random_points else ()))

    def axis(self, name: str) -> Axis:
        for a in self.axes:
            if a.name == name:
                return a
        raise KeyError(name)

    def replace(self, **changes: Any) -> Protocol:
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["axes"] = [asdict(a) for a in self.axes]
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Protocol:
        """Load (and validate) a protocol from :meth:`to_dict`'s mapping; unknown keys raise."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown protocol key(s) {unknown}")
        kw = dict(d)
        kw["criterion"] = Criterion(**kw["criterion"])
        kw["axes"] = tuple(
            Axis(**{**a, "points": tuple(a["points"]), "random": tuple(a["random"])}) for a in kw["axes"]
        )
        kw["training_seeds"] = tuple(kw.get("training_seeds", ()))
        return cls(**kw)


def _random_perturbations(protocol: Protocol) -> list[Perturbation]:
    rng = np.random.default_rng(protocol.random_seed)
    out = []
    for _ in range(protocol.random_points):
        kw: dict[str, float] = {}
        for a in protocol.axes:
            lo, hi = a.random
            v = float(rng.uniform(lo, hi))
            if a.name.endswith("delay"):  # a whole number of delay units
                v = protocol.delay_unit * int(
                    rng.integers(round(lo / protocol.delay_unit), round(hi / protocol.delay_unit) + 1)
                )
            kw[a.name] = v
        out.append(Perturbation(**kw))
    return out


def evaluation_points(protocol: Protocol) -> list[Point]:
    """Every evaluation point in order: the nominal one, each axis's sweep, the random set."""
    items: list[tuple[str, int, float, Perturbation]] = [("nominal", 0, math.nan, Perturbation())]
    for a in protocol.axes:
        items += [(a.name, i, float(v), Perturbation(**{a.name: float(v)})) for i, v in enumerate(a.points)]
    items += [("random", i, math.nan, p) for i, p in enumerate(_random_perturbations(protocol))]
    return [Point(g, i, v, p, protocol.eval_seed + n) for n, (g, i, v, p) in enumerate(items)]


_RULES = (
    "An entry may train on anything: the paper's scenario, randomised plants (``param_noise``), payloads, "
    "torque noise, delays, measurement noise (the wrappers of afsmc_gym.wrappers.actuator), other references. "
    "It may not train, tune or select on the evaluation points: not on their seeds (eval_seed and the "
    "following seeds, one per point), and not by choosing among models, seeds or hyperparameters by their "
    "leaderboard score. A controller entry is a preset by name with its published (or documented fitted) "
    "parameters. An agent entry is one trained model from one training seed (a seed of training_seeds "
    "or any seed below eval_seed), its model selected only on its own training distribution; a method trained "
    "with several seeds enters each seed as its own entry (name-s0, name-s1, ...)."
)

#: Version 1.0 of the protocol: all-or-nothing points (kept to reproduce the board it scored).
PROTOCOL_1 = Protocol(
    version="1.0",
    criterion=Criterion(horizon=20.0, window=5.0, threshold=0.1),
    axes=(
        Axis(
            "link2_scale",
            "x",
            (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0),
            (0.75, 1.5),
            "link 2's mass me and inertia Ie times the factor (paper: me = 2 kg, Ie = 0.25 kg m^2)",
        ),
        Axis(
            "payload",
            "kg",
            (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0),
            (0.0, 0.5),
            "a point mass at the end effector, 1.2 m from joint 2",
        ),
        Axis(
            "q_noise",
            "rad",
            (0.0, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3),
            (0.0, 0.02),
            "Gaussian measurement noise std on q1, q2, a draw per control period of the policy",
        ),
        Axis(
            "dq_noise",
            "rad/s",
            (0.0, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0),
            (0.0, 0.2),
            "Gaussian measurement noise std on dq1, dq2, a draw per control period of the policy",
        ),
        Axis(
            "torque_noise",
            "N*m",
            (0.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 75.0, 100.0),
            (0.0, 5.0),
            "Gaussian torque noise std per joint, each draw held 10 ms",
        ),
        Axis(
            "torque_tau",
            "s",
            (0.0, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.125, 0.15, 0.175, 0.2),
            (0.0, 0.03),
            "time constant of a first-order torque response (exact discretisation per control period)",
        ),
        Axis(
            "action_delay",
            "s",
            (0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1),
            (0.0, 0.01),
            "delay between the policy's command and the actuator",
        ),
        Axis(
            "observation_delay",
            "s",
            (0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1),
            (0.0, 0.01),
            "delay between the measurement and the policy",
        ),
    ),
    random_points=20,
    random_seed=20261215,
    eval_seed=1_000_000,
    torque_noise_interval=0.01,
    delay_unit=0.01,
    seeds_per_entry=1,
    training_seeds=tuple(range(10)),
    training_rules=_RULES,
    controller_period=1e-3,
    notes={
        "threshold": (
            "0.1 rad: the nominal controllers succeed with a margin (the worst, FSW, ends at 0.045 rad on joint 1), "
            "while runs that lose tracking end at 0.3 rad to tens of rad or diverge (measured before the protocol "
            "was fixed)"
        ),
        "delays": "multiples of 10 ms, so that a 10 ms agent and a 1 ms controller see the same delay",
        "torque_noise": "held 10 ms for every policy: the same actuator noise whatever the control period",
    },
)


#: Measured before version 2.0 was fixed: the tail errors' shift when the initial state moves by 1e-10 rad
#: (agents, points whose tail error lies within a factor 2 of the threshold).
_MARGIN_NOTE = (
    "0.25 (points between 0.075 and 0.125 rad earn partial credit, linear in the tail error): version 1.0's "
    "all-or-nothing points flipped between machines (PPO-s0 0.583 against 0.588: its random point 17 ends at "
    "0.0998 rad on one machine and 0.1029 on another). Moving the initial state by 1e-10 rad moved PPO-s0's "
    "tail errors by at most 6e-9 rad on the points without delays and by 1e-6 to 1.4e-2 rad on the points "
    "with delays and noise, where the closed loop amplifies small differences; the band's half-width, "
    "0.025 rad, is about twice the largest shift measured, and a shift of d rad moves a point's credit by at "
    "most d / 0.05, so such a shift moves an axis score by a few hundredths of a point at most instead of a "
    "whole point. The band stays clear of the nominal runs (at most 0.045 rad) and of the runs that lose "
    "tracking (0.3 rad and more)"
)

#: The current protocol, version 2.0 (``docs/protocol.md`` is generated from it): version 1.0's points with a
#: margin band of 25 % around the threshold (:meth:`Criterion.credit`).
PROTOCOL = PROTOCOL_1.replace(
    version="2.0",
    training_rules=_RULES.replace("afsmc_gym.wrappers.actuator", "afsmc_gym.wrappers.effects"),
    criterion=replace(PROTOCOL_1.criterion, margin=0.25),
    notes={**PROTOCOL_1.notes, "margin": _MARGIN_NOTE},
)


def quick_protocol(protocol: Protocol = PROTOCOL) -> Protocol:
    """A reduced protocol to check the machinery (tests, ``--quick``): 2 s runs with a 1 s window, three points per
    axis (the first, the middle and the last), 2 random points. Not for scoring."""
    axes = tuple(replace(a, points=(a.points[0], a.points[len(a.points) // 2], a.points[-1])) for a in protocol.axes)
    return replace(
        protocol,
        version=f"{protocol.version}-quick",
        criterion=replace(protocol.criterion, horizon=2.0, window=1.0),
        axes=axes,
        random_points=min(2, protocol.random_points),
    )


def _fmt(v: float) -> str:
    return f"{v:g}"


def protocol_markdown(protocol: Protocol = PROTOCOL) -> str:
    """``docs/protocol.md``: the protocol in words and tables, generated from ``protocol``."""
    c = protocol.criterion
    pts = evaluation_points(protocol)
    n_axis = sum(len(a.points) for a in protocol.axes)
    lines = [
        f"# Robustness leaderboard protocol, version {protocol.version}",
        "",
        "Generated by `afsmc-gym leaderboard --write-protocol` from `afsmc_gym/robustness/leaderboard/protocol.py` "
        "(`PROTOCOL`); a test holds this page equal to the code. Any change to a number below is a new version, "
        "and the leaderboard records the version that scored each entry. The protocol was fixed before any agent "
        "was trained on it.",
        "",
        "## Evaluation points",
        "",
        "Every point is the paper's scenario (section 5: plant, reference `sin t` on both joints, square-wave "
        "disturbance, initial state `[1, 0, 1, 0]`) with one perturbation, run for "
        f"{_fmt(c.horizon)} s. Controllers act every {_fmt(protocol.controller_period * 1e3)} ms; an agent acts "
        "at its own env's period. The points: the nominal one, each axis swept alone (the nominal value "
        f"included), and {protocol.random_points} random perturbations with every axis at once: "
        f"{len(pts)} points in all (1 + {n_axis} + {protocol.random_points}).",
        "",
        "| axis | unit | points | random range | what it changes |",
        "|---|---|---|---|---|",
    ]
    for a in protocol.axes:
        pts_s = ", ".join(_fmt(v) for v in a.points)
        lines.append(
            f"| `{a.name}` | {a.unit} | {pts_s} | [{_fmt(a.random[0])}, {_fmt(a.random[1])}] | {a.description} |"
        )
    lines += [
        "",
        f"The random perturbations are drawn from `numpy.random.default_rng({protocol.random_seed})`, each axis "
        "uniformly in its random range, in the order of the table (delays as whole multiples of "
        f"{_fmt(protocol.delay_unit * 1e3)} ms). Point `i` (in the order nominal, axes, random) is reset with "
        f"seed `{protocol.eval_seed} + i`, and its noise streams are seeded from that reset.",
        "",
        "How the effects act (`afsmc_gym.wrappers.effects`, the same classes for the batched controllers and "
        "the agents' wrappers): command -> action delay -> first-order response -> torque noise -> plant -> "
        "measurement noise -> observation delay -> policy. They act at the plant's interface (torque in N*m, "
        "state in rad and rad/s), under any action or observation scaling of an agent; for a residual agent "
        "they act on the inner plant env, so the base controller's torque and measurements go through the same "
        "actuator and sensors. The torque is clipped to the env's bound (100 N*m for the controllers, an "
        "agent's own bound otherwise). The plant and the indices always use the true state.",
        "",
        f"Torque noise draws are held {_fmt(protocol.torque_noise_interval * 1e3)} ms. "
        f"Delays are multiples of {_fmt(protocol.delay_unit * 1e3)} ms.",
        "",
        "## Success criterion",
        "",
        f"A point succeeds when the run does not diverge over {_fmt(c.horizon)} s (the env's bounds "
        "`|q| <= 100 rad`, `|dq| <= 1000 rad/s`, finite state and torque) and the mean tracking error over the "
        f"last {_fmt(c.window)} s, `(IAE_i({_fmt(c.horizon)} s) - IAE_i({_fmt(c.horizon - c.window)} s)) / "
        f"{_fmt(c.window)} s` on the plant's 1 ms grid, is below **{_fmt(c.threshold)} rad on both joints**. "
        "The same absolute criterion for every policy.",
        "",
    ]
    if c.margin:
        lo, hi = c.band
        lines += [
            f"A point's **credit** is 1 when the larger of its two tail errors `e` is below {_fmt(lo)} rad, 0 when "
            f"`e >= {_fmt(hi)}` rad or the run diverges, and `({_fmt(hi)} - e) / {_fmt(hi - lo)}` in between: a "
            f"band of {_fmt(100 * c.margin)} % around the threshold in which the credit falls linearly. A change "
            f"of `d` rad in a tail error moves the point's credit by at most `d / {_fmt(hi - lo)}`, so a "
            "perturbation far below the protocol's resolution (the last digits of the indices, which differ "
            "between machines) cannot flip a point between success and failure.",
            "",
        ]
    lines += [
        "## Scores",
        "",
        (
            "- Per axis: the mean credit of the axis's points (in [0, 1]); the random set is scored the same "
            "way, as one more axis (`random`)."
            if c.margin
            else "- Per axis: the share of the axis's points that succeed (in [0, 1]); the random set is scored "
            "the same way, as one more axis (`random`)."
        ),
        f"- Overall: the mean of the {len(protocol.groups)} axis scores.",
        f"- Also reported, not scored: the nominal point's success and its IAE per joint over {_fmt(c.horizon)} s.",
        "",
        "## Entries and training",
        "",
        protocol.training_rules,
        "",
        f"- Evaluation seeds: {protocol.eval_seed} to {protocol.eval_seed + len(pts) - 1} (reserved).",
        f"- Training seeds: {', '.join(str(s) for s in protocol.training_seeds)}; seeds per entry: "
        f"{protocol.seeds_per_entry}.",
        "- Every entry is verified by re-running it (`afsmc-gym leaderboard`): no score is copied from elsewhere.",
        "",
        "## Choices",
        "",
    ]
    lines += [f"- {k}: {v}." for k, v in protocol.notes.items()]
    return "\n".join(lines) + "\n"
