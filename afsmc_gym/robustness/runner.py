"""Running policies over a set of scenarios: batched on the native vector env, or one env at a time for agents.

The one runner of the robustness app: the Monte Carlo, the sweeps and the leaderboard's points
(:mod:`afsmc_gym.robustness.leaderboard.runner`, a client) all run here, each run one
:class:`~afsmc_gym.robustness.scenarios.Scenario`.

- :func:`run_batch` steps one batched policy (SB3's predict protocol on ``(N, 14)`` observations; the paper's
  controllers keep one adaptive state per env) on a :class:`~afsmc_gym.envs.TwoLinkTrackingVectorEnv` holding
  one scenario per env, for the whole horizon. The policy sees the observation with that scenario's
  measurement noise (:class:`~afsmc_gym.robustness.noise.MeasurementNoise`) and observation delay, the plant
  takes its command through the scenario's actuator effects (the batched classes of
  :mod:`afsmc_gym.wrappers.effects`); the indices use the true state and the applied torque.
- :func:`run_batches` runs several batched policies side by side on one vector env (each on its own copy of
  the scenarios): the same numbers as each alone, at a lower cost per plant.
- :func:`run_controllers` builds fresh controllers and runs them in the compiled closed loop
  (:func:`afsmc_gym.sim.closed_loop.run_closed_loop`: the numbers of :func:`run_batches`, bit for bit,
  without a return to Python at every step), splitting the scenarios into batches of at most ``batch_size``;
  :func:`run_controller` does it for one.
- :func:`run_agent` runs a trained agent (:func:`afsmc_gym.sim.policies.load_agent`) on its own env,
  wrappers included, one scenario after another, the scenario set through ``reset(options=...)``.
- :func:`run_benchmark` runs every policy of a config, controllers in worker processes.

A run that diverges (the env terminates it: an angle or a rate out of bounds, or a non-finite state) or whose
policy returns a non-finite torque ends alone: it is flagged (``diverged``, ``diverged_at``), its indices are
NaN, its later actions are replaced by zeros, and the other envs of the batch go on unaffected.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from afsmc_gym.config import ControllerConfig, load_configs
from afsmc_gym.envs.tracking import TwoLinkTrackingEnv, TwoLinkTrackingVectorEnv
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.parallel import adopt_loaders, loaders_for_workers, mp_context
from afsmc_gym.robustness.config import RobustnessConfig
from afsmc_gym.robustness.noise import MeasurementNoise, noisy_observation
from afsmc_gym.robustness.scenarios import Scenario, batch_signals
from afsmc_gym.sim.rollout import episode
from afsmc_gym.typing import FloatArray, PolicyPredictor
from afsmc_gym.validation import whole_steps
from afsmc_gym.vocabulary import INDICES
from afsmc_gym.wrappers.effects import (
    TORQUE_STREAM,
    Delay,
    FirstOrderLag,
    GaussianNoise,
    apply_actuator,
    effect_period,
)

__all__ = [
    "BenchmarkResult",
    "PolicyRuns",
    "describe_error",
    "run_agent",
    "run_batch",
    "run_batches",
    "run_benchmark",
    "run_compiled",
    "run_controller",
    "run_controllers",
    "step_cost",
]


#: Status of a run.
OK, DIVERGED, SKIPPED = "ok", "diverged", "skipped"

#: Scenarios per vector env when the controllers run side by side (``len(policies) x`` as many plants): large
#: enough to spread numpy's per-call cost, small enough for the measurement-noise table (4096 steps x 4 floats
#: per scenario) and the signal tables to stay in tens of MB.
BATCH_SCENARIOS = 500


@dataclass
class PolicyRuns:
    """One policy's results over a list of scenarios (row ``i`` is scenario ``scenario_ids[i]``).

    ``indices[index]`` has shape ``(n, 2)`` (joints rod1, rod2) over the whole horizon, NaN for runs that
    diverged or were skipped; ``peak_torque`` ``(n, 2)`` is the largest applied ``|u_i|`` before the run
    ended; ``status`` is "ok", "diverged" or "skipped" (a scenario the policy cannot take, with the reason in
    ``notes``).
    """

    policy: str
    scenario_ids: NDArray[np.int64]
    indices: dict[str, FloatArray]
    peak_torque: FloatArray
    diverged_at: FloatArray
    status: list[str]
    notes: dict[int, str] = field(default_factory=dict)
    #: Wall-clock seconds spent in the runs.
    elapsed: float = 0.0
    #: CPU seconds of the process(es) that made the runs (independent of the machine's load).
    cpu: float = 0.0
    #: The mean ``|e_i|`` over the last ``window`` seconds, ``(n, 2)`` (NaN where a run ended), when the runs were
    #: asked for it (:func:`run_batches`'s ``window``); None otherwise.
    tail_error: FloatArray | None = None
    #: The exception (``"TypeName: message"``) that ended the policy's runs when :func:`run_batches` caught one.
    error: str = ""
    #: What the runs measured besides: an agent's ``predict`` cost and control period (:func:`run_agent`).
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def diverged(self) -> NDArray[np.bool_]:
        return np.array([s == DIVERGED for s in self.status], dtype=bool)

    def __len__(self) -> int:
        return int(self.scenario_ids.size)

    @classmethod
    def empty(cls, policy: str, ids: Sequence[int]) -> PolicyRuns:
        n = len(ids)
        return cls(
            policy=policy,
            scenario_ids=np.asarray(ids, dtype=np.int64),
            indices={i: np.full((n, 2), math.nan) for i in INDICES},
            peak_torque=np.zeros((n, 2)),
            diverged_at=np.full(n, math.nan),
            status=[OK] * n,
        )

    @classmethod
    def concat(cls, parts: Sequence[PolicyRuns]) -> PolicyRuns:
        """Join parts of one policy's runs, ordered by scenario id."""
        if not parts:
            raise ValueError("nothing to concatenate")
        ids = np.concatenate([p.scenario_ids for p in parts])
        order = np.argsort(ids, kind="stable")
        status = [s for p in parts for s in p.status]
        notes: dict[int, str] = {}
        for p in parts:
            notes.update(p.notes)
        return cls(
            policy=parts[0].policy,
            scenario_ids=ids[order],
            indices={i: np.concatenate([p.indices[i] for p in parts])[order] for i in INDICES},
            peak_torque=np.concatenate([p.peak_torque for p in parts])[order],
            diverged_at=np.concatenate([p.diverged_at for p in parts])[order],
            status=[status[j] for j in order.tolist()],
            notes=notes,
            elapsed=sum(p.elapsed for p in parts),
            cpu=sum(p.cpu for p in parts),
            tail_error=(
                np.concatenate([p.tail_error for p in parts])[order]
                if all(p.tail_error is not None for p in parts)
                else None
            ),
            error="; ".join(dict.fromkeys(p.error for p in parts if p.error)),
        )


