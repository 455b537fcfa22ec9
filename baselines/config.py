"""Training configs: YAML files in ``configs/`` loaded into a typed dataclass that rejects unknown keys.

A config names the algorithm, the env (id and keyword arguments), the residual settings (or none), the fixed
observation scaling and the algorithm's hyperparameters, in the spirit of rl-zoo3's ``hyperparams/*.yml``::

    algo: sac
    env_id: TwoLinkTrackingResidual-v0
    env_kwargs: {reward_weights: [1.0, 1.0e-3]}
    residual: {base_controller: VUFSW, residual_scale: [10.0, 5.0], agent_period: 0.01}
    obs_scale: [0.1, 0.1, 1.0, ...]       # observation / obs_scale, element-wise, fixed
    n_timesteps: 2.0e+4
    eval_freq: 1000
    checkpoint_freq: 5000
    train_horizon: 20.0
    hyperparams: {learning_rate: 1.0e-3, policy_kwargs: {net_arch: [64, 64]}, ...}

PyYAML reads ``1e4`` as a string: numbers are converted explicitly and a bad one raises ``ValueError``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

__all__ = [
    "ALGO_NAMES",
    "CONFIG_DIR",
    "ResidualSettings",
    "TrainConfig",
    "default_config_path",
    "load_train_config",
    "packaged_config",
]

#: Algorithms that ``baselines`` trains (lower-case names, as on the command line).
ALGO_NAMES: tuple[str, ...] = ("ppo", "sac", "td3")
#: The repository's ``configs/`` folder.
CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"
PLAIN_ENV_ID = "TwoLinkTracking-v0"
RESIDUAL_ENV_ID = "TwoLinkTrackingResidual-v0"


def _number(where: str, value: Any, *, integer: bool = False, positive: bool = True) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{where} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where} must be a number, got {value!r}") from None
    if not math.isfinite(v) or (positive and v <= 0):
        raise ValueError(f"{where} must be finite{' and > 0' if positive else ''}, got {value!r}")
    if integer and v != int(v):
        raise ValueError(f"{where} must be a whole number, got {value!r}")
    return v


def _check_keys(where: str, values: Mapping[str, Any], cls: type) -> None:
    valid = [f.name for f in fields(cls)]
    unknown = [k for k in values if k not in valid]
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; valid keys are {valid}")


def _optional_scale(where: str, value: Any) -> float | None:
    if value is None:
        return None
    return _number(f"{where}.actor_init_scale", value)


def _observation_names(where: str, value: Any) -> tuple[str, ...] | None:
    if value is None:
        return None
    from afsmc_gym.envs.residual import RESIDUAL_OBS_NAMES

    if isinstance(value, str) or not isinstance(value, (list, tuple)) or not value:
        raise ValueError(f"{where}.observation must be a list of names among {list(RESIDUAL_OBS_NAMES)}, got {value!r}")
    bad = [v for v in value if v not in RESIDUAL_OBS_NAMES]
    if bad or len(set(value)) != len(value):
        raise ValueError(
            f"{where}.observation: unknown or repeated name(s) {bad or list(value)}; valid names are "
            f"{list(RESIDUAL_OBS_NAMES)}"
        )
    return tuple(str(v) for v in value)


def _reward(where: str, value: Any) -> dict[str, Any] | None:
    if value is None:
        return None
    from afsmc_gym.wrappers.residual_reward import IndexRewardWeights

    try:
        return IndexRewardWeights.from_mapping(value, where=f"{where}.reward").to_dict()
    except TypeError as exc:
        raise ValueError(str(exc)) from None


def _joint_weights(where: str, value: Any) -> tuple[float, float]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value, value)
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"{where} must be one number or two (one per joint), got {value!r}")
    pair = (_number(where, value[0], positive=False), _number(where, value[1], positive=False))
    if min(pair) < 0:
        raise ValueError(f"{where} must be >= 0 on each joint, got {value!r}")
    return pair


#: The env keyword arguments a config may set for its training envs alone (``train_env_kwargs``).
TRAIN_ONLY_ENV_KWARGS = ("init_noise", "param_noise")


@dataclass(frozen=True)
class ResidualSettings:
    """How the residual env wraps the base controller (see ``TwoLinkTrackingResidualEnv``)."""

    #: The inner-loop controller ("VUFSW"; "CSW" and "FSW" also work).
    base_controller: str = "VUFSW"
    #: Torque added per unit of action, N*m per joint: ``u = u_base + residual_scale * a``.
    residual_scale: tuple[float, float] = (10.0, 5.0)
    #: The agent's control period in s (the action is held over it; the plant and VUFSW step at 1 ms).
    agent_period: float = 0.01
    #: Zero the last layer of the actor at initialisation, so that the untrained residual is exactly 0.
    zero_init: bool = True
    #: Instead of zeroing it: scale the actor's output layer's initial weights by this factor (bias zeroed), a
    #: "small" init whose residual starts near, not at, 0. None: SB3's init (or zero with ``zero_init``).
    actor_init_scale: float | None = None
    #: The entries of the residual observation (names of ``RESIDUAL_OBS_NAMES``) the agent sees, in order; None: all
    #: 12 (``[e, de, s, u_base, y_d, dy_d]``). ``obs_scale`` stays the full 12-entry scaling.
    observation: tuple[str, ...] | None = None
    #: The training reward: per-joint weights ``{iae: [a1, a2], itae: [b1, b2], isv: [c1, c2]}`` of
    #: :class:`afsmc_gym.wrappers.residual_reward.IndexReward`, which replaces the env's reward in the training envs
    #: (None: the env's ``-(w_e dIAE + w_u dISV)/dt`` with ``env_kwargs.reward_weights``).
    reward: dict[str, Any] | None = None
    #: SAC / TD3: for the first this many agent steps the behaviour policy is the base alone plus Gaussian noise of
    #: ``base_warmup_noise`` (in units of ``residual_scale``), instead of SB3's uniform random actions before
    #: ``learning_starts``: the critics learn on data of the base before the actor moves (set ``actor_warmup``).
    base_warmup: int = 0
    #: Standard deviation of the warm-up's Gaussian action (in [-1, 1] units); 0 gives the base alone.
    base_warmup_noise: float = 0.1
    #: SAC / TD3: a LayerNorm after every hidden layer of the critics (Q networks and their targets).
    critic_layer_norm: bool = False
    #: Per-joint weights ``(p1, p2)`` of a penalty on the residual action, ``-(p1 a1^2 + p2 a2^2)`` added to every
    #: agent step's reward (``a`` in [-1, 1] units, clipped) in the training envs; (0, 0): none. A regulariser of
    #: the actor: the periodic evaluation that picks ``best_model.zip`` keeps the unshaped return.
    action_penalty: tuple[float, float] = (0.0, 0.0)
    #: Every training step's reward (index or env reward, and the action penalty) multiplied by this factor (> 0).
    reward_scale: float = 1.0

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], where: str = "residual") -> ResidualSettings:
        """Validated settings from a mapping; unknown keys raise ``ValueError``."""
        if not isinstance(values, Mapping):
            raise ValueError(f"{where} must be a mapping, got {values!r}")
        _check_keys(where, values, cls)
        d = dict(values)
        scale = d.get("residual_scale", cls.residual_scale)
        if isinstance(scale, (int, float)):
            scale = (scale, scale)
        if not isinstance(scale, (list, tuple)) or len(scale) != 2:
            raise ValueError(f"{where}.residual_scale must be two numbers, got {scale!r}")
        from afsmc_gym.vocabulary import canonical_name

        try:
            base = canonical_name(str(d.get("base_controller", cls.base_controller)))
        except ValueError as exc:
            raise ValueError(f"{where}.base_controller: {exc}") from None
        return cls(
            base_controller=base,
            residual_scale=(
                _number(f"{where}.residual_scale", scale[0], positive=False),
                _number(f"{where}.residual_scale", scale[1], positive=False),
            ),
            agent_period=_number(f"{where}.agent_period", d.get("agent_period", cls.agent_period)),
            zero_init=bool(d.get("zero_init", cls.zero_init)),
            actor_init_scale=_optional_scale(where, d.get("actor_init_scale")),
            observation=_observation_names(where, d.get("observation")),
            reward=_reward(where, d.get("reward")),
            base_warmup=int(_number(f"{where}.base_warmup", d.get("base_warmup", 0), integer=True, positive=False)),
            base_warmup_noise=_number(
                f"{where}.base_warmup_noise", d.get("base_warmup_noise", cls.base_warmup_noise), positive=False
            ),
            critic_layer_norm=bool(d.get("critic_layer_norm", cls.critic_layer_norm)),
            action_penalty=_joint_weights(f"{where}.action_penalty", d.get("action_penalty", cls.action_penalty)),
            reward_scale=_number(f"{where}.reward_scale", d.get("reward_scale", cls.reward_scale)),
        )

    @property
    def shapes_reward(self) -> bool:
        """Whether the action penalty or the reward scale changes the reward."""
        return any(self.action_penalty) or self.reward_scale != 1.0

    def env_kwargs(self) -> dict[str, Any]:
        """The residual env's keyword arguments that these settings fix."""
        return {
            "base_controller": self.base_controller,
            "residual_scale": list(self.residual_scale),
            "agent_period": self.agent_period,
        }


