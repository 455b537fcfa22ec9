"""The command-line options that several commands share, written once: ``--out``, ``--jobs``, ``--policy``,
``--agent``, ``--entry``, and the standalone entry point that prints bad input as ``<prog>: error: ...``.

``afsmc-gym robustness`` and ``afsmc-gym leaderboard`` (and their ``python -m`` forms) build their parsers from
these helpers, so an option means the same thing, with the same checks and wording, in every command.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from afsmc_gym.argtypes import positive_int
from afsmc_gym.validation import CLI_ERRORS

__all__ = [
    "add_agent_option",
    "add_entry_option",
    "add_jobs_option",
    "add_out_option",
    "add_policy_option",
    "command_line",
    "standalone_main",
]


def add_out_option(p: argparse.ArgumentParser, default: str | None, what: str = "output folder") -> None:
    """``--out FOLDER`` (``default`` None: the command chooses, and says so in ``what``)."""
    shown = f"(default: {default})" if default is not None else ""
    p.add_argument("--out", default=default, help=f"{what} {shown}".strip())


def add_jobs_option(p: argparse.ArgumentParser, default: int | None, what: str = "worker processes") -> None:
    """``--jobs N``, an integer >= 1 (``default`` None: the command chooses, and says so in ``what``)."""
    shown = f" (default: {default})" if default is not None else ""
    p.add_argument("--jobs", type=positive_int, default=default, help=f"{what}{shown}")


def add_policy_option(p: argparse.ArgumentParser, default_text: str) -> None:
    """``--policy NAME`` (repeatable): a controller by name."""
    from afsmc_gym.vocabulary import CONTROLLER_NAMES

    p.add_argument(
        "--policy",
        action="append",
        metavar="NAME",
        help=f"a controller to run: {', '.join(CONTROLLER_NAMES)} (repeatable; default: {default_text})",
    )


def add_agent_option(p: argparse.ArgumentParser) -> None:
    """``--agent PATH`` (repeatable): a trained agent run folder or model zip."""
    p.add_argument(
        "--agent", action="append", default=[], metavar="PATH", help="a trained agent run folder or zip (repeatable)"
    )


def add_entry_option(p: argparse.ArgumentParser, help_text: str) -> None:
    """``--entry NAME`` (repeatable): a leaderboard entry by its folder name."""
    p.add_argument("--entry", action="append", metavar="NAME", help=help_text)


def command_line(prog: str, command: str) -> str:
    """The command as the user typed it, for the files it writes: ``prog`` and ``sys.argv`` without the
    sub-command name ``command`` when ``afsmc-gym`` was the entry point."""
    argv = sys.argv[1:]
    argv = argv[1:] if argv[:1] == [command] else argv
    return " ".join([prog, *argv])


def standalone_main(
    build_parser: Callable[[], argparse.ArgumentParser],
    run: Callable[[argparse.Namespace], int],
    prog: str,
    argv: Sequence[str] | None = None,
) -> int:
    """Parse ``argv`` and ``run`` it; bad input (:data:`afsmc_gym.validation.CLI_ERRORS`) prints
    ``<prog>: error: <message>`` on stderr and returns 2 instead of a traceback."""
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except CLI_ERRORS as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
