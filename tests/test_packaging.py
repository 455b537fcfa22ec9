"""The package is self-sufficient: the configs it reads are inside it (``configs/`` is a link to them),
and the built wheel, installed into a fresh venv outside the clone, runs the three commands with their defaults."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_repository_configs_are_the_packaged_copy() -> None:
    """One copy of every config: ``configs/`` at the top is a link to ``afsmc_gym/data/configs/``, which an
    installed wheel reads through ``importlib.resources``."""
    link = ROOT / "configs"
    assert link.is_symlink(), "configs/ must be a link to afsmc_gym/data/configs/, not a second copy"
    packaged = Path(str(resources.files("afsmc_gym").joinpath("data", "configs")))
    assert link.resolve() == packaged.resolve()
    assert sorted(p.name for p in packaged.glob("*.yaml")), "the package carries no configs"


def test_training_config_falls_back_to_the_packaged_copy(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import baselines.config as bc

    monkeypatch.setattr(bc, "CONFIG_DIR", tmp_path / "no-clone")
    path = bc.default_config_path("sac", "vufsw")
    assert path.parts[-3:] == ("data", "configs", "sac_residual.yaml") and path.is_file()
    assert bc.load_train_config(path) == bc.load_train_config(ROOT / "configs" / "sac_residual.yaml")


def test_version_and_module_entry_point() -> None:
    import afsmc_gym

    proc = subprocess.run(
        [sys.executable, "-m", "afsmc_gym", "--version"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0 and proc.stdout.strip() == f"afsmc-gym {afsmc_gym.__version__}"


def test_the_wheel_installs_no_top_level_baselines(tmp_path: Path) -> None:
    """The wheel's top-level packages are afsmc_gym and afsmc_baselines (the clone's baselines/, renamed: the name
    baselines belongs to another project on the public index), its loader entry point names the latter, and the
    package data of both is inside."""
    import shutil
    import zipfile

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    src = tmp_path / "src"  # a copy without build/: setuptools would reuse a stale build/lib of moved modules
    junk = ("build", ".git", ".venv", "*.egg-info", "__pycache__", ".*_cache", "runs", "outputs")
    shutil.copytree(ROOT, src, symlinks=True, ignore=shutil.ignore_patterns(*junk))
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp_path), str(src)]
    _run(cmd, tmp_path, env)
    (wheel,) = tmp_path.glob("afsmc_gym-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert top == {"afsmc_gym", "afsmc_baselines"}
    modules = {Path(n).name for n in names if n.startswith("afsmc_baselines/")}
    assert {p.name for p in (ROOT / "baselines").glob("*.py")} | {"benchmark_jobs.txt"} == modules
    assert len([n for n in names if n.startswith("afsmc_gym/") and n.endswith(".py")]) == len(
        list((ROOT / "afsmc_gym").rglob("*.py"))
    )
    (entry,) = [n for n in names if n.endswith("entry_points.txt")]
    assert "sb3 = afsmc_baselines.agents:load_agent" in zipfile.ZipFile(wheel).read(entry).decode()


def test_lint_and_type_run_with_pinned_tools_before_the_tests() -> None:
    """constraints.txt pins ruff and mypy to the versions installed here (those that pass make lint and make
    type), and the Makefile's test target (what .ci/run calls) runs lint and type before pytest."""
    from importlib.metadata import version

    pins = dict(
        line.split("==") for line in (ROOT / "constraints.txt").read_text().splitlines() if "==" in line.split("#")[0]
    )
    assert pins["ruff"] == version("ruff") and pins["mypy"] == version("mypy")
    makefile = (ROOT / "Makefile").read_text()
    (rule,) = [line for line in makefile.splitlines() if line.startswith("test:")]
    assert rule.split(":", 1)[1].split() == ["$(STAMP)", "lint", "type", "docs"]
    assert "make test" in (ROOT / ".ci" / "run").read_text()
    lint = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "afsmc_gym", "baselines", "tests", "benchmarks"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert lint.returncode == 0, lint.stdout[-2000:]


