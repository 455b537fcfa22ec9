"""The residual-RL design options: what implements the fields of :class:`baselines.config.ResidualSettings`, the
``residual:`` section of a training config (the study of them: :mod:`baselines.residual_design`, ``docs/residual.md``).

- ``zero_init`` / ``actor_init_scale``: the actor's output layer (:func:`actor_output_layers`) zeroed (the residual is
  exactly 0 at the start, :func:`baselines.agents.zero_last_actor_layer`) or scaled down
  (:func:`scale_last_actor_layer`, a "small" init);
- ``observation``: the entries of ``[e, de, s, u_base, y_d, dy_d]`` the agent sees (:class:`SelectObservation`,
  :class:`VecSelectObservation`);
- ``reward``: the per-joint index reward of :class:`afsmc_gym.wrappers.residual_reward.IndexReward` (its vector form
  :class:`VecIndexReward` for the batched residual env);
- ``base_warmup`` / ``base_warmup_noise``: SAC / TD3 collect their first steps with the base alone plus a little
  Gaussian noise instead of SB3's uniform random actions (:class:`BaseWarmupSAC`, :class:`BaseWarmupTD3`), so that
  the critics warm up on the base's data (with ``actor_warmup`` the actor stays frozen meanwhile);
- ``critic_layer_norm``: LayerNorm after every hidden layer of the Q networks (:class:`LayerNormSACPolicy`,
  :class:`LayerNormTD3Policy`);
- ``action_penalty`` / ``reward_scale``: a per-joint penalty on the residual action and a factor on the reward
  (:class:`ActionPenalty`, :class:`VecActionPenalty`), the usual shaping of an off-policy actor's objective;
- ``agent_period``, ``residual_scale`` (per joint) and ``env_kwargs.reward_weights`` (the energy weight) are options
  of the residual env itself.

This module sits below :mod:`baselines.envs` and :mod:`baselines.agents`, which apply the options, and imports no
other module of ``baselines``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy

from afsmc_gym.envs.residual import RESIDUAL_OBS_NAMES
from afsmc_gym.wrappers.residual_reward import IndexReward, IndexRewardWeights, index_reward

__all__ = [
    "ActionPenalty",
    "BaseWarmupSAC",
    "BaseWarmupTD3",
    "LayerNormCritic",
    "LayerNormSACPolicy",
    "LayerNormTD3Policy",
    "SelectObservation",
    "VecActionPenalty",
    "VecIndexReward",
    "VecSelectObservation",
    "actor_output_layers",
    "observation_indices",
    "scale_last_actor_layer",
    "shaped_reward",
    "wrap_agent_env",
    "wrap_training_vec_env",
]


# ---------------------------------------------------------------------------------------------- actor
def actor_output_layers(model: BaseAlgorithm) -> list[torch.nn.Linear]:
    """The actor's output layer(s) of the mean action: SAC ``actor.mu``, TD3 the last ``Linear`` of ``actor.mu``,
    PPO ``action_net``."""
    policy: Any = model.policy
    if isinstance(model, SAC):
        layers = [policy.actor.mu]
    elif isinstance(model, TD3):
        layers = [m for m in policy.actor.mu if isinstance(m, torch.nn.Linear)][-1:]
    elif isinstance(model, PPO):
        layers = [policy.action_net]
    else:
        raise ValueError(f"no known actor output layer for {type(model).__name__}")
    for layer in layers:
        if not isinstance(layer, torch.nn.Linear):
            raise ValueError(f"expected a Linear actor output layer, got {layer!r}")
    return layers


# ---------------------------------------------------------------------------------------------- critics
class LayerNormCritic(ContinuousCritic):
    """SB3's ``ContinuousCritic`` with a ``LayerNorm`` after every hidden ``Linear`` (before its activation)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for idx, q_net in enumerate(list(self.q_networks)):
            layers: list[torch.nn.Module] = []
            modules = list(q_net)
            last = max(i for i, m in enumerate(modules) if isinstance(m, torch.nn.Linear))
            for i, m in enumerate(modules):
                layers.append(m)
                if isinstance(m, torch.nn.Linear) and i != last:
                    layers.append(torch.nn.LayerNorm(m.out_features))
            new = torch.nn.Sequential(*layers)
            self.add_module(f"qf{idx}", new)
            self.q_networks[idx] = new


class LayerNormSACPolicy(SACPolicy):
    """SAC's ``MlpPolicy`` with :class:`LayerNormCritic` critics."""

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return LayerNormCritic(**critic_kwargs).to(self.device)


class LayerNormTD3Policy(TD3Policy):
    """TD3's ``MlpPolicy`` with :class:`LayerNormCritic` critics."""

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return LayerNormCritic(**critic_kwargs).to(self.device)


