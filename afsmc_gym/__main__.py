"""``python -m afsmc_gym``: the ``afsmc-gym`` command (see :mod:`afsmc_gym.cli`)."""

import sys

from afsmc_gym.cli import main

sys.exit(main())