def describe_error(exc: BaseException) -> str:
    """How an exception that ended a run is recorded: ``"TypeName: message"`` (the type alone without one)."""
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _steps(config: RobustnessConfig) -> int:
    return round(config.horizon / config.control_period)


def _reset_seed(scenarios: Sequence[Scenario], config: RobustnessConfig) -> int | list[int]:
    """The vector env's reset seed: the config's, or one per env when a scenario has its own."""
    if all(s.seed is None for s in scenarios):
        return config.seed
    return [config.seed if s.seed is None else int(s.seed) for s in scenarios]


def _scenario_env(
    scenarios: Sequence[Scenario], config: RobustnessConfig
) -> tuple[TwoLinkTrackingVectorEnv, FloatArray]:
    """A vector env holding ``scenarios`` (one per env), reset: the env and its first observations."""
    ref, dist = batch_signals(scenarios)
    env = TwoLinkTrackingVectorEnv(
        num_envs=len(scenarios),
        params=[s.params for s in scenarios],
        reference=ref,
        disturbance=dist,
        horizon=config.horizon,
        control_period=config.control_period,
        substeps=config.substeps,
        autoreset_mode="disabled",  # a run that ends stays ended: the others keep one time (lockstep)
    )
    obs, _ = env.reset(
        seed=_reset_seed(scenarios, config), options={"state": np.array([s.initial_state for s in scenarios])}
    )
    return env, obs


class _Actuators:
    """The actuator effects of a batch of scenarios (one row per env) as the batched classes of
    :mod:`afsmc_gym.wrappers.effects`, in their order: command -> delay -> first-order response -> torque noise
    -> plant; measurement -> observation delay -> policy. Each is the identity where its setting is zero."""

    def __init__(self, scenarios: Sequence[Scenario], dt: float, obs: FloatArray) -> None:
        n = len(scenarios)
        settings = [s.effect_settings(dt) for s in scenarios]
        holds = {st["torque_noise_hold"] for s, st in zip(scenarios, settings, strict=True) if s.torque_noise > 0}
        if len(holds) > 1:
            raise ValueError(f"the scenarios of one batch hold their torque noise over different periods: {holds}")
        self.action_delay = Delay([st["action_delay"] for st in settings], n, 2, name="action delay")
        self.observation_delay = Delay(
            [st["observation_delay"] for st in settings], n, obs.shape[1], name="observation delay"
        )
        self.lag = FirstOrderLag([s.torque_tau for s in scenarios], dt, n, 2)
        self.torque_noise = GaussianNoise(
            [[s.torque_noise] * 2 for s in scenarios],
            [s.torque_noise_seed for s in scenarios],
            width=2,
            stream=TORQUE_STREAM,
            hold=holds.pop() if holds else 1,
        )
        self.action_delay.reset(0.0)
        self.lag.reset(0.0)

    def command(self, u: FloatArray) -> FloatArray:
        """The torque applied over the coming period for the command ``u``."""
        return self.torque_noise(self.lag(self.action_delay(u)))


