"""The controllers' paper-scenario indices are the same bits on every x86-64 machine (``docs/reproducibility.md``).

Another machine is emulated in a subprocess, in the three ways the indices could depend on the CPU:

- numba's code generation: ``NUMBA_CPU_NAME=generic`` compiles the kernels for the x86-64 baseline (SSE2, no AVX,
  no FMA) instead of the host CPU, in a fresh ``NUMBA_CACHE_DIR`` (so nothing compiled for the host is reused);
- numpy's CPU dispatch: ``NPY_DISABLE_CPU_FEATURES`` switches off every dispatch target numpy found on this CPU
  (AVX2/FMA3 and AVX-512 paths), leaving numpy's baseline;
- the C library's CPU variants: ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA`` makes glibc pick the SSE2 versions
  of ``sin``, ``cos``, ``exp`` instead of the FMA ones (they differ in the last bit on about 0.07 % of arguments).

The indices of CSW, FSW, VUFSW and VUFSW-fit at 20 s and 100 s are compared, as the hex of each float, with the
values recorded in ``tests/data/reproducibility.json`` (:func:`record` writes them), both in this process and in
the emulated one. Measured: numba's target and numpy's dispatch change no bit; glibc's variant changed CSW's 100 s
indices by up to 6e-10 and FSW's by 1e-14 through the reference's ``np.sin``, which is why
:class:`afsmc_gym.signals.Sinusoid` takes its sine from :func:`afsmc_gym.dynamics.sincos`. VUFSW's variable
universe ``alpha(s) = 1 - lambda exp(-k s^2)`` still calls libm's ``exp`` from its kernel
(``afsmc_gym/kernels/controllers.py``), so under glibc's other variant VUFSW and VUFSW-fit are held to
:data:`EXP_RTOL` instead of bit for bit (see :data:`LIBM_EXP_POLICIES`).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

DATA = Path(__file__).resolve().parent / "data" / "reproducibility.json"
ROOT = Path(__file__).resolve().parents[1]
POLICIES = ("CSW", "FSW", "VUFSW", "VUFSW-fit")
#: The controllers whose kernels call libm's ``exp`` (the variable universe): bit-identical across numba targets
#: and numpy's dispatch, within :data:`EXP_RTOL` across glibc's CPU variants.
LIBM_EXP_POLICIES = ("VUFSW", "VUFSW-fit")
#: Relative tolerance for :data:`LIBM_EXP_POLICIES` under glibc's SSE2 variant: measured 5e-16 at most (VUFSW;
#: VUFSW-fit gave the same bits), and the runs are contracting (one ulp of an input stays at 1e-15 of the state),
#: so 1e-12.
EXP_RTOL = 1e-12

#: Run by the subprocesses: the indices (as hex) and the reference table's hash, as JSON on stdout.
PROBE = """
import json, sys
sys.path.insert(0, sys.argv[1])
from test_reproducibility import numpy_sin_hash, paper_hex, reference_table_hash
json.dump({"indices": paper_hex(), "table": reference_table_hash(), "np_sin": numpy_sin_hash()}, sys.stdout)
"""


def paper_hex() -> dict[str, str]:
    """``{"policy|horizon|joint|index": float.hex}`` of the four controllers on the paper's scenario."""
    from afsmc_gym.sim import evaluate

    table = evaluate(list(POLICIES), horizons=(20.0, 100.0), record=False, jobs=1).table.to_dict()
    return {
        f"{p}|{h}|{j}|{i}": float(v).hex()
        for h, by_policy in table.items()
        for p, joints in by_policy.items()
        for j, idx in joints.items()
        for i, v in idx.items()
    }


def _grid() -> np.ndarray:
    """The plant-step times of the paper's 100 s at 1 ms and at 0.1 ms (the report's finest control period)."""
    return np.concatenate([np.arange(100_001) * 1e-3, np.arange(1_000_001) * 1e-4])


def reference_table_hash() -> str:
    """SHA-256 of the paper's reference ``(y_d, dy_d, ddy_d)`` on :func:`_grid`, as the env's tables compute it."""
    from afsmc_gym.signals import paper_reference

    digest = hashlib.sha256()
    for part in paper_reference().grid_evaluate(_grid()):
        digest.update(np.ascontiguousarray(part).tobytes())
    return digest.hexdigest()


def numpy_sin_hash() -> str:
    """SHA-256 of ``np.sin`` and ``np.cos`` on :func:`_grid`: shows whether an emulation changed libm's bits."""
    t = _grid()
    return hashlib.sha256(np.sin(t).tobytes() + np.cos(t).tobytes()).hexdigest()


