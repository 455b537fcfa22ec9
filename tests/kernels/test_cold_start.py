"""Cold start: the split plant kernels against the numpy form, the cache location of a read-only install, the
one-line compile message, ``afsmc-gym warmup`` filling the cache, and Monte-Carlo workers that compile nothing.

Compilation is observed through numba's own records (its ``numba:compile`` events, a dispatcher's cache hits and
the files in the cache folder), never through timing. The subprocess tests compile kernels afresh (a fresh
``NUMBA_CACHE_DIR``): the cheap kernel ``first_non_finite`` where any kernel will do.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from afsmc_gym import dynamics
from afsmc_gym.kernels import jit as kjit
from afsmc_gym.kernels import plant

ROOT = Path(__file__).resolve().parents[2]

#: Run in a subprocess: records every compilation of a package kernel (``pid name`` lines in the file argv[1]),
#: then runs the code of argv[2].
RECORDER = """
import os, sys
from numba.core import event

class Rec(event.Listener):
    def on_start(self, ev):
        d = ev.data["dispatcher"]
        if d.py_func.__module__.startswith("afsmc_gym"):
            with open(sys.argv[1], "a") as f:
                f.write(f"{os.getpid()} {d.py_func.__qualname__}\\n")
    def on_end(self, ev):
        pass

