"""Native batched ``TwoLinkTrackingResidual-v0``: N residual envs, one agent period of all of them in one
compiled call (``gym.make_vec(..., vectorization_mode="vector_entry_point")``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from afsmc_gym.config import ControllerConfig
from afsmc_gym.controllers import FuzzySMCController, make_controller
from afsmc_gym.envs.residual import InnerPlantState, TwoLinkTrackingResidualEnv, residual_observation
from afsmc_gym.envs.two_link_tracking_vector import TwoLinkTrackingVectorEnv, _autoreset_mode, batch_actions
from afsmc_gym.kernels.loop import DIVERGED, NON_FINITE_TORQUE, RUNNING, AgentPeriod

__all__ = ["TwoLinkTrackingResidualVectorEnv"]

FloatArray = NDArray[np.float64]


class TwoLinkTrackingResidualVectorEnv(InnerPlantState, VectorEnv[FloatArray, FloatArray, FloatArray]):
    """``num_envs`` copies of :class:`~afsmc_gym.envs.residual.TwoLinkTrackingResidualEnv` stepped together.

    Same keyword arguments, spaces, rewards and ``info`` keys (batched, one row per env) as the single env, and
    the same numbers, bit for bit: env ``i`` reset with ``seed`` behaves as a single residual env reset with
    ``seed + i`` (``tests/test_residual_vector.py``). One agent period of every env is one call of the compiled
    closed loop (:func:`afsmc_gym.kernels.loop.closed_loop`): the batched base controller and the plants of an
    inner :class:`~afsmc_gym.envs.TwoLinkTrackingVectorEnv` at the plant step, with each env's residual added.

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
        mode = _autoreset_mode(autoreset_mode, same_step=True)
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
        self._rngs = [seeding.np_random(None)[0] for _ in range(n)]
        self._u_base = np.zeros((n, 2))
        self._prev_done = np.zeros(n, dtype=bool)
        self._ended = np.zeros((2, n), dtype=bool)
        self._reset_called = False
        self._period = AgentPeriod(n)  # the compiled agent period's arrays

    def _agent_obs(self) -> FloatArray:
        return residual_observation(self.inner._obs, self._u_base, self._lam)

    # ------------------------------------------------------------------ reset
    def _inner_seeds(self, idx: Sequence[int], seeds: Sequence[int | None]) -> list[int | None]:
        """Reseed the generators of envs ``idx`` and draw their inner envs' seeds, as the single env does."""
        out: list[int | None] = [None] * self.num_envs
        for i in idx:
            if seeds[i] is not None:
                self._rngs[i] = seeding.np_random(seeds[i])[0]
                out[i] = int(self._rngs[i].integers(2**31 - 1))
        return out

    def _reset_some(self, mask: NDArray[np.bool_], seeds: Sequence[int | None] | None = None, **opts: Any) -> None:
        idx = np.flatnonzero(mask)
        inner_seeds = None if seeds is None else self._inner_seeds(idx.tolist(), seeds)
        if inner_seeds is not None and all(s is None for s in inner_seeds):
            inner_seeds = None
        self.inner.reset(seed=inner_seeds, options={**opts, "reset_mask": mask})
        self.controller.reset_envs(mask)
        self._u_base[idx] = 0.0
        self._prev_done[idx] = False
        self._ended[:, idx] = False

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Reset every env, or with ``options["reset_mask"]`` only the selected ones; ``seed`` (an int: ``seed + i``
        for env ``i``, or one per env) and the other options as :class:`~afsmc_gym.envs.TwoLinkTrackingVectorEnv`'s
        ``reset``. The base controller's state of the envs reset goes back to its initial value."""
        n = self.num_envs
        seeds = self.inner._seeds(seed)
        opts = dict(options or {})
        if "reset_mask" in opts:
            mask = self.inner._reset_mask(opts.pop("reset_mask"))
            self._reset_some(mask, seeds, **opts)
        else:
            if seeds is not None:
                self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
            inner_seeds = None if seeds is None else self._inner_seeds(range(n), seeds)
            self.inner.reset(seed=inner_seeds, options=opts or None)
            self.controller.reset(num_envs=n)
            self._u_base = np.zeros((n, 2))
            self._prev_done[:] = False
            self._ended[:] = False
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
        inner, ctrl, n = self.inner, self.controller, self.num_envs
        task = self.spec_task
        done_before = self._prev_done.copy()
        active = ~done_before
        steps = self.inner_steps
        k0 = inner._k.copy()
        if not active.any():
            nothing = np.zeros((steps + 1, 6, 1))  # nothing is integrated
            signals = (nothing, nothing)
        elif np.all(k0[active] == k0[active][0]):
            signals = inner._table.series(int(k0[active][0]), steps)
        else:
            signals = inner._table.gather_window(k0, steps)
        period = self._period
        plant = (inner._xs, inner._u, inner._k, inner._e, inner._iae, inner._itae, inner._isv, inner._d, inner._obs)
        period.run(ctrl, plant, inner._coefficients(), inner._lim, signals, residual, steps, active)
        status, when, rsum = period.status, period.when, period.rsum
        if np.any(status == NON_FINITE_TORQUE):
            bad = np.flatnonzero(status == NON_FINITE_TORQUE).tolist()
            self._reset_called = False
            raise ValueError(
                f"the base controller {self.base_controller!r} gave a non-finite torque in envs {bad[:10]}; "
                "reset() the env"
            )
        diverged = status == DIVERGED
        done = np.where(status == RUNNING, steps, when - k0)
        inner._steps = inner._steps + np.where(active, done + diverged, 0)
        parts = ctrl.kernel_state()[6]  # (N, 4, 2): s, u_eq, u_sw, u_c of each env's last controller step
        u_base = np.where(active[:, None], parts[:, 1] + parts[:, 2] + parts[:, 3], self._u_base)
        self._u_base = u_base
        saturated = np.any(np.abs(u_base + residual) > task.max_torque, axis=1) & active
        total = rsum.copy()
        terminated = diverged.copy()
        if inner.max_steps is not None:  # plant steps
            truncated = ~terminated & (inner._steps >= inner.max_steps) & active
            left = inner.max_steps - inner._steps + 1
        else:
            truncated = np.zeros(n, dtype=bool)
            left = np.ones(n, dtype=np.int64)
        if diverged.any():
            total = np.where(diverged, total - task.divergence_penalty * left, total)
        reward = total / self.inner_steps
        reward[done_before] = 0.0
        ended = terminated | truncated
        final: dict[str, Any] = {}
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            if done_before.any():  # reset now; their row of this step is the reset's
                self._reset_some(done_before)
                residual[done_before] = 0.0
            self._prev_done = ended
        elif self.autoreset_mode is AutoresetMode.SAME_STEP:
            if ended.any():  # the last observation and info go to final_*; the row is the reset's
                last_obs = self._agent_obs()
                final_obs = np.full(n, None, dtype=object)
                for i in np.flatnonzero(ended).tolist():
                    final_obs[i] = last_obs[i]
                final = {
                    "final_obs": final_obs,
                    "_final_obs": ended.copy(),
                    "final_info": self._info(saturated, diverged, residual.copy()),
                    "_final_info": ended.copy(),
                }
                self._reset_some(ended)
                saturated, diverged = saturated & ~ended, diverged & ~ended
                residual[ended] = 0.0
        else:  # DISABLED: an ended env stays as it ended until reset(options={"reset_mask": ...})
            terminated[done_before] = self._ended[0, done_before]
            truncated[done_before] = self._ended[1, done_before]
            self._prev_done = terminated | truncated
            self._ended = np.stack([terminated, truncated])
        return self._agent_obs(), reward, terminated, truncated, {**self._info(saturated, diverged, residual), **final}

    def _info(self, saturated: NDArray[np.bool_], diverged: NDArray[np.bool_], residual: FloatArray) -> dict[str, Any]:
        inner = self.inner
        return {
            "time": inner._k * self.h,
            "e": inner._obs[:, 4:6].copy(),
            "u": inner._u.copy(),
            "disturbance": inner._d.copy(),
            "IAE": inner._iae.copy(),
            "ITAE": inner._itae.copy(),
            "ISV": inner._isv.copy(),
            "saturated": saturated,
            "diverged": diverged,
            "u_base": self._u_base.copy(),
            "residual": residual,
        }

    def close(self, **kwargs: Any) -> None:
        self.inner.close()