def run_batch(
    policy: PolicyPredictor,
    scenarios: Sequence[Scenario],
    config: RobustnessConfig,
    *,
    name: str = "policy",
    progress: Callable[[int], None] | None = None,
    window: float | None = None,
    catch: bool = False,
) -> PolicyRuns:
    """Run a batched ``policy`` on one vector env holding ``scenarios`` (one per env) for ``config.horizon``.

    ``policy.predict`` gets ``(N, 14)`` observations,
    ``episode_start`` all true at the first step and None after. ``progress(k)`` is called every 1000 steps.
    ``window`` and ``catch``: see :func:`run_batches`.
    """
    return run_batches([(name, policy)], scenarios, config, progress=progress, window=window, catch=catch)[0]


def run_batches(
    policies: Sequence[tuple[str, PolicyPredictor]],
    scenarios: Sequence[Scenario],
    config: RobustnessConfig,
    *,
    progress: Callable[[int], None] | None = None,
    window: float | None = None,
    catch: bool = False,
) -> list[PolicyRuns]:
    """Run several batched policies side by side on one vector env: policy ``p`` of the ``M`` drives envs
    ``p N`` to ``(p + 1) N - 1``, one per scenario (the ``N`` scenarios repeated for each policy).

    Every env is computed independently of the others (and an env that ends is held, so the others stay in
    lockstep), so each policy's numbers are those of :func:`run_batch` with that policy alone, bit for bit;
    one env of ``M N`` plants spreads numpy's per-call cost over more plants and samples each scenario's
    measurement noise once. Each policy's ``cpu`` and ``elapsed`` are its own ``predict`` calls plus an equal
    share of the rest (the env, the effects, the noise).

    Each scenario's effects act on its envs (:class:`Scenario`: measurement noise, and the actuator effects
    through the batched classes of :mod:`afsmc_gym.wrappers.effects`). ``window`` (s): also the mean ``|e_i|``
    over the last ``window`` seconds, ``PolicyRuns.tail_error``. ``catch``: an exception in a policy's
    ``predict`` ends that policy's running envs there (diverged, the message in ``PolicyRuns.error`` and in the
    notes of those scenarios) instead of propagating; the other policies go on.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    n, m = len(scenarios), len(policies)
    if not n or not m:
        raise ValueError(f"run_batches needs at least one scenario and one policy, got {n} and {m}")
    total = n * m
    tiled = list(scenarios) * m
    dt = config.control_period
    steps = _steps(config)
    window_start = None
    if window is not None:
        window_start = steps - whole_steps(window, dt, what="window", minimum=1)
        if window_start < 0:
            raise ValueError(f"window ({window} s) must not be longer than the horizon ({config.horizon} s)")
    env, obs = _scenario_env(tiled, config)
    effects = _Actuators(tiled, dt, obs)
    noise = MeasurementNoise(np.array([s.measurement_std for s in scenarios]), [s.noise_seed for s in scenarios])

    def measured(k: int, o: FloatArray) -> FloatArray:
        if not noise.active:
            return o
        sample = noise.sample(k)
        return noisy_observation(o, sample if m == 1 else np.tile(sample, (m, 1)))

    seen = measured(0, obs)
    effects.observation_delay.reset(seen)
    alive = np.ones(total, dtype=bool)
    all_alive = True
    peak = np.zeros((total, 2))
    diverged_at = np.full(total, math.nan)
    iae_start = np.zeros((total, 2))
    start: NDArray[np.bool_] | None = np.ones(n, dtype=bool)
    own = np.zeros((m, 2))  # each policy's own (cpu, wall) seconds in predict
    u = np.empty((total, 2))
    slices = [slice(p * n, (p + 1) * n) for p in range(m)]
    errors: dict[int, tuple[str, NDArray[np.bool_]]] = {}  # policy -> (its exception, its envs running then)
    info: dict[str, Any] = {}
    for k in range(steps):
        for p, (name, policy) in enumerate(policies):
            if p in errors:
                u[slices[p]] = math.nan  # its runs ended at the exception
                continue
            c, w = time.process_time(), time.perf_counter()
            try:
                a, _ = policy.predict(seen[slices[p]], state=None, episode_start=start, deterministic=True)
            except Exception as exc:
                if not catch:
                    raise
                errors[p] = (describe_error(exc), alive[slices[p]].copy())
                u[slices[p]] = math.nan  # a non-finite torque: its running envs end here
                continue
            finally:
                own[p] += (time.process_time() - c, time.perf_counter() - w)
            a = np.asarray(a, dtype=np.float64)
            if a.shape != (n, 2):
                raise ValueError(f"policy {name!r} returned actions of shape {a.shape}; expected ({n}, 2)")
            u[slices[p]] = a
        start = None
        finite = np.isfinite(u).all(axis=1)
        act = u
        if not (all_alive and finite.all()):
            bad = alive & ~finite
            if bad.any():  # a non-finite torque ends that env's run here
                diverged_at[bad] = k * dt
                alive &= ~bad
                all_alive = False
            act = np.where(alive[:, None], u, 0.0)
        act = effects.command(act)
        if not all_alive:
            act = np.where(alive[:, None], act, 0.0)
        obs, _, terminated, _, info = env.step(act)
        if all_alive:
            np.maximum(peak, np.abs(info["u"]), out=peak)
        else:
            np.maximum(peak, np.where(alive[:, None], np.abs(info["u"]), 0.0), out=peak)
        if terminated.any():
            newly = terminated & alive
            diverged_at[newly] = info["time"][newly]
            alive &= ~terminated
            all_alive = bool(alive.all())
        if k + 1 < steps:
            seen = effects.observation_delay(measured(k + 1, obs))
        if k + 1 == window_start:
            iae_start = np.array(info["IAE"], dtype=np.float64)
        if progress is not None and (k + 1) % 1000 == 0:
            progress(1000 * total)
    if progress is not None and steps % 1000:
        progress((steps % 1000) * total)
    env.close()
    shared = (time.process_time() - c0 - own[:, 0].sum(), time.perf_counter() - t0 - own[:, 1].sum())
    out = []
    for p, (name, _) in enumerate(policies):
        sl = slices[p]
        runs = PolicyRuns.empty(name, [s.id for s in scenarios])
        ok = alive[sl]
        for i in INDICES:
            vals = np.array(info[i][sl], dtype=np.float64)
            vals[~ok] = math.nan
            runs.indices[i] = vals
        if window is not None:
            tail = (np.array(info["IAE"][sl], dtype=np.float64) - iae_start[sl]) / window
            tail[~ok] = math.nan
            runs.tail_error = tail
        runs.peak_torque = peak[sl].copy()
        runs.diverged_at = diverged_at[sl].copy()
        runs.status = [OK if a else DIVERGED for a in ok.tolist()]
        if p in errors:
            runs.error, running = errors[p]
            for row in np.flatnonzero(running).tolist():
                runs.notes[scenarios[row].id] = runs.error
        runs.cpu = float(own[p, 0] + shared[0] / m)
        runs.elapsed = float(own[p, 1] + shared[1] / m)
        out.append(runs)
    return out


def run_compiled(
    controllers: Sequence[tuple[str, Any]],
    scenarios: Sequence[Scenario],
    config: RobustnessConfig,
    *,
    progress: Callable[[int], None] | None = None,
) -> list[PolicyRuns]:
    """:func:`run_batches` for the paper's controllers (fresh, each with state for ``len(scenarios)`` envs), in the
    compiled closed loop: one vector env holds the scenarios (its signal tables, plants and initial observations),
    and each controller runs on its own copy of the plants, env after env, without a return to Python at every
    step. The numbers are those of :func:`run_batches`, bit for bit."""
    from afsmc_gym.sim import closed_loop as cl

    t0, c0 = time.perf_counter(), time.process_time()
    n, m = len(scenarios), len(controllers)
    if not n or not m:
        raise ValueError(f"run_compiled needs at least one scenario and one controller, got {n} and {m}")
    effects = [s.id for s in scenarios if s.has_actuator_effects]
    if effects:
        raise ValueError(
            f"the compiled loop takes no actuator effects, but scenario(s) {effects[:10]} have some: run them with "
            "run_batches (run_controllers does)"
        )
    env, obs = _scenario_env(scenarios, config)
    noise = MeasurementNoise(np.array([s.measurement_std for s in scenarios]), [s.noise_seed for s in scenarios])
    steps = _steps(config)
    own = np.zeros((m, 2))

    def timer(p: int, cpu: float, wall: float) -> None:
        own[p] += (cpu, wall)

    plants = [cl.PlantState.start(obs) for _ in controllers]
    results = cl.run_closed_loop(
        [(ctrl, plant) for (_, ctrl), plant in zip(controllers, plants, strict=True)],
        env._table,
        env._coefficients(),
        env._lim,
        steps,
        noise=noise.series if noise.active else None,
        progress=progress,
        timer=timer,
    )
    out = []
    for (name, _), plant, res in zip(controllers, plants, results, strict=True):
        runs = PolicyRuns.empty(name, [s.id for s in scenarios])
        ok = res.status == cl.RUNNING
        for key, arr in (("IAE", plant.iae), ("ITAE", plant.itae), ("ISV", plant.isv)):
            vals = np.array(arr)
            vals[~ok] = math.nan
            runs.indices[key] = vals
        runs.peak_torque = res.peak
        torque = res.status == cl.NON_FINITE_TORQUE
        div = res.status == cl.DIVERGED
        runs.diverged_at[torque] = res.when[torque] * config.control_period
        runs.diverged_at[div] = res.when[div] * env.h
        runs.status = [OK if a else DIVERGED for a in ok.tolist()]
        out.append(runs)
    env.close()
    shared = (time.process_time() - c0 - own[:, 0].sum(), time.perf_counter() - t0 - own[:, 1].sum())
    for p, runs in enumerate(out):
        runs.cpu = float(own[p, 0] + shared[0] / m)
        runs.elapsed = float(own[p, 1] + shared[1] / m)
    return out


def _controller_configs(config: RobustnessConfig) -> dict[str, ControllerConfig]:
    if config.controller_config is None:
        return {}
    return load_configs(config.controller_config)


def _batches(scenarios: Sequence[Scenario], batch_size: int | None) -> list[list[Scenario]]:
    """Scenarios in batches of at most ``batch_size`` (None: one batch)."""
    size = len(scenarios) if batch_size is None else batch_size
    return [list(scenarios[lo : lo + size]) for lo in range(0, len(scenarios), max(size, 1))]


def run_controllers(
    names: Sequence[str],
    scenarios: Sequence[Scenario],
    config: RobustnessConfig,
    *,
    controller_configs: Mapping[str, ControllerConfig] | None = None,
    batch_size: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> dict[str, PolicyRuns]:
    """Run the controllers ``names`` (fresh, the paper's parameters unless ``controller_configs[name]``) on every
    scenario, in the compiled closed loop per batch of at most ``batch_size`` scenarios (:func:`run_compiled`:
    the numbers of :func:`run_batches`); a batch with actuator effects runs in :func:`run_batches`, which applies
    them."""
    from afsmc_gym.controllers import make_controller

    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1):
        raise ValueError(f"batch_size must be an integer >= 1 or None, got {batch_size!r}")
    if not scenarios:
        raise ValueError("run_controllers needs at least one scenario")
    if not names:
        raise ValueError("run_controllers needs at least one controller name")
    if len(set(names)) != len(names):
        raise ValueError(f"run_controllers got a controller twice: {list(names)}")
    configs = dict(controller_configs or {})
    parts: dict[str, list[PolicyRuns]] = {name: [] for name in names}
    for batch in _batches(scenarios, batch_size):
        ctrls = [
            make_controller(name, configs.get(name), num_envs=len(batch), dt=config.control_period) for name in names
        ]
        pairs = list(zip(names, ctrls, strict=True))
        if any(s.has_actuator_effects for s in batch):  # the python loop applies them; the compiled one cannot
            runs = run_batches(pairs, batch, config, progress=progress)
        else:
            runs = run_compiled(pairs, batch, config, progress=progress)
        for name, r in zip(names, runs, strict=True):
            parts[name].append(r)
    return {name: PolicyRuns.concat(p) for name, p in parts.items()}


def run_controller(
    name: str,
    scenarios: Sequence[Scenario],
    config: RobustnessConfig,
    *,
    controller_config: ControllerConfig | None = None,
    batch_size: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> PolicyRuns:
    """Run the controller ``name`` (fresh, the paper's parameters unless ``controller_config``) on every
    scenario, batched (see :func:`run_batch`)."""
    configs = {} if controller_config is None else {name: controller_config}
    if not scenarios:
        raise ValueError("run_controller needs at least one scenario")
    return run_controllers(
        [name], scenarios, config, controller_configs=configs, batch_size=batch_size, progress=progress
    )[name]


def _obs_scale(env: Any) -> FloatArray | None:
    """The element-wise observation scale of a ``ScaleObservation`` wrapper in ``env``'s chain, if any."""
    e = env
    while e is not None and hasattr(e, "env"):
        if type(e).__name__ == "ScaleObservation" and hasattr(e, "scale"):
            return np.asarray(e.scale, dtype=np.float64)
        e = e.env
    return None


class _NoisyInner:
    """Measurement noise on an inner ``TwoLinkTracking`` env (residual RL): its ``reset`` and ``step`` return
    the observation of the noisy state measurement, so the inner controller and the agent's observation, both
    computed from it, see the noise; the plant and the indices do not. Installed with the env's effect hook
    (``add_effect``, :class:`afsmc_gym.envs.core.PortEffect`) while the context lasts."""

    def __init__(self, inner: Any, noise: MeasurementNoise) -> None:
        self.inner, self.noise, self.k = inner, noise, 0

    def __enter__(self) -> _NoisyInner:
        self.inner.add_effect(self)
        return self

    def __exit__(self, *exc: Any) -> None:
        self.inner.remove_effect(self)

    def _noisy(self, obs: Any) -> Any:
        out = noisy_observation(np.asarray(obs, dtype=np.float64)[None], self.noise.sample(self.k))[0]
        self.k += 1
        return out

    def on_reset(self, obs: Any) -> Any:
        self.k = 0
        return self._noisy(obs)

    def on_action(self, action: Any) -> Any:
        return action

    def on_obs(self, obs: Any) -> Any:
        return self._noisy(obs)


def _noisy_observation(noise: MeasurementNoise, scale: FloatArray | None) -> Callable[[int, Any], Any]:
    """The plain observation after ``k`` steps plus the measurement noise of sample ``k`` (in physical units,
    divided by the agent's ``ScaleObservation`` scale if it has one), in the observation's dtype."""

    def observe(k: int, obs: Any) -> Any:
        full = noisy_observation(np.zeros((1, OBS_DIM)), noise.sample(k))[0]
        return (np.asarray(obs, dtype=np.float64) + (full if scale is None else full / scale)).astype(obs.dtype)

    return observe


@dataclass
class _Episode:
    """What one agent episode measured."""

    status: str = OK
    diverged_at: float = math.nan
    indices: dict[str, FloatArray] = field(default_factory=dict)
    peak: FloatArray = field(default_factory=lambda: np.zeros(2))
    tail: FloatArray | None = None
    error: str = ""
    period: float = math.nan


def _port_episode(
    agent: Any, scenario: Scenario, config: RobustnessConfig, window: float | None, times: list[int]
) -> _Episode:
    """One episode of ``agent`` on a fresh env of its own (``agent.make_env``) with ``scenario``'s effects at the
    plant's port (:func:`~afsmc_gym.wrappers.effects.apply_actuator`: under any scaling of the agent, on the inner
    plant of a residual env), reset with ``scenario.seed``; the noise streams are the wrappers' draws from that
    reset. A non-finite action ends the run (diverged) before it reaches the env; an exception in ``predict`` or in
    the step its action drives ends it too, named in ``error``. Each ``predict``'s time (ns) goes into
    ``times``."""
    base = agent.make_env(config.horizon)
    out = _Episode(period=effect_period(base))
    env = apply_actuator(base, **scenario.effect_settings(out.period))
    obs, info = env.reset(seed=scenario.seed, options=scenario.reset_options())
    t_start = config.horizon - (window or 0.0)
    iae_start = np.zeros(2)
    state: Any = None
    start: NDArray[np.bool_] | None = np.ones(1, dtype=bool)
    while True:
        try:  # an exception in the policy (or in the step its action drives) ends the episode alone
            tp = time.perf_counter_ns()
            action, state = agent.predict(obs, state=state, episode_start=start, deterministic=True)
            times.append(time.perf_counter_ns() - tp)
            start = None
            finite = bool(np.all(np.isfinite(np.asarray(action, dtype=np.float64))))
            if finite:
                obs, _, terminated, truncated, info = env.step(action)
        except Exception as exc:
            out.status, out.error = DIVERGED, describe_error(exc)
            out.diverged_at = float(getattr(env.unwrapped, "time", math.nan))
            break
        if not finite:
            out.status, out.diverged_at = DIVERGED, float(getattr(env.unwrapped, "time", math.nan))
            break
        out.peak = np.maximum(out.peak, np.abs(np.asarray(info["u"], dtype=np.float64)))
        if window is not None and abs(float(info["time"]) - t_start) < 1e-9:
            iae_start = np.array(info["IAE"], dtype=np.float64)
        if terminated:
            out.status, out.diverged_at = DIVERGED, float(info.get("time", math.nan))
            break
        if truncated:
            break
    env.close()
    if out.status == OK:
        out.indices = {i: np.asarray(info[i], dtype=np.float64) for i in INDICES}
        if window is not None:
            out.tail = (out.indices["IAE"] - iae_start) / window
    return out


def step_cost(samples_ns: Sequence[int]) -> dict[str, float]:
    """Median and 99th percentile (microseconds) of per-step times in nanoseconds, and their count."""
    if not samples_ns:
        return {"median_us": math.nan, "p99_us": math.nan, "steps": 0}
    a = np.asarray(samples_ns, dtype=np.float64) / 1e3
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)), "steps": int(a.size)}


