"""``python -m saht.cli``: the ``saht`` command."""

import sys

from saht.cli import main

sys.exit(main())
