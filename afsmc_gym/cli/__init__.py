"""The ``afsmc-gym`` command and its sub-commands (:mod:`afsmc_gym.cli.main`)."""

from afsmc_gym.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
