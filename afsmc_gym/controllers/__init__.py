"""The paper's three controllers and the model-based references as fixed policies with SB3's predict protocol.

- :class:`CSWController`: DAFSMC with classical switching (ref. [21], the comparison controller).
- :class:`FSWController`: DAFSMC with a fuzzy switching term, laws (4.13), (4.18).
- :class:`VUFSWController`: DAFSMC with a variable-universe fuzzy switching term, laws (4.24), (4.29).
- The references (:mod:`afsmc_gym.controllers.references`, :mod:`afsmc_gym.controllers.nmpc`): ``PD``, ``CTC``
  (and ``CTC-plain``), ``NMPC`` (and ``NMPC-plain``, the optional extra ``[mpc]``), and ``CTC-oracle``, which is
  not a fair entry (``fair = False``: it is built from the env it runs in).

:func:`make_controller` builds any of them by name.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from afsmc_gym.config import (
    CONFIG_CLASSES,
    ConfigBase,
    base_controller_name,
    config_class,
    config_from_dict,
    default_config,
)
from afsmc_gym.controllers.base import (
    DEFAULT_DT,
    ControllerHistory,
    FuzzySMCController,
    sliding_surface,
)
from afsmc_gym.controllers.csw import CSWController
from afsmc_gym.controllers.fsw import FSWController
from afsmc_gym.controllers.references import CTCController, CTCOracleController, KernelReference, PDController
from afsmc_gym.controllers.vufsw import VUFSWController

__all__ = [
    "COMPILED_CONTROLLER_TYPES",
    "CONTROLLERS",
    "REFERENCE_CONTROLLERS",
    "CSWController",
    "CTCController",
    "CTCOracleController",
    "ControllerHistory",
    "FSWController",
    "FuzzySMCController",
    "KernelReference",
    "PDController",
    "VUFSWController",
    "make_controller",
    "sliding_surface",
]

#: Controller classes by canonical name.
CONTROLLERS: dict[str, type[FuzzySMCController]] = {
    "CSW": CSWController,
    "FSW": FSWController,
    "VUFSW": VUFSWController,
}
#: The references' classes by canonical name ("NMPC" is imported when built: it needs the extra ``[mpc]``).
REFERENCE_CONTROLLERS: dict[str, type[Any]] = {
    "PD": PDController,
    "CTC": CTCController,
    "CTC-oracle": CTCOracleController,
}
#: The classes whose instances run in the compiled closed loop (a ``kind`` and a ``kernel_state()``).
COMPILED_CONTROLLER_TYPES: tuple[type[Any], ...] = (FuzzySMCController, KernelReference)


def _reference_class(key: str) -> type[Any]:
    if key == "NMPC":
        from afsmc_gym.controllers.nmpc import NMPCController

        return NMPCController
    return REFERENCE_CONTROLLERS[key]


def make_controller(
    name: str,
    config: ConfigBase | Mapping[str, Any] | None = None,
    *,
    dt: float = DEFAULT_DT,
    record: bool = False,
    history: ControllerHistory | None = None,
    num_envs: int | None = None,
    env: gym.Env[Any, Any] | None = None,
    **overrides: Any,
) -> Any:
    """Build the controller ``name`` (case-insensitive): "CSW", "FSW", "VUFSW", the preset "VUFSW-fit", or a
    reference: "PD", "CTC", "CTC-plain", "NMPC", "NMPC-plain", "CTC-oracle".

    ``config`` is that controller's config object, a mapping of fields (overrides of its defaults), or None (its
    defaults: the paper's section 5, or the preset's values); ``overrides`` replace single fields
    (``make_controller("vufsw", M=(5.0, 5.0))``, ``make_controller("CTC", wn=20.0)``). Unknown names or keys
    raise ``ValueError`` listing the valid ones. ``dt`` is the control period (s) of the env the controller runs
    in (default 1 ms, the paper's). ``record=True`` (or a ``history``) records internals per step. ``env`` is
    the env the oracle "CTC-oracle" reads (its plant and disturbance) and only that one takes it: a fair
    controller given an env raises ``ValueError``. "NMPC" needs CasADi (``pip install -e '.[mpc]'``).
    """
    key = base_controller_name(name)
    cls = config_class(key)
    if config is None:
        cfg: Any = default_config(name)
    elif isinstance(config, ConfigBase):
        if not isinstance(config, cls):
            raise ValueError(f"controller {name} needs a {cls.__name__}, got a {type(config).__name__}")
        cfg = config
    elif isinstance(config, Mapping):
        cfg = config_from_dict(name, config)
    else:
        raise ValueError(f"config must be a {cls.__name__}, a mapping or None, got {config!r}")
    if overrides:
        cfg = cfg.replace(**overrides)
    if key == "CTC-oracle":
        return CTCOracleController(cfg, env=env, dt=dt, record=record, history=history, num_envs=num_envs)
    if env is not None:
        raise ValueError(
            f"controller {name} sees only the observation: it takes no env (only CTC-oracle, which is not a fair "
            "entry, is built from the env it reads)"
        )
    if key in CONFIG_CLASSES:
        return CONTROLLERS[key](cfg, dt=dt, record=record, history=history, num_envs=num_envs)
    return _reference_class(key)(cfg, dt=dt, record=record, history=history, num_envs=num_envs)
