"""``TwoLinkTrackingResidual-v0``: residual RL on top of VUFSW, ``u = u_VUFSW + scale * a``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import register, registry
from numpy.typing import NDArray

from afsmc_gym.config import ControllerConfig
from afsmc_gym.controllers import FuzzySMCController, make_controller
from afsmc_gym.envs.info import StepInfo
from afsmc_gym.envs.task import TaskSpec
from afsmc_gym.envs.two_link_tracking import TwoLinkTrackingEnv
from afsmc_gym.kernels.loop import DIVERGED, NON_FINITE_TORQUE, RUNNING, AgentPeriod
from afsmc_gym.observation import DE, DYD, OBS_DIM, YD, E
from afsmc_gym.validation import action_pair, check_number, whole_steps
from afsmc_gym.vocabulary import canonical_name

__all__ = [
    "RESIDUAL_ENV_ID",
    "RESIDUAL_OBS_NAMES",
    "InnerPlantState",
    "TwoLinkTrackingResidualEnv",
    "register_residual",
    "residual_observation",
]

FloatArray = NDArray[np.float64]

#: The registered id of :class:`TwoLinkTrackingResidualEnv`.
RESIDUAL_ENV_ID = "TwoLinkTrackingResidual-v0"

#: Names of the residual agent's observation, in order.
RESIDUAL_OBS_NAMES: tuple[str, ...] = (
    "e1", "e2", "de1", "de2", "s1", "s2", "u_base1", "u_base2", "yd1", "yd2", "dyd1", "dyd2",
)  # fmt: skip


def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number or a pair of numbers, got {value!r}") from None
    if arr.size == 1:
        arr = np.repeat(arr, 2)
    if arr.size != 2 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be one or two finite values >= 0, got {value!r}")
    return float(arr[0]), float(arr[1])


def residual_observation(inner_obs: FloatArray, u_base: FloatArray, lam: FloatArray) -> FloatArray:
    """The residual agent's observation (:data:`RESIDUAL_OBS_NAMES`) from the inner env's observation ``(..., 14)``,
    the base torque ``(..., 2)`` and the base controller's ``lambda`` (2,): ``[e, de, de + lambda e, u_base, y_d,
    dy_d]``, shape ``(..., 12)``; one env or a batch."""
    e, de = inner_obs[..., E], inner_obs[..., DE]
    s = de + lam * e
    return np.concatenate((e, de, s, u_base, inner_obs[..., YD], inner_obs[..., DYD]), axis=-1)


class InnerPlantState:
    """``state`` and ``time`` of an env built around an inner plant env (``inner``): the inner env's."""

    inner: Any

    @property
    def state(self) -> Any:
        """The plant state ``[q1, dq1, q2, dq2]``: shape ``(4,)``, or ``(num_envs, 4)`` for a vector env."""
        return self.inner.state

    @property
    def time(self) -> Any:
        """The simulated time in seconds: a float, or one per env ``(num_envs,)`` for a vector env."""
        return self.inner.time


