"""The documentation speaks of the software: no dates or clock times of runs, no load averages, no commit hashes as
measurement context, no words about how or when something was developed. CHANGELOG.md, where history goes, is
the one exception. Python files are read for their comments and docstrings only."""

from __future__ import annotations

import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: (what it is, pattern): each is a way a text speaks of its own development rather than of the software.
NARRATION: tuple[tuple[str, re.Pattern[str]], ...] = (
    ("a date", re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b")),
    ("a clock time", re.compile(r"\b[0-2]\d:[0-5]\d(?::[0-5]\d)?\s?(?:UTC|GMT)\b")),
    ("a clock time", re.compile(r"\b(?:at|from|until|between) [0-2]\d:[0-5]\d\b")),
    ("a load average", re.compile(r"\bload average", re.I)),
    ("a session", re.compile(r"\bsessions?\b", re.I)),
    ("an earlier run", re.compile(r"\b(?:earlier|previous|last|this) (?:run|session|attempt)s?\b", re.I)),
    (
        "a commit as measurement context",
        re.compile(r"\b(?:commit|with|at|on|of) (?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,12}\b"),
    ),
)


def narration(text: str) -> list[str]:
    """The lines of ``text`` that narrate (``"line: what: the match"``)."""
    hits = []
    for n, line in enumerate(text.splitlines(), 1):
        for what, pattern in NARRATION:
            m = pattern.search(line)
            if m:
                hits.append(f"{n}: {what}: {m.group(0)!r}")
    return hits


def prose_of_python(source: str) -> str:
    """The comments and string literals of a Python file, each on the line where it stands."""
    lines = [""] * (source.count("\n") + 2)
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in (tokenize.COMMENT, tokenize.STRING):
            for k, part in enumerate(tok.string.splitlines()):
                lines[tok.start[0] - 1 + k] += " " + part
    return "\n".join(lines)


def documents() -> list[Path]:
    md = [ROOT / "README.md", ROOT / "baselines" / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    py = [p for d in ("afsmc_gym", "baselines", "benchmarks") for p in sorted((ROOT / d).rglob("*.py"))]
    return [p for p in md + py if p.is_file()]


@pytest.mark.parametrize("path", documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_the_documentation_speaks_of_the_software(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    hits = narration(prose_of_python(text) if path.suffix == ".py" else text)
    assert hits == [], f"{path.relative_to(ROOT)} narrates its development:\n" + "\n".join(hits)


@pytest.mark.parametrize(
    "line",
    [
        "measured on 2026-12-15 at 16:33",
        "15:41-15:49 UTC",
        "load average 0.2-1.8",
        "last session, under load",
        "the same on an earlier run",
        "with cf4e03d (1683 against 1924)",
    ],
)
def test_the_check_sees_narration(line: str) -> None:
    assert narration(line)


@pytest.mark.parametrize(
    "line", ["obs[12:16] is the reference", "20 s IAE 0.31 at 1 ms", "the seed 1000000", "float32 against float64"]
)
def test_the_check_lets_the_software_speak(line: str) -> None:
    assert narration(line) == []


def test_python_prose_is_comments_and_strings_only() -> None:
    src = 'x = a[10:20]  # at 16:33 UTC\n"""on 2026-12-15"""\n'
    assert {h.split(":")[0] for h in narration(prose_of_python(src))} == {"1", "2"}
    assert narration("x = a[10:20]\n") == []
