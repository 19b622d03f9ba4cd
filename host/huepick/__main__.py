"""``python -m huepick ...`` is the same as the ``huepick`` command."""

import sys

from .cli import main

sys.exit(main())
