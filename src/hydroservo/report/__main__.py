"""``python -m hydroservo.report [OUT_DIR]``: write the reproduction report."""

from . import _main

raise SystemExit(_main())
