"""Running the protocol's points: controllers batched on the native vector env, agents one episode per point.

Both paths apply the same effects (:mod:`afsmc_gym.wrappers.effects`) in the same order, command -> delay ->
first-order response -> torque noise -> plant -> measurement noise -> observation delay -> policy:

- :func:`run_controllers` puts every point of every controller in one
  :class:`~afsmc_gym.envs.TwoLinkTrackingVectorEnv` (``len(names) x len(points)`` plants, a run that ends held
  where it ended) and steps a python loop over the horizon, calling each batched controller's ``predict`` on
  its ``(N, 14)`` observations. The effects are the batched classes with one row per env.
- :func:`run_agent` runs an agent (``predict`` and ``make_env(horizon)``, e.g.
  :func:`afsmc_gym.sim.policies.load_agent`) on its own env, the actuator wrappers applied around it
  (:func:`afsmc_gym.wrappers.apply_actuator`), one episode per point.

The noise streams of a point are seeded like the wrappers seed them after ``reset(seed=point.seed)`` on
``TwoLinkTracking-v0``, so a controller scored batched and the same controller run through the wrappers give
the same numbers (tested).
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

from afsmc_gym.envs.tracking import TwoLinkTrackingVectorEnv
from afsmc_gym.robustness.leaderboard.protocol import Point, Protocol
from afsmc_gym.typing import FloatArray
from afsmc_gym.wrappers.effects import (
    MEASUREMENT_STREAM,
    TORQUE_STREAM,
    Delay,
    FirstOrderLag,
    GaussianNoise,
    apply_actuator,
    effect_period,
    noise_seed,
    periods,
    sensor_observation,
)

__all__ = ["Outcome", "Outcomes", "effect_settings", "predict_cost", "run_agent", "run_controllers"]

#: Plant steps of the single-env run that :func:`run_controllers` times each controller's ``predict`` on.
COST_STEPS = 2000


@dataclass
class Outcome:
    """One run of one point: whether it diverged (and when), the mean ``|e_i|`` over the criterion's window and
    the indices over the horizon (NaN when diverged)."""

    diverged: bool
    diverged_at: float
    tail_error: tuple[float, float]
    iae: tuple[float, float]
    isv: tuple[float, float]

    def success(self, threshold: float) -> bool:
        return (not self.diverged) and all(math.isfinite(e) and e < threshold for e in self.tail_error)

    def to_dict(self) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "diverged": self.diverged,
            "diverged_at": num(self.diverged_at),
            "tail_error": [num(v) for v in self.tail_error],
            "IAE": [num(v) for v in self.iae],
            "ISV": [num(v) for v in self.isv],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Outcome:
        def num(v: Any) -> float:
            return math.nan if v is None else float(v)

        te, iae, isv = ([num(v) for v in d[k]] for k in ("tail_error", "IAE", "ISV"))
        return cls(bool(d["diverged"]), num(d["diverged_at"]), (te[0], te[1]), (iae[0], iae[1]), (isv[0], isv[1]))


@dataclass
class Outcomes:
    """One entry's outcomes, one per point (``points[i]`` -> ``outcomes[i]``), and the time the runs took."""

    points: list[Point]
    outcomes: list[Outcome]
    elapsed: float = 0.0
    cpu: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)


def _cost(samples_ns: Sequence[int]) -> dict[str, float]:
    """Median and 99th percentile (microseconds) of per-step times in nanoseconds."""
    if not samples_ns:
        return {"median_us": math.nan, "p99_us": math.nan, "steps": 0}
    a = np.asarray(samples_ns, dtype=np.float64) / 1e3
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)), "steps": int(a.size)}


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
    return _cost(times[1:])  # the first call may compile


