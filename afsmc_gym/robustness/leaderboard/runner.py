"""Running the protocol's points: a client of the one runner, :mod:`afsmc_gym.robustness.runner`.

Each point becomes the one scenario record, :class:`~afsmc_gym.robustness.scenarios.Scenario`
(:func:`point_scenario`: the point's plant, its measurement noise and its actuator effects, its reset seed), and
runs where every scenario runs:

- :func:`run_controllers` puts every point of every controller in one vector env
  (:func:`afsmc_gym.robustness.runner.run_batches`: ``len(names) x len(points)`` plants, a python loop over the
  horizon calling each batched controller's ``predict`` on its ``(N, 14)`` observations, the effects the batched
  classes of :mod:`afsmc_gym.wrappers.effects` with one row per env);
- :func:`run_agent` runs an agent (``predict`` and ``make_env(horizon)``, e.g.
  :func:`afsmc_gym.sim.policies.load_agent`) one episode per point on its own env, the actuator wrappers applied
  around it (:func:`afsmc_gym.robustness.runner.run_agent`).

Both apply the effects in the same order, command -> delay -> first-order response -> torque noise -> plant ->
measurement noise -> observation delay -> policy. The noise seeds of a point's scenario are the ones the wrappers
draw after ``reset(seed=point.seed)`` on ``TwoLinkTracking-v0``, so a controller scored batched and the same
controller run through the wrappers give the same numbers (tested).

An exception a policy raises on a point (an NMPC solve, an agent's ``predict``, the env's step with the agent's
action) is that point's failure: the run ends there, counts as diverged (no credit) and its :attr:`Outcome.error`
names the exception; the other points and entries go on. A batched controller's exception cannot be told apart
between the points of its batch, so that controller's points are run again one at a time, each on its own
vector env, where an exception fails only the point that raised it (the points are independent: the same
numbers as in the batch).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from numpy.typing import NDArray

from afsmc_gym.robustness.config import RobustnessConfig
from afsmc_gym.robustness.leaderboard.protocol import Point, Protocol
from afsmc_gym.robustness.runner import DIVERGED, OK, PolicyRuns, describe_error, run_batches, step_cost
from afsmc_gym.robustness.runner import run_agent as _run_agent
from afsmc_gym.robustness.scenarios import Scenario
from afsmc_gym.wrappers.effects import noise_seed

__all__ = [
    "Outcome",
    "Outcomes",
    "describe_error",
    "effect_settings",
    "failed",
    "point_scenario",
    "predict_cost",
    "run_agent",
    "run_controllers",
    "run_settings",
]

#: Plant steps of the single-env run that :func:`run_controllers` times each controller's ``predict`` on.
COST_STEPS = 2000


@dataclass
class Outcome:
    """One run of one point: whether it diverged (and when), the mean ``|e_i|`` over the criterion's window and
    the indices over the horizon (NaN when diverged). ``error`` is the exception that ended the run
    (``"TypeName: message"``, the run counted as diverged), empty when none did."""

    diverged: bool
    diverged_at: float
    tail_error: tuple[float, float]
    iae: tuple[float, float]
    isv: tuple[float, float]
    error: str = ""

    def success(self, threshold: float) -> bool:
        return (not self.diverged) and all(math.isfinite(e) and e < threshold for e in self.tail_error)

    def to_dict(self) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        out: dict[str, Any] = {
            "diverged": self.diverged,
            "diverged_at": num(self.diverged_at),
            "tail_error": [num(v) for v in self.tail_error],
            "IAE": [num(v) for v in self.iae],
            "ISV": [num(v) for v in self.isv],
        }
        if self.error:  # only when a policy raised: the outcomes of every other run are written as before
            out["error"] = self.error
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Outcome:
        def num(v: Any) -> float:
            return math.nan if v is None else float(v)

        te, iae, isv = ([num(v) for v in d[k]] for k in ("tail_error", "IAE", "ISV"))
        return cls(
            bool(d["diverged"]),
            num(d["diverged_at"]),
            (te[0], te[1]),
            (iae[0], iae[1]),
            (isv[0], isv[1]),
            str(d.get("error", "")),
        )


def failed(at: float, error: str) -> Outcome:
    """The outcome of a run that a policy's exception ended at time ``at`` (s): diverged, no indices."""
    nan = (math.nan, math.nan)
    return Outcome(True, at, nan, nan, nan, error)


@dataclass
class Outcomes:
    """One entry's outcomes, one per point (``points[i]`` -> ``outcomes[i]``), and the time the runs took."""

    points: list[Point]
    outcomes: list[Outcome]
    elapsed: float = 0.0
    cpu: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)


def predict_cost(name: str, steps: int = COST_STEPS, config: Any = None) -> dict[str, float]:
    """The compute time of one control step of the controller ``name`` acting alone (one env, ``predict`` on one
    observation, as an agent acts): median and 99th percentile in microseconds over ``steps`` steps of the
    paper's scenario (the plant's step is not counted)."""
    import gymnasium as gym

    from afsmc_gym.controllers import make_controller

    ctrl = make_controller(name, config, dt=1e-3)
    env = gym.make("TwoLinkTracking-v0", horizon=steps * 1e-3)
    obs, _ = env.reset(seed=0)
    start: NDArray[np.bool_] | None = np.ones(1, dtype=bool)
    times = []
    for _ in range(steps):
        t = time.perf_counter_ns()
        a, _ = ctrl.predict(obs, state=None, episode_start=start, deterministic=True)
        times.append(time.perf_counter_ns() - t)
        start = None
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    env.close()
    return step_cost(times[1:])  # the first call may compile


