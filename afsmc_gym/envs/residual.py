"""``TwoLinkTrackingResidual-v0``: residual RL on top of VUFSW, ``u = u_VUFSW + scale * a``.

:class:`ResidualCore` is the residual closed loop over the plant core (:class:`afsmc_gym.envs.core.PlantCore`)
and a base controller: one agent period of N envs, compiled, or as a Python loop when effects act at the
plant's interface. :class:`TwoLinkTrackingResidualEnv` is its ``N = 1`` adapter and
:class:`TwoLinkTrackingResidualVectorEnv` its ``N`` adapter.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import register, registry
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from afsmc_gym.config import ControllerConfig
from afsmc_gym.controllers import FuzzySMCController, make_controller
from afsmc_gym.envs.core import PlantCore, batch_actions, check_seed, derived_seeds, env_seeds
from afsmc_gym.envs.core import autoreset_mode as parse_autoreset_mode
from afsmc_gym.envs.info import StepInfo
from afsmc_gym.envs.task import TaskSpec
from afsmc_gym.envs.tracking import TwoLinkTrackingEnv, TwoLinkTrackingVectorEnv
from afsmc_gym.kernels.loop import DIVERGED, NON_FINITE_TORQUE, RUNNING, AgentPeriod
from afsmc_gym.observation import DE, DYD, OBS_DIM, YD, E
from afsmc_gym.typing import FloatArray
from afsmc_gym.validation import action_pair, check_number, whole_steps
from afsmc_gym.vocabulary import canonical_name

__all__ = [
    "RESIDUAL_ENV_ID",
    "RESIDUAL_OBS_NAMES",
    "InnerPlantState",
    "ResidualCore",
    "TwoLinkTrackingResidualEnv",
    "TwoLinkTrackingResidualVectorEnv",
    "register_residual",
    "residual_observation",
]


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


class ResidualCore:
    """One agent period of N residual envs: the base controller and the plant core at the plant step, the agent's
    residual torque of each env held over ``inner_steps`` plant steps, in one call of the compiled closed loop
    (:func:`afsmc_gym.kernels.loop.closed_loop` through :class:`~afsmc_gym.kernels.loop.AgentPeriod`).

    ``plant`` is a :class:`~afsmc_gym.envs.core.PlantCore` at ``control_period = plant_step, substeps = 1`` (the
    plain envs' core), ``controller`` the base controller with state for ``plant.num_envs`` envs. The base
    controller runs by its law's kernel: the compiled period is exact for a controller that records no history
    (:attr:`compiled`); otherwise, and when effects act at the plant's interface, the single adapter runs the
    period as a Python loop of ``controller.act`` and the plant env's ``step`` (the same numbers, bit for bit)."""

    def __init__(self, plant: PlantCore, controller: FuzzySMCController, inner_steps: int) -> None:
        self.plant = plant
        self.controller = controller
        self.inner_steps = int(inner_steps)
        self.lam = np.array(controller.config.lam, dtype=np.float64)
        self.period = AgentPeriod(plant.num_envs)  # the compiled agent period's arrays
        self.extra = np.zeros((plant.num_envs, 2))  # the residual torque, as the kernel takes it

    @property
    def compiled(self) -> bool:
        """Whether the agent period can run compiled: the base controller keeps no history (a recording needs
        its Python ``act``) and holds state for the core's envs (or has not been sized yet: a reset sizes it)."""
        ctrl = self.controller
        return ctrl.history is None and ctrl.num_envs in (None, self.plant.num_envs)

    def run(
        self, residual: FloatArray, steps: int, active: NDArray[np.bool_] | None = None
    ) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray]:
        """``steps`` plant steps of the envs ``active`` (all, in lockstep, if None) with ``residual`` (N, 2) added
        to the base torque; returns the period's ``(status, when, rsum)`` (:class:`AgentPeriod`)."""
        plant = self.plant
        table = plant.table
        if active is None:
            signals = table.series(int(plant.k[0]), steps)
        else:
            k0 = plant.k
            if not active.any():
                nothing = np.zeros((steps + 1, 6, 1))  # nothing is integrated
                signals = (nothing, nothing)
            elif np.all(k0[active] == k0[active][0]):
                signals = table.series(int(k0[active][0]), steps)
            else:
                signals = table.gather_window(k0, steps)
        period = self.period
        period.run(self.controller, plant.arrays, plant.a_kernel, plant.lim, signals, residual, steps, active)
        return period.status, period.when, period.rsum

    def base_parts(self) -> FloatArray:
        """``(N, 4, 2)``: ``s``, ``u_eq``, ``u_sw``, ``u_c`` of each env's last controller step (the base torque is
        ``u_eq + u_sw + u_c``)."""
        return self.controller.kernel_state().parts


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
    agent period runs as one call of the compiled closed loop (:class:`ResidualCore`, over the plain envs' plant
    core ``inner.core``), or as a Python loop of ``controller.act`` and ``inner.step`` when the configuration asks
    for it (:attr:`compiled`: effects installed at the plant's interface with ``inner.add_effect``, which the
    actuator wrappers and measurement noise use; a controller that records its history; human rendering); both
    give the same numbers, bit for bit.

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
        #: The residual closed loop over the plant env's core.
        self.core = ResidualCore(self.inner.core, self.controller, self.inner_steps)
        self._lam = self.core.lam
        self._lam_pair = (float(self._lam[0]), float(self._lam[1]))
        self.render_mode = render_mode
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)  # type: ignore[assignment]
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(RESIDUAL_OBS_NAMES),), dtype=np.float64)
        self._inner_obs: FloatArray = np.zeros(OBS_DIM)
        self._u_base: FloatArray = np.zeros(2)
        self._needs_reset = True

    def _agent_obs(self) -> FloatArray:
        return residual_observation(self._inner_obs, self._u_base, self._lam)

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        gym.Env.reset(self, seed=check_seed(seed))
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
        if self.compiled:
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

    @property
    def compiled(self) -> bool:
        """Whether the agent period runs as one call of the compiled closed loop: a property of the configuration,
        true unless effects are installed at the plant env's interface (``inner.effects``: measurement noise, the
        actuator wrappers), the base controller records a history, or the env renders for a human (a frame per
        plant step); then the period is a Python loop of ``controller.act`` and ``inner.step``."""
        return not self.inner.effects and self.core.compiled and self.render_mode != "human"

    def _step_compiled(self, r1: float, r2: float) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        """The agent period as one call of the closed-loop kernel (:func:`afsmc_gym.kernels.loop.closed_loop`):
        the base controller and the inner plant for ``inner_steps`` plant steps with the residual ``(r1, r2)``
        added to the controller's torque. The same numbers as the Python loop of :meth:`step`, bit for bit (the
        same kernels, the same order of operations; ``tests/envs/test_residual.py``), at about a fifth of its cost. The
        arithmetic around the kernel is on Python floats: on 2-element arrays numpy's per-call cost is several
        times the arithmetic's."""
        inner = self.inner
        core = self.core
        plant = core.plant
        steps = self.inner_steps
        done_before = inner._steps
        if inner.max_steps is not None:
            steps = min(steps, inner.max_steps - done_before)
        k0 = int(plant.k[0])
        extra = core.extra
        extra[0, 0] = r1
        extra[0, 1] = r2
        status_, when, rsum = core.run(extra, steps)
        status = int(status_[0])
        # s, u_eq, u_sw, u_c of the last controller step: the base torque is u_eq + u_sw + u_c
        _, (q1, q2), (w1, w2), (c1, c2) = core.base_parts()[0].tolist()
        ub1, ub2 = q1 + w1 + c1, q2 + w2 + c2
        total = float(rsum[0])
        if status == NON_FINITE_TORQUE:
            self._needs_reset = True
            inner._needs_reset = True
            raise ValueError(
                f"the base controller {self.base_controller!r} gave a non-finite torque at t = {inner.time:g} s; "
                "reset() the env"
            )
        done = steps if status == RUNNING else int(when[0]) - k0
        inner_steps = inner._steps = done_before + done + (status == DIVERGED)
        lim = inner.spec_task.max_torque
        saturated = abs(ub1 + r1) > lim or abs(ub2 + r2) > lim
        terminated = status == DIVERGED
        truncated = not terminated and bool(plant.truncation(inner_steps))
        if terminated:
            total += plant.divergence_reward(inner_steps)
        if terminated or truncated:
            self._needs_reset = True
            inner._needs_reset = True
        o = plant.obs[0]
        self._inner_obs = o.copy()
        self._u_base = np.array((ub1, ub2))
        _, _, _, _, e1, e2, de1, de2, yd1, yd2, dyd1, dyd2, _, _ = o.tolist()
        lam1, lam2 = self._lam_pair
        # residual_observation's [e, de, de + lambda e, u_base, y_d, dy_d], on floats (the same arithmetic)
        obs = np.array((e1, e2, de1, de2, de1 + lam1 * e1, de2 + lam2 * e2, ub1, ub2, yd1, yd2, dyd1, dyd2))
        info = plant.info_one(saturated, terminated)
        info["u_base"] = np.array((ub1, ub2))
        info["residual"] = np.array((r1, r2))
        return obs, total / self.inner_steps, terminated, truncated, info

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        return self.inner.render()

    def close(self) -> None:
        self.inner.close()


