"""The compiled kernels (afsmc_gym.kernels) against the dense numpy oracle of tests/oracle.py.

Hypothesis draws the controller, its parameters, its estimates (inside, on and outside the projection bounds;
beta on both sides of its bound and of either sign) and the observations (inside and beyond the universes of the
fuzzy sets). Tolerance: 1e-12, relative and absolute: the kernel sums the 16 active rules where the oracle sums all
81 (zeros included) in numpy's order, so the two agree to a few ulps, never bit for bit.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from oracle import dense_step

from afsmc_gym.controllers import make_controller

TOL = {"rtol": 1e-12, "atol": 1e-12}


def _theta(rng: np.random.Generator, shape: tuple[int, ...], bound: np.ndarray, where: str) -> np.ndarray:
    """Estimates of ``shape`` (N, 2, m) whose rows are inside, exactly on or outside their bounds (N, 2)."""
    th = rng.normal(size=shape)
    nrm = np.linalg.norm(th, axis=-1, keepdims=True)
    if where == "inside":
        return th / nrm * bound[..., None] * rng.uniform(0.1, 0.95, size=nrm.shape)
    if where == "outside":
        return th / nrm * bound[..., None] * rng.uniform(1.0 + 1e-9, 3.0, size=nrm.shape)
    if where == "on":  # one entry equal to the bound: the norm is the bound exactly (sqrt(fl(M^2)) == M)
        out = np.zeros(shape)
        k = rng.integers(0, shape[-1], size=shape[:-1])
        np.put_along_axis(out, k[..., None], bound[..., None] * rng.choice([-1.0, 1.0], size=k.shape)[..., None], -1)
        return out
    return th * 0.0


@st.composite
def cases(draw: st.DrawFn) -> tuple[str, dict, int, int, str, float, bool]:
    name = draw(st.sampled_from(["CSW", "FSW", "VUFSW"]))
    overrides: dict = {"projection": draw(st.booleans()) or draw(st.booleans())}
    overrides["Me"] = (draw(st.floats(0.01, 3.0)), draw(st.floats(0.01, 3.0)))
    overrides["lam"] = (draw(st.floats(0.5, 10.0)), draw(st.floats(0.5, 10.0)))
    overrides["gamma1"] = draw(st.floats(0.0, 50.0))
    overrides["dt"] = draw(st.sampled_from([1e-4, 1e-3, 1e-2]))
    if name == "CSW":
        overrides["k0"] = draw(st.floats(0.0, 5.0))
        overrides["csw_omega_hat"] = draw(st.booleans())
    elif name == "FSW":
        overrides["Ms"] = (draw(st.floats(0.5, 60.0)), draw(st.floats(0.5, 60.0)))
        overrides["fsw_contracted_input"] = draw(st.booleans())
        overrides["gamma2"] = draw(st.floats(0.0, 50.0))
    else:
        overrides["M"] = (draw(st.floats(0.1, 6.0)), draw(st.floats(0.1, 6.0)))
        overrides["gamma3"] = draw(st.floats(0.0, 50.0))
    n = draw(st.integers(1, 5))
    seed = draw(st.integers(0, 2**31 - 1))
    where = draw(st.sampled_from(["inside", "on", "outside", "zero"]))
    scale = draw(st.sampled_from([0.1, 0.7, 2.0, 10.0]))
    per_env = draw(st.booleans())
    return name, overrides, n, seed, where, scale, per_env


@settings(max_examples=300, deadline=None)
@given(cases())
def test_one_step_equals_the_dense_oracle(case: tuple[str, dict, int, int, str, float, bool]) -> None:
    name, overrides, n, seed, where, scale, per_env = case
    rng = np.random.default_rng(seed)
    ctrl = make_controller(name, num_envs=n, **overrides)
    c = ctrl.config
    bounds: dict[str, np.ndarray] = {}
    if per_env:
        for field in ctrl.env_bound_fields:
            vals = np.array(getattr(c, field)) * rng.uniform(0.3, 2.0, size=(n, 2))
            ctrl.set_env_bounds(field, vals)
            bounds[field] = vals
    me = bounds.get("Me", np.broadcast_to(np.array(c.Me), (n, 2)))
    ctrl._theta_e[:] = _theta(rng, ctrl._theta_e.shape, me, where)
    ctrl._omega_hat[:] = rng.normal(size=(n, 2))
    if name == "FSW":
        ms = bounds.get("Ms", np.broadcast_to(np.array(c.Ms), (n, 2)))
        ctrl._theta_s[:] = _theta(rng, ctrl._theta_s.shape, ms, where)
    if name == "VUFSW":
        m = bounds.get("M", np.broadcast_to(np.array(c.M), (n, 2)))
        sign = rng.choice([-1.0, 1.0], size=(n, 2))
        factor = {"inside": 0.5, "on": 1.0, "outside": 1.5, "zero": 0.0}[where]
        ctrl._beta[:] = sign * m * factor
    obs = rng.normal(scale=scale, size=(n, 14))
    before = ctrl.internals()
    u_ref, new, parts = dense_step(c, before, obs, bounds, dt=ctrl.dt)
    u = ctrl.act(obs)
    assert_allclose(u, u_ref, **TOL)
    for i, key in enumerate(("s", "u_eq", "u_sw", "u_c")):
        assert_allclose(ctrl._parts[:, i], parts[key], err_msg=key, **TOL)
    after = ctrl.internals()
    for key, value in new.items():
        assert_allclose(after[key], value, err_msg=key, **TOL)


@pytest.mark.parametrize("name", ["CSW", "FSW", "VUFSW"])
def test_a_non_finite_observation_changes_nothing(name: str) -> None:
    ctrl = make_controller(name, num_envs=3)
    rng = np.random.default_rng(0)
    for _ in range(50):
        ctrl.act(rng.normal(size=(3, 14)))
    before = ctrl.internals()
    obs = rng.normal(size=(3, 14))
    obs[2, 5] = np.nan
    with pytest.raises(ValueError, match=r"non-finite entries at \(env, index\) \[\[2, 5\]\]"):
        ctrl.act(obs)
    for key, value in ctrl.internals().items():
        assert np.array_equal(value, before[key])


def test_no_cache_location_degrades_to_compiling_in_memory(tmp_path: Path) -> None:
    """Where numba finds nowhere to cache (read-only install, no writable home), the kernels compile in memory
    with one warning instead of failing at import."""
    code = (
        "import warnings, numpy as np\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    from afsmc_gym.controllers import make_controller\n"
        "print(len([x for x in w if 'nowhere to cache' in str(x.message)]), make_controller('CSW').act(np.zeros(14)))\n"
    )
    root = Path(__file__).resolve().parents[2]
    env = {
        **os.environ,
        "NUMBA_CACHE_LOCATOR_CLASSES": "oracle.NoCacheLocator",
        "PYTHONPATH": os.pathsep.join([str(root), str(root / "tests")]),
    }
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True, check=True
    ).stdout
    assert out.startswith("1 [0. 0.]"), out


# ---------------------------------------------------------------------------------------------- the kernels' cache
def test_kernel_cache_stamp_covers_every_inlined_source() -> None:
    """A package kernel's cache is stamped with the contents of every file a kernel compiles in (numba alone stamps
    a kernel's own file only: a change of dynamics.py would leave the old compiled plant in use)."""
    import hashlib
    from pathlib import Path

    from afsmc_gym.kernels import jit as kjit
    from afsmc_gym.kernels.loop import closed_loop
    from afsmc_gym.kernels.plant import plant_envs, plant_lockstep

    package = Path(kjit.__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for name in kjit.KERNEL_SOURCES:
        digest.update(name.encode())
        digest.update((package / name).read_bytes())
    assert kjit.sources_stamp() == digest.hexdigest()
    for kernel in (plant_envs, plant_lockstep, closed_loop):
        locator = kernel._cache._impl.locator
        assert isinstance(locator, kjit._KernelSourcesStamp)
        assert locator.get_source_stamp()[1] == kjit.sources_stamp()
    # every file that a kernel module imports numba code from is in the stamp
    for name in kjit.KERNEL_SOURCES:
        assert (package / name).is_file(), name
    imported = {"dynamics.py"} | {
        f"kernels/{p.name}" for p in (package / "kernels").glob("*.py") if p.name != "__init__.py"
    }
    assert imported <= set(kjit.KERNEL_SOURCES)


def test_kernel_cache_locators_decline_files_outside_the_package(tmp_path) -> None:
    from afsmc_gym.kernels import jit as kjit

    def f(x: float) -> float:
        return x

    assert kjit._InTree.from_function(f, str(tmp_path / "elsewhere.py")) is None
