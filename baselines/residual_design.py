"""The residual design study (``docs/residual.md``): each design of residual RL on VUFSW-fit against the committed
set-up, its scores, the tuning and the page's tables and figures.

The options the designs change are implemented in :mod:`baselines.residual` (re-exported here). :data:`VARIANTS`
names each design as a config file plus changes; ``python -m baselines.residual_design run VARIANT --seeds S...``
trains them (through :func:`baselines.train.train`, into ``runs/design/``) and scores every run's models with the
evaluation harness at 20 s and 100 s, ``tune`` runs the optuna study and ``report`` writes the tables, the time to
beat the base and the learning curves (``docs/figures/residual_*.png``).
"""

from __future__ import annotations

import argparse
import json
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from .residual import (  # noqa: F401  (the options, re-exported: the study's callers import them from here)
    BaseWarmupSAC,
    BaseWarmupTD3,
    LayerNormCritic,
    LayerNormSACPolicy,
    LayerNormTD3Policy,
    SelectObservation,
    VecIndexReward,
    VecSelectObservation,
    observation_indices,
    scale_last_actor_layer,
    wrap_agent_env,
    wrap_training_vec_env,
)

__all__ = ["VARIANTS", "run_designs", "score_run", "study_summary", "tune", "variant_config"]


# ---------------------------------------------------------------------------------------------- the study
#: The study's designs: name -> (config file under configs/, changes to its ``residual`` section, changes to the
#: rest, one-line description). ``today`` is the committed set-up at the study's budget.
VARIANTS: dict[str, tuple[str, dict[str, Any], dict[str, Any], str]] = {}


def _register(name: str, config: str, residual: Mapping[str, Any], top: Mapping[str, Any], what: str) -> None:
    VARIANTS[name] = (config, dict(residual), dict(top), what)


#: The base's indices that the aligned rewards are relative to: VUFSW-fit on the paper's scenario at 20 s
#: (``afsmc-gym evaluate``; baselines/trained/RESULTS.md), rounded to 3 digits.
_FIT_20S = {
    "rod1": {"IAE": 0.398, "ITAE": 0.449, "ISV": 2898.0},
    "rod2": {"IAE": 0.280, "ITAE": 0.380, "ISV": 436.5},
}


def aligned_reward(energy: float = 1.0, itae: float = 1.0, scale: float = 0.15) -> dict[str, list[float]]:
    """The index reward relative to VUFSW-fit's 20 s indices, per joint (see :func:`relative_weights`), times
    ``scale``. Unscaled, VUFSW-fit's reward per agent step is about -1.2 on the 5 s training episodes, seven times
    the -0.17 of today's reward ``(1, 5e-5)``; PPO here normalises neither rewards nor advantages' scale, so 0.15
    brings it to today's magnitude (``ppo-aligned-x1`` is the unscaled try)."""
    from afsmc_gym.wrappers.residual_reward import relative_weights

    w = relative_weights(_FIT_20S, itae=itae, energy=energy)
    return {k: [float(f"{scale * v:.4g}") for v in vals] for k, vals in w.items()}


_STUDY = {"n_timesteps": 160_000, "eval_freq": 20_000, "checkpoint_freq": 80_000}
_SAC_STUDY = {"n_timesteps": 10_000, "eval_freq": 1_000, "checkpoint_freq": 2_500}
_P10 = {"agent_period": 0.01}
_H10 = {"gamma": 0.98, "gae_lambda": 0.95, "n_steps": 256, "batch_size": 128}

_register("ppo-today", "ppo_residual_fit.yaml", {}, _STUDY, "today's PPO set-up (configs/ppo_residual_fit.yaml)")
_register(
    "ppo-sb3-init",
    "ppo_residual_fit.yaml",
    {"zero_init": False},
    _STUDY,
    "SB3's init of the output layer (orthogonal, gain 0.01) instead of zero",
)
_register(
    "ppo-obs-plant",
    "ppo_residual_fit.yaml",
    {"observation": ["e1", "e2", "de1", "de2", "yd1", "yd2", "dyd1", "dyd2"]},
    _STUDY,
    "no base torque and no sliding variable in the observation",
)
_register(
    "ppo-aligned-x1",
    "ppo_residual_fit.yaml",
    {"reward": aligned_reward(1.0, scale=1.0)},
    _STUDY,
    "index reward per joint relative to the base, IAE + ITAE + 1.0 x ISV, unscaled (7x today's magnitude)",
)
_register(
    "ppo-aligned",
    "ppo_residual_fit.yaml",
    {"reward": aligned_reward(1.0)},
    _STUDY,
    "index reward per joint relative to the base, 0.15 x (IAE + ITAE + 1.0 x ISV)",
)
_register(
    "ppo-aligned-e2",
    "ppo_residual_fit.yaml",
    {"reward": aligned_reward(2.0)},
    _STUDY,
    "index reward relative to the base, energy weight 2",
)
_register(
    "ppo-aligned-e05",
    "ppo_residual_fit.yaml",
    {"reward": aligned_reward(0.5)},
    _STUDY,
    "index reward relative to the base, energy weight 0.5",
)
_register(
    "ppo-w1e4",
    "ppo_residual_fit.yaml",
    {},
    {**_STUDY, "env_kwargs": {"reward_weights": [1.0, 1.0e-4]}},
    "today's reward with energy weight 1e-4 (from 5e-5)",
)
_register(
    "ppo-w2e5",
    "ppo_residual_fit.yaml",
    {},
    {**_STUDY, "env_kwargs": {"reward_weights": [1.0, 2.5e-5]}},
    "today's reward with energy weight 2.5e-5 (from 5e-5)",
)
_register(
    "ppo-10ms",
    "ppo_residual_fit.yaml",
    _P10,
    {**_STUDY, "hyperparams": _H10},
    "agent period 10 ms (gamma 0.98, GAE 0.95, 256-step rollouts: the same time scales)",
)
_register(
    "ppo-scale-half",
    "ppo_residual_fit.yaml",
    {"residual_scale": [10.0, 5.0]},
    _STUDY,
    "residual scale (10, 5) N*m (from (20, 10))",
)
_register(
    "ppo-scale-double",
    "ppo_residual_fit.yaml",
    {"residual_scale": [40.0, 20.0]},
    _STUDY,
    "residual scale (40, 20) N*m (from (20, 10))",
)
_register(
    "ppo-w0",
    "ppo_residual_fit.yaml",
    {},
    {**_STUDY, "env_kwargs": {"reward_weights": [1.0, 0.0]}},
    "today's reward with energy weight 0 (from 5e-5)",
)
_register(
    "ppo-short-1s",
    "ppo_residual_fit.yaml",
    {},
    {**_STUDY, "train_horizon": 1.0},
    "1 s training episodes (from 5 s): the first 0.5 s transient is half the data instead of a tenth",
)


