"""``python -m irb140_fast.cli``: the ``irb140-fast`` command."""

import sys

from .app import main

sys.exit(main())
