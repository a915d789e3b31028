"""``python -m runtime.cli``: the ``formation`` command."""

import sys

from runtime.cli import main

sys.exit(main())