# ---------------------------------------------------------------------------------------------- base warm-up
class _BaseWarmup:
    """Mixin of an SB3 off-policy algorithm: for ``base_warmup`` steps, the action is Gaussian noise of
    ``base_warmup_noise`` around 0 (the base alone), drawn from a generator seeded with the model's seed."""

    base_warmup: int = 0
    base_warmup_noise: float = 0.1
    _warmup_rng: np.random.Generator | None = None

    def set_base_warmup(self, steps: int, noise: float, seed: int) -> None:
        """Configure the warm-up (``steps`` agent steps, noise standard deviation ``noise``)."""
        self.base_warmup = int(steps)
        self.base_warmup_noise = float(noise)
        self._warmup_rng = np.random.default_rng(seed)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_warmup_rng"]  # type: ignore[misc]

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        model: Any = self
        if model.num_timesteps < self.base_warmup:
            if self._warmup_rng is None:
                self._warmup_rng = np.random.default_rng(model.seed)
            dim = int(np.prod(model.action_space.shape))
            scaled = np.clip(self._warmup_rng.normal(0.0, self.base_warmup_noise, (n_envs, dim)), -1.0, 1.0)
            scaled = scaled.astype(np.float32)
            return model.policy.unscale_action(scaled), scaled
        return super()._sample_action(learning_starts, action_noise, n_envs)  # type: ignore[misc]


class BaseWarmupSAC(_BaseWarmup, SAC):
    """SAC whose first ``base_warmup`` steps act with the base alone plus noise (see :class:`_BaseWarmup`)."""


class BaseWarmupTD3(_BaseWarmup, TD3):
    """TD3 whose first ``base_warmup`` steps act with the base alone plus noise (see :class:`_BaseWarmup`)."""


def scale_last_actor_layer(model: BaseAlgorithm, factor: float) -> None:
    """Multiply the weights of the actor's output layer by ``factor`` and zero its bias (a "small" init)."""
    with torch.no_grad():
        for layer in actor_output_layers(model):
            layer.weight.mul_(float(factor))
            layer.bias.zero_()
    if isinstance(model, TD3):
        model.policy.actor_target.load_state_dict(model.policy.actor.state_dict())


# ---------------------------------------------------------------------------------------------- observation
def observation_indices(names: Sequence[str] | None) -> list[int]:
    """Positions of ``names`` in :data:`RESIDUAL_OBS_NAMES` (all 12 for None)."""
    if names is None:
        return list(range(len(RESIDUAL_OBS_NAMES)))
    bad = [n for n in names if n not in RESIDUAL_OBS_NAMES]
    if bad:
        raise ValueError(f"unknown residual observation name(s) {bad}; valid names are {list(RESIDUAL_OBS_NAMES)}")
    return [RESIDUAL_OBS_NAMES.index(n) for n in names]


def _select_space(space: spaces.Space[Any], idx: list[int]) -> spaces.Box:
    if not isinstance(space, spaces.Box) or space.shape != (len(RESIDUAL_OBS_NAMES),):
        raise ValueError(f"expected the residual env's 12-entry Box observation, got {space!r}")
    return spaces.Box(space.low[idx], space.high[idx], dtype=space.dtype)  # type: ignore[arg-type]


class SelectObservation(gym.ObservationWrapper[Any, Any, Any]):
    """Keep the residual observation's entries ``names`` (of :data:`RESIDUAL_OBS_NAMES`), in that order."""

    def __init__(self, env: gym.Env[Any, Any], names: Sequence[str]) -> None:
        super().__init__(env)
        self.idx = observation_indices(names)
        self.observation_space = _select_space(env.observation_space, self.idx)

    def observation(self, observation: Any) -> Any:
        return np.asarray(observation)[..., self.idx]


class VecSelectObservation(VecEnvWrapper):
    """:class:`SelectObservation` for an SB3 ``VecEnv`` (the terminal observations too)."""

    def __init__(self, venv: VecEnv, names: Sequence[str]) -> None:
        self.idx = observation_indices(names)
        super().__init__(venv, observation_space=_select_space(venv.observation_space, self.idx))

    def reset(self) -> VecEnvObs:
        return np.asarray(self.venv.reset())[:, self.idx]

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            if "terminal_observation" in info:
                info["terminal_observation"] = np.asarray(info["terminal_observation"])[self.idx]
        return np.asarray(obs)[:, self.idx], rewards, dones, infos