def effect_settings(point: Point, protocol: Protocol, period: float) -> dict[str, Any]:
    """The keyword arguments of :func:`afsmc_gym.wrappers.apply_actuator` for ``point`` on a policy acting every
    ``period`` s (delays and the torque-noise hold in its control periods)."""
    p = point.perturbation
    return {
        "action_delay": periods(p.action_delay, period, name="action delay"),
        "observation_delay": periods(p.observation_delay, period, name="observation delay"),
        "torque_noise": p.torque_noise,
        "torque_noise_hold": max(1, periods(protocol.torque_noise_interval, period, name="torque noise interval")),
        "torque_tau": p.torque_tau,
        "sensor_noise": [p.q_noise, p.dq_noise, p.q_noise, p.dq_noise],
    }


def _noise_seeds(point: Point) -> tuple[int, int]:
    """The (torque, measurement) noise seeds the wrappers draw after ``reset(seed=point.seed)``: the torque
    noise's first when both are on (:func:`apply_actuator` applies it nearer the plant)."""
    rng = seeding.np_random(point.seed)[0]
    p = point.perturbation
    torque = noise_seed(rng) if p.torque_noise > 0 else 0
    sensor = noise_seed(rng) if (p.q_noise > 0 or p.dq_noise > 0) else 0
    return torque, sensor


def _window_steps(protocol: Protocol, period: float) -> tuple[int, int]:
    c = protocol.criterion
    return periods(c.horizon, period, name="horizon"), periods(c.horizon - c.window, period, name="window start")


def _outcome(
    diverged: bool, at: float, iae_start: FloatArray, iae: FloatArray, isv: FloatArray, window: float
) -> Outcome:
    if diverged:
        nan = (math.nan, math.nan)
        return Outcome(True, at, nan, nan, nan)
    tail = (iae - iae_start) / window
    return Outcome(
        False,
        math.nan,
        (float(tail[0]), float(tail[1])),
        (float(iae[0]), float(iae[1])),
        (float(isv[0]), float(isv[1])),
    )


def run_controllers(
    names: Sequence[str],
    points: Sequence[Point],
    protocol: Protocol,
    *,
    configs: dict[str, Any] | None = None,
    cost: bool = False,
) -> dict[str, Outcomes]:
    """Run the controllers ``names`` ("CSW", "FSW", "VUFSW", "VUFSW-fit") on every point, all in one vector env.

    With ``cost``, each controller's compute time per control step acting alone (:func:`predict_cost`) goes
    into its ``meta["cost"]`` (not part of the outcomes)."""
    from afsmc_gym.controllers import make_controller

    t0, c0 = time.perf_counter(), time.process_time()
    n, m = len(points), len(names)
    if not n or not m:
        raise ValueError(f"run_controllers needs points and controllers, got {n} and {m}")
    dt = protocol.controller_period
    total = n * m
    tiled = list(points) * m
    settings = [effect_settings(p, protocol, dt) for p in tiled]
    seeds = [_noise_seeds(p) for p in tiled]
    env = TwoLinkTrackingVectorEnv(
        num_envs=total,
        params=[p.perturbation.params() for p in tiled],
        horizon=protocol.criterion.horizon,
        control_period=dt,
        substeps=1,
        autoreset_mode="disabled",
    )
    obs, info = env.reset(seed=[p.seed for p in tiled])
    act_delay = Delay([s["action_delay"] for s in settings], total, 2)
    obs_delay = Delay([s["observation_delay"] for s in settings], total, obs.shape[1])
    lag = FirstOrderLag([s["torque_tau"] for s in settings], dt, total, 2)
    hold = settings[0]["torque_noise_hold"]
    tnoise = GaussianNoise(
        [[s["torque_noise"]] * 2 for s in settings], [t for t, _ in seeds], width=2, stream=TORQUE_STREAM, hold=hold
    )
    snoise = GaussianNoise(
        [s["sensor_noise"] for s in settings], [q for _, q in seeds], width=4, stream=MEASUREMENT_STREAM
    )
    act_delay.reset(0.0)
    lag.reset(0.0)
    seen = sensor_observation(obs, snoise.sample(0)) if snoise.active else obs
    obs_delay.reset(seen)
    ctrls = [make_controller(name, (configs or {}).get(name), num_envs=n, dt=dt) for name in names]
    slices = [slice(i * n, (i + 1) * n) for i in range(m)]
    steps, start_step = _window_steps(protocol, dt)
    alive = np.ones(total, dtype=bool)
    diverged_at = np.full(total, math.nan)
    iae_start = np.zeros((total, 2))
    u = np.empty((total, 2))
    start: NDArray[np.bool_] | None = np.ones(n, dtype=bool)
    for k in range(steps):
        for c, sl in zip(ctrls, slices, strict=True):
            a, _ = c.predict(seen[sl], state=None, episode_start=start, deterministic=True)
            u[sl] = a
        start = None
        cmd = u
        finite = np.isfinite(cmd).all(axis=1)
        if not finite.all():
            bad = alive & ~finite
            diverged_at[bad] = k * dt
            alive &= ~bad
        cmd = np.where(alive[:, None], cmd, 0.0) if not alive.all() else cmd
        applied = tnoise(lag(act_delay(cmd)))
        if not alive.all():
            applied = np.where(alive[:, None], applied, 0.0)
        obs, _, terminated, _, info = env.step(applied)
        if terminated.any():
            newly = terminated & alive
            diverged_at[newly] = info["time"][newly]
            alive &= ~terminated
        if snoise.active:
            obs = sensor_observation(obs, snoise.sample(k + 1))
        seen = obs_delay(obs)
        if k + 1 == start_step:
            iae_start = np.array(info["IAE"], dtype=np.float64)
    iae, isv = np.array(info["IAE"]), np.array(info["ISV"])
    env.close()
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {}
    for name, sl in zip(names, slices, strict=True):
        idx = range(sl.start, sl.stop)
        outs = [
            _outcome(not alive[i], diverged_at[i], iae_start[i], iae[i], isv[i], protocol.criterion.window) for i in idx
        ]
        meta: dict[str, Any] = {"batched_envs": total}
        if cost:
            meta["cost"] = predict_cost(name, config=(configs or {}).get(name))
        out[name] = Outcomes(list(points), outs, elapsed=elapsed / m, cpu=cpu / m, meta=meta)
    return out


