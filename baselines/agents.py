"""SB3 agents: building them from a config, zeroing the residual at initialisation, loading trained ones.

:func:`load_agent` is what the evaluation harness calls: it takes a run folder (``best_model.zip`` and
``config.yaml`` inside) or a model zip (``config.yaml`` beside it) and returns a :class:`LoadedAgent` with
SB3's ``predict`` protocol and a ``make_env(horizon)`` that rebuilds the agent's exact env, wrappers included.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import yaml
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy

from baselines.config import TrainConfig, load_train_config
from baselines.envs import make_agent_env

__all__ = ["ALGOS", "LoadedAgent", "actor_output_layers", "build_model", "load_agent", "zero_last_actor_layer"]

#: SB3 algorithm classes by config name.
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}
_POLICIES: dict[str, type[BasePolicy]] = {"ppo": ActorCriticPolicy, "sac": SACPolicy, "td3": TD3Policy}
MODEL_FILE = "best_model.zip"
CONFIG_FILE = "config.yaml"


def _hyperparams(config: TrainConfig, action_dim: int) -> dict[str, Any]:
    """The SB3 constructor's keyword arguments from the config's ``hyperparams`` section."""
    hp = dict(config.hyperparams)
    noise = hp.pop("action_noise", None)
    if noise is not None:
        if not isinstance(noise, dict) or set(noise) - {"sigma"}:
            raise ValueError(f"hyperparams.action_noise must be {{sigma: <float>}}, got {noise!r}")
        sigma = float(noise.get("sigma", 0.1))
        hp["action_noise"] = NormalActionNoise(np.zeros(action_dim), np.full(action_dim, sigma))
    pk = dict(hp.get("policy_kwargs") or {})
    if "activation_fn" in pk and isinstance(pk["activation_fn"], str):
        pk["activation_fn"] = getattr(torch.nn, pk["activation_fn"])
    hp["policy_kwargs"] = pk
    for key in ("learning_rate", "buffer_size", "batch_size", "learning_starts", "n_steps"):
        if key in hp and isinstance(hp[key], str):
            hp[key] = float(hp[key]) if key == "learning_rate" else int(float(hp[key]))
    return hp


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


def zero_last_actor_layer(model: BaseAlgorithm) -> None:
    """Zero the weights and bias of the actor's output layer (mean action), so the policy outputs exactly 0.

    SAC: ``actor.mu`` (the tanh-squashed mean, ``tanh(0) = 0``); TD3: the last ``Linear`` of ``actor.mu``
    (before its tanh), copied into ``actor_target``; PPO: ``action_net`` (the Gaussian's mean). The
    exploration noise (SAC's log-std layer, TD3's action noise, PPO's log-std) is left as it is, and the
    layers below still receive gradients through the output layer once it moves off zero.
    """
    policy: Any = model.policy
    with torch.no_grad():
        for layer in actor_output_layers(model):
            layer.weight.zero_()
            layer.bias.zero_()
    if isinstance(model, TD3):
        policy.actor_target.load_state_dict(policy.actor.state_dict())


def build_model(
    config: TrainConfig, env: gym.Env[Any, Any], seed: int, tensorboard_log: str | None = None
) -> BaseAlgorithm:
    """A fresh SB3 model for ``config`` on ``env`` (seeded), with the residual zeroed if configured."""
    from baselines import residual_design as rd

    cls: type[BaseAlgorithm] = ALGOS[config.algo]
    policy: str | type[BasePolicy] = "MlpPolicy"
    res = config.residual
    if res is not None and res.base_warmup > 0:  # the residual design's options (baselines.residual_design)
        cls = {"sac": rd.BaseWarmupSAC, "td3": rd.BaseWarmupTD3}[config.algo]
    if res is not None and res.critic_layer_norm:
        policy = {"sac": rd.LayerNormSACPolicy, "td3": rd.LayerNormTD3Policy}[config.algo]
    shape = env.action_space.shape
    hp = _hyperparams(config, int(np.prod(shape)) if shape else 1)
    try:
        model = cls(policy, env, seed=seed, device="cpu", tensorboard_log=tensorboard_log, verbose=0, **hp)
    except TypeError as exc:
        raise ValueError(f"bad hyperparameters for {config.algo.upper()}: {exc}") from None
    if res is not None and res.zero_init:
        zero_last_actor_layer(model)
    elif res is not None and res.actor_init_scale is not None:
        rd.scale_last_actor_layer(model, res.actor_init_scale)
    if res is not None and res.base_warmup > 0:
        model.set_base_warmup(res.base_warmup, res.base_warmup_noise, seed)  # type: ignore[attr-defined]
    return model


@dataclass
class LoadedAgent:
    """A trained agent with SB3's predict protocol and the means to rebuild its env.

    ``name``: e.g. ``"SAC-residual-s0"``; ``config``: its :class:`TrainConfig`; ``run``: the training
    metadata written beside it (seed, timesteps, command line, versions, wall time).
    """

    name: str
    model: BaseAlgorithm
    config: TrainConfig
    run: dict[str, Any]
    path: Path

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3's ``PolicyPredictor.predict`` on the observation of :meth:`make_env`'s env."""
        return self.model.predict(observation, state, episode_start, deterministic)

    def make_env(self, horizon: float = 100.0) -> gym.Env[Any, Any]:
        """The agent's env (wrappers included) on the paper's scenario, truncated at ``horizon`` s."""
        return make_agent_env(self.config, horizon)


def _resolve(path: str | Path) -> tuple[Path, Path]:
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"agent not found: {p} (expected a run folder or a model .zip)")
    if p.is_dir():
        model_path, config_path = p / MODEL_FILE, p / CONFIG_FILE
    else:
        model_path, config_path = p, p.parent / CONFIG_FILE
    if not model_path.is_file():
        raise FileNotFoundError(f"agent model not found: {model_path}")
    if not config_path.is_file():
        raise FileNotFoundError(f"agent config not found: {config_path} (it must sit beside {model_path.name})")
    return model_path, config_path


def load_agent(path: str | Path) -> LoadedAgent:
    """Load a trained agent (plain or residual) with its config.

    ``path``: a run folder holding ``best_model.zip`` and ``config.yaml``, or a model zip with
    ``config.yaml`` beside it. A missing path or file raises ``FileNotFoundError`` naming it; a corrupt
    zip, a config that does not parse, or a model whose algorithm or spaces differ from the config's raise
    ``ValueError`` naming the file and what was expected.
    """
    model_path, config_path = _resolve(path)
    config = load_train_config(config_path)
    raw = yaml.safe_load(config_path.read_text(encoding="utf-8"))
    run = dict(raw.get("run") or {}) if isinstance(raw, dict) else {}
    cls = ALGOS[config.algo]
    env = make_agent_env(config, config.train_horizon)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = cls.load(model_path, device="cpu", custom_objects={"lr_schedule": 0.0})
    except Exception as exc:
        raise ValueError(
            f"{model_path}: not a readable {config.algo.upper()} model as {config_path.name} declares "
            f"({type(exc).__name__}: {exc})"
        ) from None
    expected_policy = _POLICIES[config.algo]
    if not isinstance(model.policy, expected_policy):
        raise ValueError(
            f"{model_path}: holds a {type(model.policy).__name__}, but {config_path} declares algo "
            f"{config.algo!r} (expected a {expected_policy.__name__})"
        )
    for what, got, want in (
        ("observation", model.observation_space, env.observation_space),
        ("action", model.action_space, env.action_space),
    ):
        if got.shape != want.shape:
            raise ValueError(
                f"{model_path}: {what} space of shape {got.shape}, but the env of {config_path} "
                f"({config.env_id}) has shape {want.shape}"
            )
    env.close()
    seed = run.get("seed")
    name = str(run.get("name") or f"{config.label()}-s{seed}")
    return LoadedAgent(name=name, model=model, config=config, run=run, path=model_path)
