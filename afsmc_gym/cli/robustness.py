"""``afsmc-gym robustness`` (or ``python -m afsmc_gym.robustness``): every policy over seeded perturbed scenarios.

    python -m afsmc_gym.robustness --config configs/robustness.yaml --out outputs/robustness

Reads the scenario description (a YAML file, :mod:`afsmc_gym.robustness.config`; default: the built-in
defaults, which ``configs/robustness.yaml`` writes out), runs the controllers batched on the native vector env
(and any trained agent, one env at a time), prints the Monte-Carlo summary table and writes ``scenarios.csv``,
``runs.csv``, ``results.json``, ``summary.md`` and two figures into ``--out``, each file atomically.
Command-line options override the file's top-level settings. The folders written (``--out``, ``--docs``) are
checked and held for the run before it starts (:func:`afsmc_gym.io.folder_lock`): a second run on the same
folder is refused at once instead of mixing its files with the first's. Bad input prints
``afsmc-gym robustness: error: ...`` (naming the bad value) and exits with status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from afsmc_gym.argtypes import nonnegative_int, positive_float
from afsmc_gym.cli.args import (
    Command,
    add_agent_option,
    add_jobs_option,
    add_no_figures_option,
    add_out_option,
    add_policy_option,
    command_line,
    held_outputs,
)

__all__ = ["add_subparser", "build_parser", "main", "run"]

PROG = "afsmc-gym robustness"
#: The one-line help of ``afsmc-gym --help``.
HELP = "every policy over seeded perturbed scenarios: sweeps, Monte Carlo, summary table and plots"


def _configure(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--config", help="scenario YAML (default: the built-in defaults = configs/robustness.yaml)")
    add_out_option(p, "outputs/robustness")
    add_policy_option(p, "the config's")
    add_agent_option(p)
    p.add_argument("--n", type=nonnegative_int, help="Monte-Carlo scenarios (0: none; default: the config's)")
    p.add_argument(
        "--agent-monte-carlo",
        type=nonnegative_int,
        metavar="N",
        help="Monte-Carlo scenarios each agent runs, the first N (agents run one scenario at a time; default: all)",
    )
    p.add_argument("--horizon", type=positive_float, help="seconds per run (default: the config's)")
    p.add_argument("--seed", type=nonnegative_int, help="master seed (default: the config's)")
    p.add_argument(
        "--parts",
        nargs="+",
        choices=("sweep", "monte_carlo"),
        default=["sweep", "monte_carlo"],
        help="which scenario sets to run besides the nominal one (default: both)",
    )
    add_jobs_option(p, None, "worker processes, or Ray tasks at a time with --backend ray (default: the CPUs)")
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local: worker processes on this machine; ray: the same scenario batches as Ray tasks, on a local "
        "instance or on the cluster of --address (pip install 'afsmc-gym[distributed]'; default: %(default)s)",
    )
    p.add_argument(
        "--address",
        help="with --backend ray: a running cluster (auto, HEAD:6379 or ray://HEAD:10001; default: start a local "
        "instance with --jobs CPUs)",
    )
    p.add_argument(
        "--from-results",
        metavar="FOLDER",
        help="run nothing: summarise and plot again the results.json in FOLDER (with --docs: rewrite the docs page)",
    )
    add_no_figures_option(p, "the PNG figures")
    p.add_argument(
        "--docs",
        metavar="FOLDER",
        help="also write FOLDER/robustness.md and FOLDER/figures/robustness_*.png (the committed docs: --docs docs)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _note(message: str) -> None:
    print(f"{PROG}: note: {message}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark described by parsed ``args``; returns the exit status (errors propagate)."""
    from afsmc_gym.validation import check_output_dir

    if args.address and args.backend != "ray":
        raise ValueError(f"--address {args.address} needs --backend ray")

    # every output is checked before any run starts
    if not (args.from_results and args.docs):
        check_output_dir(args.out, "--out")
    if args.docs:
        check_output_dir(args.docs, "--docs")
    command = command_line("python -m afsmc_gym.robustness", "robustness")
    written_to = [*([] if args.from_results and args.docs else [args.out]), *([args.docs] if args.docs else [])]
    with held_outputs(*written_to):
        return _run(args, command)


