"""The agent spec: ``agent.json`` beside each model, saying in plain JSON the env an agent must be stepped in.

An SB3 model zip stores the spaces but not the env: the env id, its keyword arguments (for a residual agent the
base controller, the agent period and the residual's torque scale), the wrappers between the env and the policy
(the action rescaling of a plain agent, the fixed observation scaling) and the horizons. ``agent.json`` holds them,
so that SB3 and Gymnasium alone replay an agent (``baselines/README.md`` gives the lines)::

    {
      "format": "afsmc-gym-agent/1",
      "name": "SAC-residual-fit-s0",
      "algo": "SAC",                                  # the class of stable_baselines3 that loads the model
      "model": "best_model.zip",
      "env_id": "TwoLinkTrackingResidual-v0",
      "env_kwargs": {"base_controller": "VUFSW-fit", "residual_scale": [20.0, 10.0], "agent_period": 0.01, ...},
      "wrappers": [{"entry_point": "afsmc_gym.wrappers:ScaleObservation", "kwargs": {"scale": [...]}}],
      "horizon": {"train": 20.0, "eval": 20.0, "score": [20.0, 100.0]},
      "observation_space": {"shape": [12], "dtype": "float32"},
      "action_space": {"shape": [2], "dtype": "float32", "low": [-1.0, -1.0], "high": [1.0, 1.0]},
      "training_env": "TwoLinkTrackingResidual-v0"
    }

``env_kwargs`` never holds the horizon (each use sets its own: ``horizon=20.0`` for the paper's 20 s indices).
:func:`spec_mismatches` compares an env with a spec and names every difference (env id, a keyword argument with
its value in the env, its explicit one or the constructor's default, against the spec's, the wrappers, the
spaces): what the loaders raise when an agent is given an env it was not trained for.
"""

from __future__ import annotations

import inspect
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator

from .config import TrainConfig

__all__ = [
    "AGENT_SPEC_FILE",
    "SPEC_FORMAT",
    "agent_spec",
    "check_env_matches",
    "make_spec_env",
    "read_agent_spec",
    "spec_mismatches",
    "write_agent_spec",
]

AGENT_SPEC_FILE = "agent.json"
SPEC_FORMAT = "afsmc-gym-agent/1"
#: Scoring horizons of every agent (the paper's Tables 2 and 3).
SCORE_HORIZONS = (20.0, 100.0)
#: Wrappers that ``gym.make`` adds by itself: not part of an agent's spec.
_AUTOMATIC_WRAPPERS = ("OrderEnforcing", "PassiveEnvChecker", "TimeLimit", "EnvCompatibility")
#: Wrappers that change only the reward (the residual's training objective), never what the policy sees or does:
#: a replay does not need them, and an env with or without them steps the agent alike.
_REWARD_WRAPPERS = ("IndexReward", "ActionPenalty")
RESCALE_ENTRY_POINT = "gymnasium.wrappers:RescaleAction"
SCALE_ENTRY_POINT = "afsmc_gym.wrappers:ScaleObservation"


