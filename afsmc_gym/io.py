"""Files: strict JSON written atomically, beside :func:`~afsmc_gym.vocabulary.atomic_write` (re-exported here),
through which every file the package writes goes."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import IO, Any

from afsmc_gym.vocabulary import atomic_write

__all__ = ["atomic_write", "strict", "write_json"]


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
