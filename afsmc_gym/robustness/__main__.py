"""``python -m afsmc_gym.robustness``: see :mod:`afsmc_gym.cli.robustness`."""

import sys

from afsmc_gym.cli.robustness import main

sys.exit(main())
