"""``TwoLinkTracking-v0``: the paper's two-link arm tracking ``sin t`` under a square-wave disturbance.

:class:`TwoLinkTrackingEnv` is the ``N = 1`` adapter and :class:`TwoLinkTrackingVectorEnv` the ``N`` adapter
(``vector_entry_point``) of one batch plant core, :class:`afsmc_gym.envs.core.PlantCore`: the same arrays, the
same kernel call, the same reset, the same episode rules, so the two give the same numbers bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from numpy.typing import NDArray

from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs.core import PlantCore, PortEffect, batch_actions, check_seed, env_seeds, params_per_env
from afsmc_gym.envs.core import autoreset_mode as parse_autoreset_mode
from afsmc_gym.envs.rendering import ArmRenderer
from afsmc_gym.envs.tables import SignalTable
from afsmc_gym.envs.task import TaskSpec, as_params, as_state, check_options
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.signals import Reference, Signal
from afsmc_gym.typing import FloatArray
from afsmc_gym.validation import action_pair

__all__ = ["TwoLinkTrackingEnv", "TwoLinkTrackingVectorEnv"]


class TwoLinkTrackingEnv(gym.Env[FloatArray, FloatArray]):
    r"""
    ## Description

    The trajectory-tracking task of section 5 of *Direct Adaptive Fuzzy Sliding Mode Control with Variable
    Universe Fuzzy Switching Term for a Class of MIMO Nonlinear Systems*: a two-link planar manipulator
    (eqs. 5.1-5.3)

    $$\ddot q = M(q)^{-1}\,(u - C(q, \dot q)\,\dot q) + D(t)$$

    whose joint angles ``y = [q1, q2]`` must track ``y_d1 = y_d2 = sin t`` while the square-wave disturbance
    ``d1 = d2 = square(2 pi t)`` is added to the joint accelerations. The plant is integrated with RK4 at the plant
    step ``h = control_period / substeps``, the torque held over each control period, by the compiled
    kernel :func:`afsmc_gym.kernels.plant.plant_step` that the native vector env runs too (the same
    numbers). The paper's parameters are
    the defaults (``m1 = 1, me = 2, l1 = 1, lc1 = 0.5, lce = 0.6, I1 = 0.12, Ie = 0.25, delta_e = 30 deg``).

    ## Action Space

    ``Box(-max_torque, max_torque, (2,), float32)``: the joint torques ``[u1, u2]`` in N*m. Actions beyond the bound
    are clipped (``info["saturated"]`` says so); the applied torque is what the indices and the reward see. The
    default bound, 100 N*m, is far above what the paper's controllers use (about 17 N*m at peak). RL agents should
    act in [-1, 1]: wrap the env in ``gymnasium.wrappers.RescaleAction(env, -1.0, 1.0)``.

    ## Observation Space

    ``Box(-inf, inf, (14,), float64)``: what a controller may know, at the end of the control period.

    | Index  | Observation                         | Unit    | Min  | Max |
    |--------|-------------------------------------|---------|------|-----|
    | 0      | ``q1``, joint 1 angle               | rad     | -Inf | Inf |
    | 1      | ``dq1``, joint 1 velocity           | rad/s   | -Inf | Inf |
    | 2      | ``q2``, joint 2 angle               | rad     | -Inf | Inf |
    | 3      | ``dq2``, joint 2 velocity           | rad/s   | -Inf | Inf |
    | 4, 5   | ``e = y_d - y`` (2.4)               | rad     | -Inf | Inf |
    | 6, 7   | ``de = dy_d - dy``                  | rad/s   | -Inf | Inf |
    | 8, 9   | ``y_d``                             | rad     | -Inf | Inf |
    | 10, 11 | ``dy_d``                            | rad/s   | -Inf | Inf |
    | 12, 13 | ``ddy_d``                           | rad/s^2 | -Inf | Inf |

    Neither the plant parameters nor the disturbance nor the time are observed (:mod:`afsmc_gym.observation`
    names the slices).

    ## Rewards

    Minus the weighted rate of the paper's indices over the step,

    $$r_k = -\frac{w_e\,\Delta \mathrm{IAE}_k + w_u\,\Delta \mathrm{ISV}_k}{\Delta t},\qquad
    \Delta \mathrm{IAE}_k = \sum_i \int_{t_k}^{t_{k+1}} |e_i|\,dt,\quad
    \Delta \mathrm{ISV}_k = \sum_i \int_{t_k}^{t_{k+1}} u_i^2\,dt,$$

    so ``sum(r) * control_period = -(w_e IAE + w_u ISV)`` summed over both joints: maximising the return trades
    IAE against ISV. ``reward_weights = (w_e, w_u)``, default ``(1, 1e-4)``. The reward is always ``<= 0``; it is
    bounded below by ``-(2 w_e e_max + 2 w_u max_torque^2)``. An episode that diverges ends with
    ``r = -divergence_penalty * (steps left in the horizon)`` so that diverging never pays.

    ## Starting State

    ``x0 = [1, 0, 1, 0]`` (section 5), plus a uniform draw in ``+-init_noise`` per component if configured;
    ``param_noise > 0`` draws each physical parameter in ``+-param_noise`` relative to its value. Every draw
    comes from the env's ``np_random``. ``reset(options=...)`` sets, for that episode, ``"state"`` (4 values),
    ``"params"`` (a :class:`~afsmc_gym.dynamics.PlantParams` or a mapping of its fields), ``"disturbance"`` and
    ``"reference"`` (a signal object or a config mapping) exactly; options not given return to the constructor's.

    ## Episode End

    Truncation when the simulated time reaches ``horizon`` (20 s by default, counted in control periods, so it
    stays right when ``control_period`` changes). Termination when the state is non-finite or leaves
    ``|q| <= max_angle`` (100 rad) / ``|dq| <= max_velocity`` (1000 rad/s): ``info["diverged"]`` is then true and
    the returned observation is the last finite one, never NaN.

    ## Arguments

    ``gym.make("TwoLinkTracking-v0", control_period=1e-3, substeps=1, horizon=20.0, params=None,
    reference=None, disturbance="paper", initial_state=(1, 0, 1, 0), init_noise=0.0, param_noise=0.0,
    max_torque=100.0, reward_weights=(1.0, 1e-4), max_angle=100.0, max_velocity=1000.0,
    divergence_penalty=10.0, render_mode=None)``; ``horizon=None`` removes the time limit; ``disturbance=None``
    removes the disturbance.

    ``render_mode="rgb_array"``: ``render()`` draws a frame at the render rate, ``metadata["render_fps"]`` (30)
    frames per simulated second: the first call after a reset and then the first call at or after each instant
    ``j / render_fps`` return the frame (an RGB array); calls in between return an empty list, which Gymnasium's
    ``RecordVideo`` skips (a 20 s episode gives 601 frames, not one per 1 ms step). :meth:`frame` draws the
    current frame whenever called. ``"human"`` shows the frames at the same rate.

    Effects at the plant's interface (actuators, sensors: :mod:`afsmc_gym.wrappers.actuator`) enter through
    :meth:`add_effect` (a :class:`~afsmc_gym.envs.core.PortEffect`), never by replacing this env's methods.

    ``info`` (for analysis; a policy must not use it): ``time``, ``e``, ``u`` (applied torque), ``disturbance``
    (over the last plant step), the running ``IAE``, ``ITAE``, ``ISV`` per joint (integrated by the trapezoidal rule
    on the plant grid, ``ISV`` exactly for the held torque), ``saturated``, ``diverged``.

    ## Version History

    * v0: initial version (after 0.5.1: one core for the single and the vector env, frames at the render rate, numpy
      integer seeds; the numbers are unchanged).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.spec_task = TaskSpec.build(**kwargs)
        task = self.spec_task
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.control_period = task.control_period
        self.substeps = task.substeps
        self.h = task.plant_step
        self.max_steps = task.max_steps
        self.action_space, self.observation_space = task.spaces()  # type: ignore[assignment]
        #: The batch plant core this env is the N = 1 adapter of.
        self.core = PlantCore(task, 1)
        self._effects: tuple[PortEffect, ...] = ()
        self._renderer: ArmRenderer | None = None
        self._next_frame = 0  # the index j of the next frame instant j / render_fps
        self._steps = 0  # control steps of the episode (a Python int: the core's ``steps`` counts a batch's)
        self._needs_reset = True

    # ------------------------------------------------------------------ effects
    def add_effect(self, effect: PortEffect) -> None:
        """Install ``effect`` at the plant's interface (see :class:`~afsmc_gym.envs.core.PortEffect`): from the
        next call on, ``step`` passes its action through ``effect.on_action`` and its observation through
        ``effect.on_obs``, and ``reset`` its observation through ``effect.on_reset``. Effects stack in the order
        they are added (the first nearest the plant)."""
        if not isinstance(effect, PortEffect):
            raise TypeError(
                f"effect must have on_reset, on_action and on_obs (a PortEffect), got {type(effect).__name__}"
            )
        self._effects = (*self._effects, effect)

    def remove_effect(self, effect: PortEffect) -> None:
        """Uninstall ``effect`` (installed with :meth:`add_effect`); the others keep their order."""
        if not any(e is effect for e in self._effects):
            raise ValueError(f"{effect!r} is not installed on this env (effects: {list(self._effects)!r})")
        self._effects = tuple(e for e in self._effects if e is not effect)

    @property
    def effects(self) -> tuple[PortEffect, ...]:
        """The effects installed at the plant's interface, nearest the plant first (empty: the bare plant)."""
        return self._effects

    # ------------------------------------------------------------------ episode
    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        super().reset(seed=check_seed(seed))
        opts = check_options(options)
        task = self.spec_task
        # exactly as given (no randomisation), else drawn from np_random: parameters first, then the state
        params = [as_params(opts["params"])] if "params" in opts else None
        state = as_state(opts["state"], "options['state']")[None, :] if "state" in opts else None
        self.core.reset_all(params, state, task.episode_signals(opts), rng=lambda i: self.np_random)
        self._steps = 0
        self._needs_reset = False
        self._next_frame = 0
        obs = self.core.obs[0].copy()
        for effect in self._effects:
            obs = effect.on_reset(obs)
        if self.render_mode == "human":
            self.render()
        return obs, self.core.info_one(False, False)

    def _check_action(self, action: Any) -> tuple[float, float, bool]:
        u1, u2 = action_pair(action, "2 torques [u1, u2] in N*m")
        lim = self.spec_task.max_torque
        saturated = abs(u1) > lim or abs(u2) > lim
        if saturated:
            u1 = min(max(u1, -lim), lim)
            u2 = min(max(u2, -lim), lim)
        return u1, u2, saturated

    def step(self, action: FloatArray) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step(), and again after an episode ends")
        effects = self._effects
        if effects:
            for effect in reversed(effects):
                action = effect.on_action(action)
        u1, u2, saturated = self._check_action(action)
        core = self.core
        u = core.u
        u[0, 0] = u1
        u[0, 1] = u2
        core.integrate_one()
        steps = self._steps = self._steps + 1
        if core.diverged[0]:
            self._needs_reset = True
            obs = core.obs[0].copy()
            if effects:
                for effect in effects:
                    obs = effect.on_obs(obs)
            return obs, core.divergence_reward(steps), True, False, core.info_one(saturated, True)
        truncated = self.max_steps is not None and steps >= self.max_steps  # core.truncation, for one env
        if truncated:
            self._needs_reset = True
        if self.render_mode == "human":
            self.render()
        obs = core.obs[0].copy()
        if effects:
            for effect in effects:
                obs = effect.on_obs(obs)
        return obs, float(core.reward[0]), False, truncated, core.info_one(saturated, False)

    # ------------------------------------------------------------------ contracts
    @property
    def state(self) -> FloatArray:
        """The plant state ``[q1, dq1, q2, dq2]``, float64, shape (4,)."""
        return self.core.x[0].copy()

    @property
    def time(self) -> float:
        """The simulated time in seconds (plant steps times the plant step, from the integer count)."""
        return int(self.core.k[0]) * self.h

    @property
    def params(self) -> PlantParams:
        """The plant parameters of the episode."""
        return self.core.episode_params[0]

    @property
    def reference(self) -> Reference:
        """The reference of the episode."""
        return self.core.reference  # type: ignore[no-any-return]

    @property
    def disturbance(self) -> Signal:
        """The disturbance of the episode."""
        return self.core.disturbance  # type: ignore[no-any-return]

    # The core's arrays under the names the compiled runners read (afsmc_gym.sim.rollout): views, not copies.
    @property
    def _x(self) -> FloatArray:
        return self.core.x

    @property
    def _kk(self) -> NDArray[np.int64]:
        return self.core.k

    @property
    def _e(self) -> FloatArray:
        return self.core.e

    @property
    def _iae(self) -> FloatArray:
        return self.core.iae

    @property
    def _itae(self) -> FloatArray:
        return self.core.itae

    @property
    def _isv(self) -> FloatArray:
        return self.core.isv

    @property
    def _d_last(self) -> FloatArray:
        return self.core.d

    @property
    def _u_last(self) -> FloatArray:
        return self.core.u

    @property
    def _obs(self) -> FloatArray:
        return self.core.obs

    @property
    def _plant(self) -> tuple[Any, ...]:
        return self.core.arrays

    @property
    def _table(self) -> SignalTable:
        return self.core.table

    @property
    def _a(self) -> FloatArray:
        return self.core.a_kernel

    @property
    def _lim(self) -> FloatArray:
        return self.core.lim

    # ------------------------------------------------------------------ rendering
    def frame(self) -> NDArray[np.uint8]:
        """The current frame (an RGB array): the arm, its reference pose (dashed) and the time."""
        if self._renderer is None:
            self._renderer = ArmRenderer(self.params, human=self.render_mode == "human")
        ref = self.core.table.column(int(self.core.k[0]), 0)[:, 0]
        return self._renderer.draw(self.state, (ref[0], ref[1]), self.time)

    def _frame_due(self) -> bool:
        """Whether the simulated time has reached the next frame instant ``j / render_fps`` (and count it)."""
        fps = self.metadata["render_fps"]
        due = self._next_frame == 0 or int(self.core.k[0]) * self.h * fps >= self._next_frame - 1e-9
        if due:
            self._next_frame = math.floor(int(self.core.k[0]) * self.h * fps + 1e-9) + 1
        return due

    def render(self) -> NDArray[np.uint8] | list[NDArray[np.uint8]] | None:  # type: ignore[override]
        """The frame at the render rate (see the class docstring): an RGB array when a frame is due, else an empty
        list (``"rgb_array"``); ``None`` in ``"human"`` mode, which shows the frames."""
        if self.render_mode is None:
            gym.logger.warn('render() needs render_mode="rgb_array" or "human" when the env is made')
            return None
        if not self._frame_due():
            return [] if self.render_mode == "rgb_array" else None
        frame = self.frame()
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def batched_spaces(task: TaskSpec, num_envs: int) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """The vector env's ``(action_space, observation_space)``: the single env's spaces batched, equal to
    ``gymnasium.vector.utils.batch_space`` of them, built from their scalar bounds (``batch_space`` tiles and
    casts the bound arrays, seconds for 10^6 envs)."""
    lim = np.float32(task.max_torque)
    return (
        gym.spaces.Box(-lim, lim, shape=(num_envs, 2), dtype=np.float32),
        gym.spaces.Box(-np.inf, np.inf, shape=(num_envs, OBS_DIM), dtype=np.float64),
    )


