"""``afsmc-gym leaderboard`` (or ``python -m afsmc_gym.leaderboard``): score every entry, verified by re-running.

    afsmc-gym leaderboard --jobs 2                       # every entry of leaderboard/entries -> docs/leaderboard.*
    afsmc-gym leaderboard --entry VUFSW --entry CSW      # re-run some entries, merged into the board in --out
    afsmc-gym leaderboard --entry CSW --out /tmp/csw     # a board of CSW alone (a new folder)
    afsmc-gym leaderboard --quick --out /tmp/board       # a reduced protocol (2 s, 3 points per axis): a check
    afsmc-gym leaderboard --add-agent baselines/trained/ppo-s0 --name PPO-s0   # add an agent entry, run nothing
    afsmc-gym leaderboard --write-protocol               # regenerate docs/protocol.md from the code

With ``--entry``, the named entries are re-run and their rows merged into the board already in ``--out``
(default ``docs``): every other entry stays as it was. Without ``--entry`` every entry is re-run and the board
rewritten. Everything is checked before any entry runs: ``--out`` (a folder, or one that can be made; not in
use by another run), the entries (each ``entry.yaml``, with file and line for a malformed one), the agents'
folders, and, with ``--entry``, that the board there was scored under the same protocol. Bad input prints
``afsmc-gym leaderboard: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from afsmc_gym.cli.args import (
    Command,
    add_entry_option,
    add_jobs_option,
    add_no_figures_option,
    add_out_option,
    command_line,
    held_outputs,
)

__all__ = ["add_subparser", "build_parser", "main", "run"]

PROG = "afsmc-gym leaderboard"
#: The one-line help of ``afsmc-gym --help``.
HELP = "the robustness leaderboard: re-run and score every entry under the fixed protocol"


def _configure(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    add_entry_option(p, "re-run this entry and merge its row into the board in --out (repeatable; default: all)")
    p.add_argument("--entries-dir", default="leaderboard/entries", help="the entries' folder (default: %(default)s)")
    p.add_argument("--repo", default=".", help="repository root that agent paths are relative to (default: .)")
    add_out_option(p, None, "output folder (default: docs; with --quick: outputs/leaderboard-quick)")
    p.add_argument("--quick", action="store_true", help="a reduced protocol (2 s runs, 3 points per axis): a check")
    add_jobs_option(p, 1)
    add_no_figures_option(p, "figures/leaderboard.png")
    p.add_argument("--add-agent", metavar="PATH", help="add the agent run folder PATH as an entry (needs --name)")
    p.add_argument("--name", help="the name of the entry that --add-agent writes")
    p.add_argument("--force", action="store_true", help="with --add-agent: overwrite an existing entry of --name")
    p.add_argument("--write-protocol", action="store_true", help="write docs/protocol.md (or --out) and stop")
    return p


def run(args: argparse.Namespace) -> int:
    """Run the command described by parsed ``args``; returns the exit status (errors propagate)."""
    from afsmc_gym.io import atomic_write
    from afsmc_gym.robustness.leaderboard.board import (
        board_header,
        board_markdown,
        load_board,
        merge_rows,
        run_board,
        write_board,
    )
    from afsmc_gym.robustness.leaderboard.entries import add_agent_entry, check_agent_folder, load_entries
    from afsmc_gym.robustness.leaderboard.protocol import PROTOCOL, protocol_markdown, quick_protocol
    from afsmc_gym.validation import check_output_dir

    if args.force and not args.add_agent:
        raise ValueError("--force only applies to --add-agent (it overwrites an existing entry)")
    if args.write_protocol:
        out = check_output_dir(args.out or "docs", "--out")
        with held_outputs(out):
            text = protocol_markdown(PROTOCOL)
            atomic_write(out / "protocol.md", lambda fh: fh.write(text))
        print(f"wrote {out / 'protocol.md'} (protocol {PROTOCOL.version})")
        return 0
    if args.add_agent:
        if not args.name:
            raise ValueError("--add-agent needs --name NAME (the entry's folder name)")
        folder = add_agent_entry(args.entries_dir, args.add_agent, args.name, repo=args.repo, force=args.force)
        print(f"wrote {folder / 'entry.yaml'} and {folder / 'README.md'}")
        return 0
    protocol = quick_protocol() if args.quick else PROTOCOL
    out = Path(args.out or ("outputs/leaderboard-quick" if args.quick else "docs"))
    check_output_dir(out, "--out")
    entries = load_entries(args.entries_dir, args.entry)
    if not entries:
        raise ValueError(f"no entries found in {args.entries_dir!r}")
    for e in entries:
        if e.kind == "agent":
            try:
                check_agent_folder(Path(args.repo) / str(e.path))
            except (FileNotFoundError, ValueError) as exc:
                raise type(exc)(f"entry {e.name!r}: {exc}") from None
    command = command_line("afsmc-gym leaderboard", "leaderboard")

    def say(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    with held_outputs(out):
        earlier = load_board(out, protocol) if args.entry else []
        rows, elapsed = run_board(entries, protocol, repo=args.repo, jobs=args.jobs, say=say, command=command)
        board_command, board_elapsed = command, elapsed
        if earlier:  # the board already in --out stays, with these rows re-run and merged into it
            rows = merge_rows(earlier, rows)
            board_command, board_elapsed = board_header(out)
        paths = write_board(
            rows, protocol, out, command=board_command or command, elapsed=board_elapsed, figure=not args.no_figures
        )
    print(board_markdown(rows, protocol))
    merged = f" (re-ran {', '.join(args.entry)}, kept {len(rows) - len(entries)})" if earlier else ""
    print(
        f"{len(rows)} entries under protocol {protocol.version}{merged} in {elapsed:.1f} s ({args.jobs} process(es)); "
        f"wrote {', '.join(str(p) for p in paths.values())}"
    )
    return 0


#: The command: ``add_subparser`` (under ``afsmc-gym``), ``build_parser`` (standalone) and ``main`` are its methods.
COMMAND = Command("leaderboard", PROG, HELP, __doc__, _configure, run)
add_subparser, build_parser, main = COMMAND.add_subparser, COMMAND.build_parser, COMMAND.main

if __name__ == "__main__":
    sys.exit(main())