def _plain(value: Any) -> Any:
    """JSON-ready: tuples and arrays as lists, numpy scalars as Python numbers."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _space(space: gym.Space[Any]) -> dict[str, Any]:
    out: dict[str, Any] = {"shape": list(space.shape or ()), "dtype": str(space.dtype)}
    if isinstance(space, gym.spaces.Box) and np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)):
        out["low"] = _plain(space.low.astype(np.float64))
        out["high"] = _plain(space.high.astype(np.float64))
    return out


def agent_spec(config: TrainConfig, name: str | None = None) -> dict[str, Any]:
    """The spec of an agent trained with ``config`` (its scoring env: the paper's scenario, no training set-up)."""
    from .envs import env_kwargs_of, make_agent_env, training_env_id

    kwargs = env_kwargs_of(config)
    wrappers: list[dict[str, Any]] = []
    if config.residual is None:  # integer bounds: the float32 rescaling of make_agent_env, without a cast warning
        wrappers.append({"entry_point": RESCALE_ENTRY_POINT, "kwargs": {"min_action": -1, "max_action": 1}})
    if config.obs_scale is not None:
        wrappers.append({"entry_point": SCALE_ENTRY_POINT, "kwargs": {"scale": list(config.obs_scale)}})
    env = make_agent_env(config, config.eval_horizon)
    try:
        obs_space, act_space = _space(env.observation_space), _space(env.action_space)
    finally:
        env.close()
    return {
        "format": SPEC_FORMAT,
        "name": name,
        "algo": config.algo.upper(),
        "model": "best_model.zip",
        "env_id": config.env_id,
        "env_kwargs": _plain(kwargs),
        "wrappers": wrappers,
        "horizon": {"train": config.train_horizon, "eval": config.eval_horizon, "score": list(SCORE_HORIZONS)},
        "observation_space": obs_space,
        "action_space": act_space,
        "training_env": training_env_id(config),
    }


def write_agent_spec(folder: str | Path, config: TrainConfig, name: str | None = None) -> Path:
    """Write ``<folder>/agent.json`` for ``config``; returns its path."""
    path = Path(folder) / AGENT_SPEC_FILE
    path.write_text(json.dumps(agent_spec(config, name), indent=2) + "\n", encoding="utf-8")
    return path


def read_agent_spec(path: str | Path) -> dict[str, Any]:
    """An ``agent.json`` (or the one in a folder), checked for its format and keys; ``ValueError`` naming the file
    and what is wrong otherwise."""
    p = Path(path)
    if p.is_dir():
        p = p / AGENT_SPEC_FILE
    try:
        spec = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"agent spec not found: {p}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}, line {exc.lineno}, column {exc.colno}: not valid JSON: {exc.msg}") from None
    if not isinstance(spec, dict) or spec.get("format") != SPEC_FORMAT:
        got = spec.get("format") if isinstance(spec, dict) else type(spec).__name__
        raise ValueError(f"{p}: not an agent spec of format {SPEC_FORMAT!r} (format {got!r})")
    missing = [
        k for k in ("algo", "env_id", "env_kwargs", "wrappers", "observation_space", "action_space") if k not in spec
    ]
    if missing:
        raise ValueError(f"{p}: agent spec without key(s) {missing}")
    return spec


def make_spec_env(spec: Mapping[str, Any], horizon: float) -> gym.Env[Any, Any]:
    """The env ``spec`` describes, truncated at ``horizon`` s: ``gym.make(env_id, **env_kwargs, horizon=...)``
    and the wrappers in order (what the README's replay lines do)."""
    env: gym.Env[Any, Any] = gym.make(spec["env_id"], **spec["env_kwargs"], horizon=horizon)
    for w in spec["wrappers"]:
        env = load_env_creator(w["entry_point"])(env, **w["kwargs"])
    return env


# ---------------------------------------------------------------------- comparing an env with a spec
def _defaults(entry_point: Any) -> dict[str, Any]:
    """The keyword defaults of an env's constructor, and of the task it builds from its ``**kwargs``."""
    creator = load_env_creator(entry_point) if isinstance(entry_point, str) else entry_point
    out: dict[str, Any] = {}
    try:
        params = inspect.signature(creator).parameters
    except (TypeError, ValueError):
        return out
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        from afsmc_gym.envs.task import TaskSpec

        out.update(_defaults(TaskSpec.build))
    out.update({n: p.default for n, p in params.items() if p.default is not inspect.Parameter.empty})
    return out


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (list, tuple, np.ndarray)) or isinstance(b, (list, tuple, np.ndarray)):
        aa = np.atleast_1d(np.asarray(_plain(a), dtype=object))
        bb = np.atleast_1d(np.asarray(_plain(b), dtype=object))
        if aa.size == 1 and bb.size > 1:
            aa = np.repeat(aa, bb.size)
        if bb.size == 1 and aa.size > 1:
            bb = np.repeat(bb, aa.size)
        return aa.shape == bb.shape and all(_same(x, y) for x, y in zip(aa.ravel(), bb.ravel(), strict=True))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0) or float(a) == float(b)
    return bool(a == b)


def _chain(env: gym.Env[Any, Any]) -> list[Any]:
    out = []
    e: Any = env
    while isinstance(e, gym.Wrapper):
        out.append(e)
        e = e.env
    return out