@dataclass(frozen=True)
class TrainConfig:
    """One training configuration (one YAML file of ``configs/``)."""

    #: "ppo", "sac" or "td3".
    algo: str
    #: "TwoLinkTracking-v0" (plain agent) or "TwoLinkTrackingResidual-v0" (residual agent).
    env_id: str = PLAIN_ENV_ID
    #: Keyword arguments of the env (the horizon is set per use: training, evaluation, scoring).
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    #: Residual settings; None for a plain agent.
    residual: ResidualSettings | None = None
    #: Fixed observation scaling: the agent sees ``observation / obs_scale`` (element-wise, float32).
    obs_scale: tuple[float, ...] | None = None
    #: Default training budget in agent steps (``--timesteps`` overrides it).
    n_timesteps: int = 20_000
    #: Evaluate (one deterministic 20 s episode on the paper's scenario) every this many agent steps.
    eval_freq: int = 1_000
    #: Save a checkpoint (without replay buffer) every this many agent steps.
    checkpoint_freq: int = 5_000
    #: Episode length in s during training (and, without a ``training`` section, of the periodic evaluation).
    train_horizon: float = 20.0
    #: Number of envs trained on in parallel (SB3's ``make_vec_env``, a ``DummyVecEnv``; rl-zoo3's ``n_envs``).
    n_envs: int = 1
    #: The training set-up of :class:`afsmc_gym.wrappers.TrackingTraining` (its keyword arguments: bounded reward,
    #: error band, randomised starts) applied to the training envs only; None trains on the env's own index reward.
    #: Scoring and the periodic paper-scenario evaluation never see it.
    training: dict[str, Any] | None = None
    #: Length in s of the periodic evaluation on the paper's scenario (the learning curves).
    eval_horizon: float = 20.0
    #: Validation episodes per evaluation on the training distribution (seeds ``10_000 + k``), whose mean return
    #: picks ``best_model.zip`` when a ``training`` or an ``actuator`` section is set (never the paper's scenario);
    #: 0, or neither section: the paper-scenario evaluation's return picks it.
    n_val_episodes: int = 3
    #: Agent steps during which the actor is frozen while the critics learn ("critic burn-in" of residual RL,
    #: Silver et al. 2018); a residual actor then stays exactly zero, i.e. VUFSW plus the exploration noise.
    actor_warmup: int = 0
    #: Keyword arguments of the SB3 algorithm (``policy_kwargs``, ``action_noise: {sigma: ...}``, ...).
    hyperparams: dict[str, Any] = field(default_factory=dict)
    #: Realistic actuators and plants for the training envs only (None: none): ranges of
    #: :class:`afsmc_gym.wrappers.RandomizedActuator` (``action_delay``, ``observation_delay`` in s, ``torque_noise``
    #: N*m, ``torque_tau`` s, ``q_noise`` rad, ``dq_noise`` rad/s, ``torque_noise_interval`` s) drawn per episode,
    #: and ``param_noise`` (the env's relative plant randomisation). Scoring never sees it.
    actuator: dict[str, Any] | None = None
    #: Keyword arguments of the env for the training envs only, among :data:`TRAIN_ONLY_ENV_KWARGS`: ``init_noise``
    #: (rad, rad/s: a uniform draw added to each component of the initial state per episode, randomised initial
    #: errors) and ``param_noise`` (the env's relative plant randomisation). The periodic paper-scenario evaluation
    #: that picks ``best_model.zip``, the agent spec (``agent.json``) and scoring never see them.
    train_env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.algo not in ALGO_NAMES:
            raise ValueError(f"algo must be one of {list(ALGO_NAMES)}, got {self.algo!r}")
        if self.env_id not in (PLAIN_ENV_ID, RESIDUAL_ENV_ID):
            raise ValueError(f"env_id must be {PLAIN_ENV_ID!r} or {RESIDUAL_ENV_ID!r}, got {self.env_id!r}")
        if (self.env_id == RESIDUAL_ENV_ID) != (self.residual is not None):
            raise ValueError(
                f"a residual section goes with env_id {RESIDUAL_ENV_ID!r} and only with it "
                f"(env_id={self.env_id!r}, residual={self.residual!r})"
            )
        if "horizon" in self.env_kwargs:
            raise ValueError("env_kwargs must not set horizon: it is set by train_horizon and by the scorer")
        unknown = [k for k in self.train_env_kwargs if k not in TRAIN_ONLY_ENV_KWARGS]
        if unknown:
            raise ValueError(
                f"train_env_kwargs: unknown key(s) {unknown}; valid keys are {list(TRAIN_ONLY_ENV_KWARGS)}"
            )
        for key, value in self.train_env_kwargs.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= float(value) < math.inf:
                raise ValueError(f"train_env_kwargs.{key} must be a finite number >= 0, got {value!r}")
            if key in self.env_kwargs:
                raise ValueError(
                    f"train_env_kwargs.{key}={value!r} and env_kwargs.{key}={self.env_kwargs[key]!r}: set it in one "
                    "place (env_kwargs: every env, the evaluation's too; train_env_kwargs: the training envs only)"
                )
        if "param_noise" in self.train_env_kwargs and self.actuator and "param_noise" in self.actuator:
            raise ValueError("param_noise is set in both train_env_kwargs and actuator: set it in one place")
        if self.training is not None and self.residual is not None:
            raise ValueError("a training section is for plain agents; a residual agent trains on the index reward")
        res = self.residual
        if res is not None:
            if res.zero_init and res.actor_init_scale is not None:
                raise ValueError(
                    f"residual.zero_init and residual.actor_init_scale={res.actor_init_scale} exclude each other: "
                    "set zero_init: false for a small init"
                )
            if self.algo == "ppo" and (res.base_warmup or res.critic_layer_norm):
                raise ValueError(
                    "residual.base_warmup and residual.critic_layer_norm are for SAC and TD3 (replay-buffer "
                    f"critics), not for {self.algo!r}"
                )

    @property
    def is_residual(self) -> bool:
        """Whether the agent is a residual on top of a base controller."""
        return self.residual is not None

    def label(self) -> str:
        """``SAC``, ``SAC-residual`` (on the published VUFSW) or ``SAC-residual-fit`` (on VUFSW-fit); on another
        base controller ``SAC-residual-<base>``; with an ``actuator`` section (trained on randomised plants and
        actuators) ``-robust`` appended: ``PPO-robust``, ``PPO-residual-fit-robust``."""
        robust = "-robust" if self.actuator else ""
        if self.residual is None:
            return self.algo.upper() + robust
        base = self.residual.base_controller
        suffix = {"VUFSW": "", "VUFSW-fit": "-fit"}.get(base, f"-{base.lower()}")
        return f"{self.algo.upper()}-residual{suffix}{robust}"

    def to_dict(self) -> dict[str, Any]:
        """Plain YAML-ready values."""
        d = asdict(self)
        d["obs_scale"] = None if self.obs_scale is None else list(self.obs_scale)
        if self.residual is not None:
            obs = self.residual.observation
            d["residual"] = {
                **asdict(self.residual),
                "residual_scale": list(self.residual.residual_scale),
                "observation": None if obs is None else list(obs),
                "action_penalty": list(self.residual.action_penalty),
            }
        return d

    @classmethod
    def from_dict(cls, values: Mapping[str, Any], where: str = "config") -> TrainConfig:
        """Validated config from a mapping; unknown keys and bad values raise ``ValueError`` naming them."""
        if not isinstance(values, Mapping):
            raise ValueError(f"{where}: the top level must be a mapping, got {type(values).__name__}")
        _check_keys(where, values, cls)
        d = dict(values)
        if "algo" not in d:
            raise ValueError(f"{where}: missing key 'algo' (one of {list(ALGO_NAMES)})")
        residual = d.get("residual")
        env_kwargs = d.get("env_kwargs") or {}
        hyper = d.get("hyperparams") or {}
        train_kwargs = d.get("train_env_kwargs") or {}
        for key, val in (("env_kwargs", env_kwargs), ("hyperparams", hyper), ("train_env_kwargs", train_kwargs)):
            if not isinstance(val, Mapping):
                raise ValueError(f"{where}.{key} must be a mapping, got {val!r}")
        training = d.get("training")
        if training is not None:
            if not isinstance(training, Mapping):
                raise ValueError(f"{where}.training must be a mapping of TrackingTraining arguments, got {training!r}")
            from afsmc_gym.wrappers import TrackingTraining

            valid = [k for k in TrackingTraining.__init__.__kwdefaults__ or {}]
            unknown = [k for k in training if k not in valid]
            if unknown:
                raise ValueError(f"{where}.training: unknown key(s) {unknown}; valid keys are {valid}")
        actuator = d.get("actuator")
        if actuator is not None:
            from afsmc_gym.wrappers.actuator import RANDOMIZED_SETTINGS

            valid_act = [*RANDOMIZED_SETTINGS, "torque_noise_interval", "param_noise"]
            if not isinstance(actuator, Mapping) or [k for k in actuator if k not in valid_act]:
                raise ValueError(f"{where}.actuator must be a mapping with keys among {valid_act}, got {actuator!r}")
        scale = d.get("obs_scale")
        if scale is not None:
            if not isinstance(scale, (list, tuple)) or not scale:
                raise ValueError(f"{where}.obs_scale must be a list of positive numbers, got {scale!r}")
            scale = tuple(_number(f"{where}.obs_scale", v) for v in scale)
        try:
            return cls(
                algo=str(d["algo"]).lower(),
                env_id=str(d.get("env_id", PLAIN_ENV_ID)),
                env_kwargs=dict(env_kwargs),
                residual=None if residual is None else ResidualSettings.from_dict(residual, where=f"{where}.residual"),
                obs_scale=scale,
                n_timesteps=int(_number(f"{where}.n_timesteps", d.get("n_timesteps", 20_000), integer=True)),
                eval_freq=int(_number(f"{where}.eval_freq", d.get("eval_freq", 1_000), integer=True)),
                checkpoint_freq=int(_number(f"{where}.checkpoint_freq", d.get("checkpoint_freq", 5_000), integer=True)),
                train_horizon=_number(f"{where}.train_horizon", d.get("train_horizon", 20.0)),
                n_envs=int(_number(f"{where}.n_envs", d.get("n_envs", 1), integer=True)),
                training=None if training is None else dict(training),
                eval_horizon=_number(f"{where}.eval_horizon", d.get("eval_horizon", 20.0)),
                n_val_episodes=int(
                    _number(f"{where}.n_val_episodes", d.get("n_val_episodes", 3), integer=True, positive=False)
                ),
                actor_warmup=int(
                    _number(f"{where}.actor_warmup", d.get("actor_warmup", 0), integer=True, positive=False)
                ),
                hyperparams=dict(hyper),
                actuator=None if actuator is None else dict(actuator),
                train_env_kwargs=dict(train_kwargs),
            )
        except ValueError as exc:
            msg = str(exc)
            raise ValueError(msg if msg.startswith(where) else f"{where}: {msg}") from None

    def replace(self, **changes: Any) -> TrainConfig:
        """A validated copy with some fields changed."""
        d = self.to_dict()
        d.update(changes)
        return TrainConfig.from_dict(d)


