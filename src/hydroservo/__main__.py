"""``python -m hydroservo``: the same as the ``hydroservo`` command."""

import sys

from .cli import main

sys.exit(main())
