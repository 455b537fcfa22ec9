"""Every Python block and shell command of README.md runs, from the repository's root, in a subprocess: long ones
with a tiny budget (the rewrites below say which), files into a temporary folder. ``make`` lines are the set-up
commands that CI itself runs (``make test`` is this suite), so they are checked to be Makefile targets instead."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

#: (pattern, replacement) applied to each shell command: a tiny budget, short horizons, outputs in the temp folder.
BUDGET: tuple[tuple[str, str], ...] = (
    (r"--timesteps \d+", "--timesteps 256"),
    (r"--horizons [\d. ]+?(?= --|$)", "--horizons 0.1"),
    (r"--out (\S+)", r"--out {tmp}/\1"),
    (r"--agent (runs/\S+)", r"--agent {tmp}/\1"),
)


def blocks(language: str) -> list[str]:
    """The fenced blocks of README.md in ``language``, in order."""
    text = README.read_text(encoding="utf-8")
    return re.findall(rf"^```{language}\n(.*?)^```", text, flags=re.S | re.M)


def shell_commands() -> list[str]:
    lines = []
    for block in blocks("bash"):
        for line in block.splitlines():
            command = line.split("  #")[0].strip()
            if command:
                lines.append(command)
    return lines


def tiny(command: str, tmp: Path) -> str:
    for pattern, replacement in BUDGET:
        command = re.sub(pattern, replacement.replace("{tmp}", str(tmp)), command)
    return command


def _env() -> dict[str, str]:
    env = dict(os.environ, OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


def test_the_readme_has_blocks_to_run() -> None:
    assert len(blocks("python")) >= 2 and len(shell_commands()) >= 4


@pytest.mark.parametrize("index", range(len(blocks("python"))))
def test_python_blocks_run(index: int) -> None:
    code = blocks("python")[index]
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=900, check=False
    )
    assert done.returncode == 0, f"README python block {index} failed:\n{code}\n{done.stderr[-3000:]}"


def test_make_lines_are_makefile_targets() -> None:
    targets = set(re.findall(r"^([a-z-]+):", (ROOT / "Makefile").read_text(), flags=re.M))
    for command in shell_commands():
        words = shlex.split(command)
        if words[0] == "make":
            assert words[1] in targets, f"README runs `{command}`, but the Makefile has no target {words[1]!r}"


@pytest.mark.slow
def test_shell_commands_run_with_a_tiny_budget(tmp_path: Path) -> None:
    """In order, since a later command may score what an earlier one trained."""
    for command in shell_commands():
        if command.startswith("make "):
            continue
        small = tiny(command, tmp_path)
        done = subprocess.run(
            small, shell=True, cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=1200, check=False
        )
        assert done.returncode == 0, f"README command failed: {small}\n{done.stderr[-3000:]}"


def test_the_budget_rewrites() -> None:
    tmp = Path("/t")
    cmd = "python -m baselines.train --algo ppo --timesteps 50000 --out runs --name quick"
    assert tiny(cmd, tmp) == "python -m baselines.train --algo ppo --timesteps 256 --out /t/runs --name quick"
    cmd = "afsmc-gym evaluate --agent runs/quick --horizons 20 100 --out outputs/q"
    assert tiny(cmd, tmp) == "afsmc-gym evaluate --agent /t/runs/quick --horizons 0.1 --out /t/outputs/q"


def test_relative_links_resolve() -> None:
    """Every relative link and image of README.md names a file of the repository (the docs site's own links are
    checked by ``mkdocs build --strict``)."""
    text = README.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    missing = [t for t in targets if "://" not in t and not (ROOT / t).exists()]
    assert targets and missing == [], f"README.md links to missing files: {missing}"
