"""``TwoLinkTracking-v0``: the paper's two-link arm tracking ``sin t`` under a square-wave disturbance."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from afsmc_gym.dynamics import PlantParams
from afsmc_gym.envs.info import StepInfo
from afsmc_gym.envs.rendering import ArmRenderer
from afsmc_gym.envs.tables import SignalTable
from afsmc_gym.envs.task import TaskSpec, as_params, as_state, check_options
from afsmc_gym.kernels.plant import plant_limits, plant_step
from afsmc_gym.observation import OBS_DIM
from afsmc_gym.signals import Reference, Signal
from afsmc_gym.validation import action_pair

__all__ = ["TwoLinkTrackingEnv"]

FloatArray = NDArray[np.float64]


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

    ``info`` (for analysis; a policy must not use it): ``time``, ``e``, ``u`` (applied torque), ``disturbance``
    (over the last plant step), the running ``IAE``, ``ITAE``, ``ISV`` per joint (integrated by the trapezoidal rule
    on the plant grid, ``ISV`` exactly for the held torque), ``saturated``, ``diverged``.

    ## Version History

    * v0: initial version.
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

        self._table_cache: dict[tuple[int, int], SignalTable] = {}
        self._renderer: ArmRenderer | None = None
        # The plant kernel's state for one env (arrays with a batch axis of 1), written in place by each step.
        self._x = np.array([task.initial_state], dtype=np.float64)
        self._kk = np.zeros(1, dtype=np.int64)
        # e, u, disturbance, IAE, ITAE, ISV: views of one buffer, so that info copies it once
        self._buf = np.zeros((6, 1, 2))
        self._e, self._u_last, self._d_last, self._iae, self._itae, self._isv = self._buf
        self._obs = np.zeros((1, OBS_DIM))
        self._reward = np.zeros(1)
        self._active = np.ones(1, dtype=bool)
        self._ofs = np.zeros(1, dtype=np.int64)
        # the kernel's view of the state: the same arrays, written in place
        self._plant = (
            self._x,
            self._u_last,
            self._kk,
            self._e,
            self._iae,
            self._itae,
            self._isv,
            self._d_last,
            self._obs,
        )
        self._diverged = np.zeros(1, dtype=bool)
        self._lim = plant_limits(task)
        self._steps = 0
        self._needs_reset = True
        self._set_episode(task.params, task.reference, task.disturbance)

    # ------------------------------------------------------------------ episode set-up
    def _set_episode(self, params: PlantParams, reference: Reference, disturbance: Signal) -> None:
        self.params = params
        self.reference = reference
        self.disturbance = disturbance
        self._a = params.coefficients().reshape(1, 4)
        key = (id(reference), id(disturbance))
        table = self._table_cache.get(key)
        if table is None:
            table = SignalTable(reference, disturbance, self.h)
            if table.rows != (1, 1):
                raise ValueError(
                    f"the single env takes a reference and a disturbance with one parameter row (shape (2,)), got "
                    f"{table.rows[0]} and {table.rows[1]} rows; TwoLinkTrackingVectorEnv takes one row per env"
                )
            if len(self._table_cache) > 4:
                self._table_cache.clear()
            self._table_cache[key] = table
        self._table = table

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        super().reset(seed=seed)
        opts = check_options(options)
        task = self.spec_task
        if "params" in opts:
            params = as_params(opts["params"])  # exactly as given: no randomisation
        else:
            params = task.draw_params(task.params, self.np_random)
        reference, disturbance = task.episode_signals(opts)
        if "state" in opts:
            x0 = as_state(opts["state"], "options['state']")
        else:
            x0 = task.draw_state(np.asarray(task.initial_state), self.np_random)
        self._set_episode(params, reference, disturbance)
        self._x[0] = x0
        self._kk[0] = 0
        self._steps = 0
        self._buf.fill(0.0)
        self._needs_reset = False
        ref = self._table.column(0, 0)[:, 0]
        self._e[0] = (ref[0] - x0[0], ref[1] - x0[2])
        self._obs[0] = self._observation(x0, ref)
        if self.render_mode == "human":
            self.render()
        return self._obs[0].copy(), self._info(False, False)

    # ------------------------------------------------------------------ stepping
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
        u1, u2, saturated = self._check_action(action)
        u = self._u_last
        u[0, 0] = u1
        u[0, 1] = u2
        dist, ref, ofs = self._table.window(int(self._kk[0]), self.substeps)
        self._ofs[0] = ofs
        plant_step(self._plant, self._a, dist, ref, self._ofs, self._lim, self._active, self._diverged, self._reward)
        self._steps += 1
        if self._diverged[0]:
            left = 1 if self.max_steps is None else self.max_steps - self._steps + 1
            reward = -self.spec_task.divergence_penalty * left
            self._needs_reset = True
            return self._obs[0].copy(), reward, True, False, self._info(saturated, True)
        truncated = self.max_steps is not None and self._steps >= self.max_steps
        if truncated:
            self._needs_reset = True
        if self.render_mode == "human":
            self.render()
        return self._obs[0].copy(), float(self._reward[0]), False, truncated, self._info(saturated, False)

    @staticmethod
    def _observation(x: FloatArray, ref: FloatArray) -> FloatArray:
        q1, v1, q2, v2 = x
        yd1, yd2, dyd1, dyd2, ddyd1, ddyd2 = ref
        return np.array(
            [q1, v1, q2, v2, yd1 - q1, yd2 - q2, dyd1 - v1, dyd2 - v2, yd1, yd2, dyd1, dyd2, ddyd1, ddyd2],
            dtype=np.float64,
        )

    def _info(self, saturated: bool, diverged: bool) -> dict[str, Any]:
        vals = self._buf.reshape(12).copy()
        return StepInfo(
            time=self.time,
            e=vals[0:2],
            u=vals[2:4],
            disturbance=vals[4:6],
            IAE=vals[6:8],
            ITAE=vals[8:10],
            ISV=vals[10:12],
            saturated=saturated,
            diverged=diverged,
        )

    # ------------------------------------------------------------------ contracts
    @property
    def state(self) -> FloatArray:
        """The plant state ``[q1, dq1, q2, dq2]``, float64, shape (4,)."""
        return self._x[0].copy()

    @property
    def time(self) -> float:
        """The simulated time in seconds (plant steps times the plant step, from the integer count)."""
        return int(self._kk[0]) * self.h

    # ------------------------------------------------------------------ rendering
    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        if self.render_mode is None:
            gym.logger.warn('render() needs render_mode="rgb_array" or "human" when the env is made')
            return None
        if self._renderer is None:
            self._renderer = ArmRenderer(self.params, human=self.render_mode == "human")
        ref = self._table.column(int(self._kk[0]), 0)[:, 0]
        frame = self._renderer.draw(self.state, (ref[0], ref[1]), self.time)
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