def record() -> None:
    """Write ``tests/data/reproducibility.json`` from this process (run it after a change that moves the indices
    on purpose, and say by how much in the commit)."""
    DATA.write_text(
        json.dumps({"indices": paper_hex(), "table": reference_table_hash()}, indent=1, sort_keys=True) + "\n",
        encoding="utf-8",
    )


REFERENCE: dict[str, Any] = json.loads(DATA.read_text(encoding="utf-8")) if DATA.is_file() else {}


def _numpy_dispatch_on() -> list[str]:
    """numpy's dispatch targets that this CPU has (the ones ``NPY_DISABLE_CPU_FEATURES`` can switch off)."""
    from numpy._core import _multiarray_umath as umath

    return [f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f)]


def _emulated(tmp_path: Path, **env: str) -> dict[str, Any]:
    """:data:`PROBE`'s output in a subprocess with ``env`` added and a fresh numba cache."""
    full = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "OMP_NUM_THREADS": "1", **env}
    full["PYTHONPATH"] = os.pathsep.join([str(ROOT), full.get("PYTHONPATH", "")])
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, str(Path(__file__).resolve().parent)],
        capture_output=True,
        text=True,
        env=full,
        cwd=ROOT,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)  # type: ignore[no-any-return]


def _compare(got: dict[str, str], *, exp_rtol: float = 0.0) -> list[str]:
    """The keys of ``got`` that are not the recorded bits (or, for :data:`LIBM_EXP_POLICIES`, not within
    ``exp_rtol``)."""
    ref = REFERENCE["indices"]
    assert sorted(got) == sorted(ref)
    bad = []
    for key, value in got.items():
        a, b = float.fromhex(value), float.fromhex(ref[key])
        if key.split("|")[0] in LIBM_EXP_POLICIES and exp_rtol > 0:
            if abs(a - b) > exp_rtol * abs(b):
                bad.append(f"{key}: {a!r} against {b!r}")
        elif value != ref[key]:
            bad.append(f"{key}: {a!r} against {b!r}")
    return bad


pytestmark = pytest.mark.skipif(not REFERENCE, reason="tests/data/reproducibility.json not recorded")


def test_this_process_gives_the_recorded_bits() -> None:
    assert _compare(paper_hex()) == []
    assert reference_table_hash() == REFERENCE["table"]


def test_reference_table_is_sincos_and_within_one_ulp_of_libm() -> None:
    """The reference is :func:`afsmc_gym.dynamics.sincos` bit for bit and at most 1 ulp from ``np.sin``."""
    from afsmc_gym.dynamics import sincos
    from afsmc_gym.signals import paper_reference

    t = _grid()
    yd, dyd, ddyd = paper_reference().grid_evaluate(t)
    s, c = sincos(t)
    assert np.array_equal(yd[:, 0, 0], s) and np.array_equal(dyd[:, 0, 1], c) and np.array_equal(ddyd[:, 0, 0], -s)
    assert np.max(np.abs(s - np.sin(t)) / np.spacing(np.abs(np.sin(t)) + 1e-300)) <= 1.0


def test_another_cpu_target_and_numpy_baseline_give_the_same_bits(tmp_path: Path) -> None:
    """numba compiled for the generic x86-64 target and numpy without its SIMD dispatch: every index is the recorded
    bits, for every controller."""
    got = _emulated(
        tmp_path,
        NUMBA_CPU_NAME="generic",
        NUMBA_CPU_FEATURES="",
        NPY_DISABLE_CPU_FEATURES=" ".join(_numpy_dispatch_on()),
    )
    assert _compare(got["indices"]) == []
    assert got["table"] == REFERENCE["table"]


def test_glibcs_other_variant_gives_the_same_bits(tmp_path: Path) -> None:
    """glibc's SSE2 ``sin``/``cos``/``exp`` (a CPU without FMA/AVX2), with numba's generic target: the reference
    table and CSW and FSW are the recorded bits; VUFSW and VUFSW-fit (libm's ``exp`` in their kernel) are within
    :data:`EXP_RTOL`. The emulation is real: ``np.sin`` gives other bits under it."""
    got = _emulated(tmp_path, GLIBC_TUNABLES="glibc.cpu.hwcaps=-AVX2,-FMA", NUMBA_CPU_NAME="generic")
    if got["np_sin"] == numpy_sin_hash():
        pytest.skip("glibc's sine has no other CPU variant here (no FMA/AVX2, or not glibc): nothing to emulate")
    assert got["table"] == REFERENCE["table"]
    assert _compare(got["indices"], exp_rtol=EXP_RTOL) == []
