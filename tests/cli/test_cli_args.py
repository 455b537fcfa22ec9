"""The option block that ``afsmc-gym robustness`` and ``afsmc-gym leaderboard`` share (afsmc_gym/cli/args.py): the
same options declared once, both parsers of a command from one :class:`Command`, the output folders held alike."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from afsmc_gym.cli import args as cli_args
from afsmc_gym.cli import build_parser as main_parser
from afsmc_gym.cli import leaderboard, robustness
from afsmc_gym.io import FolderInUseError, folder_lock

COMMANDS = (robustness.COMMAND, leaderboard.COMMAND)


def _actions(p: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {s: a for a in p._actions for s in a.option_strings}


def _sub(p: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c.name)
def test_a_command_has_the_same_options_under_afsmc_gym_and_standalone(command: cli_args.Command) -> None:
    standalone, nested = command.build_parser(), _sub(main_parser(), command.name)
    assert standalone.prog == command.prog and standalone.description == nested.description == command.description
    a, b = _actions(standalone), _actions(nested)
    assert a.keys() == b.keys()
    for opt in a:
        assert (a[opt].dest, a[opt].help, a[opt].type, a[opt].default) == (
            b[opt].dest,
            b[opt].help,
            b[opt].type,
            b[opt].default,
        ), opt
    assert standalone.get_default("func") is command.run and nested.get_default("func") is command.run


def test_the_shared_options_are_one_declaration() -> None:
    rob, lb = (_actions(c.build_parser()) for c in COMMANDS)
    # --jobs: the same type (an integer >= 1) and the same refusal in both
    assert rob["--jobs"].type is lb["--jobs"].type is cli_args.positive_int
    # --no-figures (and its short form --no-figure) in both, one dest
    for acts in (rob, lb):
        assert acts["--no-figures"] is acts["--no-figure"] and acts["--no-figures"].dest == "no_figures"
    assert (
        lb["--no-figures"].help == "skip figures/leaderboard.png" and rob["--no-figures"].help == "skip the PNG figures"
    )
    assert rob["--out"].default == "outputs/robustness" and lb["--out"].default is None
    for c in COMMANDS:
        ns = c.build_parser().parse_args(["--no-figure"])
        assert ns.no_figures is True and c.build_parser().parse_args([]).no_figures is False


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c.name)
def test_bad_jobs_is_refused_alike(command: cli_args.Command, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        command.build_parser().parse_args(["--jobs", "0"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usage: {command.prog}") and "--jobs" in err and "'0'" in err


def test_command_main_prints_bad_input_and_returns_2(capsys: pytest.CaptureFixture[str]) -> None:
    def run(ns: argparse.Namespace) -> int:
        raise ValueError(f"bad --out {ns.out!r}")

    def configure(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
        cli_args.add_out_option(p, "x")
        return p

    cmd = cli_args.Command("demo", "afsmc-gym demo", "a demo", "one line\n\nmore", configure, run)
    assert cmd.description == "one line"
    assert cmd.main(["--out", "y"]) == 2
    assert capsys.readouterr().err == "afsmc-gym demo: error: bad --out 'y'\n"


def test_held_outputs_locks_each_folder_and_removes_a_new_one_on_failure(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "new" / "b"
    a.mkdir()
    with pytest.raises(RuntimeError, match="boom"), cli_args.held_outputs(a, b, a):  # a twice: held once
        assert (a / ".afsmc-gym.lock").exists() and (b / ".afsmc-gym.lock").exists()
        raise RuntimeError("boom")
    assert a.is_dir() and not (a / ".afsmc-gym.lock").exists()  # it existed: kept, released
    assert not (tmp_path / "new").exists()  # made for the run: removed with the folder above it
    with folder_lock(a), pytest.raises(FolderInUseError, match="in use"), cli_args.held_outputs(a):
        pass