def effect_settings(point: Point, protocol: Protocol, period: float) -> dict[str, Any]:
    """The keyword arguments of :func:`afsmc_gym.wrappers.apply_actuator` for ``point`` on a policy acting every
    ``period`` s (delays and the torque-noise hold in its control periods)."""
    return point_scenario(point, protocol).effect_settings(period)


def _noise_seeds(point: Point) -> tuple[int, int]:
    """The (torque, measurement) noise seeds the wrappers draw after ``reset(seed=point.seed)``: the torque
    noise's first when both are on (:func:`apply_actuator` applies it nearer the plant)."""
    rng = seeding.np_random(point.seed)[0]
    p = point.perturbation
    torque = noise_seed(rng) if p.torque_noise > 0 else 0
    sensor = noise_seed(rng) if (p.q_noise > 0 or p.dq_noise > 0) else 0
    return torque, sensor


def point_scenario(point: Point, protocol: Protocol, sid: int = 0) -> Scenario:
    """``point`` as the one scenario record (id ``sid``): the paper's scenario with the point's plant, measurement
    noise and actuator effects, its reset seed, and the noise seeds the wrappers draw from that reset."""
    p = point.perturbation
    torque_seed, sensor_seed = _noise_seeds(point)
    return Scenario(
        id=sid,
        group=point.group,
        factor=point.group,
        level=None if math.isnan(point.value) else point.value,
        params=p.params(),
        noise_q=p.q_noise,
        noise_dq=p.dq_noise,
        noise_seed=sensor_seed,
        action_delay=p.action_delay,
        observation_delay=p.observation_delay,
        torque_tau=p.torque_tau,
        torque_noise=p.torque_noise,
        torque_noise_interval=protocol.torque_noise_interval,
        torque_noise_seed=torque_seed,
        seed=point.seed,
    )


def run_settings(protocol: Protocol) -> RobustnessConfig:
    """The run settings of ``protocol``'s points for the one runner: its horizon, the controllers' period, one
    plant step per period."""
    return RobustnessConfig(
        horizon=protocol.criterion.horizon,
        control_period=protocol.controller_period,
        substeps=1,
        policies=(),
        monte_carlo=None,
        sweeps={},
    )


def _outcomes(runs: PolicyRuns) -> list[Outcome]:
    """The outcome of every scenario of ``runs`` (made with a ``window``)."""
    tail = runs.tail_error
    if tail is None:
        raise ValueError("the runs were made without a tail window")
    outs = []
    for row, sid in enumerate(runs.scenario_ids.tolist()):
        if runs.status[row] == OK:
            iae, isv, te = runs.indices["IAE"][row], runs.indices["ISV"][row], tail[row]
            outs.append(
                Outcome(
                    False,
                    math.nan,
                    (float(te[0]), float(te[1])),
                    (float(iae[0]), float(iae[1])),
                    (float(isv[0]), float(isv[1])),
                )
            )
        elif sid in runs.notes and runs.status[row] == DIVERGED:
            outs.append(failed(float(runs.diverged_at[row]), runs.notes[sid]))
        else:
            nan = (math.nan, math.nan)
            outs.append(Outcome(True, float(runs.diverged_at[row]), nan, nan, nan))
    return outs


def run_controllers(
    names: Sequence[str],
    points: Sequence[Point],
    protocol: Protocol,
    *,
    configs: dict[str, Any] | None = None,
    cost: bool = False,
) -> dict[str, Outcomes]:
    """Run the controllers ``names`` (the paper's, the references) on every point, all in one vector env.

    With ``cost``, each controller's compute time per control step acting alone (:func:`predict_cost`) goes
    into its ``meta["cost"]`` (not part of the outcomes)."""
    from afsmc_gym.controllers import make_controller

    t0, c0 = time.perf_counter(), time.process_time()
    n, m = len(points), len(names)
    if not n or not m:
        raise ValueError(f"run_controllers needs points and controllers, got {n} and {m}")
    dt = protocol.controller_period
    scenarios = [point_scenario(p, protocol, i) for i, p in enumerate(points)]
    ctrls = [(name, make_controller(name, (configs or {}).get(name), num_envs=n, dt=dt)) for name in names]
    runs = run_batches(ctrls, scenarios, run_settings(protocol), window=protocol.criterion.window, catch=True)
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {}
    for name, r in zip(names, runs, strict=True):
        outs = _outcomes(r)
        meta: dict[str, Any] = {"batched_envs": n * m}
        if r.error and n > 1:  # which point raised is unknown: each point again on its own, where it fails alone
            config = (configs or {}).get(name)
            cfg = {name: config} if config is not None else None
            outs = [run_controllers([name], [p], protocol, configs=cfg)[name].outcomes[0] for p in points]
            meta["rerun_alone"] = r.error
        if cost:
            meta["cost"] = predict_cost(name, config=(configs or {}).get(name))
        out[name] = Outcomes(list(points), outs, elapsed=elapsed / m, cpu=cpu / m, meta=meta)
    return out


def run_agent(agent: Any, points: Sequence[Point], protocol: Protocol, *, name: str = "agent") -> Outcomes:
    """Run ``agent`` (``predict`` and ``make_env(horizon)``) on every point, one episode each, on its own env with
    the actuator wrappers of the point applied around it."""
    scenarios = [point_scenario(p, protocol, i) for i, p in enumerate(points)]
    runs = _run_agent(agent, scenarios, run_settings(protocol), name=name, window=protocol.criterion.window)
    return Outcomes(
        list(points),
        _outcomes(runs),
        elapsed=runs.elapsed,
        cpu=runs.cpu,
        meta={"name": name, "control_period": runs.meta.get("control_period"), "cost": runs.meta["cost"]},
    )
