"""Leaderboard entries: a folder ``leaderboard/entries/<name>/`` with ``entry.yaml`` and a short ``README.md``.

``entry.yaml`` of a controller (a preset by name) and of an agent (a run folder, relative to the repository)::

    kind: controller              kind: agent
    preset: VUFSW-fit             path: baselines/trained/ppo-s0
                                  description: plain PPO, seed 0   # optional, both kinds
                                  reference: true                  # optional: listed, not ranked

Unknown keys, a missing key, an unknown preset or kind raise ``ValueError`` naming the value; a file that is not
valid YAML raises ``ValueError`` naming the file and line (:func:`afsmc_gym.validation.read_yaml`). An entry with
``reference: true`` (a model-based reference that knows what no fair entry may know, such as CTC-oracle) is
re-run and scored like every other entry, and shown on the board as a labelled row that is not ranked.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from afsmc_gym.validation import read_yaml
from afsmc_gym.vocabulary import KNOWN_CONTROLLER_NAMES, ORACLE_NAMES, atomic_write, canonical_name

__all__ = [
    "AGENT_CONFIG_FILE",
    "AGENT_MODEL_FILE",
    "ENTRIES_DIR",
    "Entry",
    "add_agent_entry",
    "check_agent_folder",
    "load_entries",
    "load_entry",
    "write_entry",
]

#: Where the entries live, relative to the repository.
ENTRIES_DIR = Path("leaderboard") / "entries"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")
#: What an agent run folder holds (the layout ``baselines.agents.load_agent`` reads): the model and its config.
AGENT_MODEL_FILE = "best_model.zip"
AGENT_CONFIG_FILE = "config.yaml"
_KEYS = ("kind", "preset", "path", "description", "reference")


@dataclass(frozen=True)
class Entry:
    """One entry: ``name`` (its folder), ``kind`` ("controller" or "agent"), the controller's ``preset`` or the
    agent's run folder ``path`` (relative to the repository root), an optional one-line ``description``, and
    ``reference`` (True: a labelled reference row, scored but not ranked)."""

    name: str
    kind: str
    preset: str | None = None
    path: str | None = None
    description: str = ""
    reference: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.reference, bool):
            raise ValueError(f"entry {self.name!r}: reference must be true or false, got {self.reference!r}")
        if not _NAME.match(self.name):
            raise ValueError(f"entry name {self.name!r} must be letters, digits and ._+- (no spaces or slashes)")
        if self.kind == "controller":
            try:
                canonical: str | None = canonical_name(self.preset)
            except ValueError:
                canonical = None
            if canonical is None or self.path is not None:
                raise ValueError(
                    f"entry {self.name!r}: a controller needs preset one of {list(KNOWN_CONTROLLER_NAMES)} and no "
                    "path, "
                    f"got preset={self.preset!r}, path={self.path!r}"
                )
            object.__setattr__(self, "preset", canonical)
            if canonical in ORACLE_NAMES and not self.reference:
                raise ValueError(
                    f"entry {self.name!r}: {canonical} knows the plant and the disturbance ahead, which no ranked "
                    "entry may know: its entry.yaml needs 'reference: true' (a labelled row, not ranked)"
                )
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
        if self.reference:
            d["reference"] = True
        return d

    @classmethod
    def from_dict(cls, name: str, d: Any) -> Entry:
        if not isinstance(d, dict):
            raise ValueError(f"entry {name!r}: entry.yaml must be a mapping, got {d!r}")
        unknown = sorted(set(d) - set(_KEYS))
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
            reference=d.get("reference", False),
        )


def load_entry(folder: str | Path) -> Entry:
    """The entry of ``folder`` (its ``entry.yaml``)."""
    folder = Path(folder)
    f = folder / "entry.yaml"
    if not f.is_file():
        raise FileNotFoundError(f"no entry.yaml in {folder}")
    return Entry.from_dict(folder.name, read_yaml(f, "leaderboard entry"))


def load_entries(root: str | Path, names: list[str] | None = None) -> list[Entry]:
    """Every entry under ``root`` (sorted by name), or the ``names`` given (each must exist)."""
    root = Path(root)
    if names:
        for n in names:
            if not _NAME.match(n):
                raise ValueError(f"--entry {n!r} is not an entry name (letters, digits and ._+-)")
            if not (root / n / "entry.yaml").is_file():
                have = sorted(p.name for p in root.iterdir() if (p / "entry.yaml").is_file()) if root.is_dir() else []
                raise FileNotFoundError(f"no entry {n!r} in {str(root)!r} (entries: {', '.join(have) or 'none'})")
        if len(set(names)) != len(names):
            raise ValueError(f"--entry names repeat: {names}")
        return [load_entry(root / n) for n in names]
    if not root.is_dir():
        return []
    return [load_entry(p) for p in sorted(root.iterdir()) if (p / "entry.yaml").is_file()]


def write_entry(root: str | Path, entry: Entry, readme: str) -> Path:
    """Write ``root/<name>/entry.yaml`` and ``README.md``; returns the folder."""
    folder = Path(root) / entry.name
    text = yaml.safe_dump(entry.to_dict(), sort_keys=False)
    atomic_write(folder / "entry.yaml", lambda fh: fh.write(text))
    atomic_write(folder / "README.md", lambda fh: fh.write(readme.rstrip() + "\n"))
    return folder


def check_agent_folder(path: str | Path) -> Path:
    """``path`` as an agent run folder that holds an agent: :data:`AGENT_MODEL_FILE` and
    :data:`AGENT_CONFIG_FILE` (or a model ``.zip`` with the config beside it); otherwise ``FileNotFoundError``
    (missing) or ``ValueError`` (no agent in it) naming the path and what was expected. Nothing is loaded."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"agent run folder {str(path)!r} does not exist")
    if p.is_dir():
        missing = [f for f in (AGENT_MODEL_FILE, AGENT_CONFIG_FILE) if not (p / f).is_file()]
        if missing:
            raise ValueError(
                f"{str(path)!r} holds no agent: an agent run folder has {AGENT_MODEL_FILE} and {AGENT_CONFIG_FILE}, "
                f"and {' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} missing"
            )
    elif p.suffix != ".zip" or not (p.parent / AGENT_CONFIG_FILE).is_file():
        raise ValueError(
            f"{str(path)!r} is not an agent: expected a run folder with {AGENT_MODEL_FILE} and {AGENT_CONFIG_FILE}, "
            f"or a model .zip with {AGENT_CONFIG_FILE} beside it"
        )
    return p


