"""The paper's three controllers as fixed policies with SB3's predict protocol.

- :class:`CSWController`: DAFSMC with classical switching (ref. [21], the comparison controller).
- :class:`FSWController`: DAFSMC with a fuzzy switching term, laws (4.13), (4.18).
- :class:`VUFSWController`: DAFSMC with a variable-universe fuzzy switching term, laws (4.24), (4.29).

:func:`make_controller` builds one by name.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from afsmc_gym.config import CONFIG_CLASSES, ControllerConfig, base_controller_name, config_from_dict, default_config
from afsmc_gym.controllers.base import (
    DEFAULT_DT,
    ControllerHistory,
    FuzzySMCController,
    sliding_surface,
)
from afsmc_gym.controllers.csw import CSWController
from afsmc_gym.controllers.fsw import FSWController
from afsmc_gym.controllers.vufsw import VUFSWController

__all__ = [
    "CONTROLLERS",
    "CSWController",
    "ControllerHistory",
    "FSWController",
    "FuzzySMCController",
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


def make_controller(
    name: str,
    config: ControllerConfig | Mapping[str, Any] | None = None,
    *,
    dt: float = DEFAULT_DT,
    record: bool = False,
    history: ControllerHistory | None = None,
    num_envs: int | None = None,
    **overrides: Any,
) -> FuzzySMCController:
    """Build the controller ``name`` ("CSW", "FSW", "VUFSW" or the preset "VUFSW-fit", case-insensitive).

    ``config`` is that controller's config object, a mapping of fields (overrides of its defaults), or None (its
    defaults: the paper's section 5, or the preset's values for "VUFSW-fit"); ``overrides`` replace single fields
    (``make_controller("vufsw", M=(5.0, 5.0))``). Unknown names or keys raise ``ValueError`` listing the valid
    ones. ``dt`` is the step (s) of the adaptation laws: the control period of the env the controller runs in
    (default 1 ms, the paper's). ``record=True`` (or a ``history``) records internals per step.
    """
    key = base_controller_name(name)
    cls = CONFIG_CLASSES[key]
    if config is None:
        cfg: ControllerConfig = default_config(name)
    elif isinstance(config, ControllerConfig):
        if not isinstance(config, cls):
            raise ValueError(f"controller {name} needs a {cls.__name__}, got a {type(config).__name__}")
        cfg = config
    elif isinstance(config, Mapping):
        cfg = config_from_dict(name, config)
    else:
        raise ValueError(f"config must be a {cls.__name__}, a mapping or None, got {config!r}")
    if overrides:
        cfg = cfg.replace(**overrides)
    return CONTROLLERS[key](cfg, dt=dt, record=record, history=history, num_envs=num_envs)  # type: ignore[arg-type]