def run_agent(agent: Any, points: Sequence[Point], protocol: Protocol, *, name: str = "agent") -> Outcomes:
    """Run ``agent`` (``predict`` and ``make_env(horizon)``) on every point, one episode each, on its own env with
    the actuator wrappers of the point applied around it."""
    t0, c0 = time.perf_counter(), time.process_time()
    outs = []
    period = None
    times: list[int] = []
    for point in points:
        base = agent.make_env(protocol.criterion.horizon)
        period = effect_period(base)
        env = apply_actuator(base, **effect_settings(point, protocol, period))
        obs, info = env.reset(seed=point.seed, options={"params": point.perturbation.params()})
        t_start = protocol.criterion.horizon - protocol.criterion.window
        iae_start = np.zeros(2)
        state: Any = None
        start: NDArray[np.bool_] | None = np.ones(1, dtype=bool)
        diverged, at = False, math.nan
        while True:
            tp = time.perf_counter_ns()
            action, state = agent.predict(obs, state=state, episode_start=start, deterministic=True)
            times.append(time.perf_counter_ns() - tp)
            start = None
            if not np.all(np.isfinite(np.asarray(action, dtype=np.float64))):
                diverged, at = True, float(getattr(env.unwrapped, "time", math.nan))
                break
            obs, _, terminated, truncated, info = env.step(action)
            if abs(float(info["time"]) - t_start) < 1e-9:
                iae_start = np.array(info["IAE"], dtype=np.float64)
            if terminated:
                diverged, at = True, float(info.get("time", math.nan))
                break
            if truncated:
                break
        env.close()
        iae = np.asarray(info["IAE"], dtype=np.float64)
        isv = np.asarray(info["ISV"], dtype=np.float64)
        outs.append(_outcome(diverged, at, iae_start, iae, isv, protocol.criterion.window))
    return Outcomes(
        list(points),
        outs,
        elapsed=time.perf_counter() - t0,
        cpu=time.process_time() - c0,
        meta={"name": name, "control_period": period, "cost": _cost(times[1:])},
    )