def _register_tuned(path: Path) -> None:
    """``ppo-tuned``: the best trial of the tuning (``tune --write``), when its summary file exists."""
    if not path.is_file():
        return
    best = json.loads(path.read_text(encoding="utf-8"))["best"]
    residual, top = params_changes(best["params"])
    p = best["params"]
    what = (
        f"optuna's best trial ({best['number']}): lr {p['learning_rate']:.2g}, n_steps {p['n_steps']}, batch "
        f"{p['batch_size']}, gamma {p['gamma']}, GAE {p['gae_lambda']}, ent {p['ent_coef']:.1g}, width "
        f"{p['net_width']}, scale x{p['scale_factor']:g}, w_u {p['energy_weight']:g}"
    )
    _register("ppo-tuned", "ppo_residual_fit.yaml", residual, {**_STUDY, **top}, what)


_register("sac-today", "sac_residual_fit.yaml", {}, _SAC_STUDY, "today's SAC set-up (configs/sac_residual_fit.yaml)")
_register(
    "sac-warmup",
    "sac_residual_fit.yaml",
    {"base_warmup": 2000},
    {**_SAC_STUDY, "actor_warmup": 2000},
    "2k steps of base-only data (noise 0.1) for the critics, actor frozen meanwhile",
)
_register("sac-ln", "sac_residual_fit.yaml", {"critic_layer_norm": True}, _SAC_STUDY, "LayerNorm critics")
_register(
    "sac-all",
    "sac_residual_fit.yaml",
    {"base_warmup": 2000, "critic_layer_norm": True, "reward": aligned_reward(1.0)},
    {**_SAC_STUDY, "actor_warmup": 2000},
    "base warm-up + LayerNorm critics + aligned reward",
)
_register("td3-today", "td3_residual_fit.yaml", {}, _SAC_STUDY, "today's TD3 set-up (configs/td3_residual_fit.yaml)")
_register(
    "td3-all",
    "td3_residual_fit.yaml",
    {"base_warmup": 2000, "critic_layer_norm": True, "reward": aligned_reward(1.0)},
    {**_SAC_STUDY, "actor_warmup": 2000},
    "base warm-up + LayerNorm critics + aligned reward",
)

DESIGN_RUNS = Path("runs/design")


def variant_config(name: str) -> Any:
    """The :class:`~baselines.config.TrainConfig` of the study's design ``name``."""
    if name not in VARIANTS:
        raise ValueError(f"unknown design {name!r}; the designs are {list(VARIANTS)}")
    file, residual, top, _ = VARIANTS[name]
    return _design_config(file, residual, top, f"design {name}")


def _design_config(file: str, residual: Mapping[str, Any], top: Mapping[str, Any], where: str) -> Any:
    from .config import CONFIG_DIR, TrainConfig, load_train_config

    d = load_train_config(CONFIG_DIR / file).to_dict()
    d["residual"] = {**d["residual"], **residual}
    for key, value in top.items():
        d[key] = {**d[key], **value} if isinstance(value, dict) and isinstance(d.get(key), dict) else value
    return TrainConfig.from_dict(d, where=where)


def train_variant(name: str, seed: int, out: Path = DESIGN_RUNS, timesteps: int | None = None) -> Path:
    """Train the design ``name`` with ``seed`` into ``out/<name>-s<seed>`` (its config in ``out/configs/``)."""
    import yaml

    from .train import Args, train

    config = variant_config(name)
    if timesteps is not None:
        config = config.replace(n_timesteps=int(timesteps))
    cdir = out / "configs"
    cdir.mkdir(parents=True, exist_ok=True)
    path = cdir / f"{name}.yaml"
    path.write_text(yaml.safe_dump(config.to_dict(), sort_keys=False), encoding="utf-8")
    base = config.residual.base_controller.lower()
    argv = ["--algo", config.algo, "--residual", base, "--config", str(path), "--seed", str(seed),
            "--out", str(out), "--name", f"{name}-s{seed}", "--no-progress"]  # fmt: skip
    args = Args(algo=config.algo, residual=base, config=str(path), seed=seed, out=str(out),
                name=f"{name}-s{seed}", progress=False)  # fmt: skip
    return train(args, argv)


def run_designs(names: Sequence[str], seeds: Sequence[int], out: Path = DESIGN_RUNS) -> list[Path]:
    """Train and score (best and final model, :func:`score_run` without the intermediate checkpoints) every design of
    ``names`` with every seed of ``seeds`` (design by design), skipping runs that are scored already and scoring runs
    that finished without scores; a run folder left by an interrupted training
    (status not ``finished``) is removed and trained again. Returns the run folders."""
    bad = [n for n in names if n not in VARIANTS]
    if bad:
        raise ValueError(f"unknown design(s) {bad}; the designs are {list(VARIANTS)}")
    done: list[Path] = []
    for name in names:
        for seed in seeds:
            run = out / f"{name}-s{seed}"
            if (run / "scores.json").is_file():
                done.append(run)
                continue
            status = run / "status.json"
            finished = status.is_file() and json.loads(status.read_text(encoding="utf-8")).get("status") == "finished"
            if run.exists() and not finished:
                shutil.rmtree(run)
            if not finished:
                train_variant(name, seed, out)
            score_run(run, checkpoints=False)
            print(f"scored {run}", flush=True)
            done.append(run)
    return done


