"""``python -m afsmc_gym.cli``: the ``afsmc-gym`` command."""

import sys

from afsmc_gym.cli.main import main

sys.exit(main())
