"""Files: atomic writes, strict JSON, YAML reading that names file and line, and a lock on an output folder.

- :func:`atomic_write` (defined in :mod:`afsmc_gym.vocabulary`, re-exported here): every file the package
  writes goes through it; :func:`write_json` writes strict JSON through it (:func:`strict`: ``null`` for a
  number that does not exist).
- :func:`read_yaml` (defined in :mod:`afsmc_gym.validation`): a YAML file, or an error naming its file and line.
- :func:`folder_lock`: a context manager that holds an output folder for one run, so that two runs writing to
  the same folder at once do not mix their files: the second one is refused with :class:`FolderInUseError`
  naming the folder and the process that holds it.

The lock is an advisory ``fcntl.flock`` on a file ``.afsmc-gym.lock`` inside the folder (the operating system
releases it when the holding process ends, so a killed run leaves no stale lock behind); the file is removed
when the lock is released. Where ``fcntl`` does not exist (Windows) the file itself is the lock, created
exclusively, and a lock file whose process is no longer alive is taken over.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from afsmc_gym.validation import read_yaml
from afsmc_gym.vocabulary import atomic_write

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOCK_NAME", "FolderInUseError", "atomic_write", "folder_lock", "read_yaml", "strict", "write_json"]


def strict(data: Any) -> Any:
    """A copy of ``data`` (nested dicts, lists, tuples, numbers) with every non-finite float replaced by
    ``None``, so that ``json.dumps(..., allow_nan=False)`` works: ``null`` is a number that does not exist."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: strict(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [strict(v) for v in data]
    return data


def write_json(path: str | Path, data: Any) -> Path:
    """``data`` as indented strict JSON, atomically: a non-finite number raises ``ValueError`` before anything
    is written (pass the data through :func:`strict` to write ``null`` for it)."""

    def dump(fh: IO[Any]) -> None:
        json.dump(data, fh, indent=2, allow_nan=False)
        fh.write("\n")

    return atomic_write(path, dump)


#: The lock file :func:`folder_lock` keeps inside a folder while a run writes there.
LOCK_NAME = ".afsmc-gym.lock"


class FolderInUseError(FileExistsError):
    """An output folder is held by another run (a ``FileExistsError``, so the commands report it as bad input)."""


def _holder(lock: Path) -> str:
    try:
        text = lock.read_text(encoding="utf-8").strip()
    except OSError:
        return "another process"
    return text or "another process"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextlib.contextmanager
def folder_lock(folder: str | Path, *, what: str = "output folder") -> Iterator[Path]:
    """Hold ``folder`` (made if missing) for the ``with`` body; another holder raises :class:`FolderInUseError`.

    The refusal comes at once (no waiting), with the folder and the holder's process id and command, e.g.
    ``output folder 'docs' is in use by another run (pid 4242: afsmc-gym leaderboard); wait for it to end or
    choose another folder``. The same process may not take the same folder twice either (two writers in one
    process mix files just the same).
    """
    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    lock = path / LOCK_NAME
    label = f"{what} {str(folder)!r}"
    me = f"pid {os.getpid()}"
    if fcntl is None:  # pragma: no cover - Windows
        yield from _exclusive_file_lock(lock, label, me)
        return
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderInUseError(
                f"{label} is in use by another run ({_holder(lock)}); wait for it to end or choose another folder"
            ) from None
        # the holder before us may have removed the file after we opened it: then our lock is on a dead inode
        try:
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{me}: {_command()}\n".encode())
        yield path
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def _command() -> str:
    import sys

    argv = [Path(sys.argv[0]).name, *sys.argv[1:]] if sys.argv and sys.argv[0] else []
    return " ".join(argv) or "python"


def _exclusive_file_lock(lock: Path, label: str, me: str) -> Iterator[Path]:  # pragma: no cover - Windows
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            break
        except FileExistsError:
            holder = _holder(lock)
            pid = holder.split(":")[0].removeprefix("pid ").strip()
            if pid.isdigit() and not _pid_alive(int(pid)):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(lock)
                continue
            raise FolderInUseError(
                f"{label} is in use by another run ({holder}); wait for it to end or choose another folder"
            ) from None
    else:
        raise FolderInUseError(f"{label} is in use by another run ({_holder(lock)})")
    try:
        os.write(fd, f"{me}: {_command()}\n".encode())
        os.close(fd)
        yield lock.parent
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)
