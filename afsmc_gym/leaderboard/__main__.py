"""``python -m afsmc_gym.leaderboard``: the same command as ``afsmc-gym leaderboard``."""

import sys

from afsmc_gym.cli.leaderboard import main

sys.exit(main())
