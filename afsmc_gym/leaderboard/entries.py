"""Leaderboard entries: a folder ``leaderboard/entries/<name>/`` with ``entry.yaml`` and a short ``README.md``.

``entry.yaml`` of a controller (a preset by name) and of an agent (a run folder, relative to the repository)::

    kind: controller              kind: agent
    preset: VUFSW-fit             path: baselines/trained/ppo-s0
                                  description: plain PPO, seed 0   # optional, both kinds

Unknown keys, a missing key, an unknown preset or kind raise ``ValueError`` naming the value.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from afsmc_gym.vocabulary import CONTROLLER_NAMES, canonical_name

__all__ = ["ENTRIES_DIR", "Entry", "add_agent_entry", "load_entries", "load_entry", "write_entry"]

#: Where the entries live, relative to the repository.
ENTRIES_DIR = Path("leaderboard") / "entries"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")


@dataclass(frozen=True)
class Entry:
    """One entry: ``name`` (its folder), ``kind`` ("controller" or "agent"), the controller's ``preset`` or the
    agent's run folder ``path`` (relative to the repository root), and an optional one-line ``description``."""

    name: str
    kind: str
    preset: str | None = None
    path: str | None = None
    description: str = ""

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise ValueError(f"entry name {self.name!r} must be letters, digits and ._+- (no spaces or slashes)")
        if self.kind == "controller":
            try:
                canonical: str | None = canonical_name(self.preset)
            except ValueError:
                canonical = None
            if canonical is None or self.path is not None:
                raise ValueError(
                    f"entry {self.name!r}: a controller needs preset one of {list(CONTROLLER_NAMES)} and no path, "
                    f"got preset={self.preset!r}, path={self.path!r}"
                )
            object.__setattr__(self, "preset", canonical)
        elif self.kind == "agent":
            if not self.path or self.preset is not None:
                raise ValueError(f"entry {self.name!r}: an agent needs a path (a run folder) and no preset")
            if Path(self.path).is_absolute():
                raise ValueError(
                    f"entry {self.name!r}: the agent path must be relative to the repository, got {self.path!r}"
                )
        else:
            raise ValueError(f"entry {self.name!r}: kind must be 'controller' or 'agent', got {self.kind!r}")

    @property
    def source(self) -> str:
        """The preset name or the run folder."""
        return str(self.preset if self.kind == "controller" else self.path)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": self.kind}
        d.update({"preset": self.preset} if self.kind == "controller" else {"path": self.path})
        if self.description:
            d["description"] = self.description
        return d

    @classmethod
    def from_dict(cls, name: str, d: Any) -> Entry:
        if not isinstance(d, dict):
            raise ValueError(f"entry {name!r}: entry.yaml must be a mapping, got {d!r}")
        unknown = sorted(set(d) - {"kind", "preset", "path", "description"})
        if unknown:
            raise ValueError(f"entry {name!r}: unknown key(s) {unknown} in entry.yaml")
        if "kind" not in d:
            raise ValueError(f"entry {name!r}: entry.yaml needs 'kind' (controller or agent)")
        return cls(
            name=name,
            kind=str(d["kind"]),
            preset=None if d.get("preset") is None else str(d["preset"]),
            path=None if d.get("path") is None else str(d["path"]),
            description=str(d.get("description", "")),
        )


def load_entry(folder: str | Path) -> Entry:
    """The entry of ``folder`` (its ``entry.yaml``)."""
    folder = Path(folder)
    f = folder / "entry.yaml"
    if not f.is_file():
        raise FileNotFoundError(f"no entry.yaml in {folder}")
    return Entry.from_dict(folder.name, yaml.safe_load(f.read_text(encoding="utf-8")))


def load_entries(root: str | Path, names: list[str] | None = None) -> list[Entry]:
    """Every entry under ``root`` (sorted by name), or the ``names`` given (each must exist)."""
    root = Path(root)
    if names:
        return [load_entry(root / n) for n in names]
    if not root.is_dir():
        return []
    return [load_entry(p) for p in sorted(root.iterdir()) if (p / "entry.yaml").is_file()]


def write_entry(root: str | Path, entry: Entry, readme: str) -> Path:
    """Write ``root/<name>/entry.yaml`` and ``README.md``; returns the folder."""
    folder = Path(root) / entry.name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "entry.yaml").write_text(yaml.safe_dump(entry.to_dict(), sort_keys=False), encoding="utf-8")
    (folder / "README.md").write_text(readme.rstrip() + "\n", encoding="utf-8")
    return folder


def add_agent_entry(root: str | Path, path: str | Path, name: str, repo: str | Path = ".") -> Path:
    """Add the agent whose run folder is ``path`` (inside the repository ``repo``) as entry ``name``, with a
    README drawn from the run's ``config.yaml`` (algorithm, env, residual base, training seed)."""
    repo = Path(repo).resolve()
    run = Path(path)
    full = (run if run.is_absolute() else Path.cwd() / run).resolve()
    if not full.exists():
        raise FileNotFoundError(f"agent run folder {str(path)!r} does not exist")
    try:
        rel = full.relative_to(repo)
    except ValueError:
        raise ValueError(f"agent run folder {str(full)!r} is not inside the repository {str(repo)!r}") from None
    cfg: dict[str, Any] = {}
    if (full / "config.yaml").is_file():
        cfg = yaml.safe_load((full / "config.yaml").read_text(encoding="utf-8")) or {}
    run_info = cfg.get("run") or {}
    algo = str(cfg.get("algo", "?")).upper()
    residual = cfg.get("residual")
    what = f"residual {algo} on {residual.get('base_controller', 'VUFSW')}" if residual else f"plain {algo}"
    seed = run_info.get("seed", "?")
    command = run_info.get("command", "")
    entry = Entry(name=name, kind="agent", path=rel.as_posix(), description=f"{what}, training seed {seed}")
    readme = "\n".join(
        [
            f"# {name}",
            "",
            f"An agent entry: {what} (training seed {seed}), the model `{rel.as_posix()}/best_model.zip` "
            "loaded by `afsmc_gym.sim.policies.load_agent`.",
            "",
            f"Made with: `{command}`" if command else "Made with: see the run folder's `config.yaml`.",
            "",
            f"Added by `afsmc-gym leaderboard --add-agent {rel.as_posix()} --name {name}`.",
        ]
    )
    return write_entry(root, entry, readme)
