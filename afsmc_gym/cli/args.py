"""The command-line options that several commands share, written once: ``--out``, ``--jobs``, ``--policy``,
``--agent``, ``--entry``, ``--no-figures``; the output folders held for a run (:func:`held_outputs`); and
:class:`Command`, one sub-command's two parsers (under ``afsmc-gym`` and standalone, ``python -m ...``) and its
standalone entry point that prints bad input as ``<prog>: error: ...``.

``afsmc-gym robustness`` and ``afsmc-gym leaderboard`` (and their ``python -m`` forms) build their parsers from
these helpers, so an option means the same thing, with the same checks and wording, in every command.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from afsmc_gym.argtypes import positive_int
from afsmc_gym.validation import CLI_ERRORS

__all__ = [
    "Command",
    "add_agent_option",
    "add_entry_option",
    "add_jobs_option",
    "add_no_figures_option",
    "add_out_option",
    "add_policy_option",
    "command_line",
    "held_outputs",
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


def add_no_figures_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--no-figures`` (``--no-figure`` too): skip the figures ``what`` (``args.no_figures``)."""
    p.add_argument("--no-figures", "--no-figure", dest="no_figures", action="store_true", help=f"skip {what}")


@contextlib.contextmanager
def held_outputs(*folders: str | Path) -> Iterator[None]:
    """Hold every output folder of a run (each once) while it lasts: its lock
    (:func:`afsmc_gym.io.folder_lock`: a second run on it is refused at once), and a folder made for the run only
    is removed again if the run fails (:func:`afsmc_gym.validation.cleanup_on_failure`)."""
    from afsmc_gym.io import folder_lock
    from afsmc_gym.validation import cleanup_on_failure

    with contextlib.ExitStack() as held:
        for folder in dict.fromkeys(str(f) for f in folders):
            held.enter_context(cleanup_on_failure(folder))
            held.enter_context(folder_lock(folder))
        yield


@dataclass(frozen=True)
class Command:
    """One sub-command of ``afsmc-gym`` that also runs standalone (``python -m ...``): ``name``, its ``prog`` for
    messages, the one-line ``help`` of ``afsmc-gym --help``, the module ``doc`` (its first paragraph is the
    description), ``configure`` (adds the options to a parser and returns it) and ``run`` (parsed args -> exit
    status; bad input raises)."""

    name: str
    prog: str
    help: str
    doc: str
    configure: Callable[[argparse.ArgumentParser], argparse.ArgumentParser]
    run: Callable[[argparse.Namespace], int]

    @property
    def description(self) -> str:
        return self.doc.split("\n\n")[0]

    def add_subparser(self, subparsers: Any) -> argparse.ArgumentParser:
        """Add the command to an ``argparse`` sub-parser set (``parser.add_subparsers()``)."""
        p = self.configure(subparsers.add_parser(self.name, help=self.help, description=self.description))
        p.set_defaults(func=self.run)
        return p

    def build_parser(self) -> argparse.ArgumentParser:
        """The standalone parser (``prog``)."""
        p = self.configure(argparse.ArgumentParser(prog=self.prog, description=self.description))
        p.set_defaults(func=self.run)
        return p

    def main(self, argv: Sequence[str] | None = None) -> int:
        """The standalone entry point: bad input prints ``<prog>: error: ...`` and returns 2."""
        return standalone_main(self.build_parser, self.run, self.prog, argv)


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