class TwoLinkTrackingResidualVectorEnv(InnerPlantState, VectorEnv[FloatArray, FloatArray, FloatArray]):
    """``num_envs`` copies of :class:`~afsmc_gym.envs.residual.TwoLinkTrackingResidualEnv` stepped together.

    Same keyword arguments, spaces, rewards and ``info`` keys (batched, one row per env) as the single env, and
    the same numbers, bit for bit: env ``i`` reset with ``seed`` behaves as a single residual env reset with
    ``seed + i`` (``tests/envs/test_residual_vector.py``). One agent period of every env is one call of the compiled
    closed loop (:func:`afsmc_gym.kernels.loop.closed_loop`): the batched base controller and the plants of an
    inner :class:`~afsmc_gym.envs.TwoLinkTrackingVectorEnv` at the plant step (its plant core, the plain envs'),
    with each env's residual added: the ``N`` adapter of :class:`ResidualCore`. Seeding costs no random generator
    unless the task randomises its plants or starts (then one per env that draws, as the plain vector env).

    Autoreset: Gymnasium's ``NEXT_STEP`` by default (the step after an env ends returns its reset observation,
    reward 0); ``SAME_STEP`` (an env that ends is reset in the same step; its last observation and info are in
    ``info["final_obs"]`` and ``info["final_info"]``, masked by ``info["_final_obs"]``, as Gymnasium's
    ``SyncVectorEnv`` does: what SB3's ``VecEnv`` convention needs, see ``baselines.vec_env``); ``DISABLED`` (an env
    that ends is held until ``reset(options={"reset_mask": mask})``). A diverging env ends alone; a non-finite
    base torque raises ``ValueError`` naming the envs, after which the batch must be reset.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        agent_period: float = 0.01,
        plant_step: float = 0.001,
        residual_scale: float | Sequence[float] = (5.0, 5.0),
        base_controller: str = "VUFSW",
        controller_config: ControllerConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **task_kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(f"the native vector env does not render; got render_mode={render_mode!r}")
        mode = parse_autoreset_mode(autoreset_mode, same_step=True)
        # One single env validates the arguments and describes the task at the agent's period.
        single = TwoLinkTrackingResidualEnv(
            agent_period=agent_period,
            plant_step=plant_step,
            residual_scale=residual_scale,
            base_controller=base_controller,
            controller_config=controller_config,
            **task_kwargs,
        )
        self.num_envs = n = int(num_envs)
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.render_mode = None
        self.spec_task = single.spec_task
        self.plant_step, self.agent_period, self.inner_steps = (
            single.plant_step,
            single.agent_period,
            single.inner_steps,
        )
        self.control_period, self.substeps, self.h = single.control_period, single.substeps, single.h
        self.max_steps = single.max_steps
        self.residual_scale = single.residual_scale
        self.base_controller = single.base_controller
        self._lam = single._lam
        self.single_action_space = single.action_space
        self.single_observation_space = single.observation_space
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.inner = TwoLinkTrackingVectorEnv(
            num_envs=n,
            control_period=self.plant_step,
            substeps=1,
            autoreset_mode=AutoresetMode.DISABLED,
            **task_kwargs,
        )
        self.controller: FuzzySMCController = make_controller(
            base_controller, single.controller.config, dt=self.plant_step
        )
        self.controller.reset(num_envs=n)
        # The inner env is never stepped (its core is, by the residual closed loop): its core's autoreset and
        # masks (PlantCore.autoreset_envs) are this env's, in this env's mode.
        self.inner.core.autoreset = mode
        #: The residual closed loop over the inner env's plant core.
        self.core = ResidualCore(self.inner.core, self.controller, self.inner_steps)
        self._u_base = np.zeros((n, 2))
        self._reset_called = False

    def _agent_obs(self) -> FloatArray:
        return residual_observation(self.inner.core.obs, self._u_base, self._lam)

    # ------------------------------------------------------------------ reset
    def _reset_some(self, mask: NDArray[np.bool_], **opts: Any) -> None:
        """Reset the envs ``mask``: their plants (the inner env, which clears the core's autoreset flags of them),
        the base controller's state and the base torque."""
        idx = np.flatnonzero(mask)
        self.inner.reset(options={**opts, "reset_mask": mask})
        self.controller.reset_envs(mask)
        self._u_base[idx] = 0.0

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Reset every env, or with ``options["reset_mask"]`` only the selected ones; ``seed`` (an integer:
        ``seed + i`` for env ``i``, or one per env) and the other options as
        :class:`~afsmc_gym.envs.TwoLinkTrackingVectorEnv`'s ``reset``. The base controller's state of the envs reset
        goes back to its initial value. Env ``i`` seeded with ``s`` seeds its plant as a single residual env does
        (with ``np_random(s).integers(2**31 - 1)``), when the plant first draws."""
        n = self.num_envs
        seeds = env_seeds(seed, n)
        opts = dict(options or {})
        streams = self.inner.core.streams
        if "reset_mask" in opts:
            mask = self.inner.core.reset_mask(opts.pop("reset_mask"), self.inner._reset_called)
            if seeds is not None:
                streams.seed_some(np.flatnonzero(mask).tolist(), derived_seeds(seeds))
            self._reset_some(mask, **opts)
        else:
            if seeds is not None:
                self._np_random, self._np_random_seed = seeding.np_random(seeds(0))
                streams.seed_all(derived_seeds(seeds))
            self.inner.reset(options=opts or None)
            self.controller.reset(num_envs=n)
            self._u_base = np.zeros((n, 2))
        self._reset_called = True
        zeros = np.zeros(n, dtype=bool)
        return self._agent_obs(), self._info(zeros, zeros, np.zeros((n, 2)))

    # ------------------------------------------------------------------ step
    def _check_action(self, actions: Any) -> FloatArray:
        return batch_actions(actions, self.num_envs, "in [-1, 1]", "values")

    def step(  # type: ignore[override]
        self, actions: FloatArray
    ) -> tuple[FloatArray, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        if not self._reset_called:
            raise RuntimeError("call reset() before step()")
        residual = self.residual_scale * np.clip(self._check_action(actions), -1.0, 1.0)
        inner, n = self.inner, self.num_envs
        plant = self.core.plant
        task = self.spec_task
        done_before = plant.prev_done.copy()
        active = ~done_before
        steps = self.inner_steps
        k0 = plant.k.copy()
        status, when, rsum = self.core.run(residual, steps, active)
        if np.any(status == NON_FINITE_TORQUE):
            bad = np.flatnonzero(status == NON_FINITE_TORQUE).tolist()
            self._reset_called = False
            raise ValueError(
                f"the base controller {self.base_controller!r} gave a non-finite torque in envs {bad[:10]}; "
                "reset() the env"
            )
        diverged = status == DIVERGED
        done = np.where(status == RUNNING, steps, when - k0)
        plant.steps += np.where(active, done + diverged, 0)
        parts = self.core.base_parts()  # (N, 4, 2): s, u_eq, u_sw, u_c of each env's last controller step
        u_base = np.where(active[:, None], parts[:, 1] + parts[:, 2] + parts[:, 3], self._u_base)
        self._u_base = u_base
        saturated = np.any(np.abs(u_base + residual) > task.max_torque, axis=1) & active
        total = rsum.copy()
        terminated = diverged.copy()
        if inner.max_steps is not None:  # plant steps
            truncated = ~terminated & (plant.steps >= inner.max_steps) & active
            left = inner.max_steps - plant.steps + 1
        else:
            truncated = np.zeros(n, dtype=bool)
            left = np.ones(n, dtype=np.int64)
        if diverged.any():
            total = np.where(diverged, total - task.divergence_penalty * left, total)
        reward = total / self.inner_steps

        def reset(idx: NDArray[np.intp]) -> None:  # the row of this step of an env reset now is its reset's
            mask = np.zeros(n, dtype=bool)
            mask[idx] = True
            self._reset_some(mask)
            residual[idx] = 0.0

        def final(ended: NDArray[np.bool_]) -> dict[str, Any]:  # SAME_STEP: the last observation and info
            last_obs = self._agent_obs()
            final_obs = np.full(n, None, dtype=object)
            for i in np.flatnonzero(ended).tolist():
                final_obs[i] = last_obs[i]
            return {
                "final_obs": final_obs,
                "_final_obs": ended.copy(),
                "final_info": self._info(saturated, diverged, residual.copy()),
                "_final_info": ended.copy(),
            }

        # the core's autoreset and masks, as the plain vector env's (PlantCore.autoreset_envs)
        entries = plant.autoreset_envs(done_before, terminated, truncated, reward, reset=reset, final=final)
        if entries:  # SAME_STEP: the envs reset in this step report their reset's row
            ended = entries["_final_obs"]
            saturated, diverged = saturated & ~ended, diverged & ~ended
        return (
            self._agent_obs(),
            reward,
            terminated,
            truncated,
            {**self._info(saturated, diverged, residual), **entries},
        )

    def _info(self, saturated: NDArray[np.bool_], diverged: NDArray[np.bool_], residual: FloatArray) -> dict[str, Any]:
        plant = self.core.plant
        return {
            "time": plant.k * self.h,
            "e": plant.obs[:, 4:6].copy(),
            "u": plant.u.copy(),
            "disturbance": plant.d.copy(),
            "IAE": plant.iae.copy(),
            "ITAE": plant.itae.copy(),
            "ISV": plant.isv.copy(),
            "saturated": saturated,
            "diverged": diverged,
            "u_base": self._u_base.copy(),
            "residual": residual,
        }

    def close(self, **kwargs: Any) -> None:
        self.inner.close()


def register_residual() -> None:
    """Register ``TwoLinkTrackingResidual-v0`` (idempotent); ``import afsmc_gym`` should call it."""
    if RESIDUAL_ENV_ID not in registry:
        register(
            id=RESIDUAL_ENV_ID,
            entry_point="afsmc_gym.envs.residual:TwoLinkTrackingResidualEnv",
            vector_entry_point="afsmc_gym.envs.residual:TwoLinkTrackingResidualVectorEnv",
        )