class TwoLinkTrackingVectorEnv(VectorEnv[FloatArray, FloatArray, FloatArray]):
    """``num_envs`` copies of :class:`TwoLinkTrackingEnv` stepped together: the ``N`` adapter of the plant core.

    Same keyword arguments, spaces, rewards and ``info`` keys (batched, one row per env) as the single env, and the
    same trajectories, bit for bit (both run :class:`~afsmc_gym.envs.core.PlantCore` and its kernel): env ``i``
    reset with ``seed`` behaves as a single env reset with ``seed + i``; ``seed`` may be a Python or numpy
    integer or one per env. Making and resetting the envs costs no random generator unless randomisation is
    configured (``init_noise``, ``param_noise``); then each env's generator is made when it first draws.
    Autoreset follows Gymnasium's ``NEXT_STEP`` mode by default: the step after an env ends returns its reset
    observation with reward 0. With ``autoreset_mode=AutoresetMode.DISABLED`` an env that ends stays as it ended
    (not integrated; its state, time, indices, observation and ``terminated``/``truncated`` flags held, reward 0)
    until ``reset(options={"reset_mask": mask})`` resets it, as evaluations that run a batch to a fixed horizon
    want.

    ``params`` may also be a sequence of ``num_envs`` :class:`~afsmc_gym.dynamics.PlantParams` (one plant per env),
    and the reference and disturbance may carry parameters of shape ``(num_envs, 2)``. ``reset(options=...)``
    takes the single env's keys; ``"state"`` may have shape ``(4,)`` or ``(num_envs, 4)`` and ``"params"`` may be
    a sequence. A diverging env ends alone (``terminated[i]``, ``info["diverged"][i]``); the others go on.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        params: Any = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.autoreset_mode = parse_autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        if render_mode is not None:
            raise ValueError(f"the native vector env does not render; got render_mode={render_mode!r}")
        self.num_envs = int(num_envs)
        per_env = isinstance(params, Sequence) and not isinstance(params, (str, Mapping))
        self.spec_task = task = TaskSpec.build(params=None if per_env else params, **kwargs)
        self.render_mode = None
        self.control_period = task.control_period
        self.substeps = task.substeps
        self.h = task.plant_step
        self.max_steps = task.max_steps
        self.single_action_space, self.single_observation_space = task.spaces()
        self.action_space, self.observation_space = batched_spaces(task, self.num_envs)
        #: The batch plant core this env is the N adapter of.
        plants = params_per_env(params, self.num_envs) if per_env else None
        self.core = PlantCore(task, self.num_envs, plants, autoreset=self.autoreset_mode)
        self._reset_called = False

    @property
    def reference(self) -> Reference:
        """The reference of the batch's episode (shared, or with one parameter row per env)."""
        return self.core.reference  # type: ignore[no-any-return]

    @property
    def disturbance(self) -> Signal:
        """The disturbance of the batch's episode (shared, or with one parameter row per env)."""
        return self.core.disturbance  # type: ignore[no-any-return]

    # ------------------------------------------------------------------ reset
    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Reset every env, or with ``options["reset_mask"]`` (a bool array, one entry per env) only the selected
        ones: the others go on where they are. ``seed`` (an integer: ``seed + i`` for env ``i``, or one per env)
        reseeds the envs it resets; ``"state"`` and ``"params"`` apply to them; the signals (``"reference"``,
        ``"disturbance"``) belong to the whole batch and change only in a full reset."""
        core = self.core
        mask = None
        if isinstance(options, Mapping) and "reset_mask" in options:
            mask = core.reset_mask(options["reset_mask"], self._reset_called)
            options = {key: v for key, v in options.items() if key != "reset_mask"}
        opts = check_options(options)
        seeds = env_seeds(seed, self.num_envs)
        state = core.state_option(opts)
        params = core.params_list(opts["params"]) if "params" in opts else None
        zeros = np.zeros(self.num_envs, dtype=bool)
        if mask is not None:
            shared = sorted({"reference", "disturbance"} & set(opts))
            if shared:
                raise ValueError(
                    f"options {shared} cannot be combined with reset_mask: the signals belong to the whole batch"
                )
            idx = np.flatnonzero(mask)
            if seeds is not None:
                core.streams.seed_some(idx.tolist(), seeds)
            core.reset_envs(idx, params=params, state=state)
            return core.obs.copy(), core.info_batch(zeros, zeros)
        if seeds is not None:
            core.streams.seed_all(seeds)
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seeds(0))
        core.reset_all(params, state, self.spec_task.episode_signals(opts))
        self._reset_called = True
        return core.obs.copy(), core.info_batch(zeros, zeros)

    # ------------------------------------------------------------------ step
    def _check_action(self, actions: Any) -> FloatArray:
        return batch_actions(actions, self.num_envs, "in N*m", "torques")

    def step(  # type: ignore[override]
        self, actions: FloatArray
    ) -> tuple[FloatArray, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        if not self._reset_called:
            raise RuntimeError("call reset() before step()")
        return self.core.step(self._check_action(actions))

    @property
    def state(self) -> FloatArray:
        """The plant states, shape ``(num_envs, 4)``, rows ``[q1, dq1, q2, dq2]``."""
        return self.core.x.copy()

    @property
    def time(self) -> FloatArray:
        """The simulated time of each env in seconds, shape ``(num_envs,)``."""
        return np.asarray(self.core.k * self.h, dtype=np.float64)

    # The core's arrays under the names the compiled runners read (afsmc_gym.robustness.runner, the residual vector
    # env): views, not copies.
    def _coefficients(self) -> FloatArray:
        return self.core.a_kernel

    @property
    def _table(self) -> SignalTable:
        return self.core.table

    @property
    def _lim(self) -> FloatArray:
        return self.core.lim

    @property
    def _episode_params(self) -> list[PlantParams]:
        return self.core.episode_params

    @property
    def _steps(self) -> NDArray[np.int64]:
        return self.core.steps