event.register("numba:compile", Rec())
exec(sys.argv[2])
"""


def _run(code: str, env: dict[str, str], log: Path, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        [sys.executable, "-c", RECORDER, str(log), code], capture_output=True, text=True, env=env, cwd=cwd, check=False
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def _env(tmp_path: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update({"NUMBA_CACHE_DIR": str(tmp_path / "numba"), "PYTHONPATH": str(ROOT), **extra})
    return env


def _compiled(log: Path) -> list[str]:
    return log.read_text().split("\n")[:-1] if log.exists() else []


# ---------------------------------------------------------------------------------------------- split kernels
def _plant_case(n: int, seed: int) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-3, 3, (n, 4))
    u = rng.uniform(-80, 80, (n, 2))
    e = rng.normal(size=(n, 2))
    sums = [np.abs(rng.normal(size=(n, 2))) for _ in range(3)]
    arrays = (x, u, rng.integers(0, 500, n), e, *sums, np.zeros((n, 2)), np.zeros((n, 14)))
    dist = rng.choice([-1.0, 1.0], (1, 6, 1))
    ref = rng.normal(size=(2, 6, 1))
    a = dynamics.PlantParams().coefficients()[None]
    return arrays, dist, ref, a


def test_plant_kernels_equal_the_numpy_form_bit_for_bit() -> None:
    """One plant step of both split kernels gives ``dynamics.rk4_step``'s bits (the same arithmetic, compiled),
    and the same indices, observations and rewards as each other, with inactive and diverging envs."""
    n = 16
    arrays, dist, ref, a = _plant_case(n, 3)
    arrays[0][5] = (0.0, 1e9, 0.0, 0.0)  # leaves |dq| <= max_velocity: diverges
    active = np.ones(n, dtype=np.bool_)
    active[[2, 7]] = False
    lim = plant.limit_vector(1e-3, 1, 100.0, 1000.0, 1.0, 1e-4, 1e-3, 100.0)
    x0, u0 = arrays[0].copy(), arrays[1].copy()
    d = dist[0, :, 0]
    want = dynamics.rk4_step(x0, u0, (d[0:2], d[2:4], d[4:6]), 1e-3, a[0])
    runs = []
    for kernel, ofs in ((plant.plant_envs, np.zeros(1, dtype=np.int64)), (plant.plant_lockstep, 0)):
        st = tuple(arr.copy() for arr in arrays)
        div, rew = np.zeros(n, dtype=np.bool_), np.zeros(n)
        n_div = kernel(st, a, dist, ref, ofs, lim, active, div, rew)
        runs.append((n_div, st, div, rew))
    (n1, s1, d1, r1), (n2, s2, d2, r2) = runs
    assert n1 == n2 == 1 and d1[5] and d1.sum() == 1
    moved = active & ~d1
    assert np.array_equal(s1[0][moved], want[moved])  # bit for bit
    assert np.array_equal(s1[0][~moved], x0[~moved])
    for p, q in zip(s1, s2, strict=True):
        assert np.array_equal(p, q)
    assert np.array_equal(d1, d2) and np.array_equal(r1, r2)


def test_plant_step_picks_the_lockstep_kernel_for_four_envs_or_more(monkeypatch: pytest.MonkeyPatch) -> None:
    """``plant_step`` calls the vectorised kernel only for N >= 4 with one substep, lockstep and shared, contiguous
    arrays (so the single env never compiles it), the per-env kernel otherwise."""
    calls: list[str] = []
    monkeypatch.setattr(plant, "plant_lockstep", lambda *a: calls.append("lockstep") or 0)
    monkeypatch.setattr(plant, "plant_envs", lambda *a: calls.append("envs") or 0)
    lim = plant.limit_vector(1e-3, 1, 100.0, 1000.0, 1.0, 1e-4, 1e-3, 100.0)
    for n, substeps, expect in ((1, 1, "envs"), (4, 1, "lockstep"), (8, 2, "envs")):
        arrays, dist, ref, a = _plant_case(n, 0)
        lim[1] = substeps
        flags = np.ones(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
        plant.plant_step(arrays, a, dist, ref, np.zeros(1, dtype=np.int64), lim, *flags, np.zeros(n))
        assert calls[-1] == expect, (n, substeps)
    arrays, dist, ref, a = _plant_case(8, 0)
    lim[1] = 1
    view = (np.zeros((8, 8))[:, ::2], *arrays[1:])  # a strided state: not C-contiguous
    plant.plant_step(view, a, dist, ref, np.zeros(1, dtype=np.int64), lim, *flags, np.zeros(8))
    assert calls[-1] == "envs"


def test_task_computes_its_kernel_limit_vector() -> None:
    from afsmc_gym.envs.task import TaskSpec

    task = TaskSpec.build(control_period=2e-3, substeps=4, max_torque=50.0, reward_weights=(2.0, 3e-4))
    lim = task.kernel_limits()
    assert lim.dtype == np.float64 and lim.shape == (plant.N_LIMITS,)
    assert lim.tolist() == [5e-4, 4.0, 100.0, 1000.0, 2.0, 3e-4, 2e-3, 50.0]
    assert np.array_equal(plant.plant_limits(task), lim)


# ---------------------------------------------------------------------------------------------- cache location
def test_user_cache_dir_follows_xdg(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert kjit.user_cache_dir() == tmp_path / "afsmc-gym" / "numba"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert kjit.user_cache_dir() == Path.home() / ".cache" / "afsmc-gym" / "numba"


FIRST_NON_FINITE = """
import numpy as np
from afsmc_gym.kernels.controllers import first_non_finite
assert first_non_finite(np.array([[0.0, np.nan]])) == 1
print(sum(first_non_finite.stats.cache_hits.values()))
"""


def _read_only_copy(tmp_path: Path) -> Path:
    """The package copied to ``tmp_path/site`` with no writable folder (for root too: every ``__pycache__`` is a
    file, so nothing can be created in it, and the folders are read-only)."""
    site = tmp_path / "site"
    shutil.copytree(ROOT / "afsmc_gym", site / "afsmc_gym", ignore=shutil.ignore_patterns("__pycache__"))
    folders = [p for p in (site / "afsmc_gym").rglob("*") if p.is_dir()] + [site / "afsmc_gym"]
    for folder in folders:
        (folder / "__pycache__").write_text("not a folder")
    for folder in folders:
        folder.chmod(stat.S_IRUSR | stat.S_IXUSR | stat.S_IRGRP | stat.S_IXGRP)
    return site


def test_a_read_only_package_caches_its_kernels_in_the_user_cache(tmp_path: Path) -> None:
    """A read-only copy of the package (a system-wide wheel) keeps its compiled kernels in
    ``$XDG_CACHE_HOME/afsmc-gym/numba``, and a second process loads them from there instead of compiling."""
    site = _read_only_copy(tmp_path)
    try:
        env = _env(tmp_path, PYTHONPATH=str(site), XDG_CACHE_HOME=str(tmp_path / "xdg"))
        del env["NUMBA_CACHE_DIR"]
        log = tmp_path / "compiled.txt"
        first = _run(FIRST_NON_FINITE, env, log, cwd=tmp_path)
        cache = tmp_path / "xdg" / "afsmc-gym" / "numba"
        assert any(cache.rglob("*.nbi")) and any(cache.rglob("*.nbc"))
        assert "first_non_finite" in " ".join(_compiled(log)) and first.stdout.split() == ["0"]
        log.unlink()
        second = _run(FIRST_NON_FINITE, env, log, cwd=tmp_path)
        assert _compiled(log) == [] and int(second.stdout) >= 1
        assert not [p for p in site.rglob("*.nb*")]  # nothing written in the package
    finally:
        for folder in [p for p in site.rglob("*") if p.is_dir()] + [site / "afsmc_gym"]:
            folder.chmod(stat.S_IRWXU)


def test_numba_cache_dir_wins_over_the_user_cache(tmp_path: Path) -> None:
    env = _env(tmp_path, XDG_CACHE_HOME=str(tmp_path / "xdg"))
    _run(FIRST_NON_FINITE, env, tmp_path / "compiled.txt")
    assert any((tmp_path / "numba").rglob("*.nbi"))
    assert not (tmp_path / "xdg" / "afsmc-gym").exists()


# ---------------------------------------------------------------------------------------------- compile message
MESSAGE = """
import numpy as np
from afsmc_gym.kernels.controllers import first_non_finite
first_non_finite(np.zeros((2, 2)))
first_non_finite(np.zeros((2, 2), order="F"))  # another layout: a second compilation
"""


def test_first_compilation_says_so_once_per_process(tmp_path: Path) -> None:
    env = _env(tmp_path)
    log = tmp_path / "compiled.txt"
    first = _run(MESSAGE, env, log)
    assert len(_compiled(log)) == 2
    lines = [line for line in first.stderr.splitlines() if "compiling kernels" in line]
    assert lines == [f"afsmc-gym: compiling kernels once (cached in {kjit_cache_path(tmp_path / 'numba')})"]
    log.unlink()
    second = _run(MESSAGE, env, log)  # loaded from the cache: nothing compiles, nothing said
    assert _compiled(log) == [] and "compiling kernels" not in second.stderr


def kjit_cache_path(base: Path) -> Path:
    """numba's folder for the package's ``kernels/`` files under the cache ``base``."""
    from numba.core.caching import _CacheLocator

    return base / _CacheLocator.get_suitable_cache_subpath(str(ROOT / "afsmc_gym" / "kernels" / "controllers.py"))


# ---------------------------------------------------------------------------------------------- warmup, workers
USE_EVERYTHING = """
import numpy as np, gymnasium as gym, afsmc_gym
from afsmc_gym.cli import main
from afsmc_gym.controllers import make_controller
env = gym.make("TwoLinkTracking-v0"); obs, _ = env.reset(seed=0); env.step(np.zeros(2))
make_controller("VUFSW", num_envs=1).predict(obs[None])
vec = gym.make_vec("TwoLinkTracking-v0", num_envs=8, vectorization_mode="vector_entry_point")
obs, _ = vec.reset(seed=0); vec.step(np.zeros((8, 2))); make_controller("FSW", num_envs=8).predict(obs)
res = gym.make("TwoLinkTrackingResidual-v0"); res.reset(seed=0); res.step(np.zeros(2))
out = sys.argv[3]
assert main(["evaluate", "--no-discover", "--jobs", "1", "--horizons", "1", "--no-figures", "--no-progress",
             "--policy", "CSW", "--out", out + "/ev"]) == 0