def add_agent_entry(
    root: str | Path, path: str | Path, name: str, repo: str | Path = ".", *, force: bool = False
) -> Path:
    """Add the agent whose run folder is ``path`` (inside the repository ``repo``) as entry ``name``, with a
    README drawn from the run's ``config.yaml`` (algorithm, env, residual base, training seed).

    Checked before anything is written: ``path`` must hold an agent (:func:`check_agent_folder`), ``name`` must be
    a valid entry name, and an entry ``name`` that exists already raises ``FileExistsError`` unless ``force``
    (then it is overwritten)."""
    repo = Path(repo).resolve()
    check_agent_folder(path)
    run = Path(path)
    full = (run if run.is_absolute() else Path.cwd() / run).resolve()
    try:
        rel = full.relative_to(repo)
    except ValueError:
        raise ValueError(f"agent run folder {str(full)!r} is not inside the repository {str(repo)!r}") from None
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"entry name {name!r} must be letters, digits and ._+- (no spaces or slashes)")
    existing = Path(root) / name / "entry.yaml"
    if existing.is_file() and not force:
        raise FileExistsError(
            f"entry {name!r} exists already ({existing}); choose another --name, or pass --force to overwrite it"
        )
    cfg_file = full / AGENT_CONFIG_FILE if full.is_dir() else full.parent / AGENT_CONFIG_FILE
    cfg = read_yaml(cfg_file, "agent config") or {}
    if not isinstance(cfg, dict):
        raise ValueError(f"{cfg_file}: an agent config must be a mapping, got {type(cfg).__name__}")
    run_info = cfg.get("run") or {}
    algo = str(cfg.get("algo", "?")).upper()
    residual = cfg.get("residual")
    what = f"residual {algo} on {residual.get('base_controller', 'VUFSW')}" if residual else f"plain {algo}"
    seed = run_info.get("seed", "?")
    command = run_info.get("command", "")
    entry = Entry(name=name, kind="agent", path=rel.as_posix(), description=f"{what}, training seed {seed}")
    model = f"{rel.as_posix()}/{AGENT_MODEL_FILE}" if full.is_dir() else rel.as_posix()
    readme = "\n".join(
        [
            f"# {name}",
            "",
            f"An agent entry: {what} (training seed {seed}), the model `{model}` "
            "loaded by `afsmc_gym.sim.policies.load_agent`.",
            "",
            f"Made with: `{command}`" if command else "Made with: see the run folder's `config.yaml`.",
            "",
            f"Added by `afsmc-gym leaderboard --add-agent {rel.as_posix()} --name {name}`.",
        ]
    )
    return write_entry(root, entry, readme)