def run_agent(
    agent: Any,
    scenarios: Sequence[Scenario],
    config: RobustnessConfig,
    *,
    name: str | None = None,
    skip: Collection[int] = (),
    progress: Callable[[int], None] | None = None,
    window: float | None = None,
) -> PolicyRuns:
    """Run a trained agent (a path for :func:`afsmc_gym.sim.policies.load_agent`, or a loaded
    :class:`~afsmc_gym.vocabulary.TrainedAgent`: ``predict`` and ``make_env(horizon)``) on each scenario in
    turn, on its own env with its wrappers.

    The scenario's plant, disturbance, reference and initial state go in through ``reset(options=...)``.

    A scenario with its own reset ``seed`` (a leaderboard point) runs on a fresh ``make_env`` with its effects at
    the plant's port (:func:`_port_episode`; the noise streams are drawn from that reset, like the batched runs'
    seeds, :func:`afsmc_gym.robustness.leaderboard.runner.point_scenario`), its ``predict`` timed
    (``meta["cost"]``: :func:`step_cost` over every call but the first, which may compile; ``meta["control_period"]``
    its env's), an exception in it failing that scenario alone (noted). ``window`` (s): the tail error as in
    :func:`run_batches`.

    A scenario without one (the Monte Carlo and the sweeps) is reset with ``config.seed``, and its measurement
    noise is added where the agent looks: for an agent that sees the plain 14-entry ``TwoLinkTracking``
    observation it is added to that observation (in physical units, divided by the ``ScaleObservation`` scale if
    the agent has one); for a residual agent (an env with an ``inner`` ``TwoLinkTracking`` env whose observation
    feeds both the base controller and the agent) it is added to the inner env's observation; otherwise noisy
    scenarios are skipped and noted; actuator effects on such a scenario raise ``ValueError``. Scenarios whose id
    is in ``skip`` are skipped too (noted "not run").
    """
    t0, c0 = time.perf_counter(), time.process_time()
    if isinstance(agent, (str, Path)):
        from afsmc_gym.sim.policies import load_agent

        agent = load_agent(str(agent))
    label = name or str(getattr(agent, "name", "agent"))
    for s in scenarios:
        if s.seed is None and s.has_actuator_effects:
            raise ValueError(
                f"scenario {s.id} has actuator effects but no reset seed: an agent takes them at the plant's port, "
                "seeded from the reset (give the scenario a seed)"
            )
    runs = PolicyRuns.empty(label, [s.id for s in scenarios])
    if window is not None:
        runs.tail_error = np.full((len(scenarios), 2), math.nan)
    status = runs.status
    skip = set(skip)
    env: Any = None
    times: list[int] = []
    for row, s in enumerate(scenarios):
        if s.id in skip:
            status[row] = SKIPPED
            runs.notes[s.id] = "not run (agent_monte_carlo limit)"
            continue
        if s.seed is not None:
            ep = _port_episode(agent, s, config, window, times)
            status[row], runs.diverged_at[row], runs.peak_torque[row] = ep.status, ep.diverged_at, ep.peak
            if ep.error:
                runs.notes[s.id] = ep.error
            if ep.status == OK:
                for i in INDICES:
                    runs.indices[i][row] = ep.indices[i]
                if ep.tail is not None and runs.tail_error is not None:
                    runs.tail_error[row] = ep.tail
            runs.meta["control_period"] = ep.period
            if progress is not None:
                progress(_steps(config))
            continue
        if env is None:
            env = agent.make_env(config.horizon)
        base = env.unwrapped
        plain = (
            isinstance(base, TwoLinkTrackingEnv)
            and base.observation_space.shape == (OBS_DIM,)
            and env.observation_space.shape == (OBS_DIM,)
        )
        inner = getattr(base, "inner", None)
        nested = not plain and isinstance(inner, TwoLinkTrackingEnv)
        scale = _obs_scale(env) if plain else None
        noisy = s.noise_q > 0 or s.noise_dq > 0
        if noisy and not (plain or nested):
            status[row] = SKIPPED
            runs.notes[s.id] = f"measurement noise is not supported on {type(base).__name__}"
            continue
        noise = MeasurementNoise(np.array(s.measurement_std), [s.noise_seed])
        hook = _NoisyInner(inner, noise) if noisy and nested else contextlib.nullcontext()
        observe = _noisy_observation(noise, scale) if noisy and plain else None
        with hook:
            peak = np.zeros(2)
            info: dict[str, Any] = {}
            for st in episode(agent, env, seed=config.seed, options=s.reset_options(), observe=observe):
                info = st.info
                if st.k == 0:
                    continue
                peak = np.maximum(peak, np.abs(np.asarray(info["u"], dtype=np.float64)))
                if st.terminated:
                    status[row] = DIVERGED
                    runs.diverged_at[row] = float(info.get("time", math.nan))
        runs.peak_torque[row] = peak
        if status[row] == OK:
            for i in INDICES:
                runs.indices[i][row] = np.asarray(info[i], dtype=np.float64)
        if progress is not None:
            progress(_steps(config))
    if env is not None:
        env.close()
    if any(s.seed is not None for s in scenarios):
        runs.meta["cost"] = step_cost(times[1:])
    runs.elapsed = time.perf_counter() - t0
    runs.cpu = time.process_time() - c0
    return runs