def spec_mismatches(spec: Mapping[str, Any], env: gym.Env[Any, Any]) -> list[str]:
    """Every way ``env`` differs from the env ``spec`` describes (empty: it matches), each as a phrase naming
    the item, the env's value and the spec's."""
    out: list[str] = []
    env_spec = env.spec if env.spec is not None else env.unwrapped.spec
    if env_spec is None:
        return [f"the env {env!r} has no Gymnasium spec (make it with gym.make({spec['env_id']!r}, ...))"]
    if env_spec.id != spec["env_id"]:
        out.append(f"env id {env_spec.id!r}, the agent's is {spec['env_id']!r}")
        return out
    defaults = _defaults(env_spec.entry_point)
    given = dict(env_spec.kwargs or {})
    for key, want in spec["env_kwargs"].items():
        if key in given:
            got, how = given[key], "given"
        elif key in defaults:
            got, how = defaults[key], "its default"
        else:
            out.append(f"{key}: not set in the env, the agent's is {want!r}")
            continue
        if not _same(got, want):
            out.append(f"{key}={_plain(got)!r} ({how}), the agent's is {want!r}")
    ignored = _AUTOMATIC_WRAPPERS + _REWARD_WRAPPERS
    wrappers = [w for w in _chain(env) if type(w).__name__ not in ignored][::-1]  # inner to outer
    got_names = [type(w).__name__ for w in wrappers]
    want_names = [str(w["entry_point"]).rsplit(":", 1)[-1] for w in spec["wrappers"]]
    if got_names != want_names:
        out.append(f"wrappers {got_names} (inner to outer), the agent's are {want_names}")
    else:
        for w, ws in zip(wrappers, spec["wrappers"], strict=True):
            scale = ws["kwargs"].get("scale")
            if scale is not None and not _same(getattr(w, "scale", None), scale):
                out.append(f"{type(w).__name__} scale {_plain(getattr(w, 'scale', None))}, the agent's is {scale}")
    for what in ("observation_space", "action_space"):
        space = getattr(env, what)
        want = spec[what]
        got = _space(space)
        for key in ("shape", "dtype", "low", "high"):
            if key in want and (key not in got or not _same(got[key], want[key])):
                out.append(f"{what} {key} {got.get(key)!r}, the agent's is {want[key]!r}")
    return out


def check_env_matches(spec: Mapping[str, Any], env: gym.Env[Any, Any], where: str = "agent") -> None:
    """``ValueError`` naming every mismatch if ``env`` is not the env of ``spec``."""
    bad = spec_mismatches(spec, env)
    if bad:
        raise ValueError(
            f"{where} ({spec.get('name') or spec['algo']}) cannot be stepped in this env: "
            + "; ".join(bad)
            + f". Make its env with {spec['env_id']!r}, the spec's env_kwargs and wrappers (agent.json), "
            "or with the agent's make_env(horizon)"
        )


def agent_name(config: TrainConfig, run: Mapping[str, Any]) -> str:
    """A trained agent's name: its config's ``run.name``, else ``<label>-s<seed>``."""
    return str(run.get("name") or f"{config.label()}-s{run.get('seed')}")


def main(argv: list[str] | None = None) -> int:
    """``python -m baselines.spec RUN_FOLDER ...``: write (or rewrite) ``agent.json`` in each run folder from its
    ``config.yaml`` (the name from its ``run`` section), for agents trained before the training command wrote it.
    The model itself is checked against the spec when it is loaded (:func:`baselines.agents.load_agent`)."""
    import argparse
    import sys

    import yaml

    from .config import load_train_config

    p = argparse.ArgumentParser(prog="python -m baselines.spec", description=main.__doc__)
    p.add_argument("folders", nargs="+", help="run folders (best_model.zip and config.yaml inside)")
    args = p.parse_args(argv)
    for folder in args.folders:
        try:
            root = Path(folder)
            for needed in ("best_model.zip", "config.yaml"):
                if not (root / needed).is_file():
                    raise FileNotFoundError(f"{root / needed}: not found (expected a run folder)")
            config_path = root / "config.yaml"
            config = load_train_config(config_path)
            raw = yaml.safe_load(config_path.read_text(encoding="utf-8"))
            run = dict(raw.get("run") or {}) if isinstance(raw, dict) else {}
            (root / AGENT_SPEC_FILE).unlink(missing_ok=True)
            print(write_agent_spec(root, config, agent_name(config, run)))
        except (ValueError, FileNotFoundError) as exc:
            print(f"python -m baselines.spec: error: {exc}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
