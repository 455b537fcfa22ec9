"""The Ray backend: the same scenario batches as the local backend's worker processes, the same numbers bit for
bit (a local Ray instance of 2 CPUs); skipped when ray is not installed."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from afsmc_gym.cli import robustness as rcli
from afsmc_gym.robustness import RobustnessConfig, generate_scenarios, run_benchmark
from afsmc_gym.vocabulary import INDICES

ray = pytest.importorskip("ray")

from afsmc_gym.distributed import RayExecutor  # noqa: E402

TINY: dict[str, Any] = {
    "horizon": 0.2,
    "monte_carlo": {"n": 5},
    "sweeps": {"m1": [-0.25, 0.25], "disturbance_shape": ["noise", "step"]},
    "policies": ["CSW", "FSW", "VUFSW"],
}


@pytest.fixture(scope="module")
def local_ray() -> Any:
    """One local Ray instance (2 CPUs) for the module; the executors below connect to it."""
    executor = RayExecutor(num_cpus=2)
    yield executor
    executor.shutdown()


def test_ray_backend_gives_the_local_numbers_bit_for_bit(local_ray: RayExecutor) -> None:
    assert local_ray.cpus == 2
    config = RobustnessConfig.from_dict(TINY)
    scenarios = generate_scenarios(config)
    local = run_benchmark(config, scenarios, jobs=2)
    remote = run_benchmark(config, scenarios, jobs=2, executor=lambda n: RayExecutor())
    one = run_benchmark(config, scenarios, jobs=1, executor=lambda n: RayExecutor())
    for other in (remote, one):
        assert other.policies == local.policies
        for name in local.policies:
            a, b = local.runs[name], other.runs[name]
            assert np.array_equal(a.scenario_ids, b.scenario_ids)
            assert a.status == b.status
            for i in INDICES:
                assert np.array_equal(a.indices[i], b.indices[i], equal_nan=True)
            assert np.array_equal(a.peak_torque, b.peak_torque, equal_nan=True)
            assert np.array_equal(a.diverged_at, b.diverged_at, equal_nan=True)
    assert ray.is_initialized()  # an executor that connected leaves the instance it did not start running


def test_robustness_cli_on_ray(local_ray: RayExecutor, tmp_path: Path) -> None:
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(json.dumps(TINY), encoding="utf-8")  # JSON is YAML
    common = ["--config", str(cfg), "--no-progress", "--no-figures", "--jobs", "2"]
    assert rcli.main([*common, "--out", str(tmp_path / "local")]) == 0
    assert rcli.main([*common, "--out", str(tmp_path / "ray"), "--backend", "ray"]) == 0
    a = json.loads((tmp_path / "local" / "results.json").read_text())
    b = json.loads((tmp_path / "ray" / "results.json").read_text())
    assert a["runs"] == b["runs"] and a["summary"] == b["summary"]
    assert b["meta"]["settings"]["backend"] == "ray"


def test_address_needs_the_ray_backend(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert rcli.main(["--address", "auto", "--out", str(tmp_path / "o")]) == 2
    assert "--address auto needs --backend ray" in capsys.readouterr().err


@pytest.mark.slow
def test_distributed_trainings_run_as_ray_tasks(local_ray: RayExecutor, tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    from baselines import distributed

    out = tmp_path / "runs"
    job = "--algo ppo --seed 3 --timesteps 64 --eval-freq 64 --name ppo-tiny"
    assert distributed.main(["--out", str(out), "--job", job]) == 0
    assert (out / "ppo-tiny" / "best_model.zip").is_file()


def test_distributed_benchmark_is_the_list_of_run_benchmark() -> None:
    """One list of the benchmark's trainings (baselines/benchmark_jobs.txt) for both runners; each folder name says
    what its arguments train (<algo>[-residual[-fit]][-robust]-s<seed>, -robust for a config with randomised plants
    and actuators), as the reports read it."""
    import re

    from baselines import distributed

    root = Path(__file__).resolve().parents[2]
    script = (root / "baselines" / "run_benchmark.sh").read_text()
    assert "benchmark_jobs.txt" in script and "--algo" not in script.split("JOBLIST=", 1)[1].split("\n", 1)[0]
    bench = distributed.benchmark()
    names = [n for n, _ in bench]
    assert len(names) == len(set(names)) == 28
    # the committed agents are those trainings (the untrained TD3 residuals were dropped from both; the TD3
    # residuals of configs/td3_residual_fit_n20.yaml and configs/td3_residual_n20.yaml are in both)
    assert set(names) == {p.name for p in (root / "baselines" / "trained").iterdir() if p.is_dir()}
    for name, line in bench:
        args = line.split()
        algo = args[args.index("--algo") + 1]
        seed = args[args.index("--seed") + 1]
        base = args[args.index("--residual") + 1] if "--residual" in args else None
        suffix = {None: "", "vufsw": "-residual", "vufsw-fit": "-residual-fit"}[base]
        if "--config" in args and "robust" in Path(args[args.index("--config") + 1]).stem:
            suffix += "-robust"
        assert name == f"{algo}{suffix}-s{seed}", (name, line)
        assert re.fullmatch(r"[a-z0-9-]+", name)
    todo = distributed.jobs("out", None)
    assert [a[a.index("--name") + 1] for a in todo] == names
    assert all("--timesteps" not in a and a[-3:] == ["--out", "out", "--no-progress"] for a in todo)
    assert all(a[a.index("--timesteps") + 1] == "500" for a in distributed.jobs("out", 500))
    given = distributed.jobs("o", None, ["--algo ppo --seed 9"])
    assert given == [["--algo", "ppo", "--seed", "9", "--out", "o", "--no-progress"]]


def test_a_registered_loader_reaches_the_ray_workers(local_ray: RayExecutor, tmp_path: Path) -> None:
    """An agent loader registered at run time, a lambda (Ray sends it with cloudpickle), loads the agent in the Ray
    worker; the numbers are those of one process."""
    from types import SimpleNamespace

    import gymnasium as gym

    from afsmc_gym.controllers import make_controller
    from afsmc_gym.robustness import run_agent
    from afsmc_gym.sim import policies, register_agent_loader, unregister_agent_loader

    def agent(path: str) -> Any:
        ctrl = make_controller("CSW")
        return SimpleNamespace(
            name="lambda-agent", predict=ctrl.predict, make_env=lambda h: gym.make("TwoLinkTracking-v0", horizon=h)
        )

    register_agent_loader("lambda", lambda path: agent(path))
    try:
        assert policies.agent_loader_names()[0] == "lambda"
        config = RobustnessConfig.from_dict({**TINY, "horizon": 0.05, "sweeps": None, "policies": ["CSW"]})
        scenarios = generate_scenarios(config)
        remote = run_benchmark(config, scenarios, jobs=2, agents=[str(tmp_path)], executor=lambda n: RayExecutor())
        alone = run_agent(str(tmp_path), scenarios, config)
    finally:
        unregister_agent_loader("lambda")
    assert list(remote.runs) == ["CSW", "lambda-agent"]
    for i in INDICES:
        assert np.array_equal(remote.runs["lambda-agent"].indices[i], alone.indices[i], equal_nan=True)


# ---------------------------------------------------------------------- bad input, refused before Ray starts
def _closed_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])  # closed once the with ends: nothing listens there


def test_an_unreachable_head_is_refused_within_the_timeout(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from afsmc_gym.distributed import check_address
    from baselines import distributed

    address = f"127.0.0.1:{_closed_port()}"
    started: list[Any] = []
    monkeypatch.setattr(ray, "init", lambda *a, **k: started.append(a))
    with pytest.raises(ConnectionError, match=rf"no Ray head answers at --address '{address}' within 0\.5 s"):
        RayExecutor(address=address, connect_timeout=0.5)
    with pytest.raises(ConnectionError, match="no Ray head answers"):
        check_address(f"ray://{address}", 0.5)
    for bad in ("nowhere", "host:", "host:99999", ":80"):
        with pytest.raises(ValueError, match=r"--address must be 'auto', 'host:port' or 'ray://host:port'"):
            check_address(bad)
    job = ["--job", "--algo ppo --seed 0", "--out", str(tmp_path)]
    assert distributed.main(["--address", address, *job]) == 2
    assert f"error: no Ray head answers at --address '{address}'" in capsys.readouterr().err
    rb = ["--backend", "ray", "--address", address, "--out", str(tmp_path / "rb"), "--n", "1", "--no-progress"]
    assert rcli.main([*rb, "--horizon", "0.05", "--no-figures"]) == 2
    assert f"no Ray head answers at --address '{address}'" in capsys.readouterr().err
    assert started == []  # Ray was never asked to connect


@pytest.mark.parametrize("cpus", ["0", "-2"])
def test_zero_cpus_is_refused(cpus: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from baselines import distributed

    assert distributed.main(["--cpus", cpus, "--job", "--algo ppo --seed 0", "--out", str(tmp_path)]) == 2
    assert f"--cpus must be a whole number >= 1 (each task takes one CPU), got {cpus}" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"--cpus must be a whole number >= 1"):
        RayExecutor(num_cpus=int(cpus))


@pytest.mark.parametrize(
    ("job", "message"),
    [
        ("--algo dqn --seed 0", r"job 1 \(--algo dqn --seed 0 .*\): argument --algo: invalid choice: 'dqn'"),
        ("--algo ppo --seed -1", r"job 1 .*--seed must be a whole number in \[0, 2\*\*32 - 1\], got -1"),
        ("--algo ppo --timesteps 0", r"job 1 .*n_timesteps must be finite and > 0, got 0"),
        ("--algo sac --residual pid", r"job 1 .*unknown controller 'pid'; valid names are"),
        ("--algo ppo --config nowhere.yaml", r"job 1 .*training config not found: nowhere\.yaml"),
        ("--algo ppo --name ../up", r"job 1 .*--name must be a single folder name inside --out"),
    ],
)
def test_bad_job_lines_are_refused_before_ray_starts(
    job: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from baselines import distributed

    started: list[Any] = []
    monkeypatch.setattr(ray, "init", lambda *a, **k: started.append(a))
    assert distributed.main(["--job", "--algo ppo --seed 1", "--job", job, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("python -m baselines.distributed: error: ")
    assert re_search(message.replace("job 1", "job 2"), err), err
    assert started == []


def re_search(pattern: str, text: str) -> bool:
    import re

    return re.search(pattern, text) is not None
