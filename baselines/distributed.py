"""The agents' benchmark trainings (algorithms x seeds) as Ray tasks, one command for the whole set.

Usage::

    python -m baselines.distributed [--address ADDR] [--cpus N] [--out runs/benchmark] [--timesteps N]
                                    [--job "--algo sac --residual vufsw --seed 0"] ... [--dry-run]

Without ``--job`` it runs the committed benchmark, the trainings of ``baselines/benchmark_jobs.txt`` (the list that
``baselines/run_benchmark.sh`` runs, :func:`benchmark`), each into the run folder of its name, with the configs'
budgets (``--timesteps`` overrides them). Each job is one ``python -m baselines.train`` command line, run by
:func:`baselines.train.main` in a Ray task of one CPU (torch with one thread), its run folder in ``--out`` on
the machine that runs the task (with a cluster: a shared file system, or collect each node's ``--out``; see
``docs/distributed.md``). Without ``--address`` a local Ray instance with ``--cpus`` CPUs is started; needs
``pip install 'afsmc-gym[distributed]'``. The exit status is 0 when every job succeeded, else 1.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Sequence
from importlib import resources

from afsmc_gym.distributed import RayExecutor, check_address, check_cpus, require_ray
from afsmc_gym.validation import CLI_ERRORS

__all__ = ["benchmark", "check_jobs", "jobs", "main", "run_job"]


def benchmark() -> list[tuple[str, str]]:
    """The committed benchmark, ``(run folder name, baselines.train arguments)`` per training, from
    ``baselines/benchmark_jobs.txt`` (package data: also in an installed wheel)."""
    text = resources.files(__package__ or "baselines").joinpath("benchmark_jobs.txt").read_text(encoding="utf-8")
    out = []
    for line in text.splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, args = line.strip().partition(" ")
            out.append((name, args.strip()))
    return out


def jobs(out: str, timesteps: int | None = None, given: Sequence[str] = ()) -> list[list[str]]:
    """The ``baselines.train`` argument lists: the ``given`` ones, else the benchmark's (each with ``--name``),
    each with ``--out`` and ``--no-progress``, and ``--timesteps`` when given (jobs that set it keep theirs)."""
    lines: list[tuple[str | None, str]] = [(None, g) for g in given] or list(benchmark())
    out_args = []
    for name, line in lines:
        args = shlex.split(line)
        if timesteps is not None and "--timesteps" not in args:
            args += ["--timesteps", str(timesteps)]
        if name is not None:
            args += ["--name", name]
        out_args.append([*args, "--out", out, "--no-progress"])
    return out_args


def check_jobs(todo: Sequence[list[str]]) -> None:
    """Check every job's arguments as ``baselines.train`` would (options, algorithm, config file and its values,
    seed, run folder name) before any Ray worker starts: ``ValueError`` naming the job and what is wrong."""
    import contextlib
    import io

    from .train import check_run_folder_name, check_seed, parse_args, resolve_config

    for k, argv in enumerate(todo, 1):
        where = f"job {k} ({shlex.join(argv)})"
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err):
                args = parse_args(argv)
        except SystemExit:
            lines = [line for line in err.getvalue().splitlines() if line.strip()]
            last = lines[-1].split(": error: ", 1)[-1] if lines else "bad arguments"
            raise ValueError(f"{where}: {last}") from None
        try:
            check_seed(args.seed)
            if args.name is not None:
                check_run_folder_name(args.name)
            with contextlib.redirect_stderr(io.StringIO()):  # the overrides' notes: printed again by the job
                resolve_config(args)
        except CLI_ERRORS as exc:
            raise ValueError(f"{where}: {exc}") from None


def run_job(argv: list[str]) -> tuple[list[str], int, float]:
    """One training (in a Ray worker): ``baselines.train.main(argv)`` with one torch thread; returns
    ``(argv, exit status, wall seconds)``."""
    import torch

    from .train import main as train_main

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    code = train_main(argv)
    return argv, code, time.perf_counter() - t0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m baselines.distributed``."""
    p = argparse.ArgumentParser(prog="python -m baselines.distributed", description=__doc__.split("\n\n")[0])
    p.add_argument("--address", help="a running Ray cluster (default: start a local instance)")
    p.add_argument("--cpus", type=int, default=None, help="CPUs of the local instance (default: all)")
    p.add_argument("--out", default="runs/benchmark", help="folder of the run folders (default: %(default)s)")
    p.add_argument("--timesteps", type=int, default=None, help="agent steps of every job (default: the configs')")
    p.add_argument("--job", action="append", default=[], help="one training's arguments, quoted (repeatable)")
    p.add_argument("--dry-run", action="store_true", help="print the jobs and exit")
    args = p.parse_args(argv)
    todo = jobs(args.out, args.timesteps, args.job)
    try:  # everything that can be checked here is, before Ray starts (a bad job would fail in a worker)
        check_cpus(args.cpus)
        check_jobs(todo)
        if args.address and not args.dry_run:
            check_address(args.address)
    except (ValueError, ConnectionError) as exc:
        print(f"python -m baselines.distributed: error: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        for a in todo:
            print("python -m baselines.train " + shlex.join(a))
        return 0
    try:
        require_ray()
    except ImportError as exc:
        print(f"python -m baselines.distributed: error: {exc}", file=sys.stderr)
        return 2
    failed = 0
    t0 = time.perf_counter()
    with RayExecutor(address=args.address, num_cpus=args.cpus) as ex:
        for a, code, wall in ex.map(run_job, todo):
            failed += code != 0
            print(f"{'ok' if code == 0 else f'FAILED ({code})'}: {shlex.join(a)} ({wall:.0f} s)", flush=True)
    print(f"{len(todo) - failed}/{len(todo)} trainings done in {time.perf_counter() - t0:.0f} s -> {args.out}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
