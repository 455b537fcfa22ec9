"""SB3 agents: building them from a config, zeroing the residual at initialisation, loading trained ones.

:func:`load_agent` is what the evaluation harness calls: it takes a run folder (``best_model.zip`` and
``config.yaml`` inside) or a model zip (``config.yaml`` beside it) and returns a :class:`LoadedAgent` with
SB3's ``predict`` protocol and a ``make_env(horizon)`` that rebuilds the agent's exact env, wrappers included.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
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

from . import residual as rd
from .config import TrainConfig, load_train_config
from .envs import make_agent_env
from .residual import actor_output_layers
from .spec import AGENT_SPEC_FILE, agent_name, agent_spec, check_env_matches, read_agent_spec, write_agent_spec

__all__ = [
    "AGENT_SPEC_FILE",
    "ALGOS",
    "LoadedAgent",
    "actor_output_layers",
    "build_model",
    "load_agent",
    "run_status",
    "write_agent_spec",
    "zero_last_actor_layer",
]

#: SB3 algorithm classes by config name.
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3}
_POLICIES: dict[str, type[BasePolicy]] = {"ppo": ActorCriticPolicy, "sac": SACPolicy, "td3": TD3Policy}
MODEL_FILE = "best_model.zip"
FINAL_MODEL_FILE = "final_model.zip"
CONFIG_FILE = "config.yaml"
#: ``{"status": "running" | "finished" | "failed", ...}``, written by the training command.
STATUS_FILE = "status.json"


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
    for key, value in list(hp.items()):
        if key in _WHOLE_HYPERPARAMS or key in _REAL_HYPERPARAMS:
            hp[key] = _hyperparam_number(key, value, whole=key in _WHOLE_HYPERPARAMS)
    return hp


#: SB3 hyperparameters that are whole numbers (``train_freq`` also takes ``[n, "step" | "episode"]``).
_WHOLE_HYPERPARAMS = frozenset(
    {
        "buffer_size",
        "batch_size",
        "learning_starts",
        "n_steps",
        "n_epochs",
        "gradient_steps",
        "policy_delay",
        "target_update_interval",
        "train_freq",
    }
)
#: SB3 hyperparameters that are real numbers (``ent_coef`` also takes SAC's ``"auto"``, ``"auto_0.1"``).
_REAL_HYPERPARAMS = frozenset(
    {
        "learning_rate",
        "tau",
        "gamma",
        "gae_lambda",
        "clip_range",
        "vf_coef",
        "max_grad_norm",
        "ent_coef",
        "target_policy_noise",
        "target_noise_clip",
    }
)


def _hyperparam_number(key: str, value: Any, *, whole: bool) -> Any:
    """``value`` of ``hyperparams.<key>`` as a number (YAML reads ``1e-3`` as a string); ``ValueError`` naming the
    key and the value otherwise. Numbers are passed on unchanged (the same training as before)."""
    if key == "train_freq" and isinstance(value, (list, tuple)):
        return value
    if key == "ent_coef" and isinstance(value, str) and value.startswith("auto"):
        return value
    what = "a whole number" if whole else "a number"
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ValueError(f"hyperparams.{key} must be {what}, got {value!r}")
    try:
        number = float(value)
    except ValueError:
        raise ValueError(f"hyperparams.{key} must be {what}, got {value!r}") from None
    if not np.isfinite(number) or (whole and number != int(number)):
        raise ValueError(f"hyperparams.{key} must be {what} (finite), got {value!r}")
    if isinstance(value, str):
        return int(number) if whole else number
    return value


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
    #: The agent's spec (``agent.json``: env id, keyword arguments, wrappers, spaces).
    spec: dict[str, Any] = field(default_factory=dict)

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

    def check_env(self, env: gym.Env[Any, Any]) -> None:
        """``ValueError`` naming every difference if ``env`` is not the env this agent must be stepped in (env id,
        base controller, agent period, residual scale, any other keyword argument, wrappers, spaces)."""
        check_env_matches(self.spec, env, where=f"agent {self.path}")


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


def run_status(folder: str | Path) -> dict[str, Any]:
    """The run folder's ``status.json`` (``{}`` for a run written before the training guard kept one)."""
    p = Path(folder) / STATUS_FILE
    if not p.is_file():
        return {}
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}, line {exc.lineno}: not valid JSON: {exc.msg}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{p}: expected a JSON object with a 'status' key, got {type(doc).__name__}")
    return doc


def load_agent(path: str | Path, env: gym.Env[Any, Any] | None = None) -> LoadedAgent:
    """Load a trained agent (plain or residual) with its config.

    ``path``: a run folder holding ``best_model.zip`` and ``config.yaml``, or a model zip with
    ``config.yaml`` beside it. A missing path or file raises ``FileNotFoundError`` naming it; a corrupt
    zip, a config that does not parse, or a model whose algorithm or spaces differ from the config's raise
    ``ValueError`` naming the file and what was expected; so do a run marked failed (``status.json``), an
    ``agent.json`` beside it that disagrees with ``config.yaml``, and an ``env`` given that is not the env the
    agent must be stepped in (:meth:`LoadedAgent.check_env`: every mismatch named).
    """
    folder = Path(path) if Path(path).is_dir() else Path(path).parent
    status = run_status(folder) if folder.is_dir() else {}
    if status.get("status") == "failed":
        raise ValueError(f"{folder}: the training failed ({status.get('error')}); no agent to load")
    model_path, config_path = _resolve(path)
    config = load_train_config(config_path)
    raw = yaml.safe_load(config_path.read_text(encoding="utf-8"))
    run = dict(raw.get("run") or {}) if isinstance(raw, dict) else {}
    cls = ALGOS[config.algo]
    own_env = make_agent_env(config, config.train_horizon)
    custom: dict[str, Any] = {"lr_schedule": 0.0}
    if config.residual is not None and config.residual.critic_layer_norm:
        # the model names its policy class by the module it was trained under (``baselines.residual`` in a
        # clone); give the class itself, so that the installed package (``afsmc_baselines``) loads it too
        custom["policy_class"] = {"sac": rd.LayerNormSACPolicy, "td3": rd.LayerNormTD3Policy}[config.algo]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = cls.load(model_path, device="cpu", custom_objects=custom)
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
        ("observation", model.observation_space, own_env.observation_space),
        ("action", model.action_space, own_env.action_space),
    ):
        if got.shape != want.shape:
            raise ValueError(
                f"{model_path}: {what} space of shape {got.shape}, but the env of {config_path} "
                f"({config.env_id}) has shape {want.shape}"
            )
    own_env.close()
    name = agent_name(config, run)
    spec = agent_spec(config, name)
    spec_path = config_path.parent / AGENT_SPEC_FILE
    if spec_path.is_file():
        written = read_agent_spec(spec_path)
        for key in ("algo", "env_id", "env_kwargs", "wrappers", "observation_space", "action_space"):
            if written.get(key) != spec[key]:
                raise ValueError(
                    f"{spec_path}: {key} {written.get(key)!r} disagrees with {config_path.name}, which gives "
                    f"{spec[key]!r}"
                )
    agent = LoadedAgent(name=name, model=model, config=config, run=run, path=model_path, spec=spec)
    if env is not None:
        agent.check_env(env)
    return agent