def score_run(run: Path, jobs: int = 1, checkpoints: bool = True) -> dict[str, Any]:
    """Score a run's ``best_model.zip``, ``final_model.zip`` and (with ``checkpoints``) its checkpoints with the
    evaluation harness at 20 s and 100 s; writes and returns ``run/scores.json`` (``{"best": indices, "final": ...,
    "checkpoints": {steps: ...}}``; without ``checkpoints`` the final model is the one checkpoint, at its steps)."""
    from afsmc_gym.agents import register_agent_loader
    from afsmc_gym.sim import AgentSpec, evaluate

    from .agents import load_agent

    register_agent_loader("sb3", load_agent)  # this checkout's loader, whatever the installed entry point names
    ck = run / "checkpoints"
    import yaml

    steps = int(yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8"))["run"]["timesteps"])
    zips: dict[str, Path] = {"best": run / "best_model.zip"}
    if ck.is_dir() and checkpoints:
        shutil.copy(run / "config.yaml", ck / "config.yaml")
        for z in sorted(ck.glob("model_*_steps.zip")):
            zips[z.stem.split("_")[1]] = z
    if str(steps) not in zips:  # the final model is the last checkpoint where one was saved at the end
        zips["final"] = run / "final_model.zip"
    specs = [AgentSpec(str(z), label=k) for k, z in zips.items() if z.is_file()]
    table = evaluate(specs, horizons=(20.0, 100.0), record=False, jobs=jobs).to_dict()
    out: dict[str, Any] = {"best": {}, "final": {}, "checkpoints": {}}
    for horizon, rows in table.items():
        for label, joints in rows.items():
            slot = out["checkpoints"].setdefault(label, {}) if label.isdigit() else out[label]
            slot[horizon] = joints
    if not out["final"]:
        out["final"] = out["checkpoints"][str(steps)]
    out["checkpoints"].setdefault(str(steps), out["final"])
    (run / "scores.json").write_text(json.dumps(out, indent=1), encoding="utf-8")
    return out


# ---------------------------------------------------------------------------------------------- tuning
#: The tuning objective's held-out scenarios: the paper's plant, reference and disturbance, from initial states
#: ``x0 + U(-TUNE_INIT_NOISE, TUNE_INIT_NOISE)^4`` drawn by the env's own generator seeded ``TUNE_SEED + k``
#: (``init_noise`` of the env), ``TUNE_HORIZON`` s each. The paper's scenario (x0 exactly, 20 s and 100 s) is never
#: seen by the objective; the training envs' seeds are the trial's seed + i, far from these.
TUNE_SEED = 20_000
TUNE_SCENARIOS = 4
TUNE_INIT_NOISE = 0.5
TUNE_HORIZON = 10.0
#: The tuned variant's set-up (the best trial's parameters and the study's record), written by ``tune --write``.
TUNED_FILE = Path(__file__).resolve().parent / "residual_study" / "ppo_tuned.json"
#: The PPO set-up of configs/ppo_residual_fit.yaml in the tuning's parameters (trial 0 of every study).
TODAY_PARAMS: dict[str, Any] = {
    "learning_rate": 3.0e-4,
    "n_steps": 512,
    "batch_size": 256,
    "gamma": 0.99,
    "gae_lambda": 0.975,
    "ent_coef": 1e-8,
    "net_width": 64,
    "scale_factor": 1.0,
    "energy_weight": 5.0e-5,
}


def sample_ppo_residual(trial: Any) -> dict[str, Any]:
    """PPO's residual set-up drawn from ``trial`` (an ``optuna.Trial``): rl-zoo3's PPO ranges where they apply
    (log-uniform learning rate and entropy coefficient, categorical rollout and batch sizes, gamma, GAE lambda, net
    width), the residual's scale as a factor of (20, 10) N*m and the reward's energy weight ``w_u``. ``ent_coef``
    1e-8 stands for today's 0 (a log range excludes 0)."""
    return {
        "learning_rate": trial.suggest_float("learning_rate", 3e-5, 3e-3, log=True),
        "n_steps": trial.suggest_categorical("n_steps", [128, 256, 512, 1024]),
        "batch_size": trial.suggest_categorical("batch_size", [64, 128, 256, 512]),
        "gamma": trial.suggest_categorical("gamma", [0.98, 0.99, 0.995, 0.999]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.975, 0.99]),
        "ent_coef": trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True),
        "net_width": trial.suggest_categorical("net_width", [64, 128, 256]),
        "scale_factor": trial.suggest_categorical("scale_factor", [0.5, 1.0, 2.0]),
        "energy_weight": trial.suggest_categorical("energy_weight", [0.0, 2.5e-5, 5.0e-5, 1.0e-4]),
    }


