"""Checks that the command-line tools run on their input before any work starts, each naming what is wrong.

- :func:`read_yaml`: a YAML file, or ``FileNotFoundError`` / ``ValueError`` naming the file, the line and the
  column of a syntax error (not the parser's traceback).
- :func:`check_output_dir`: an output folder that exists as a folder or can be made, and can be written to
  (checked by writing a probe file, which also works for root, for whom permission bits say nothing).
- :func:`check_input_dir`: a folder that must exist.
- :func:`cleanup_on_failure`: remove a folder that a failed command made, so that no half-made folder stays.

And the checks that the configs, the envs and the wrappers share, so that each rule is written once:

- :func:`check_number`: a real number (or an integer) from a config value or a keyword argument, with the sign,
  finiteness and string rules of the caller as parameters; ``TypeError`` (or the caller's exception) for a value
  of the wrong type, ``ValueError`` for a bad value, both naming the value and what was expected.
- :func:`action_pair`: a single env's action of two values as two finite Python floats (with a fast path for a float
  array of shape ``(2,)``), or ``TypeError`` / ``ValueError`` naming the action and what was expected.
- :func:`whole_steps`: a duration as a whole number of periods (a horizon in control periods, an agent period in
  plant steps, a delay in control periods), or ``ValueError`` naming the duration, the period and the minimum;
  :func:`is_whole_multiple` is its test, for callers that warn instead of raising.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = [
    "CLI_ERRORS",
    "WHOLE_TOLERANCE",
    "action_pair",
    "check_input_dir",
    "check_number",
    "check_output_dir",
    "cleanup_on_failure",
    "is_whole_multiple",
    "read_yaml",
    "whole_steps",
]

#: The exceptions that bad input raises: the commands print them as ``<prog>: error: ...`` and exit 2.
CLI_ERRORS = (
    ValueError,
    TypeError,
    FileNotFoundError,
    FileExistsError,
    NotADirectoryError,
    PermissionError,
    ImportError,
    ConnectionError,  # e.g. no Ray head at --address (afsmc_gym.distributed.check_address)
)


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, except that a key written twice in one mapping is an error (PyYAML keeps the last
    one silently), reported at the second one with the line of the first."""

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)
            seen: dict[Any, yaml.Node] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=deep)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: PyYAML's own error follows
                    continue
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        None,
                        None,
                        f"duplicate key {key!r} (first on line {first.start_mark.line + 1})",
                        key_node.start_mark,
                    )
                seen[key] = key_node
        return super().construct_mapping(node, deep=deep)  # type: ignore[arg-type]