def test_torch_cpu_index_is_offered_for_the_torch_line_only() -> None:
    """Where no CPU wheel lies locally the public index's torch==2.13.0 is the CUDA build: the Makefile takes
    PyTorch's CPU wheel index through TORCH_INDEX, for the torch line only; constraints.txt says how."""
    url = "https://download.pytorch.org/whl/cpu"
    assert url in (ROOT / "constraints.txt").read_text()
    cpu = subprocess.run(
        ["make", "-n", "install", f"TORCH_INDEX={url}", "VENV=/nonexistent-venv"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    pip_lines = [line for line in cpu if " -m pip install " in line]
    assert len(pip_lines) == 2
    assert f"--index-url {url}" in pip_lines[0] and pip_lines[0].endswith("torch==2.13.0")
    assert "--index-url" not in pip_lines[1]
    plain = subprocess.run(
        ["make", "-n", "install", "VENV=/nonexistent-venv"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    assert "--index-url" not in plain


def _run(cmd: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_a_clone(tmp_path: Path) -> None:
    """Build the wheel, install it (with torch pinned to the CPU build, as the Makefile does) into a fresh
    venv, and run ``afsmc-gym evaluate``, ``afsmc-gym robustness`` and ``python -m afsmc_baselines.train`` (the
    clone's ``baselines/`` as the wheel installs it) from a folder that is not the clone, with tiny budgets."""
    wheels = tmp_path / "wheels"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", str(wheels), str(ROOT)],
        tmp_path,
        env,
    )
    (wheel,) = wheels.glob("afsmc_gym-*.whl")
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    py = venv / "bin" / "python"
    pip = [str(py), "-m", "pip", "install", "-q", "-c", str(ROOT / "constraints.txt")]
    _run([*pip, "torch==2.13.0"], tmp_path, env)
    _run([*pip, f"{wheel}[rl]"], tmp_path, env)
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _run(
        [str(py), "-c", "import afsmc_gym, afsmc_baselines; print(afsmc_gym.__file__, afsmc_baselines.__file__)"],
        work,
        env,
    )
    assert str(ROOT) not in where.stdout and str(venv) in where.stdout
    # no top-level "baselines": that name on the public index is another project's
    nothing = subprocess.run([str(py), "-c", "import baselines"], cwd=work, env=env, capture_output=True, text=True)
    assert nothing.returncode != 0 and "No module named 'baselines'" in nothing.stderr
    cli = str(venv / "bin" / "afsmc-gym")
    ev = _run([cli, "evaluate", "--horizons", "0.05", "--out", "ev", "--no-figures", "--no-progress"], work, env)
    assert "found no agents" in ev.stderr and str(work / "baselines" / "trained") in ev.stderr
    assert (work / "ev" / "results.json").is_file()
    rb = [cli, "robustness", "--horizon", "0.05", "--n", "2", "--out", "rb", "--no-figures", "--no-progress"]
    _run([*rb, "--jobs", "1"], work, env)
    assert (work / "rb" / "results.json").is_file()
    train = [str(py), "-m", "afsmc_baselines.train", "--algo", "sac", "--timesteps", "64", "--eval-freq", "64"]
    _run([*train, "--out", "runs", "--name", "tiny", "--no-progress"], work, env)
    assert (work / "runs" / "tiny" / "best_model.zip").is_file()
    # the harness finds baselines' loader through the entry point the wheel declares
    ev = [cli, "evaluate", "--policy", "CSW", "--agent", "runs/tiny", "--horizons", "0.05", "--out", "ev-agent"]
    _run([*ev, "--no-figures", "--no-progress", "--no-discover"], work, env)
    assert len(json.loads((work / "ev-agent" / "results.json").read_text())["0.05"]) == 2
