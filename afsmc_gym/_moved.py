"""Old module paths kept for one minor version: each is the new module itself, under its old name, with a
``DeprecationWarning`` (CHANGELOG.md lists them)."""

from __future__ import annotations

import importlib
import sys
import warnings


def alias(old: str, new: str) -> None:
    """Make the module ``old`` (being imported) the module ``new``, warning once that it moved."""
    warnings.warn(f"{old} moved to {new}; the old path goes in afsmc-gym 0.7", DeprecationWarning, stacklevel=3)
    sys.modules[old] = importlib.import_module(new)