def read_yaml(path: str | Path, what: str = "YAML file") -> Any:
    """The content of the YAML file ``path`` (``what`` names it in errors: "robustness config", ...).

    A missing file raises ``FileNotFoundError``; a malformed one ``ValueError`` with the file, line and
    column, e.g. ``configs/x.yaml, line 3, column 9: not valid YAML: mapping values are not allowed here``; so
    does a key written twice in one mapping (``duplicate key 'eta' (first on line 2)``), which PyYAML would
    merge silently, keeping the last.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{what} not found: {p}")
    if not p.is_file():
        raise ValueError(f"{what} {p} is not a file")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{p}: not a text file in UTF-8 ({exc.reason} at byte {exc.start})") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader that refuses duplicate keys
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{p}, line {mark.line + 1}, column {mark.column + 1}" if mark is not None else str(p)
        problem = exc.problem or exc.context or "syntax error"
        raise ValueError(f"{where}: not valid YAML: {problem}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{p}: not valid YAML: {exc}") from None


def check_output_dir(path: str | Path, option: str = "--out") -> Path:
    """Check, without creating anything, that ``path`` can receive output files.

    It must be a folder, or not exist yet with its nearest existing ancestor a folder (the missing folders
    are made when the first file is written); the folder (or that ancestor) must be writable. Each failure
    raises an error that names ``option`` and the path: ``NotADirectoryError`` if it (or an ancestor) is a
    file, ``PermissionError`` if nothing can be written there.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise NotADirectoryError(f"{option} {str(path)!r} exists and is not a folder")
    probe_dir = p
    while not probe_dir.exists():
        parent = probe_dir.parent
        if parent == probe_dir:
            break
        probe_dir = parent
    if probe_dir.exists() and not probe_dir.is_dir():
        raise NotADirectoryError(f"{option} {str(path)!r}: {str(probe_dir)!r} is a file, not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".afsmc-write-probe.", dir=probe_dir)
    except OSError as exc:
        detail = "" if probe_dir == p else f" (its nearest existing folder {str(probe_dir)!r} is not writable)"
        raise PermissionError(f"{option} {str(path)!r} is not writable{detail}: {exc.strerror}") from None
    os.close(fd)
    os.unlink(probe)
    return p


def check_input_dir(path: str | Path, option: str) -> Path:
    """``path`` as a folder that exists, or ``FileNotFoundError`` / ``NotADirectoryError`` naming ``option``."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{option} {str(path)!r} does not exist (looked in {p.resolve()})")
    if not p.is_dir():
        raise NotADirectoryError(f"{option} {str(path)!r} is not a folder")
    return p


@contextlib.contextmanager
def cleanup_on_failure(path: str | Path) -> Iterator[Path]:
    """Run the ``with`` body; if it raises an ``Exception`` and ``path`` did not exist before it, remove
    ``path`` and the folders above it that did not exist either (the body made them) before the exception
    propagates. A ``KeyboardInterrupt`` keeps it
    (a user who stops a long run keeps what it saved)."""
    p = Path(path)
    top = None  # the outermost folder of path that does not exist yet: the body may make it and its children
    probe = p.absolute()
    while not probe.exists():
        top = probe
        if probe.parent == probe:
            break
        probe = probe.parent
    try:
        yield p
    except Exception:
        if top is not None and top.is_dir():
            shutil.rmtree(top, ignore_errors=True)
        raise


# ---------------------------------------------------------------------- numbers and whole numbers of steps
#: Relative tolerance of :func:`is_whole_multiple`: ``t / p`` is whole if within ``1e-9 * max(1, |t / p|)`` of
#: an integer (the rounding of ``t / p`` grows with the quotient, so an absolute bound would reject long horizons).
WHOLE_TOLERANCE = 1e-9


def check_number(
    value: Any,
    name: str,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    minimum: float | None = None,
    finite: bool = True,
    integer: bool = False,
    whole_floats: bool = False,
    allow_str: bool = True,
    type_error: type[Exception] = TypeError,
) -> Any:
    """``value`` as a ``float`` (an ``int`` with ``integer=True``), checked; ``name`` names it in the errors.

    A value of the wrong type (a bool, ``None``, a list, a non-numeric string; a float with ``integer=True``
    unless ``whole_floats`` and it is whole) raises ``type_error`` (``TypeError``; the controller and
    robustness configs pass ``ValueError``), e.g. ``max_torque must be a real number, got [1, 2]``. A bad value
    raises ``ValueError`` naming the rule it breaks: ``dt must be > 0, got 0.0`` (``positive``),
    ``gamma must be >= 0, got -1.0`` (``nonnegative``), ``seed must be an integer >= 0, got -1`` (``minimum``),
    ``k0 must be finite, got nan`` (``finite``, the default). ``allow_str`` reads numeric strings as numbers
    (PyYAML reads ``1e-3`` as a string); without it a string is of the wrong type.
    """
    kind = "an integer" if integer else "a real number"
    if isinstance(value, (bool, np.bool_)) or (isinstance(value, (str, bytes)) and not allow_str):
        raise type_error(f"{name} must be {kind}, got {value!r}")
    if integer and isinstance(value, (int, np.integer)):
        out: Any = int(value)
    else:
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise type_error(f"{name} must be {kind}, got {value!r}") from None
        if integer:
            if not (whole_floats and x.is_integer()):
                raise type_error(f"{name} must be {kind}, got {value!r}")
            out = int(x)
        else:
            out = x
    if finite and not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    prefix = "an integer " if integer else ""
    if positive and not out > 0:
        raise ValueError(f"{name} must be {prefix}> 0, got {value!r}")
    if nonnegative and not out >= 0:
        raise ValueError(f"{name} must be {prefix}>= 0, got {value!r}")
    if minimum is not None and not out >= minimum:
        raise ValueError(f"{name} must be {prefix}>= {minimum}, got {value!r}")
    return out


def is_whole_multiple(duration: float, period: float) -> bool:
    """Whether ``duration / period`` is a whole number, to :data:`WHOLE_TOLERANCE` relative to the quotient."""
    n = duration / period
    return abs(n - round(n)) <= WHOLE_TOLERANCE * max(1.0, abs(n))


def whole_steps(duration: float, period: float, *, what: str, unit: str = "control periods", minimum: int = 1) -> int:
    """``duration`` (s) as the whole number ``>= minimum`` of periods of ``period`` s that it is.

    ``what`` names the duration ("horizon", "agent_period", "action delay") and ``unit`` the periods ("control
    periods", "plant steps"): otherwise ``ValueError``, e.g. ``horizon (0.0105 s) must be a whole number of
    control periods (0.001 s), at least 1; it is 10.5 of them``. Whole is :func:`is_whole_multiple`.
    """
    n = duration / period
    k = round(n)
    if k < minimum or not is_whole_multiple(duration, period):
        raise ValueError(
            f"{what} ({duration!r} s) must be a whole number of {unit} ({period!r} s), at least {minimum}; "
            f"it is {n:.10g} of them"
        )
    return int(k)


def action_pair(action: Any, expected: str) -> tuple[float, float]:
    """``action`` as two finite Python floats: a float array of shape ``(2,)`` read as it is (the single envs' step,
    where a numpy conversion would cost more than the arithmetic), anything else converted to float64 first.
    ``TypeError`` if it does not convert, ``ValueError`` for another shape or a non-finite value, each naming the
    action and ``expected`` (e.g. ``"2 torques [u1, u2] in N*m"``)."""
    if type(action) is np.ndarray and action.shape == (2,) and action.dtype.kind == "f":
        a1, a2 = action.tolist()
    else:
        try:
            arr = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"action must be an array of {expected}, got {action!r}") from None
        if arr.shape != (2,):
            raise ValueError(f"action must have shape (2,), {expected}; got shape {arr.shape}: {action!r}")
        a1, a2 = float(arr[0]), float(arr[1])
    if not (math.isfinite(a1) and math.isfinite(a2)):
        raise ValueError(f"action must be finite, {expected}; got {[a1, a2]}")
    return a1, a2