assert main(["robustness", "--n", "4", "--horizon", "0.05", "--parts", "monte_carlo", "--jobs", "1",
             "--no-figures", "--no-progress", "--policy", "CSW", "--out", out + "/rb"]) == 0
"""


@pytest.mark.slow
def test_after_warmup_nothing_compiles(tmp_path: Path) -> None:
    """``afsmc-gym warmup`` fills the cache so that a fresh process stepping the env, the vector env, the
    controllers, the residual env, the evaluation and the robustness runner compiles no kernel."""
    env = _env(tmp_path)
    proc = subprocess.run(
        [sys.executable, "-m", "afsmc_gym.cli", "warmup"], capture_output=True, text=True, env=env, cwd=ROOT
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "closed_loop" in proc.stderr
    log = tmp_path / "compiled.txt"
    code = "import sys\n" + USE_EVERYTHING
    out = subprocess.run(
        [sys.executable, "-c", RECORDER, str(log), code, str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert _compiled(log) == []


MONTE_CARLO = """
import os, sys
from afsmc_gym.robustness import RobustnessConfig, generate_scenarios, run_benchmark
cfg = RobustnessConfig.from_dict({"monte_carlo": {"n": 6}, "sweeps": None, "horizon": 0.05, "policies": ["CSW"]})
run_benchmark(cfg, generate_scenarios(cfg, parts=("monte_carlo",)), jobs=2)
print(os.getpid())
"""


def test_monte_carlo_workers_compile_nothing(tmp_path: Path) -> None:
    """With an empty cache, the Monte Carlo on two worker processes compiles its kernels once, in the parent:
    no worker compiles any."""
    log = tmp_path / "compiled.txt"
    proc = _run("import sys\n" + MONTE_CARLO, _env(tmp_path), log)
    parent = proc.stdout.split()[-1]
    pids = {line.split()[0] for line in _compiled(log)}
    assert pids == {parent}, _compiled(log)
