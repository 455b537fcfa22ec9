"""Train an SB3 agent (PPO, SAC, TD3): a plain agent on TwoLinkTrackingTrain-v0 (the training set-up over the
paper's TwoLinkTracking-v0), a residual agent on TwoLinkTrackingResidual-v0 over VUFSW or VUFSW-fit.

Usage::

    python -m baselines.train --algo sac [--residual vufsw] [--timesteps N] [--seed S] [--config FILE]
                              [--out runs] [--name NAME] [--eval-freq N] [--no-progress]

The config is ``configs/<algo>.yaml`` (``configs/<algo>_residual.yaml`` with ``--residual``) unless
``--config`` names another. A run writes, in ``<out>/<run name>/`` (run name
``{training env id}__{algo}__s{seed}__{YYYYmmdd-HHMMSS}``):

- ``config.yaml``: the config, plus a ``run`` section (name, seed, timesteps, command line, SB3 / torch /
  gymnasium versions, wall time);
- ``best_model.zip``: the model with the best return of the periodic evaluation (one deterministic
  ``train_horizon`` episode on the paper's scenario every ``eval_freq`` steps, the first before training;
  for a residual agent that first one is VUFSW itself), without replay buffer; ``final_model.zip``;
- ``evaluations.csv``: per evaluation, the steps, the return and each joint's IAE, ITAE, ISV;
- ``checkpoints/``: a model every ``checkpoint_freq`` steps; ``tb/``: TensorBoard logs (``eval/*`` holds
  the indices).

Seeding: ``--seed`` seeds Python's ``random``, numpy and torch (``set_random_seed``), the algorithm and the
env; torch uses one thread.
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import stable_baselines3
import torch
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
from stable_baselines3.common.utils import set_random_seed

from afsmc_gym.validation import CLI_ERRORS, check_output_dir, cleanup_on_failure
from afsmc_gym.vocabulary import INDICES, JOINTS, canonical_name

from .agents import (
    AGENT_SPEC_FILE,
    CONFIG_FILE,
    FINAL_MODEL_FILE,
    MODEL_FILE,
    STATUS_FILE,
    build_model,
    write_agent_spec,
)
from .config import ALGO_NAMES, TrainConfig, default_config_path, load_train_config
from .envs import make_agent_env, make_training_vec_env, training_env_id
from .guard import (
    GUARD_FREQ,
    FiniteActionsVecEnv,
    FiniteGuard,
    NonFiniteTrainingError,
    check_array,
    check_model,
)
from .scoring import rollout_indices

__all__ = ["Args", "IndexEvalCallback", "main", "run_name", "train"]

PROG = "python -m baselines.train"
EVAL_COLUMNS = ["timesteps", "wall_s", "return", "val_return"] + [f"{i}_{j}" for j in JOINTS for i in INDICES]


@dataclass
class Args:
    """Command-line arguments of the training command."""

    #: Algorithm: "ppo", "sac" or "td3".
    algo: str
    #: Base controller of a residual agent ("vufsw"), or None for a plain agent.
    residual: str | None = None
    #: Training budget in agent steps (None: the config's n_timesteps).
    timesteps: int | None = None
    #: Seed of numpy, torch, Python's random, the algorithm and the env.
    seed: int = 0
    #: Config file (None: configs/<algo>[_residual].yaml).
    config: str | None = None
    #: Folder that receives the run folder.
    out: str = "runs"
    #: Run folder name (None: {env}__{algo}__s{seed}__{time}).
    name: str | None = None
    #: Periodic evaluation interval in agent steps (None: the config's).
    eval_freq: int | None = None
    #: Show a progress bar.
    progress: bool = True


def run_name(config: TrainConfig, seed: int, stamp: str | None = None) -> str:
    """``{training env id}__{algo}[-residual-{base}]__s{seed}__{YYYYmmdd-HHMMSS}``, the env id the one the agent
    trains on (:func:`baselines.envs.training_env_id`)."""
    algo = config.algo
    if config.residual is not None:
        algo += f"-residual-{config.residual.base_controller.lower()}"
    return f"{training_env_id(config)}__{algo}__s{seed}__{stamp or time.strftime('%Y%m%d-%H%M%S')}"


class IndexEvalCallback(BaseCallback):
    """Every ``eval_freq`` steps (and once before training): one deterministic episode on ``eval_env`` (the
    paper's scenario: the learning curves) and, with a ``val_env``, ``n_val`` deterministic episodes on it (the
    training distribution, seeds ``10_000 + k``).

    Logs the returns and the indices to TensorBoard (``eval/*``) and to ``evaluations.csv`` (with the wall time
    since training started); saves the model with the best validation return (without ``val_env``: the best
    ``eval_env`` return) as ``best_model.zip`` (SB3 saves no replay buffer with a model).
    """

    def __init__(
        self,
        eval_env: Any,
        eval_freq: int,
        run_dir: Path,
        horizon: float,
        seed: int,
        val_env: Any = None,
        n_val: int = 0,
    ) -> None:
        super().__init__(verbose=0)
        self.eval_env = eval_env
        self.eval_freq = int(eval_freq)
        self.run_dir = run_dir
        self.horizon = float(horizon)
        self.seed = seed
        self.val_env = val_env if n_val > 0 else None
        self.n_val = int(n_val)
        self.best_return = -np.inf
        self.rows: list[dict[str, float]] = []
        self._last = -1
        self._t0 = time.perf_counter()

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()
        self._evaluate()

    def _validation_return(self) -> float:
        total = 0.0
        for k in range(self.n_val):
            obs, _ = self.val_env.reset(seed=10_000 + k)
            while True:
                action, _ = self.model.predict(obs, deterministic=True)
                obs, reward, terminated, truncated, _ = self.val_env.step(action)
                total += float(reward)
                if terminated or truncated:
                    break
        return total / self.n_val

    def _on_step(self) -> bool:
        if self.num_timesteps - self._last >= self.eval_freq:
            self._evaluate()
        return True

    def _on_training_end(self) -> None:
        if self.num_timesteps != self._last:
            self._evaluate()

    def _evaluate(self) -> None:
        self._last = self.num_timesteps
        wall = time.perf_counter() - self._t0
        check_model(self.model, self.num_timesteps)  # never score, let alone save, a model gone non-finite
        try:
            indices, ret = rollout_indices(self.model, self.eval_env, (self.horizon,), seed=self.seed, strict=False)
        except FloatingPointError as exc:
            raise NonFiniteTrainingError(f"evaluation at step {self.num_timesteps}: {exc}") from None
        val = self._validation_return() if self.val_env is not None else ret
        check_array("evaluation return", np.array([ret, val]), self.num_timesteps)
        row: dict[str, float] = {
            "timesteps": float(self.num_timesteps),
            "wall_s": wall,
            "return": ret,
            "val_return": val,
        }
        for joint, vals in indices[f"{self.horizon:g}"].items():
            for name, v in vals.items():
                row[f"{name}_{joint}"] = v
                self.logger.record(f"eval/{name}_{joint}", v)
        self.logger.record("eval/return", ret)
        self.logger.record("eval/val_return", val)
        self.logger.dump(self.num_timesteps)
        self.rows.append(row)
        with open(self.run_dir / "evaluations.csv", "w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=EVAL_COLUMNS)
            writer.writeheader()
            writer.writerows(self.rows)
        if np.isfinite(val) and val > self.best_return:
            self.best_return = val
            self.model.save(self.run_dir / MODEL_FILE)


class ActorWarmup(BaseCallback):
    """Freeze the actor's parameters for the first ``steps`` agent steps (the critics keep learning)."""

    def __init__(self, steps: int) -> None:
        super().__init__(verbose=0)
        self.steps = int(steps)
        self.frozen = False

    def _set(self, trainable: bool) -> None:
        for p in self.model.policy.actor.parameters():  # type: ignore[attr-defined,union-attr]
            p.requires_grad_(trainable)
        self.frozen = not trainable

    def _on_training_start(self) -> None:
        if self.steps > 0:
            self._set(False)

    def _on_step(self) -> bool:
        if self.frozen and self.num_timesteps >= self.steps:
            self._set(True)
        return True


def _versions() -> dict[str, str]:
    return {
        "stable_baselines3": str(stable_baselines3.__version__),
        "torch": str(torch.__version__),
        "gymnasium": str(gymnasium.__version__),
        "numpy": str(np.__version__),
        "python": sys.version.split()[0],
    }


def resolve_config(args: Args) -> TrainConfig:
    """The config the arguments select, with the command line's overrides applied."""
    algo = args.algo.lower()
    if algo not in ALGO_NAMES:
        raise ValueError(f"--algo must be one of {list(ALGO_NAMES)}, got {args.algo!r}")
    path = Path(args.config) if args.config else default_config_path(algo, args.residual)
    config = load_train_config(path)
    if config.algo != algo:
        raise ValueError(f"{path} is a config for {config.algo!r}, not for --algo {algo!r}")
    if args.residual is not None:
        if config.residual is None:
            raise ValueError(f"--residual {args.residual} needs a residual config; {path} is a plain one")
        if config.residual.base_controller.lower() != args.residual.lower():
            res = {**config.to_dict()["residual"], "base_controller": canonical_name(args.residual)}
            config = config.replace(residual=res)
    elif config.residual is not None:
        raise ValueError(f"{path} is a residual config: pass --residual {config.residual.base_controller}")
    changes: dict[str, Any] = {}
    if args.timesteps is not None:
        changes["n_timesteps"] = args.timesteps
    if args.eval_freq is not None:
        changes["eval_freq"] = args.eval_freq
    for key, option in (("n_timesteps", "--timesteps"), ("eval_freq", "--eval-freq")):
        if key in changes and changes[key] != getattr(config, key):
            print(
                f"{PROG}: note: {option} {changes[key]} overrides {key}: {getattr(config, key)} of {path}",
                file=sys.stderr,
            )
    return config.replace(**changes) if changes else config


def check_seed(seed: Any) -> int:
    """``seed`` if it is a whole number in [0, 2**32 - 1] (what numpy and torch accept), else ``ValueError``
    (``TypeError`` for a non-number) naming it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"--seed must be a whole number in [0, 2**32 - 1], got {seed!r} ({type(seed).__name__})")
    if not 0 <= int(seed) <= 2**32 - 1:
        raise ValueError(f"--seed must be a whole number in [0, 2**32 - 1], got {seed!r}")
    return int(seed)


def check_run_folder_name(name: str) -> str:
    """``name`` if it is one folder name (the run folder goes inside ``--out``), else ``ValueError`` naming it."""
    if not name or name in (".", "..") or "/" in name or "\\" in name or Path(name).is_absolute():
        raise ValueError(f"--name must be a single folder name inside --out (no '/', '\\' or '..'), got {name!r}")
    return name


def train(args: Args, argv: list[str] | None = None) -> Path:
    """Train as ``args`` says; returns the run folder.

    A training that the guard (:mod:`baselines.guard`) stops raises :class:`NonFiniteTrainingError`; its run folder
    stays, with ``status.json`` saying ``failed`` and why, its config and learning curve, and no model. Any other
    failure removes the run folder."""
    check_seed(args.seed)
    config = resolve_config(args)
    torch.set_num_threads(1)
    set_random_seed(args.seed)
    name = check_run_folder_name(args.name) if args.name is not None else run_name(config, args.seed)
    run_dir = Path(args.out) / name
    check_output_dir(args.out, "--out")
    if run_dir.exists():
        raise FileExistsError(f"run folder {run_dir} exists already: choose another --name (or --out)")
    failure: NonFiniteTrainingError
    with cleanup_on_failure(run_dir):  # a failed training leaves no half-made run folder
        run_dir.mkdir(parents=True)
        try:
            return _train(args, argv, config, name, run_dir)
        except NonFiniteTrainingError as exc:  # kept: the folder says that and why it failed
            failure = exc
    raise failure  # the with block ended normally: the run folder stays


def write_status(run_dir: Path, status: str, **extra: Any) -> None:
    """``<run_dir>/status.json``: ``{"status": "running" | "finished" | "failed", ...}``."""
    (run_dir / STATUS_FILE).write_text(json.dumps({"status": status, **extra}, indent=2) + "\n", encoding="utf-8")


def _remove_models(run_dir: Path) -> None:
    for f in (MODEL_FILE, FINAL_MODEL_FILE, AGENT_SPEC_FILE):
        (run_dir / f).unlink(missing_ok=True)
    shutil.rmtree(run_dir / "checkpoints", ignore_errors=True)


def _train(args: Args, argv: list[str] | None, config: TrainConfig, name: str, run_dir: Path) -> Path:
    agent_name = f"{config.label()}-s{args.seed}"
    command = "python -m baselines.train " + " ".join(shlex.quote(a) for a in (argv or []))
    env_id = training_env_id(config)
    meta: dict[str, Any] = {
        "name": agent_name,
        "run_name": name,
        "seed": args.seed,
        "timesteps": config.n_timesteps,
        "training_env": env_id,
        "command": command,
        "versions": _versions(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }

    def write_config(extra: dict[str, Any] | None = None) -> None:
        doc = {**config.to_dict(), "run": {**meta, **(extra or {})}}
        (run_dir / CONFIG_FILE).write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")

    write_config()
    write_status(run_dir, "running")
    env = FiniteActionsVecEnv(make_training_vec_env(config, args.seed))  # refuses non-finite actions and rewards
    eval_env = make_agent_env(config, config.eval_horizon)  # the paper's scenario: the learning curves
    # the best model is picked on the training distribution where it differs from the paper's scenario: the plain
    # agents' training set-up, or randomised plants and actuators (an actuator section)
    randomised = config.training is not None or bool(config.actuator)
    val_env = make_agent_env(config, config.train_horizon, training=True) if randomised else None
    model: BaseAlgorithm = build_model(config, env, args.seed, tensorboard_log=str(run_dir / "tb"))
    callbacks = CallbackList(
        [
            FiniteGuard(min(GUARD_FREQ, config.eval_freq)),  # first: it checks before anything is saved
            IndexEvalCallback(
                eval_env,
                config.eval_freq,
                run_dir,
                config.eval_horizon,
                args.seed,
                val_env=val_env,
                n_val=config.n_val_episodes,
            ),
            CheckpointCallback(  # save_freq counts vec-env steps: n_envs agent steps each
                save_freq=max(config.checkpoint_freq // config.n_envs, 1),
                save_path=str(run_dir / "checkpoints"),
                name_prefix="model",
            ),
            *([ActorWarmup(config.actor_warmup)] if config.actor_warmup > 0 else []),
        ]
    )
    t0 = time.perf_counter()
    try:
        model.learn(
            total_timesteps=config.n_timesteps, callback=callbacks, progress_bar=args.progress, tb_log_name="tb"
        )
    except NonFiniteTrainingError as exc:
        _remove_models(run_dir)
        msg = f"{agent_name}: training stopped: {exc}; no model saved, {run_dir} marked failed"
        write_status(run_dir, "failed", error=str(exc), timesteps=int(model.num_timesteps))
        write_config({"status": "failed", "error": str(exc), "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
        raise NonFiniteTrainingError(msg) from None
    finally:
        env.close()
        eval_env.close()
        if val_env is not None:
            val_env.close()
    wall = time.perf_counter() - t0
    model.save(run_dir / FINAL_MODEL_FILE)
    trained = int(model.num_timesteps)
    write_config(
        {
            "timesteps": trained,
            "timesteps_requested": config.n_timesteps,
            "status": "finished",
            "wall_time_s": round(wall, 1),
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
    )
    write_agent_spec(run_dir, config, name=agent_name)
    write_status(run_dir, "finished", timesteps=trained)
    note = ""
    if trained != config.n_timesteps:
        note = f" ({config.n_timesteps} asked; SB3 ends a training at the end of a rollout)"
    print(f"{agent_name}: {trained} steps{note} on {env_id} in {wall:.0f} s -> {run_dir}")
    return run_dir


def parse_args(argv: list[str] | None = None) -> Args:
    """Parse the command line into :class:`Args`."""
    p = argparse.ArgumentParser(prog="python -m baselines.train", description=__doc__.split("\n\n")[0])
    p.add_argument("--algo", required=True, choices=list(ALGO_NAMES))
    p.add_argument("--residual", default=None, help="base controller of a residual agent (vufsw, vufsw-fit)")
    p.add_argument("--timesteps", type=int, default=None, help="agent steps (default: the config's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", default=None, help="config YAML (default: configs/<algo>[_residual].yaml)")
    p.add_argument("--out", default="runs", help="folder that receives the run folder")
    p.add_argument("--name", default=None, help="run folder name (default: env__algo__seed__time)")
    p.add_argument("--eval-freq", type=int, default=None, help="evaluation interval in agent steps")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    ns = p.parse_args(argv)
    return Args(
        algo=ns.algo,
        residual=ns.residual,
        timesteps=ns.timesteps,
        seed=ns.seed,
        config=ns.config,
        out=ns.out,
        name=ns.name,
        eval_freq=ns.eval_freq,
        progress=not ns.no_progress,
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m baselines.train``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        train(parse_args(argv), argv)
    except CLI_ERRORS as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except NonFiniteTrainingError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
