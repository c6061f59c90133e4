"""``python -m ctrlkit`` is the ``ctrlkit`` command."""

import sys

from ctrlkit.cli import main

sys.exit(main())
