"""``python -m signnav.cli``: the ``signnav`` command."""

import sys

from signnav.cli import main

sys.exit(main())
