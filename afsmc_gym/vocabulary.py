"""The names every part of the benchmark speaks in, defined once: controllers, joints, indices, and the
atomic file write.

This module imports nothing from the rest of the package, so that any module (the env, the harness, the
robustness and leaderboard runners, the training package ``baselines``) can import it without a cycle.

- :data:`CONTROLLER_NAMES`: the controller policies in table order, the paper's three (section 5) and then the
  presets; :func:`canonical_name` spells one canonically, case-insensitively. The configurations behind the
  names live in :mod:`afsmc_gym.config` (``CONFIG_CLASSES`` for :data:`PAPER_CONTROLLERS`, ``PRESETS`` for
  :data:`PRESET_NAMES`). :data:`REFERENCE_NAMES` are the model-based references (PD, computed torque, NMPC),
  accepted by name too (:data:`KNOWN_CONTROLLER_NAMES`); :data:`ORACLE_NAMES` are never ranked.
- :data:`JOINTS` and :data:`INDICES`: the keys of every table of indices (``results.json``, the training
  evaluations, the robustness runs).
- The predict protocol (``PolicyPredictor``) and the agent protocols are in :mod:`afsmc_gym.typing`.
- :func:`atomic_write`: every file the package writes goes through it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

__all__ = [
    "CONTROLLER_NAMES",
    "INDICES",
    "JOINTS",
    "KNOWN_CONTROLLER_NAMES",
    "ORACLE_NAMES",
    "PAPER_CONTROLLERS",
    "PRESET_NAMES",
    "REFERENCE_NAMES",
    "atomic_write",
    "canonical_name",
]

#: The paper's controllers (section 5), in table order; each has a config class in ``afsmc_gym.config``.
PAPER_CONTROLLERS: tuple[str, ...] = ("CSW", "FSW", "VUFSW")
#: Named configurations of a paper controller (``afsmc_gym.config.PRESETS``): "VUFSW-fit" is VUFSW with the
#: bound on beta fitted to Tables 2-3.
PRESET_NAMES: tuple[str, ...] = ("VUFSW-fit",)
#: Every controller policy name, in table order: the paper's three, then the presets (the default evaluation).
CONTROLLER_NAMES: tuple[str, ...] = (*PAPER_CONTROLLERS, *PRESET_NAMES)
#: The model-based references beside the paper's controllers (``afsmc_gym.config.REFERENCE_CONFIG_CLASSES``,
#: ``REFERENCE_PRESETS``): joint-space PD, computed torque with the nominal model and its plain form, nonlinear MPC
#: and its plain form, and the computed torque that knows the true plant and previews the disturbance.
REFERENCE_NAMES: tuple[str, ...] = ("PD", "CTC", "CTC-plain", "NMPC", "NMPC-plain", "CTC-oracle")
#: References that know what no controller may know (the scenario's plant, the disturbance ahead): labelled
#: everywhere as references, never ranked.
ORACLE_NAMES: tuple[str, ...] = ("CTC-oracle",)
#: Every name :func:`canonical_name` accepts: the controllers, then the references.
KNOWN_CONTROLLER_NAMES: tuple[str, ...] = (*CONTROLLER_NAMES, *REFERENCE_NAMES)

#: Joint keys of the tables ("rod1" is joint 1).
JOINTS: tuple[str, str] = ("rod1", "rod2")
#: Index keys, in the paper's column order: IAE_i = int |e_i| dt, ITAE_i = int t |e_i| dt, ISV_i = int u_i^2 dt.
INDICES: tuple[str, str, str] = ("IAE", "ITAE", "ISV")


def canonical_name(name: object, what: str = "controller") -> str:
    """The canonical spelling of a controller policy name ("vufsw-FIT" -> "VUFSW-fit").

    A name that is not a string, or not one of :data:`KNOWN_CONTROLLER_NAMES` (case-insensitive), raises ``ValueError``
    listing the valid ones; ``what`` names the thing in the message ("controller", "policy").
    """
    if not isinstance(name, str):
        raise ValueError(f"a {what} name must be a string, got {name!r}")
    for key in KNOWN_CONTROLLER_NAMES:
        if key.lower() == name.lower():
            return key
    raise ValueError(
        f"unknown {what} {name!r}; valid names are {list(CONTROLLER_NAMES)} or a reference {list(REFERENCE_NAMES)} "
        "(case-insensitive)"
    )


def atomic_write(path: str | Path, write: Callable[[IO[Any]], object], *, binary: bool = False) -> Path:
    """Call ``write(fh)`` on a temporary file beside ``path``, then move it onto ``path`` (:func:`os.replace`).

    A failure (or a reader) never sees a half-written file: if ``write`` raises, the temporary file is removed
    and ``path`` is left as it was. Text files are UTF-8 with the newlines as written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        fh: IO[Any] = os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8", newline="")
        with fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path