def load_train_config(path: str | Path) -> TrainConfig:
    """Read a training config (YAML). A missing file raises ``FileNotFoundError``, a bad one ``ValueError``.

    Extra keys written by the training command beside the config proper (``run``: seed, command line,
    versions, ...) are ignored here; everything else must be a :class:`TrainConfig` field.
    """
    from afsmc_gym.validation import read_yaml

    path = Path(path)
    data = read_yaml(path, "training config")  # a malformed file names its line
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: the top level must be a mapping, got {type(data).__name__}")
    data = {k: v for k, v in data.items() if k != "run"}
    return TrainConfig.from_dict(data, where=str(path))


def default_config_path(algo: str, residual: str | None = None) -> Path:
    """``configs/<algo>.yaml``; for a residual agent ``configs/<algo>_residual.yaml``, or on the fitted preset
    ``configs/<algo>_residual_fit.yaml`` where that file exists (the set-up made for the VUFSW-fit base). From the
    clone's ``configs/`` if there is one, else the copy packaged in ``afsmc_gym/data/configs/`` (an installed
    wheel; ``configs/`` in the repository is a link to it)."""
    names = [f"{algo.lower()}.yaml"]
    if residual:
        names = [f"{algo.lower()}_residual.yaml"]
        if residual.lower() == "vufsw-fit":
            names.insert(0, f"{algo.lower()}_residual_fit.yaml")
    for name in names:
        if (CONFIG_DIR / name).is_file():
            return CONFIG_DIR / name
    for name in names:
        packaged = packaged_config(name)
        if packaged.is_file():
            return packaged
    return CONFIG_DIR / names[-1]


def packaged_config(name: str) -> Path:
    """The packaged copy of ``configs/<name>``, read through :mod:`importlib.resources`."""
    from importlib import resources

    return Path(str(resources.files("afsmc_gym").joinpath("data", "configs", name)))
