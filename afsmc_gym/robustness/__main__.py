"""``python -m afsmc_gym.robustness``: see :mod:`afsmc_gym.robustness.cli`."""

import sys

from afsmc_gym.robustness.cli import main

sys.exit(main())