class TwoLinkTrackingResidualEnv(InnerPlantState, gym.Env[FloatArray, NDArray[np.float32]]):
    r"""
    ## Description

    Residual reinforcement learning on the task of :class:`~afsmc_gym.envs.TwoLinkTrackingEnv` (section 5 of
    the paper): the base controller, VUFSW by default (control law 4.24, adaptation laws 4.29), runs as the
    inner loop at the plant's rate (``plant_step``, 1 ms), seeing only the plant env's observation, and the
    agent's action ``a``, held over the agent's coarser period (``agent_period``, 10 ms), is added to its
    torque:

    $$u(t) = u_{\mathrm{VUFSW}}(t_j) + \mathrm{diag}(\mathrm{scale})\, a_k,\qquad
    t_j \in [t_k, t_k + T_{\mathrm{agent}}),\ a_k \in [-1, 1]^2.$$

    The plant, its RK4 integration and the indices are those of the inner ``TwoLinkTrackingEnv`` at
    ``control_period = plant_step, substeps = 1``: an agent whose action is exactly zero makes this env
    reproduce VUFSW's trajectory and indices bit for bit.

    Built by composition: an inner ``TwoLinkTrackingEnv`` at ``plant_step`` (attribute ``inner``) integrates the
    plant and the indices, and the base controller (``controller``) acts at every plant step. The env describes
    the task at the agent's period on the plant's grid as ``TwoLinkTrackingEnv`` does (``spec_task``,
    ``control_period = agent_period``, ``substeps = agent_period / plant_step``, ``h``, ``max_steps``, ``time``,
    ``state``, ``params``, ``reference``, ``disturbance``), so that the harness reads either the same way. One
    agent period runs as one call of the compiled closed loop (:func:`afsmc_gym.kernels.loop.closed_loop`), or as
    a Python loop of ``controller.act`` and ``inner.step`` when something hooks them (measurement noise and the
    actuator wrappers replace ``inner.step`` on the instance; a controller that records its history); both give
    the same numbers, bit for bit.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: the normalised residual ``a``; the torque added is ``residual_scale * a``
    (N*m per joint, default ``(5, 5)``, about a third of VUFSW's peak torque of 17 N*m). Values outside
    [-1, 1] are clipped.

    ## Observation Space

    ``Box(-inf, inf, (12,), float64)`` in physical units, at the end of the agent's period. The base
    controller's adaptive state makes the plant state alone non-Markov for the agent; its last torque
    summarises that state.

    | Index  | Observation                                | Unit    | Min  | Max |
    |--------|--------------------------------------------|---------|------|-----|
    | 0, 1   | ``e = y_d - y`` (2.4)                      | rad     | -Inf | Inf |
    | 2, 3   | ``de = dy_d - dy``                         | rad/s   | -Inf | Inf |
    | 4, 5   | ``s = de + lambda e`` (2.5), base's lambda | rad/s   | -Inf | Inf |
    | 6, 7   | ``u_base``: the base controller's torque at the last plant step | N*m | -Inf | Inf |
    | 8, 9   | ``y_d``                                    | rad     | -Inf | Inf |
    | 10, 11 | ``dy_d``                                   | rad/s   | -Inf | Inf |

    ## Rewards

    The inner env's reward averaged over the agent's period, i.e. minus the weighted rate of the indices
    ``-(w_e dIAE + w_u dISV) / T_agent`` (see ``TwoLinkTrackingEnv``); the ISV counts the total torque,
    base plus residual. ``reward_weights`` is passed to the inner env.

    ## Starting State

    That of the inner env; ``reset`` also resets the base controller's adaptive state to its initial value.

    ## Episode End

    That of the inner env (truncation at ``horizon``, which must be a whole number of agent periods;
    termination on divergence).

    ## Arguments

    ``gym.make("TwoLinkTrackingResidual-v0", agent_period=0.01, plant_step=0.001, residual_scale=(5, 5),
    base_controller="VUFSW", controller_config=None, render_mode=None, **task_kwargs)``;
    ``controller_config`` is a mapping of the base controller's config fields (its ``dt`` is set to
    ``plant_step``); ``task_kwargs`` are ``TwoLinkTrackingEnv``'s (``horizon``, ``reward_weights``,
    ``max_torque``, ...) except ``control_period`` and ``substeps``.

    ``info``: the inner env's info after the last plant step (``time``, ``e``, ``u`` = applied total torque,
    the running ``IAE``, ``ITAE``, ``ISV`` per joint on the plant grid, ``saturated``, ``diverged``), plus
    ``u_base`` (the base torque at the last plant step) and ``residual`` (the torque added, N*m).

    ## Version History

    * v0: initial version.
    """

    metadata = TwoLinkTrackingEnv.metadata

    def __init__(
        self,
        agent_period: float = 0.01,
        plant_step: float = 0.001,
        residual_scale: float | Sequence[float] = (5.0, 5.0),
        base_controller: str = "VUFSW",
        controller_config: ControllerConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        **task_kwargs: Any,
    ) -> None:
        for key in ("control_period", "substeps"):
            if key in task_kwargs:
                raise ValueError(
                    f"{key} is fixed by the residual env (the plant steps at plant_step); got {key}="
                    f"{task_kwargs[key]!r}"
                )
        self.plant_step = float(check_number(plant_step, "plant_step", positive=True))
        self.agent_period = float(check_number(agent_period, "agent_period", positive=True))
        self.inner_steps = whole_steps(self.agent_period, self.plant_step, what="agent_period", unit="plant steps")
        # The task at the agent's period (plant step as substep): it validates the horizon against the agent period.
        self.spec_task = TaskSpec.build(control_period=self.agent_period, substeps=self.inner_steps, **task_kwargs)
        self.control_period = self.spec_task.control_period
        self.substeps = self.spec_task.substeps
        self.h = self.spec_task.plant_step
        self.max_steps = self.spec_task.max_steps
        self.params, self.reference, self.disturbance = (
            self.spec_task.params,
            self.spec_task.reference,
            self.spec_task.disturbance,
        )
        self.inner = TwoLinkTrackingEnv(
            render_mode=render_mode, control_period=self.plant_step, substeps=1, **task_kwargs
        )
        self._scale = _pair("residual_scale", residual_scale)
        self.residual_scale = np.array(self._scale, dtype=np.float64)
        self.controller: FuzzySMCController = make_controller(base_controller, controller_config, dt=self.plant_step)
        self.base_controller = canonical_name(base_controller)
        lam = self.controller.config.lam
        self._lam = np.array(lam, dtype=np.float64)
        self._lam_pair = (float(self._lam[0]), float(self._lam[1]))
        self.render_mode = render_mode
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)  # type: ignore[assignment]
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(RESIDUAL_OBS_NAMES),), dtype=np.float64)
        self._inner_obs: FloatArray = np.zeros(OBS_DIM)
        self._u_base: FloatArray = np.zeros(2)
        self._needs_reset = True
        self._period = AgentPeriod(1)  # the compiled agent period's arrays (see _step_compiled)
        self._extra = np.zeros((1, 2))  # the residual torque, as the kernel takes it

    def _agent_obs(self) -> FloatArray:
        return residual_observation(self._inner_obs, self._u_base, self._lam)

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        gym.Env.reset(self, seed=seed)
        # The inner env draws from its own generator, seeded from ours so that one seed fixes both.
        inner_seed = int(self.np_random.integers(2**31 - 1)) if seed is not None else None
        obs, info = self.inner.reset(seed=inner_seed, options=options)
        self.params, self.reference, self.disturbance = (
            self.inner.params,
            self.inner.reference,
            self.inner.disturbance,
        )
        self.controller.reset(num_envs=1)
        self._inner_obs = obs
        self._u_base = np.zeros(2)
        self._needs_reset = False
        info = StepInfo(info, u_base=self._u_base.copy(), residual=np.zeros(2))
        return self._agent_obs(), info

    def _check_action(self, action: Any) -> tuple[float, float]:
        """The action as two Python floats clipped to [-1, 1]; a clear error for anything else."""
        a1, a2 = action_pair(action, "2 finite values in [-1, 1]")
        return min(max(a1, -1.0), 1.0), min(max(a2, -1.0), 1.0)

    def step(self, action: Any) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step(), and again after an episode ends")
        a1, a2 = self._check_action(action)
        r1, r2 = self._scale[0] * a1, self._scale[1] * a2  # residual_scale * clip(a, -1, 1)
        if self._compiled_applies():
            return self._step_compiled(r1, r2)
        residual = np.array((r1, r2))
        total = 0.0
        terminated = truncated = False
        info: dict[str, Any] = {}
        obs = self._inner_obs
        u_base = self._u_base
        for _ in range(self.inner_steps):
            u_base = self.controller.act(obs)
            obs, r, terminated, truncated, info = self.inner.step(u_base + residual)
            total += r
            if terminated or truncated:
                break
        self._inner_obs, self._u_base = obs, u_base
        if terminated or truncated:
            self._needs_reset = True
        info = StepInfo(info, u_base=np.array(u_base, dtype=np.float64), residual=residual)
        return self._agent_obs(), total / self.inner_steps, terminated, truncated, info

    def _compiled_applies(self) -> bool:
        """The agent period runs compiled unless something hooks the inner loop: an instance-level ``step`` of the
        inner env (measurement noise, actuator wrappers), a controller that keeps a history or is not the class's
        own ``act``, or human rendering (a frame per plant step)."""
        inner, ctrl = self.inner, self.controller
        return (
            "step" not in vars(inner)
            and "act" not in vars(ctrl)
            and ctrl.history is None
            and ctrl.num_envs == 1
            and self.render_mode != "human"
        )

    def _step_compiled(self, r1: float, r2: float) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        """The agent period as one call of the closed-loop kernel (:func:`afsmc_gym.kernels.loop.closed_loop`):
        the base controller and the inner plant for ``inner_steps`` plant steps with the residual ``(r1, r2)``
        added to the controller's torque. The same numbers as the Python loop of :meth:`step`, bit for bit (the
        same kernels, the same order of operations; ``tests/test_residual.py``), at about a fifth of its cost. The
        arithmetic around the kernel is on Python floats: on 2-element arrays numpy's per-call cost is several
        times the arithmetic's."""
        inner = self.inner
        steps = self.inner_steps
        if inner.max_steps is not None:
            steps = min(steps, inner.max_steps - inner._steps)
        k0 = int(inner._kk[0])
        signals = inner._table.series(k0, steps)
        period = self._period
        extra = self._extra
        extra[0, 0] = r1
        extra[0, 1] = r2
        period.run(self.controller, inner._plant, inner._a, inner._lim, signals, extra, steps)
        status = int(period.status[0])
        # s, u_eq, u_sw, u_c of the last controller step: the base torque is u_eq + u_sw + u_c
        _, (q1, q2), (w1, w2), (c1, c2) = self.controller.kernel_state()[6][0].tolist()
        ub1, ub2 = q1 + w1 + c1, q2 + w2 + c2
        total = float(period.rsum[0])
        if status == NON_FINITE_TORQUE:
            self._needs_reset = True
            inner._needs_reset = True
            raise ValueError(
                f"the base controller {self.base_controller!r} gave a non-finite torque at t = {inner.time:g} s; "
                "reset() the env"
            )
        done = steps if status == RUNNING else int(period.when[0]) - k0
        inner._steps += done + (status == DIVERGED)
        lim = inner.spec_task.max_torque
        saturated = abs(ub1 + r1) > lim or abs(ub2 + r2) > lim
        terminated = status == DIVERGED
        truncated = not terminated and inner.max_steps is not None and inner._steps >= inner.max_steps
        if terminated:
            left = 1 if inner.max_steps is None else inner.max_steps - inner._steps + 1
            total += -inner.spec_task.divergence_penalty * left
        if terminated or truncated:
            self._needs_reset = True
            inner._needs_reset = True
        o = inner._obs[0]
        self._inner_obs = o.copy()
        self._u_base = np.array((ub1, ub2))
        _, _, _, _, e1, e2, de1, de2, yd1, yd2, dyd1, dyd2, _, _ = o.tolist()
        lam1, lam2 = self._lam_pair
        # residual_observation's [e, de, de + lambda e, u_base, y_d, dy_d], on floats (the same arithmetic)
        obs = np.array((e1, e2, de1, de2, de1 + lam1 * e1, de2 + lam2 * e2, ub1, ub2, yd1, yd2, dyd1, dyd2))
        info = inner._info(saturated, terminated)
        info["u_base"] = np.array((ub1, ub2))
        info["residual"] = np.array((r1, r2))
        return obs, total / self.inner_steps, terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        return self.inner.render()

    def close(self) -> None:
        self.inner.close()


def register_residual() -> None:
    """Register ``TwoLinkTrackingResidual-v0`` (idempotent); ``import afsmc_gym`` should call it."""
    if RESIDUAL_ENV_ID not in registry:
        register(
            id=RESIDUAL_ENV_ID,
            entry_point="afsmc_gym.envs.residual:TwoLinkTrackingResidualEnv",
            vector_entry_point="afsmc_gym.envs.residual_vector:TwoLinkTrackingResidualVectorEnv",
        )
