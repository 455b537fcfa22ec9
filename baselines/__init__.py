"""SB3 agents (PPO, SAC, TD3) and residual RL on top of VUFSW: training, loading, scoring.

- ``python -m baselines.train --algo sac [--residual vufsw] --timesteps N --seed S`` trains one agent
  (:mod:`baselines.train`), configured by ``configs/<algo>[_residual].yaml`` (:mod:`baselines.config`).
- :func:`load_agent` loads a trained agent by path for the evaluation harness (:mod:`baselines.agents`).
- :func:`make_agent_env` builds an agent's env with its wrappers (:mod:`baselines.envs`).
"""

from .agents import ALGOS, LoadedAgent, build_model, load_agent, zero_last_actor_layer
from .config import ResidualSettings, TrainConfig, load_train_config
from .envs import ScaleObservation, make_agent_env
from .scoring import rollout_indices

__all__ = [
    "ALGOS",
    "LoadedAgent",
    "ResidualSettings",
    "ScaleObservation",
    "TrainConfig",
    "build_model",
    "load_agent",
    "load_train_config",
    "make_agent_env",
    "rollout_indices",
    "zero_last_actor_layer",
]