def _run(args: argparse.Namespace, command: str) -> int:
    from afsmc_gym.robustness.config import RobustnessConfig, load_config
    from afsmc_gym.robustness.files import write_docs, write_results
    from afsmc_gym.robustness.runner import run_benchmark
    from afsmc_gym.robustness.scenarios import generate_scenarios
    from afsmc_gym.robustness.stats import summarize
    from afsmc_gym.robustness.tables import monte_carlo_markdown
    from afsmc_gym.validation import cleanup_on_failure

    if args.from_results:
        from afsmc_gym.robustness.files import load_results

        result = load_results(args.from_results)
        if args.docs:
            written = write_docs(result, args.docs, command=command)
        else:
            written = write_results(result, args.out, figures=not args.no_figures)
        print(monte_carlo_markdown(summarize(result)))
        print(f"wrote {', '.join(str(p) for p in written.values())}")
        return 0
    config = load_config(args.config) if args.config else RobustnessConfig()
    changes: dict[str, Any] = {}
    if args.config:
        file_values = config.to_dict()
        given = {
            "policies": args.policy,
            "horizon": args.horizon,
            "agent_monte_carlo": args.agent_monte_carlo,
            "seed": args.seed,
        }
        for key, value in given.items():
            if value is not None and file_values[key] != value:
                option = "--" + key.replace("_", "-") if key != "policies" else "--policy"
                _note(f"{option} {value} overrides {key}: {file_values[key]} of {args.config}")
        mc_n = (file_values["monte_carlo"] or {}).get("n")
        if args.n is not None and mc_n is not None and mc_n != args.n:
            _note(f"--n {args.n} overrides monte_carlo.n: {mc_n} of {args.config}")
    if args.policy:
        changes["policies"] = list(args.policy)
    if args.agent:
        for path in args.agent:
            if not Path(path).exists():
                raise FileNotFoundError(f"agent path {path!r} does not exist")
        changes["agents"] = [*config.agents, *args.agent]
    if args.horizon is not None:
        changes["horizon"] = args.horizon
    if args.agent_monte_carlo is not None:
        changes["agent_monte_carlo"] = args.agent_monte_carlo
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.n is not None:
        if args.n == 0:
            changes["monte_carlo"] = None
        else:
            mc = config.to_dict()["monte_carlo"] or {}
            changes["monte_carlo"] = {**mc, "n": args.n}
    if changes:
        config = config.replace(**changes)
    for path in config.agents:
        if not Path(path).exists():
            raise FileNotFoundError(f"agent path {path!r} does not exist")
    scenarios = generate_scenarios(config, parts=args.parts)
    jobs = args.jobs or max(1, min(os.cpu_count() or 1, len(config.policies) * 2 + len(config.agents)))
    executor = None
    if args.backend == "ray":
        from afsmc_gym.distributed import RayExecutor, require_ray

        require_ray()
        address = args.address

        def executor(n: int) -> RayExecutor:
            return RayExecutor(address=address, num_cpus=None if address else n)

    result = run_benchmark(config, scenarios, jobs=jobs, progress=not args.no_progress, executor=executor)
    result.settings["backend"] = args.backend if args.address is None else f"ray ({args.address})"
    result.settings["command"] = command
    with cleanup_on_failure(args.out):  # a failed write leaves no half-made new folder
        paths = write_results(result, args.out, figures=not args.no_figures)
    if args.docs:
        paths.update({f"docs_{k}": v for k, v in write_docs(result, args.docs, command=command).items()})
    if any(s.group == "monte_carlo" for s in scenarios):
        print(monte_carlo_markdown(summarize(result)))
    print(
        f"{len(result.policies)} policies over {len(scenarios)} scenarios of {config.horizon:g} s in "
        f"{result.elapsed:.1f} s ({jobs} process(es)); wrote {', '.join(p.name for p in paths.values())} to {args.out}"
    )
    return 0


#: The command: ``add_subparser`` (under ``afsmc-gym``), ``build_parser`` (standalone) and ``main`` are its methods.
COMMAND = Command("robustness", PROG, HELP, __doc__, _configure, run)
add_subparser, build_parser, main = COMMAND.add_subparser, COMMAND.build_parser, COMMAND.main

if __name__ == "__main__":
    sys.exit(main())
