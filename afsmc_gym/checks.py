"""Checks that the command-line tools run on their input before any work starts, each naming what is wrong.

- :func:`read_yaml`: a YAML file, or ``FileNotFoundError`` / ``ValueError`` naming the file, the line and the
  column of a syntax error (not the parser's traceback).
- :func:`check_output_dir`: an output folder that exists as a folder or can be made, and can be written to
  (checked by writing a probe file, which also works for root, for whom permission bits say nothing).
- :func:`check_input_dir`: a folder that must exist.
- :func:`cleanup_on_failure`: remove a folder that a failed command made, so that no half-made folder stays.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

__all__ = ["CLI_ERRORS", "check_input_dir", "check_output_dir", "cleanup_on_failure", "read_yaml"]

#: The exceptions that bad input raises: the commands print them as ``<prog>: error: ...`` and exit 2.
CLI_ERRORS = (
    ValueError,
    TypeError,
    FileNotFoundError,
    FileExistsError,
    NotADirectoryError,
    PermissionError,
    ImportError,
)


def read_yaml(path: str | Path, what: str = "YAML file") -> Any:
    """The content of the YAML file ``path`` (``what`` names it in errors: "robustness config", ...).

    A missing file raises ``FileNotFoundError``; a malformed one ``ValueError`` with the file, line and
    column, e.g. ``configs/x.yaml, line 3, column 9: not valid YAML: mapping values are not allowed here``.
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
        return yaml.safe_load(text)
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
