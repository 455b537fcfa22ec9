"""Command line: ``afsmc-gym evaluate`` (Tables 2-3 and Figures 1-4), ``afsmc-gym report`` (docs/reproduction.md),
``afsmc-gym fit`` (the VUFSW-fit preset), ``afsmc-gym robustness``, ``afsmc-gym leaderboard`` and ``afsmc-gym warmup``
(compile the kernels into the cache).

Also runnable as ``python -m afsmc_gym.cli``. ``evaluate`` runs the controllers (CSW, FSW, VUFSW and the fitted
VUFSW-fit unless ``--policy`` picks some) and the SB3 agents given by ``--agent PATH`` or found under
``baselines/trained/*/``, prints the table beside the paper's, and writes ``results.json``, ``results.csv``,
``results.md`` and the PNG figures into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from afsmc_gym.argtypes import positive_float, positive_int
from afsmc_gym.validation import CLI_ERRORS

__all__ = ["build_parser", "main"]

#: Where ``evaluate`` looks for committed agents when ``--agents-dir`` is not given (a clone's layout).
DEFAULT_AGENTS_DIR = "baselines/trained"


def note(message: str) -> None:
    """A remark that changes nothing but that the user should see (on stderr)."""
    print(f"afsmc-gym: note: {message}", file=sys.stderr)


def build_parser() -> argparse.ArgumentParser:
    """The ``afsmc-gym`` argument parser."""
    from afsmc_gym._version import __version__

    parser = argparse.ArgumentParser(prog="afsmc-gym", description=__doc__.split("\n\n")[0])
    parser.add_argument("--version", action="version", version=f"afsmc-gym {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evaluate", help="score policies with the paper's indices; write results and figures")
    ev.add_argument("--out", default="outputs/evaluation", help="output folder (default: %(default)s)")
    ev.add_argument(
        "--policy",
        action="append",
        metavar="NAME",
        help="a controller to run: CSW, FSW, VUFSW, VUFSW-fit or a reference (PD, CTC, CTC-plain, NMPC, NMPC-plain, "
        "CTC-oracle; docs/references.md) (repeatable). With no --policy and no --agent: every controller of the paper "
        "and the agents found under --agents-dir; with either, exactly the policies named",
    )
    ev.add_argument(
        "--agent", action="append", default=[], metavar="PATH", help="an SB3 agent run folder or zip (repeatable)"
    )
    ev.add_argument(
        "--agents-dir",
        default=None,
        help="score every agent found in the sub-folders of this folder if stable-baselines3 is installed "
        f"(default: {DEFAULT_AGENTS_DIR}, relative to the current folder; a folder given here must exist)",
    )
    ev.add_argument("--no-discover", action="store_true", help="do not look for agents in --agents-dir")
    ev.add_argument(
        "--discover",
        action="store_true",
        help="look for agents in --agents-dir even when --policy or --agent names the policies",
    )
    ev.add_argument(
        "--horizons",
        nargs="+",
        type=positive_float,
        default=[20.0, 100.0],
        metavar="SECONDS",
        help="horizons in s (default: 20 100, the paper's Tables 2 and 3; one run of the longest gives all)",
    )
    ev.add_argument(
        "--control-period",
        type=positive_float,
        default=1e-3,
        help="control period in s; the controllers' dt follows it (default: %(default)s)",
    )
    ev.add_argument("--substeps", type=positive_int, default=1, help="RK4 plant steps per control period")
    ev.add_argument("--config", help="YAML file of controller sections (see afsmc_gym.config); default: the paper's")
    ev.add_argument("--jobs", type=positive_int, help="worker processes (default: one per policy, at most the CPUs)")
    ev.add_argument(
        "--plot-horizon", type=positive_float, help="time axis of the figures in s (default: shortest horizon)"
    )
    ev.add_argument("--no-figures", action="store_true", help="skip Figures 1-4")
    ev.add_argument("--no-progress", action="store_true", help="no progress bar")

    rp = sub.add_parser("report", help="regenerate docs/reproduction.md with its figures and the ablation")
    rp.add_argument("--out", default="docs", help="output folder (default: %(default)s)")
    rp.add_argument("--jobs", type=positive_int, help="worker processes (default: the CPUs)")
    rp.add_argument(
        "--quick",
        action="store_true",
        help="short horizons (1 s and 2 s) and no 0.1 ms runs: to check the machinery, not for the docs",
    )
    rp.add_argument("--no-progress", action="store_true", help="no progress bar")
    rp.add_argument("--no-fit", action="store_true", help="leave out the bound fit (`afsmc-gym fit`, about 5 min)")
    ft = sub.add_parser(
        "fit",
        help="fit VUFSW's per-joint bound M (and study FSW's Ms) to Tables 2-3 by a batched grid; write the preset",
    )
    ft.add_argument(
        "--out", default="docs", help="output folder: fit.md, figures/fit_*.png, fit/ (default: %(default)s)"
    )
    ft.add_argument("--jobs", type=positive_int, help="worker processes (default: the CPUs)")
    ft.add_argument("--quick", action="store_true", help="3 x 3 grids over 2 s: to check the machinery only")
    ft.add_argument("--no-progress", action="store_true", help="print nothing while the grids run")
    wu = sub.add_parser("warmup", help="compile every kernel into numba's cache (the install step runs it)")
    wu.add_argument("--quiet", action="store_true", help="print nothing")
    wu.add_argument(
        "--mpc",
        action="store_true",
        help="also build NMPC's generated C code for NMPC and NMPC-plain into ~/.cache/afsmc_gym/nmpc (needs the "
        "extra [mpc] and gcc; minutes the first time, cached by content after)",
    )
    from afsmc_gym.cli.robustness import add_subparser as add_robustness

    add_robustness(sub)
    from afsmc_gym.cli.leaderboard import add_subparser as add_leaderboard

    add_leaderboard(sub)
    from afsmc_gym.paper.front import add_subparser as add_front

    add_front(sub)
    return parser


def _evaluate(args: argparse.Namespace) -> int:
    from afsmc_gym.config import load_configs
    from afsmc_gym.paper.results import write_results
    from afsmc_gym.sim import default_jobs, discover_agents, evaluate, resolve_specs, sb3_missing
    from afsmc_gym.sim.policies import AgentSpec
    from afsmc_gym.validation import check_input_dir, check_output_dir, cleanup_on_failure

    # every input and output is checked here, before any run starts
    check_output_dir(args.out, "--out")
    configs = load_configs(args.config) if args.config else None
    # explicit policies mean exactly those: discovery only when none is named, or when asked for
    named = bool(args.policy or args.agent)
    specs = resolve_specs(args.policy if args.policy or not args.agent else [], args.agent, configs)
    if args.agent and sb3_missing():
        raise ImportError(
            "scoring SB3 agents (--agent) needs stable-baselines3, which is not installed: pip install -e '.[rl]'"
        )
    if args.no_discover and (args.agents_dir is not None or args.discover):
        flag = "--agents-dir" if args.agents_dir is not None else "--discover"
        raise ValueError(f"{flag} and --no-discover contradict each other: give one of them")
    if args.discover or args.agents_dir is not None or not (named or args.no_discover):
        agents_dir = DEFAULT_AGENTS_DIR if args.agents_dir is None else args.agents_dir
        if args.agents_dir is not None:
            check_input_dir(args.agents_dir, "--agents-dir")
        found = discover_agents(agents_dir)
        if not found:
            where = Path(agents_dir).resolve()
            why = "it does not exist" if not where.is_dir() else "it has no agent sub-folders"
            note(f"found no agents to score: looked in {where} ({why}); --agent PATH scores one")
        elif sb3_missing():
            note(f"{len(found)} agent(s) under {agents_dir} not scored: stable-baselines3 is not installed")
        else:
            given = {Path(a).resolve() for a in args.agent}
            extra = [s for s in found if Path(s.path).resolve() not in given]
            specs += [AgentSpec(s.path, optional=True) for s in extra]
    jobs = args.jobs or default_jobs(len(specs))
    ev = evaluate(
        specs,
        args.horizons,
        control_period=args.control_period,
        substeps=args.substeps,
        record=not args.no_figures,
        jobs=jobs,
        progress=not args.no_progress,
    )
    with cleanup_on_failure(args.out):  # a failed write leaves no half-made new folder
        paths = write_results(ev, args.out, figures=not args.no_figures, t_max=args.plot_horizon)
    names = ", ".join(ev.rollouts)
    print(ev.table.to_markdown())
    print(
        f"{len(ev.rollouts)} policies ({names}) over {max(args.horizons):g} s in {ev.elapsed:.2f} s "
        f"({jobs} process(es)); wrote {', '.join(p.name for p in paths.values())} to {args.out}"
    )
    return 0


def _report(args: argparse.Namespace) -> int:
    from afsmc_gym.paper.report import build_report
    from afsmc_gym.validation import check_output_dir

    check_output_dir(args.out, "--out")
    path = build_report(args.out, jobs=args.jobs, quick=args.quick, progress=not args.no_progress, fit=not args.no_fit)
    print(f"wrote {path}")
    return 0


def _fit(args: argparse.Namespace) -> int:
    from afsmc_gym.paper.fit_report import write_fit
    from afsmc_gym.sim.harness import default_jobs
    from afsmc_gym.validation import check_output_dir

    check_output_dir(args.out, "--out")
    jobs = args.jobs or default_jobs(2)
    say = None if args.no_progress else (lambda msg: print(msg, file=sys.stderr, flush=True))
    study, _, _ = write_fit(args.out, jobs=jobs, quick=args.quick, progress=say)
    m1, m2, d = study.fitted
    print(
        f"VUFSW-fit: M = ({m1:g}, {m2:g}), distance to the paper x{d:.4f} "
        f"(published M = (2, 2): x{float(study.vufsw_coarse.distance[0, 0]):.4f}); "
        f"{study.elapsed:.0f} s of grids; wrote {Path(args.out) / 'fit.md'} and {Path(args.out) / 'fit'}/"
    )
    return 0


def _warmup(args: argparse.Namespace) -> int:
    from afsmc_gym.kernels.warmup import warmup

    seconds = warmup(verbose=not args.quiet)
    if not args.quiet:
        print(f"afsmc-gym warmup: {len(seconds)} kernels in {sum(seconds.values()):.1f} s", file=sys.stderr)
    if args.mpc:
        import time

        from afsmc_gym.controllers import make_controller

        for name in ("NMPC", "NMPC-plain"):
            t0 = time.perf_counter()
            make_controller(name)  # builds (or finds in the cache) the generated C of its solver
            if not args.quiet:
                print(f"afsmc-gym warmup: {name} built in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``afsmc-gym`` / ``python -m afsmc_gym.cli``; returns the exit status.

    Bad input (an unknown policy, a missing agent path, a missing optional dependency) prints
    ``afsmc-gym: error: ...`` and returns 2.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "evaluate":
            return _evaluate(args)
        if args.command == "fit":
            return _fit(args)
        if args.command == "warmup":
            return _warmup(args)
        if args.command == "robustness":
            from afsmc_gym.cli.robustness import run as run_robustness

            return run_robustness(args)
        if args.command == "leaderboard":
            from afsmc_gym.cli.leaderboard import run as run_leaderboard

            return run_leaderboard(args)
        if args.command == "front":
            from afsmc_gym.paper.front import run as run_front

            return run_front(args)
        return _report(args)
    except CLI_ERRORS as exc:
        print(f"afsmc-gym: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
