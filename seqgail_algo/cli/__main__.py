"""``python -m seqgail_algo.cli``: the ``crowdnav`` command."""

import sys

from seqgail_algo.cli.main import main

sys.exit(main())