@dataclass
class BenchmarkResult:
    """Every policy's runs over the scenario set of a config."""

    config: RobustnessConfig
    scenarios: list[Scenario]
    runs: dict[str, PolicyRuns]
    #: Wall-clock seconds of the whole benchmark (all policies, workers included).
    elapsed: float = 0.0
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def policies(self) -> list[str]:
        return list(self.runs)


# ---------------------------------------------------------------------- worker processes
def _task(
    args: tuple[list[str], list[Scenario], RobustnessConfig, dict[str, ControllerConfig]],
) -> dict[str, PolicyRuns]:
    names, scenarios, config, configs = args
    return run_controllers(names, scenarios, config, controller_configs=configs, batch_size=BATCH_SCENARIOS)


def _agent_task(args: tuple[Any, list[Scenario], RobustnessConfig, set[int], dict[str, Any]]) -> PolicyRuns:
    agent, scenarios, config, skip, loaders = args
    adopt_loaders(loaders)
    return run_agent(agent, scenarios, config, skip=skip)


def _agent_skips(config: RobustnessConfig, scenarios: Sequence[Scenario]) -> set[int]:
    """Monte-Carlo scenario ids beyond ``config.agent_monte_carlo`` (agents run one scenario at a time)."""
    limit = config.agent_monte_carlo
    if limit is None:
        return set()
    mc = [s.id for s in scenarios if s.group == "monte_carlo"]
    return set(mc[limit:])