def params_changes(params: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The tuning's ``params`` as changes of configs/ppo_residual_fit.yaml: (residual section, top level)."""
    from .config import CONFIG_DIR, load_train_config

    missing = [k for k in TODAY_PARAMS if k not in params]
    if missing:
        raise ValueError(f"tuning parameters without {missing}; expected the keys {list(TODAY_PARAMS)}")
    policy_kwargs = dict(load_train_config(CONFIG_DIR / "ppo_residual_fit.yaml").hyperparams.get("policy_kwargs", {}))
    policy_kwargs["net_arch"] = [int(params["net_width"])] * 2
    f = float(params["scale_factor"])
    hp = {k: params[k] for k in ("learning_rate", "n_steps", "batch_size", "gamma", "gae_lambda", "ent_coef")}
    top = {
        "env_kwargs": {"reward_weights": [1.0, float(params["energy_weight"])]},
        "hyperparams": {**hp, "policy_kwargs": policy_kwargs},
    }
    return {"residual_scale": [20.0 * f, 10.0 * f]}, top


def params_config(params: Mapping[str, Any], **top: Any) -> Any:
    """The :class:`~baselines.config.TrainConfig` of the study's PPO set-up (``ppo-today``) with the tuning's
    ``params`` applied, and the top-level changes ``top`` (e.g. ``n_timesteps``, ``n_envs``)."""
    residual, changes = params_changes(params)
    return _design_config("ppo_residual_fit.yaml", residual, {**_STUDY, **changes, **top}, "tuned PPO residual")


def held_out_indices(
    model: BaseAlgorithm | None,
    config: Any,
    *,
    n_scenarios: int = TUNE_SCENARIOS,
    horizon: float = TUNE_HORIZON,
    init_noise: float = TUNE_INIT_NOISE,
    seed: int = TUNE_SEED,
) -> np.ndarray:
    """The indices ``[IAE, ITAE, ISV] x [rod1, rod2]`` of ``model`` (deterministic; None: the zero residual, i.e.
    the base alone) on the held-out scenarios, shape ``(n_scenarios, 3, 2)``; an episode that ends early (the
    env's divergence) gives NaN."""
    from .config import TrainConfig

    if int(n_scenarios) < 2:
        raise ValueError(f"n_scenarios must be at least 2 (the batched env), got {n_scenarios!r}")
    d = config.to_dict()
    d["env_kwargs"] = {**d["env_kwargs"], "init_noise": float(init_noise)}
    d.update(n_envs=int(n_scenarios), train_horizon=float(horizon))
    venv = _make_vec(TrainConfig.from_dict(d, where="held-out scenarios"), seed)
    out = np.full((int(n_scenarios), 3, 2), np.nan)
    ended = np.zeros(int(n_scenarios), dtype=bool)
    obs = venv.reset()
    while not ended.all():
        if model is None:
            action = np.zeros((int(n_scenarios), 2), dtype=np.float32)
        else:
            action, _ = model.predict(np.asarray(obs), deterministic=True)
        obs, _, dones, infos = venv.step(action)
        for i in np.flatnonzero(dones & ~ended):
            ended[i] = True
            if infos[i].get("TimeLimit.truncated", False):
                out[i] = [infos[i][k] for k in ("IAE", "ITAE", "ISV")]
    venv.close()
    return out


def _make_vec(config: Any, seed: int) -> VecEnv:
    from .envs import make_training_vec_env

    return make_training_vec_env(config, seed)


def tuning_objective(indices: np.ndarray, base: np.ndarray, isv_limit: float = 0.05, penalty: float = 4.0) -> float:
    """The value a trial minimises: the mean over the two joints and over IAE and ITAE of the ratio to the base
    (each index summed over the held-out scenarios), plus ``penalty`` times each joint's ISV ratio above
    ``1 + isv_limit``. The base scores 1; NaN (a diverged scenario) stays NaN, which optuna records as a failed
    trial."""
    ratio = np.sum(indices, axis=0) / np.sum(base, axis=0)  # (3, 2)
    excess = np.maximum(ratio[2] - (1.0 + isv_limit), 0.0)
    return float(np.mean(ratio[:2]) + penalty * np.sum(excess))


def tune(
    out: Path = DESIGN_RUNS / "tune",
    *,
    n_trials: int = 12,
    timesteps: int = 100_000,
    n_evals: int = 4,
    seed: int = 0,
    n_envs: int | None = None,
    n_scenarios: int = TUNE_SCENARIOS,
    horizon: float = TUNE_HORIZON,
) -> dict[str, Any]:
    """An optuna study of PPO's residual set-up on VUFSW-fit, as rl-zoo3's ``-optimize`` runs one: a TPE sampler
    seeded with ``seed``, a median pruner on ``n_evals`` intermediate evaluations of each trial (every
    ``timesteps / n_evals`` steps), ``n_trials`` trials of ``timesteps`` agent steps, trial 0 today's set-up; the
    objective :func:`tuning_objective` on the held-out scenarios (:func:`held_out_indices`), never the paper's.
    The trials are stored in ``out/study.db`` (resumable) and summarised in ``out/trials.json``; returns the
    summary (``best`` holds the best trial's parameters)."""
    import optuna

    from .agents import build_model

    for what, v in (("n_trials", n_trials), ("timesteps", timesteps), ("n_evals", n_evals)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{what} must be a whole number >= 1, got {v!r}")
    out.mkdir(parents=True, exist_ok=True)
    top: dict[str, Any] = {} if n_envs is None else {"n_envs": int(n_envs)}
    base_cfg = params_config(TODAY_PARAMS, **top)
    base = held_out_indices(None, base_cfg, n_scenarios=n_scenarios, horizon=horizon)
    chunk = max(timesteps // n_evals, 1)

    def objective(trial: optuna.Trial) -> float:
        params = sample_ppo_residual(trial)
        config = params_config(params, n_timesteps=timesteps, **top)
        torch.set_num_threads(1)
        venv = _make_vec(config, seed + 1_000 * trial.number)
        model = build_model(config, venv, seed + 1_000 * trial.number)  # type: ignore[arg-type]  # a VecEnv, as in train
        value = float("nan")
        try:
            for k in range(n_evals):
                model.learn(chunk, reset_num_timesteps=(k == 0))
                ind = held_out_indices(model, config, n_scenarios=n_scenarios, horizon=horizon)
                value = tuning_objective(ind, base)
                if not np.isfinite(value):
                    return float("nan")
                trial.report(value, step=int(model.num_timesteps))
                if trial.should_prune():
                    raise optuna.TrialPruned()
        finally:
            venv.close()
        return value

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name="ppo-residual-fit",
        storage=f"sqlite:///{out / 'study.db'}",
        load_if_exists=True,
        direction="minimize",
        sampler=optuna.samplers.TPESampler(seed=seed, n_startup_trials=max(n_trials // 3, 1)),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=max(n_trials // 3, 1), n_warmup_steps=chunk),
    )
    if not study.trials:
        study.enqueue_trial(dict(TODAY_PARAMS))
    remaining = n_trials - len([t for t in study.trials if t.state.is_finished()])
    if remaining > 0:
        study.optimize(objective, n_trials=remaining, catch=(ValueError,))
    summary = _tuning_summary(study, base, n_trials=n_trials, timesteps=timesteps, n_evals=n_evals, seed=seed,
                              n_scenarios=n_scenarios, horizon=horizon)  # fmt: skip
    (out / "trials.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
    return summary


def _tuning_summary(study: Any, base: np.ndarray, **setup: Any) -> dict[str, Any]:
    trials = [
        {
            "number": t.number,
            "state": t.state.name,
            "value": t.value,
            "params": t.params,
            "intermediate": {str(k): v for k, v in sorted(t.intermediate_values.items())},
            "wall_s": None if t.datetime_complete is None else (t.datetime_complete - t.datetime_start).total_seconds(),
        }
        for t in study.trials
    ]
    complete = [t for t in trials if t["state"] == "COMPLETE" and t["value"] is not None]
    best = min(complete, key=lambda t: t["value"]) if complete else None
    return {
        "setup": {
            **setup,
            "sampler": "TPESampler",
            "pruner": "MedianPruner",
            "init_noise": TUNE_INIT_NOISE,
            "scenario_seed": TUNE_SEED,
            "objective": "mean of IAE and ITAE ratios to VUFSW-fit over both joints + 4 x ISV ratio above 1.05",
        },
        "base_indices": base.tolist(),
        "trials": trials,
        "best": None if best is None else {"number": best["number"], "value": best["value"], "params": best["params"]},
    }


def write_tuned(summary: Mapping[str, Any], path: Path = TUNED_FILE) -> Path:
    """Write the tuning's summary (the best trial's parameters under ``best``) to ``path``, the tuned variant's
    source; ``ValueError`` if no trial completed."""
    if not summary.get("best"):
        raise ValueError("the tuning has no completed trial: nothing to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    return path


_register_tuned(TUNED_FILE)

JOINT_NAMES = ("rod1", "rod2")
#: The issue's targets against the base: IAE at least 20 % and ITAE at least 50 % lower, ISV at most 5 % higher,
#: on each joint at 20 s and 100 s; "beats the base" drops the IAE and ITAE margins to 0.
TARGET = {"IAE": -0.20, "ITAE": -0.50, "ISV": 0.05}
BEATS = {"IAE": 0.0, "ITAE": 0.0, "ISV": 0.05}


def base_indices(base: str = "VUFSW-fit") -> dict[str, dict[str, dict[str, float]]]:
    """The base controller's harness indices at 20 s and 100 s."""
    from afsmc_gym.sim import evaluate

    table = evaluate([base], horizons=(20.0, 100.0), record=False).to_dict()
    return {h: rows[base] for h, rows in table.items()}


def relative(ind: Mapping[str, Any], base: Mapping[str, Any]) -> dict[str, dict[str, dict[str, float]]]:
    """``ind / base - 1`` cell by cell (horizon, joint, index)."""
    return {
        h: {
            j: {k: float(ind[h][j][k]) / float(base[h][j][k]) - 1.0 for k in ("IAE", "ITAE", "ISV")}
            for j in JOINT_NAMES
        }
        for h in base
        if h in ind
    }


def meets(rel: Mapping[str, Any], limits: Mapping[str, float], horizons: Sequence[str] = ("20", "100")) -> bool:
    """Whether every cell of ``rel`` (relative changes) meets ``limits`` at the given horizons: IAE and ITAE strictly
    below their limit (a residual that equals its base does not beat it), ISV at or below its limit."""

    def ok(v: float, k: str) -> bool:
        return bool(np.isfinite(v) and (v <= limits[k] if k == "ISV" else v < limits[k]))

    return all(h in rel and all(ok(rel[h][j][k], k) for j in JOINT_NAMES for k in limits) for h in horizons)


def _mean_indices(items: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for h in items[0]:
        out[h] = {
            j: {k: float(np.mean([it[h][j][k] for it in items])) for k in ("IAE", "ITAE", "ISV")} for j in JOINT_NAMES
        }
    return out


def _read_curve(run: Path) -> dict[str, np.ndarray]:
    import csv

    with open(run / "evaluations.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def load_study(runs: Path) -> dict[str, list[dict[str, Any]]]:
    """The scored runs under ``runs``, by design: each ``{"run", "seed", "scores", "curve", "wall", "steps"}``."""
    import yaml

    out: dict[str, list[dict[str, Any]]] = {}
    for run in sorted(runs.iterdir()):
        if not (run / "scores.json").is_file():
            continue
        name, _, seed = run.name.rpartition("-s")
        meta = yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8")).get("run", {})
        out.setdefault(name, []).append(
            {
                "run": run,
                "seed": int(seed),
                "scores": json.loads((run / "scores.json").read_text(encoding="utf-8")),
                "curve": _read_curve(run),
                "wall": float(meta.get("wall_time_s", float("nan"))),
                "steps": int(meta.get("timesteps", 0)),
            }
        )
    return out


def time_to_beat(
    runs: Sequence[Mapping[str, Any]], base: Mapping[str, Any], limits: Mapping[str, float] = BEATS
) -> dict[str, tuple[int, float] | None]:
    """The env steps and wall time (s) at which the seed mean first meets ``limits`` against ``base``: ``"20"`` from
    the periodic 20 s evaluations, ``"both"`` at 20 s and 100 s from the checkpoints (scored by the harness);
    None where never within the run."""
    out: dict[str, tuple[int, float] | None] = {"20": None, "both": None}
    curves = [r["curve"] for r in runs]
    steps = sorted(set.intersection(*(set(c["timesteps"].tolist()) for c in curves)))
    for st in steps:
        cells = []
        walls = []
        for c in curves:
            k = int(np.flatnonzero(c["timesteps"] == st)[0])
            cells.append({"20": {j: {i: c[f"{i}_{j}"][k] for i in ("IAE", "ITAE", "ISV")} for j in JOINT_NAMES}})
            walls.append(c["wall_s"][k])
        if meets(relative(_mean_indices(cells), base), limits, ("20",)):
            out["20"] = (int(st), float(np.mean(walls)))
            break
    cks = [r["scores"]["checkpoints"] for r in runs]
    common = sorted(set.intersection(*(set(c) for c in cks)), key=int)
    for st in common:
        if meets(relative(_mean_indices([c[st] for c in cks]), base), limits):
            walls = [float(np.interp(int(st), r["curve"]["timesteps"], r["curve"]["wall_s"])) for r in runs]
            out["both"] = (int(st), float(np.mean(walls)))
            break
    return out


def _pct(v: float) -> str:
    return f"{round(100 * v):+d}"


def _pair(rel: Mapping[str, Any], h: str, k: str) -> str:
    return f"{_pct(rel[h]['rod1'][k])} / {_pct(rel[h]['rod2'][k])}"


def _when(t: tuple[int, float] | None) -> str:
    return "not within budget" if t is None else f"{t[0]:,} steps, {t[1] / 60:.1f} min"


CELLS = [(h, k, j) for h in ("20", "100") for k in ("IAE", "ITAE", "ISV") for j in JOINT_NAMES]


def relative_per_seed(runs: Sequence[Mapping[str, Any]], base: Mapping[str, Any], model: str = "best") -> np.ndarray:
    """Each run's change against ``base`` per cell of :data:`CELLS` (horizon, index, joint): shape (runs, 12)."""
    rows = []
    for r in runs:
        rel = relative(r["scores"][model], base)
        rows.append([rel[h][j][k] for h, k, j in CELLS])
    return np.array(rows, dtype=float)


def mean_std(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column means and sample standard deviations (ddof 1; NaN for a single row)."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 2 or v.shape[0] < 1:
        raise ValueError(f"mean_std needs a (runs, cells) array with at least one run, got shape {v.shape}")
    std = np.std(v, axis=0, ddof=1) if v.shape[0] > 1 else np.full(v.shape[1], np.nan)
    return np.mean(v, axis=0), std


def _ms(mean: float, std: float) -> str:
    return f"{round(100 * mean):+d}" if not np.isfinite(std) else f"{round(100 * mean):+d} ± {round(100 * std)}"


def study_table(study: Mapping[str, Sequence[Mapping[str, Any]]], base: Mapping[str, Any], model: str = "best") -> str:
    """The design study's table (markdown): per cell, the seed mean ± sample standard deviation (percentage points)
    of the change against the base, rod1 / rod2, of ``model`` (``best`` or ``final``); ``n`` seeds, of which
    "at base" are the base itself (every cell within 1e-9 relative: a best model that is the initial zero
    residual)."""
    head = (
        "| design | what changes | n | at base | steps | wall (min) | 20 s IAE | 20 s ITAE | 20 s ISV | 100 s IAE "
        "| 100 s ITAE | 100 s ISV | 20 s IAE sum | target |\n|" + "---|" * 14
    )
    lines = [head]
    for name, runs in study.items():
        per_seed = relative_per_seed(runs, base, model)
        mean, std = mean_std(per_seed)
        at_base = int(np.sum(np.all(np.abs(per_seed) < 1e-9, axis=1)))
        wall = np.mean([r["wall"] for r in runs]) / 60
        ind = _mean_indices([r["scores"][model] for r in runs])
        rel = relative(ind, base)
        what = VARIANTS[name][3] if name in VARIANTS else name
        iae = [r["scores"][model]["20"]["rod1"]["IAE"] + r["scores"][model]["20"]["rod2"]["IAE"] for r in runs]
        iae_sum = f"{np.mean(iae):.3f}" + (f" ± {np.std(iae, ddof=1):.3f}" if len(iae) > 1 else "")
        cells = []
        for i in range(0, len(CELLS), 2):
            cells.append(f"{_ms(mean[i], std[i])} / {_ms(mean[i + 1], std[i + 1])}")
        lines.append(
            f"| {name} | {what} | {len(runs)} | {at_base} | {runs[0]['steps']:,} | {wall:.1f} | "
            + " | ".join(cells)
            + f" | {iae_sum} | {'met' if meets(rel, TARGET) else 'missed'} |"
        )
    return "\n".join(lines)


def beyond_spread(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per column, whether the seeds of ``a`` and of ``b`` (rows) do not overlap: every value of one above every
    value of the other. False where either has fewer than 2 seeds (no spread to compare with)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape[0] < 2 or b.shape[0] < 2:
        return np.zeros(a.shape[1], dtype=bool)
    return (a.min(axis=0) > b.max(axis=0)) | (a.max(axis=0) < b.min(axis=0))


def compare_table(
    study: Mapping[str, Sequence[Mapping[str, Any]]],
    base: Mapping[str, Any],
    reference: str = "ppo-today",
    model: str = "best",
) -> str:
    """Each design against ``reference`` (markdown): the difference of the seed means of the change against the
    base, in percentage points, rod1 / rod2; **bold** where the two designs' seeds do not overlap
    (:func:`beyond_spread`)."""
    if reference not in study:
        raise ValueError(f"the reference design {reference!r} has no scored runs")
    ref = relative_per_seed(study[reference], base, model)
    head = (
        f"| design | n | against {reference} (n={len(ref)}): 20 s IAE | 20 s ITAE | 20 s ISV | 100 s IAE | 100 s ITAE "
        "| 100 s ISV | cells beyond the seed spread |\n|" + "---|" * 9
    )
    lines = [head]
    for name, runs in study.items():
        if name == reference:
            continue
        rel = relative_per_seed(runs, base, model)
        diff = np.mean(rel, axis=0) - np.mean(ref, axis=0)
        apart = beyond_spread(rel, ref)

        def cell(i: int, diff: np.ndarray = diff, apart: np.ndarray = apart) -> str:
            t = f"{round(100 * diff[i]):+d}"
            return f"**{t}**" if apart[i] else t

        cells = [f"{cell(i)} / {cell(i + 1)}" for i in range(0, len(CELLS), 2)]
        lines.append(f"| {name} | {len(runs)} | " + " | ".join(cells) + f" | {int(apart.sum())} of {len(CELLS)} |")
    return "\n".join(lines)


def beat_table(study: Mapping[str, Sequence[Mapping[str, Any]]], base: Mapping[str, Any]) -> str:
    """Time to beat the base (markdown): every IAE and ITAE cell below the base's at no more than +5 % ISV."""
    lines = [
        "| design | n | budget (steps) | beats the base at 20 s (evaluations) | at 20 s and 100 s (checkpoints) |",
        "|---|---|---|---|---|",
    ]
    for name, runs in study.items():
        t = time_to_beat(runs, base)
        lines.append(f"| {name} | {len(runs)} | {runs[0]['steps']:,} | {_when(t['20'])} | {_when(t['both'])} |")
    return "\n".join(lines)


def plot_curves(
    study: Mapping[str, Sequence[Mapping[str, Any]]], base: Mapping[str, Any], path: Path, names: Sequence[str]
) -> Path:
    """Learning curves of the designs ``names``: the periodic 20 s evaluation's IAE (both joints summed), ITAE sum and
    the ISV of each joint, relative to the base; the seed mean as a line, +- one sample standard deviation over the
    seeds as a band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    fig, axes = plt.subplots(1, 4, figsize=(18, 4.6))
    b = base["20"]
    colours = plt.get_cmap("tab20")
    for c_i, name in enumerate(n for n in names if n in study):
        curves = [r["curve"] for r in study[name]]
        n = min(len(c["timesteps"]) for c in curves)
        x = curves[0]["timesteps"][:n]

        def rel(c: dict[str, np.ndarray], n: int = n) -> list[np.ndarray]:
            return [
                (c["IAE_rod1"][:n] + c["IAE_rod2"][:n]) / (b["rod1"]["IAE"] + b["rod2"]["IAE"]) - 1,
                (c["ITAE_rod1"][:n] + c["ITAE_rod2"][:n]) / (b["rod1"]["ITAE"] + b["rod2"]["ITAE"]) - 1,
                c["ISV_rod1"][:n] / b["rod1"]["ISV"] - 1,
                c["ISV_rod2"][:n] / b["rod2"]["ISV"] - 1,
            ]

        per_seed = np.array([rel(c) for c in curves])  # (seeds, 4, n)
        mean = per_seed.mean(axis=0)
        colour = colours(c_i % 20)
        for k, ax in enumerate(axes):
            ax.plot(x, 100 * mean[k], color=colour, label=f"{name} (n={len(curves)})")
            if len(curves) > 1:
                sd = per_seed[:, k].std(axis=0, ddof=1)
                ax.fill_between(x, 100 * (mean[k] - sd), 100 * (mean[k] + sd), color=colour, alpha=0.15, lw=0)
    titles = ("20 s IAE, rod1 + rod2", "20 s ITAE, rod1 + rod2", "20 s ISV rod1", "20 s ISV rod2")
    for ax, title in zip(axes, titles, strict=True):
        ax.axhline(0, color="k", lw=0.8)
        ax.set_title(f"{title}: % against VUFSW-fit", fontsize=9)
        ax.set_xlabel("env steps")
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
        ax.grid(alpha=0.3)
    for ax in axes[2:]:
        ax.axhline(5, color="r", lw=0.8, ls="--")
    axes[0].legend(fontsize=7)
    fig.suptitle("seed mean (line) +- one sample standard deviation over the seeds (band)", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_front(
    study: Mapping[str, Sequence[Mapping[str, Any]]],
    base: Mapping[str, Any],
    path: Path,
    names: Sequence[str] | None = None,
) -> Path:
    """Each design's (of ``names``; None: all) seed-mean 20 s IAE sum against its largest per-joint ISV change (the
    energy axis), with each seed as a small dot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    b = base["20"]
    for name, runs in study.items():
        if names is not None and name not in names:
            continue
        pts = []
        for r in runs:
            ind = r["scores"]["best"]["20"]
            pts.append(
                (
                    max(ind[j]["ISV"] / b[j]["ISV"] - 1 for j in JOINT_NAMES),
                    ind["rod1"]["IAE"] + ind["rod2"]["IAE"],
                )
            )
        p = np.array(pts)
        dots = ax.scatter(100 * p[:, 0], p[:, 1], s=8, alpha=0.5)
        ax.scatter(100 * p[:, 0].mean(), p[:, 1].mean(), s=30, color=dots.get_facecolor()[0])
        ax.annotate(name, (100 * p[:, 0].mean(), p[:, 1].mean()), fontsize=7)
    ax.scatter(0, b["rod1"]["IAE"] + b["rod2"]["IAE"], marker="*", s=120, color="k")
    ax.annotate("VUFSW-fit", (0, b["rod1"]["IAE"] + b["rod2"]["IAE"]), fontsize=8)
    ax.axvline(5, color="r", lw=0.8, ls="--")
    ax.axhline(0.47, color="g", lw=0.8, ls=":")
    ax.set_xlabel("largest per-joint 20 s ISV change against VUFSW-fit (%)")
    ax.set_ylabel("20 s IAE, rod1 + rod2 (rad s)")
    title = "designs at equal energy: seed means (labelled) and seeds (green: least IAE sum at VUFSW-fit's energy)"
    ax.set_title(title, fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


#: The committed summary of the scored runs (indices and learning curves), from which ``report --summary``
#: rebuilds the tables and figures without the run folders.
SUMMARY_FILE = Path(__file__).resolve().parent / "residual_study" / "summary.json"


def study_summary(study: Mapping[str, Sequence[Mapping[str, Any]]]) -> dict[str, Any]:
    """The study as plain data: per design, per seed, the steps, wall time, scores and learning curve."""
    return {
        name: [
            {
                "seed": r["seed"],
                "steps": r["steps"],
                "wall": r["wall"],
                "scores": r["scores"],
                "curve": {k: np.asarray(v).tolist() for k, v in r["curve"].items()},
            }
            for r in runs
        ]
        for name, runs in study.items()
    }


def load_summary(path: Path = SUMMARY_FILE) -> dict[str, list[dict[str, Any]]]:
    """A study written by :func:`study_summary`, in :func:`load_study`'s form."""
    data = json.loads(path.read_text(encoding="utf-8"))
    return {
        name: [{**r, "run": None, "curve": {k: np.array(v) for k, v in r["curve"].items()}} for r in runs]
        for name, runs in data.items()
    }


def _ordered(study: Mapping[str, list[dict[str, Any]]]) -> dict[str, list[dict[str, Any]]]:
    order = {n: i for i, n in enumerate(VARIANTS)}
    return {n: sorted(study[n], key=lambda r: r["seed"]) for n in sorted(study, key=lambda n: order.get(n, len(order)))}


def fill_doc(text: str, tables: Mapping[str, str]) -> str:
    """``text`` with the block between ``<!-- TABLE:key -->`` and ``<!-- /TABLE:key -->`` (or after a lone
    ``<!-- TABLE:key -->``) replaced by ``tables[key]``, for every key; ``ValueError`` for a key without a marker."""
    for key, table in tables.items():
        start, end = f"<!-- TABLE:{key} -->", f"<!-- /TABLE:{key} -->"
        if start not in text:
            raise ValueError(f"no {start} marker in the page")
        block = f"{start}\n{table}\n{end}"
        if end in text:
            i, j = text.index(start), text.index(end, text.index(start)) + len(end)
            text = text[:i] + block + text[j:]
        else:
            text = text.replace(start, block, 1)
    return text


def report_tables(study: Mapping[str, Sequence[Mapping[str, Any]]], base: Mapping[str, Any]) -> dict[str, str]:
    """The page's tables by marker key: ``best``, ``final``, ``compare`` (with ``ppo-today`` scored), ``beat``."""
    tables = {"best": study_table(study, base, "best"), "final": study_table(study, base, "final")}
    if "ppo-today" in study:
        tables["compare"] = compare_table(study, base)
    tables["beat"] = beat_table(study, base)
    return tables


def report(
    runs: Path = DESIGN_RUNS,
    figures: Path = Path("docs/figures"),
    summary: Path | None = None,
    write: bool = False,
    doc: Path | None = None,
) -> str:
    """The study's tables (markdown) and figures from the scored runs under ``runs`` (or from the committed
    ``summary`` file); ``write`` also writes the summary file (:data:`SUMMARY_FILE`) from the runs, ``doc`` fills
    the tables into that page's markers (:func:`fill_doc`)."""
    study = _ordered(load_summary(summary) if summary is not None else load_study(runs))
    if not study:
        raise FileNotFoundError(f"no scored runs under {runs} (run `score` first)")
    if write and summary is None:
        SUMMARY_FILE.parent.mkdir(parents=True, exist_ok=True)
        SUMMARY_FILE.write_text(json.dumps(study_summary(study), indent=None) + "\n", encoding="utf-8")
    base = base_indices()
    ppo = [n for n in study if n.startswith("ppo")]
    off = [n for n in study if not n.startswith("ppo")]
    plot_curves(study, base, figures / "residual_ppo.png", ppo)
    if off:
        plot_curves(study, base, figures / "residual_offpolicy.png", off)
    plot_front(study, base, figures / "residual_front.png", ppo)
    tables = report_tables(study, base)
    if doc is not None:
        doc.write_text(fill_doc(doc.read_text(encoding="utf-8"), tables), encoding="utf-8")
    return "\n\n".join(tables.values())


def main(argv: list[str] | None = None) -> int:
    """``python -m baselines.residual_design {train NAME --seed S | score RUN... | report | list}``."""
    p = argparse.ArgumentParser(prog="python -m baselines.residual_design", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="train one design")
    t.add_argument("name", choices=list(VARIANTS))
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--timesteps", type=int, default=None)
    t.add_argument("--out", default=str(DESIGN_RUNS))
    s = sub.add_parser("score", help="score runs' checkpoints with the harness (20 s and 100 s)")
    s.add_argument("runs", nargs="+")
    r = sub.add_parser("report", help="tables and figures from the scored runs")
    r.add_argument("--runs", default=str(DESIGN_RUNS))
    r.add_argument("--figures", default="docs/figures")
    r.add_argument("--summary", default=None, help=f"read the study from this summary file (e.g. {SUMMARY_FILE.name})")
    r.add_argument("--write-summary", action="store_true", help=f"write {SUMMARY_FILE} from the runs")
    r.add_argument("--doc", default=None, help="fill the tables into this page's markers (docs/residual.md)")
    q = sub.add_parser("run", help="train and score designs over seeds (resumable)")
    q.add_argument("names", nargs="+", choices=list(VARIANTS))
    q.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    q.add_argument("--out", default=str(DESIGN_RUNS))
    o = sub.add_parser("tune", help="optuna study of PPO's residual set-up (held-out objective)")
    o.add_argument("--trials", type=int, default=12)
    o.add_argument("--timesteps", type=int, default=100_000)
    o.add_argument("--evals", type=int, default=4, help="intermediate evaluations per trial (the pruner's)")
    o.add_argument("--seed", type=int, default=0)
    o.add_argument("--out", default=str(DESIGN_RUNS / "tune"))
    o.add_argument("--write", action="store_true", help=f"write the summary to {TUNED_FILE} (ppo-tuned's set-up)")
    sub.add_parser("list", help="the designs")
    ns = p.parse_args(argv)
    torch.set_num_threads(1)
    if ns.cmd == "train":
        train_variant(ns.name, ns.seed, Path(ns.out), ns.timesteps)
    elif ns.cmd == "score":
        for run in ns.runs:
            score_run(Path(run))
            print(f"scored {run}")
    elif ns.cmd == "tune":
        summary = tune(Path(ns.out), n_trials=ns.trials, timesteps=ns.timesteps, n_evals=ns.evals, seed=ns.seed)
        for t in summary["trials"]:
            print(f"trial {t['number']:2d} {t['state']:8s} {t['value']} {t['params']}")
        print(f"best: {summary['best']}")
        if ns.write:
            print(f"wrote {write_tuned(summary)}")
    elif ns.cmd == "run":
        run_designs(ns.names, ns.seeds, Path(ns.out))
    elif ns.cmd == "report":
        summary = None if ns.summary is None else Path(ns.summary)
        doc = None if ns.doc is None else Path(ns.doc)
        print(report(Path(ns.runs), Path(ns.figures), summary, ns.write_summary, doc))
    else:
        for name, (file, _res, _top, what) in VARIANTS.items():
            print(f"{name:20s} {file:24s} {what}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
