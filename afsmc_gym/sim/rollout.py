"""One closed-loop run of a policy on the tracking env, kept as a data object: :class:`Rollout`.

:func:`episode` is the one episode loop of every policy kind (controllers from Python, SB3 agents, residual agents):
``reset``, then SB3's ``predict`` and ``env.step`` until the episode ends, yielding after every step. The harness
(:func:`simulate`), the robustness runner's agents (:func:`afsmc_gym.robustness.runner.run_agent`) and the training
package's periodic evaluation (``baselines.scoring.rollout_indices``) are that loop plus what each records.

:func:`simulate` steps a policy with SB3's predict protocol on a ``TwoLinkTracking`` env and records the plant
state and the applied torque at every control step into preallocated arrays; the paper's indices are read from
the env's running integrals (``info["IAE"]``, ``info["ITAE"]``, ``info["ISV"]``, integrated on the plant's fine
grid) when the simulated time reaches each horizon, so one 100 s run gives both the 20 s and the 100 s figures.

A paper controller (:class:`~afsmc_gym.controllers.FuzzySMCController`) on a plain ``gym.make`` env runs in
the compiled closed loop instead (:func:`afsmc_gym.sim.closed_loop.run_closed_loop`, on the env's own
state): the same numbers as the Python loop, bit for bit, without a return to Python at every step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import gymnasium as gym
import numpy as np

from afsmc_gym.envs.tracking import TwoLinkTrackingEnv
from afsmc_gym.observation import DYD, OBS_DIM, STATE, YD
from afsmc_gym.sim.indices import Indices, horizon_key
from afsmc_gym.typing import FloatArray, PolicyPredictor
from afsmc_gym.validation import whole_steps
from afsmc_gym.vocabulary import INDICES, JOINTS

if TYPE_CHECKING:
    pass

__all__ = ["EpisodeStep", "Rollout", "episode", "horizon_steps", "simulate"]


#: Steps between two progress callbacks.
PROGRESS_CHUNK = 1024

#: Wrappers of ``gym.make`` that change neither observations nor actions: the compiled loop may skip them.
PASSIVE_WRAPPERS = frozenset({"OrderEnforcing", "PassiveEnvChecker"})


class EpisodeStep(NamedTuple):
    """What :func:`episode` yields: after ``k`` steps (``k = 0``: the reset), the env's observation, the step's
    reward (0 at the reset), its ``terminated`` and ``truncated`` flags and its ``info``."""

    k: int
    obs: Any
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]


def episode(
    policy: PolicyPredictor,
    env: gym.Env[Any, Any],
    *,
    seed: int | None = None,
    options: Mapping[str, Any] | None = None,
    observe: Callable[[int, Any], Any] | None = None,
) -> Iterator[EpisodeStep]:
    """One deterministic episode of ``policy`` on ``env``: ``env.reset(seed=seed, options=options)``, then
    ``policy.predict(obs, state=state, episode_start=start, deterministic=True)`` (``start = [True]`` at the first
    step, None after; the recurrent ``state`` carried over) and ``env.step(action)`` until the episode terminates or
    is truncated. Yields an :class:`EpisodeStep` for the reset (``k = 0``) and after every step; the caller may stop
    early. ``observe(k, obs)``, if given, is what the policy sees after ``k`` steps instead of ``obs`` (measurement
    noise, say)."""
    obs, info = env.reset(seed=seed, options=None if options is None else dict(options))
    yield EpisodeStep(0, obs, 0.0, False, False, info)
    predict = policy.predict
    step = env.step
    state: Any = None
    start: np.ndarray | None = np.ones(1, dtype=bool)
    k = 0
    while True:
        action, state = predict(
            obs if observe is None else observe(k, obs), state=state, episode_start=start, deterministic=True
        )
        start = None
        obs, reward, terminated, truncated, info = step(action)
        k += 1
        yield EpisodeStep(k, obs, float(reward), bool(terminated), bool(truncated), info)
        if terminated or truncated:
            return


@dataclass
class Rollout:
    """The record of one run: traces on the control grid and the indices at each horizon.

    ``x[k]`` is the plant state ``[q1, dq1, q2, dq2]`` at ``t[k] = k * control_period`` and ``u[k]`` the
    applied torque held over ``[t[k], t[k+1])``; ``yd``/``dyd`` are the reference and its rate at ``t``. Traces
    are empty (length 0) when the run was made with ``record=False``.
    """

    name: str
    control_period: float
    substeps: int
    t: FloatArray
    x: FloatArray
    u: FloatArray
    yd: FloatArray
    dyd: FloatArray
    #: horizon key ("20", "100") -> joint -> index -> value (NaN for horizons after a divergence).
    indices: dict[str, Indices]
    #: Simulated time at which the run diverged (the env terminated), or None.
    diverged_at: float | None = None
    #: Slopes of the sliding surfaces drawn in Figure 3, ``s_i = de_i + lam_i e_i`` (section 5: 5).
    lam: tuple[float, float] = (5.0, 5.0)
    #: Free-form details of how the run was made (config, agent path, ...).
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def q(self) -> FloatArray:
        """Joint angles ``y = [q1, q2]``, shape ``(T, 2)``."""
        return self.x[:, 0::2]

    @property
    def e(self) -> FloatArray:
        """Tracking errors ``e = y_d - y`` (2.4), shape ``(T, 2)``."""
        return self.yd - self.x[:, 0::2]

    @property
    def de(self) -> FloatArray:
        """Error rates ``de = dy_d - dy``, shape ``(T, 2)``."""
        return self.dyd - self.x[:, 1::2]

    @property
    def s(self) -> FloatArray:
        """Sliding surfaces ``s_i = de_i + lam_i e_i`` (2.5), shape ``(T, 2)``."""
        return self.de + np.asarray(self.lam) * self.e

    def to_dict(self) -> dict[str, Indices]:
        """The indices as ``horizon -> joint -> index -> float`` (this policy's part of ``results.json``)."""
        return {h: {j: dict(v[j]) for j in JOINTS} for h, v in self.indices.items()}


def horizon_steps(horizons: Sequence[float], control_period: float) -> dict[int, str]:
    """Control steps at which each horizon ends -> its key; a horizon must be a whole number of periods."""
    out: dict[int, str] = {}
    for h in horizons:
        out[whole_steps(float(h), control_period, what="horizon")] = horizon_key(h)
    return dict(sorted(out.items()))


def _nan_indices() -> Indices:
    return {j: dict.fromkeys(INDICES, math.nan) for j in JOINTS}


def _indices_from(info: Mapping[str, Any]) -> Indices:
    iae, itae, isv = info["IAE"], info["ITAE"], info["ISV"]
    return {j: {"IAE": float(iae[n]), "ITAE": float(itae[n]), "ISV": float(isv[n])} for n, j in enumerate(JOINTS)}


def _compiled_loop_applies(policy: Any, env: gym.Env[Any, Any], step_unwrapped: bool) -> bool:
    """A compiled controller (a paper controller or a kernel reference) without a history, on the env itself or
    through passive wrappers only (the plant env: :func:`simulate` checks that)."""
    from afsmc_gym.controllers import COMPILED_CONTROLLER_TYPES

    if not isinstance(policy, COMPILED_CONTROLLER_TYPES) or policy.history is not None:
        return False
    e: Any = env
    while not step_unwrapped and isinstance(e, gym.Wrapper):
        if type(e).__name__ not in PASSIVE_WRAPPERS:
            return False
        e = e.env
    return True


def _simulate_compiled(
    policy: Any,
    base: TwoLinkTrackingEnv,
    marks: dict[int, str],
    *,
    name: str,
    record: bool,
    lam: tuple[float, float],
    progress: Callable[[int], None] | None,
) -> Rollout:
    """:func:`simulate` of a paper controller in the compiled closed loop, on the env's own (reset) state."""
    from afsmc_gym.sim.closed_loop import DIVERGED, NON_FINITE_TORQUE, PlantState, run_closed_loop

    n = max(marks)
    policy.reset(num_envs=1)  # episode start, as predict(..., episode_start=[True]) on a fresh state
    plant = PlantState(
        x=base._x,
        k=base._kk,
        e=base._e,
        iae=base._iae,
        itae=base._itae,
        isv=base._isv,
        dmid=base._d_last,
        u=base._u_last,
        obs=base._obs,
    )
    obs0 = base._obs[0].copy()
    (res,) = run_closed_loop(
        [(policy, plant)], base._table, base._a, base._lim, n, marks=list(marks), record=record, progress=progress
    )
    steps = int(res.steps_done[0])
    base._steps += steps + (1 if res.status[0] == DIVERGED else 0)
    base._needs_reset = True
    if res.status[0] == NON_FINITE_TORQUE:
        raise ValueError(f"the controller {name!r} gave a non-finite torque at control step {steps}")
    diverged_at = base.time if res.status[0] == DIVERGED else None
    indices: dict[str, Indices] = {}
    for m, (step, key) in enumerate(marks.items()):
        v = res.indices[m, 0]
        if step > steps:
            indices[key] = _nan_indices()
        else:
            indices[key] = {
                j: {"IAE": float(v[c]), "ITAE": float(v[2 + c]), "ISV": float(v[4 + c])} for c, j in enumerate(JOINTS)
            }
    dt = base.control_period
    if record:
        assert res.obs is not None and res.u is not None
        trace = np.concatenate([obs0[None], res.obs[0, :steps]])
        x, yd, dyd = trace[:, STATE], trace[:, YD], trace[:, DYD]
        u = res.u[0, :steps]
        t = np.arange(steps + 1, dtype=np.float64) * dt
    else:
        x, yd, dyd, u, t = np.empty((0, 4)), np.empty((0, 2)), np.empty((0, 2)), np.empty((0, 2)), np.empty(0)
    return Rollout(
        name=name,
        control_period=dt,
        substeps=base.substeps,
        t=t,
        x=np.ascontiguousarray(x),
        u=np.ascontiguousarray(u),
        yd=np.ascontiguousarray(yd),
        dyd=np.ascontiguousarray(dyd),
        indices={key: indices[key] for key in marks.values()},
        diverged_at=diverged_at,
        lam=lam,
    )


def simulate(
    policy: PolicyPredictor,
    env: gym.Env[Any, Any],
    horizons: Sequence[float],
    *,
    name: str = "policy",
    step_unwrapped: bool = False,
    raw_observation: bool = False,
    record: bool = True,
    seed: int | None = None,
    lam: tuple[float, float] = (5.0, 5.0),
    progress: Callable[[int], None] | None = None,
) -> Rollout:
    """Run ``policy`` for one episode of ``max(horizons)`` seconds on ``env`` and return its :class:`Rollout`.

    ``env`` must be (a wrapper of) :class:`~afsmc_gym.envs.TwoLinkTrackingEnv` whose horizon is at least the
    longest one here. ``step_unwrapped=True`` steps ``env.unwrapped`` directly (skipping ``gym.make``'s
    wrappers; ``benchmarks/bench_evaluation.py`` measures no gain, so the harness does not do it); otherwise the
    env is stepped as given, so that wrappers an agent was trained with (action rescaling, ...) apply.
    ``raw_observation=True`` says the observation the policy gets is the env's own (no observation wrapper), so
    the trace is recorded from it; otherwise the plant state is recorded and the reference evaluated afterwards.
    The policy is called as ``policy.predict(obs, state=state, episode_start=start, deterministic=True)`` with
    unbatched observations, ``start = [True]`` at the first step and ``None`` after. ``progress(n)`` is called every
    :data:`PROGRESS_CHUNK` steps with the steps done since the last call.
    """
    from afsmc_gym.envs.residual import TwoLinkTrackingResidualEnv

    base = env.unwrapped
    if not isinstance(base, (TwoLinkTrackingEnv, TwoLinkTrackingResidualEnv)):
        raise TypeError(f"simulate needs a TwoLinkTracking env, got {type(base).__name__}")
    dt = base.control_period
    marks = horizon_steps(horizons, dt)
    n = max(marks)
    if base.max_steps is not None and base.max_steps < n:
        raise ValueError(
            f"the env's horizon ({base.spec_task.horizon} s) is shorter than the longest requested ({n * dt:g} s)"
        )
    target: gym.Env[Any, Any] = base if step_unwrapped else env
    if isinstance(base, TwoLinkTrackingEnv) and _compiled_loop_applies(policy, env, step_unwrapped):
        target.reset(seed=seed)
        return _simulate_compiled(policy, base, marks, name=name, record=record, lam=lam, progress=progress)
    # The raw observation [x, e, de, yd, dyd, ddyd] holds the whole trace: record it when the env is stepped
    # unwrapped (cheapest), else the plant state (the reference is then evaluated afterwards).
    raw = step_unwrapped or raw_observation
    width = OBS_DIM if raw else 4
    rec_n = n if record else 0
    trace = np.empty((rec_n + 1 if record else 0, width))
    u = np.empty((rec_n, 2))
    indices: dict[str, Indices] = {}
    mark_iter = iter(marks.items())
    next_mark, next_key = next(mark_iter)
    diverged_at: float | None = None
    done = 0
    steps = 0  # the steps made without a divergence
    for st in episode(policy, target, seed=seed):
        if st.k == 0:
            if record:
                trace[0] = st.obs if raw else base.state
            continue
        if st.terminated:
            diverged_at = base.time
            break
        steps = st.k
        if record:
            u[steps - 1] = st.info["u"]
            trace[steps] = st.obs if raw else base.state
        if steps == next_mark:
            indices[next_key] = _indices_from(st.info)
            next_mark, next_key = next(mark_iter, (-1, ""))
        if progress is not None and steps - done >= PROGRESS_CHUNK:
            progress(steps - done)
            done = steps
        if steps == n:
            break
    if progress is not None and steps > done:
        progress(steps - done)
    for key in marks.values():
        indices.setdefault(key, _nan_indices())
    t = np.arange(steps + 1, dtype=np.float64) * dt if record else np.empty(0)
    if not record:
        x = np.empty((0, 4))
        yd = dyd = np.empty((0, 2))
    elif raw:
        trace = trace[: steps + 1]
        x, yd, dyd = trace[:, STATE], trace[:, YD], trace[:, DYD]
    else:
        x = trace[: steps + 1]
        kk = np.arange(steps + 1, dtype=np.int64) * base.substeps
        yd, dyd, _ = base.reference.evaluate(kk.astype(np.float64) * base.h)  # as the env's signal table does
    if record:
        u = u[:steps]
    return Rollout(
        name=name,
        control_period=dt,
        substeps=base.substeps,
        t=t,
        x=x,
        u=u,
        yd=np.asarray(yd, dtype=np.float64),
        dyd=np.asarray(dyd, dtype=np.float64),
        indices={key: indices[key] for key in marks.values()},
        diverged_at=diverged_at,
        lam=lam,
    )