def _chunks(items: Sequence[Scenario], parts: int) -> list[list[Scenario]]:
    size = math.ceil(len(items) / parts)
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


def run_benchmark(
    config: RobustnessConfig,
    scenarios: Sequence[Scenario],
    *,
    jobs: int = 1,
    agents: Sequence[Any] = (),
    progress: bool = False,
    executor: Callable[[int], Any] | None = None,
) -> BenchmarkResult:
    """Run every controller of ``config`` (and its agents, plus ``agents``) on ``scenarios``.

    The controllers run side by side (:func:`run_controllers`, batches of at most :data:`BATCH_SCENARIOS`
    scenarios). ``jobs > 1`` spreads the work over worker processes: the scenario set cut into ``jobs`` chunks,
    each chunk one task for every controller, and each agent one task (one scenario at a time, at most
    ``config.agent_monte_carlo`` of the Monte-Carlo scenarios). The numbers do not depend on ``jobs``: every
    env of a batch is computed independently of the others. ``executor(jobs)``, if given, makes the pool
    instead of a :class:`ProcessPoolExecutor` (e.g. :class:`afsmc_gym.distributed.RayExecutor`: the same
    tasks, the same numbers, on a Ray cluster), also for ``jobs == 1``.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    if not scenarios:
        raise ValueError("run_benchmark needs at least one scenario")
    configs = _controller_configs(config)
    t0 = time.perf_counter()
    runs: dict[str, PolicyRuns] = {}
    names = list(config.policies)
    total = (len(names) + len(config.agents) + len(agents)) * len(scenarios) * _steps(config)
    bar = _make_bar(total) if progress else None
    tick = bar.update if bar is not None else None
    all_agents = [*config.agents, *agents]
    skip = _agent_skips(config, scenarios)
    agent_runs: list[PolicyRuns]
    if (jobs == 1 and executor is None) or not (names or all_agents):
        if names:
            runs.update(
                run_controllers(
                    names, scenarios, config, controller_configs=configs, batch_size=BATCH_SCENARIOS, progress=tick
                )
            )
        agent_runs = [run_agent(a, scenarios, config, skip=skip, progress=tick) for a in all_agents]
    else:
        tasks = [(names, c, config, configs) for c in _chunks(list(scenarios), jobs)] if names else []
        ctx = None if executor else mp_context()
        # the agent loaders registered here, for workers that were not forked from this process (spawned, Ray)
        loaders = loaders_for_workers(ctx.get_start_method() if ctx else None) if all_agents else {}
        atasks = [(a, list(scenarios), config, skip, loaders) for a in all_agents]
        if ctx is not None and tasks:
            # the first task's kernels compiled (or loaded) here, on two steps (one would make other array layouts):
            # forked workers inherit them, spawned ones load them from the cache this fills, instead of compiling
            _task((tasks[0][0], tasks[0][1], replace(config, horizon=2 * config.control_period), configs))
        pool = executor(jobs) if executor else ProcessPoolExecutor(max_workers=jobs, mp_context=ctx)
        with pool as ex:
            afut = [ex.submit(_agent_task, t) for t in atasks]  # the longest tasks first
            results = list(ex.map(_task, tasks))
            agent_runs = [f.result() for f in afut]
        for name in names:
            runs[name] = PolicyRuns.concat([r[name] for r in results])
            if bar is not None:
                bar.update(len(scenarios) * _steps(config))
    for r in agent_runs:
        label = r.policy
        c = 2
        while label in runs:
            label, c = f"{r.policy}-{c}", c + 1
        r.policy = label
        runs[label] = r
    if bar is not None:
        bar.close()
    return BenchmarkResult(
        config=config,
        scenarios=list(scenarios),
        runs=runs,
        elapsed=time.perf_counter() - t0,
        settings={"jobs": jobs, "cpu_count": os.cpu_count()},
    )


def _make_bar(total: int) -> Any:
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="env-step", unit_scale=True, desc="robustness", file=sys.stderr, leave=False)