class VecIndexReward(VecEnvWrapper):
    """:class:`afsmc_gym.wrappers.residual_reward.IndexReward` for an SB3 ``VecEnv`` whose infos carry the running
    indices (the batched residual env through :class:`baselines.vec_env.VectorEnvAdapter`): the same rewards, env
    by env, as the single-env wrapper."""

    def __init__(self, venv: VecEnv, period: float, iae: Any = 1.0, itae: Any = 0.0, isv: Any = 1e-4) -> None:
        super().__init__(venv)
        self.weights = IndexRewardWeights(iae, itae, isv)
        if not float(period) > 0:
            raise ValueError(f"VecIndexReward needs an agent period > 0, got {period!r}")
        self.period = float(period)
        self._prev = np.zeros((venv.num_envs, 3, 2))

    def reset(self) -> VecEnvObs:
        self._prev[:] = 0.0
        return self.venv.reset()

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        out = np.empty(len(infos), dtype=np.float32)
        for i, info in enumerate(infos):
            r, now = index_reward(self.weights, self._prev[i], info, self.period)
            if dones[i] and not info.get("TimeLimit.truncated", False):  # divergence: keep the env's penalty
                r += float(rewards[i])
            out[i] = r
            self._prev[i] = 0.0 if dones[i] else now
        return obs, out, dones, infos


def _penalty_weights(action_penalty: Any, reward_scale: float) -> tuple[np.ndarray, float]:
    weights = np.asarray(action_penalty, dtype=np.float64).reshape(-1)
    if weights.size != 2 or not np.all(np.isfinite(weights)) or np.any(weights < 0):
        raise ValueError(f"action_penalty must be two finite values >= 0 (one per joint), got {action_penalty!r}")
    scale = float(reward_scale)
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"reward_scale must be finite and > 0, got {reward_scale!r}")
    return weights, scale


def shaped_reward(reward: Any, action: Any, weights: np.ndarray, scale: float) -> Any:
    """``scale * (reward - sum_i weights_i * clip(a_i, -1, 1)^2)``, for one action (shape ``(2,)``) or a batch
    (shape ``(n, 2)``, one reward per row)."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return scale * (reward - (a * a) @ weights)


class ActionPenalty(gym.Wrapper[Any, Any, Any, Any]):
    """The reward of a residual env shaped for its agent: ``reward_scale * (r - p1 a1^2 - p2 a2^2)`` with ``a`` the
    agent's action in [-1, 1] units (clipped). With penalty (0, 0) and scale 1 the reward is unchanged. Training
    envs only: the periodic evaluation's return (which picks ``best_model.zip``) is the unshaped objective."""

    def __init__(self, env: gym.Env[Any, Any], action_penalty: Any = (0.0, 0.0), reward_scale: float = 1.0) -> None:
        super().__init__(env)
        self.weights, self.scale = _penalty_weights(action_penalty, reward_scale)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float(shaped_reward(float(reward), action, self.weights, self.scale)), terminated, truncated, info


class VecActionPenalty(VecEnvWrapper):
    """:class:`ActionPenalty` for an SB3 ``VecEnv``: the same rewards, env by env."""

    def __init__(self, venv: VecEnv, action_penalty: Any = (0.0, 0.0), reward_scale: float = 1.0) -> None:
        super().__init__(venv)
        self.weights, self.scale = _penalty_weights(action_penalty, reward_scale)
        self._actions = np.zeros((venv.num_envs, 2))

    def reset(self) -> VecEnvObs:
        return self.venv.reset()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        self.venv.step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        shaped = shaped_reward(np.asarray(rewards, dtype=np.float64), self._actions, self.weights, self.scale)
        return obs, shaped.astype(np.float32), dones, infos


def wrap_agent_env(env: gym.Env[Any, Any], config: Any, *, training: bool, stage: str) -> gym.Env[Any, Any]:
    """The residual design's wrappers of a single env: ``stage="plant"`` right after ``gym.make`` (the index reward),
    ``stage="agent"`` outermost (the action penalty and reward scale, with ``training`` alone; then the observation
    selection). The index reward applies with or without ``training``: the periodic evaluation's return, which picks
    ``best_model.zip``, is then the training objective without the actor's regulariser; scoring reads the indices,
    never the reward."""
    res = getattr(config, "residual", None)
    if res is None:
        return env
    if stage == "plant" and res.reward is not None:
        return IndexReward(env, **res.reward)
    if stage == "agent":
        if training and res.shapes_reward:  # a regulariser of the actor: the evaluation scores the objective
            env = ActionPenalty(env, res.action_penalty, res.reward_scale)
        if res.observation is not None:
            env = SelectObservation(env, res.observation)
    return env


def wrap_training_vec_env(venv: VecEnv, config: Any) -> VecEnv:
    """The residual design's wrappers of the batched training env (index reward, observation selection)."""
    res = getattr(config, "residual", None)
    if res is None:
        return venv
    if res.reward is not None:
        venv = VecIndexReward(venv, res.agent_period, **res.reward)
    if res.shapes_reward:
        venv = VecActionPenalty(venv, res.action_penalty, res.reward_scale)
    if res.observation is not None:
        venv = VecSelectObservation(venv, res.observation)
    return venv
