"""``python -m afsmc_gym.leaderboard``: the same command as ``afsmc-gym leaderboard``."""

import sys

from afsmc_gym.robustness.leaderboard.cli import main

sys.exit(main())
