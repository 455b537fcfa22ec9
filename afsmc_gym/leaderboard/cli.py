"""``afsmc-gym leaderboard`` (or ``python -m afsmc_gym.leaderboard``): score every entry, verified by re-running.

    afsmc-gym leaderboard --jobs 2                       # every entry of leaderboard/entries -> docs/leaderboard.*
    afsmc-gym leaderboard --entry VUFSW --entry CSW      # some entries
    afsmc-gym leaderboard --quick --out /tmp/board       # a reduced protocol (2 s, 3 points per axis): a check
    afsmc-gym leaderboard --add-agent baselines/trained/ppo-s0 --name PPO-s0   # add an agent entry, run nothing
    afsmc-gym leaderboard --write-protocol               # regenerate docs/protocol.md from the code

Bad input prints ``afsmc-gym leaderboard: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from afsmc_gym.argtypes import positive_int

__all__ = ["add_subparser", "build_parser", "main", "run"]

PROG = "afsmc-gym leaderboard"


def _configure(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("--entry", action="append", metavar="NAME", help="score this entry (repeatable; default: all)")
    p.add_argument("--entries-dir", default="leaderboard/entries", help="the entries' folder (default: %(default)s)")
    p.add_argument("--repo", default=".", help="repository root that agent paths are relative to (default: .)")
    p.add_argument("--out", help="output folder (default: docs; with --quick: outputs/leaderboard-quick)")
    p.add_argument("--quick", action="store_true", help="a reduced protocol (2 s runs, 3 points per axis): a check")
    p.add_argument("--jobs", type=positive_int, default=1, help="worker processes (default: %(default)s)")
    p.add_argument("--no-figure", action="store_true", help="skip figures/leaderboard.png")
    p.add_argument("--add-agent", metavar="PATH", help="add the agent run folder PATH as an entry (needs --name)")
    p.add_argument("--name", help="the name of the entry that --add-agent writes")
    p.add_argument("--write-protocol", action="store_true", help="write docs/protocol.md (or --out) and stop")
    p.set_defaults(func=run)
    return p


def add_subparser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``leaderboard`` command to an ``argparse`` sub-parser set."""
    p = subparsers.add_parser(
        "leaderboard",
        help="the robustness leaderboard: re-run and score every entry under the fixed protocol",
        description=__doc__.split("\n\n")[0],
    )
    return _configure(p)


def build_parser() -> argparse.ArgumentParser:
    """The standalone parser of ``python -m afsmc_gym.leaderboard``."""
    return _configure(argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0]))


def run(args: argparse.Namespace) -> int:
    """Run the command described by parsed ``args``; returns the exit status (errors propagate)."""
    from afsmc_gym.leaderboard.board import board_markdown, run_board, write_board
    from afsmc_gym.leaderboard.entries import add_agent_entry, load_entries
    from afsmc_gym.leaderboard.protocol import PROTOCOL, protocol_markdown, quick_protocol

    if args.write_protocol:
        out = Path(args.out or "docs")
        out.mkdir(parents=True, exist_ok=True)
        (out / "protocol.md").write_text(protocol_markdown(PROTOCOL), encoding="utf-8")
        print(f"wrote {out / 'protocol.md'} (protocol {PROTOCOL.version})")
        return 0
    if args.add_agent:
        if not args.name:
            raise ValueError("--add-agent needs --name NAME (the entry's folder name)")
        folder = add_agent_entry(args.entries_dir, args.add_agent, args.name, repo=args.repo)
        print(f"wrote {folder / 'entry.yaml'} and {folder / 'README.md'}")
        return 0
    protocol = quick_protocol() if args.quick else PROTOCOL
    entries = load_entries(args.entries_dir, args.entry)
    if not entries:
        raise ValueError(f"no entries found in {args.entries_dir!r}")
    argv = sys.argv[1:]
    argv = argv[1:] if argv[:1] == ["leaderboard"] else argv
    command = " ".join(["afsmc-gym leaderboard", *argv])

    def say(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    rows, elapsed = run_board(entries, protocol, repo=args.repo, jobs=args.jobs, say=say)
    out = Path(args.out or ("outputs/leaderboard-quick" if args.quick else "docs"))
    paths = write_board(rows, protocol, out, command=command, elapsed=elapsed, figure=not args.no_figure)
    print(board_markdown(rows, protocol))
    print(
        f"{len(rows)} entries under protocol {protocol.version} in {elapsed:.1f} s ({args.jobs} process(es)); "
        f"wrote {', '.join(str(p) for p in paths.values())}"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m afsmc_gym.leaderboard``; bad input prints an error and returns 2."""
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except (ValueError, TypeError, FileNotFoundError, ImportError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
