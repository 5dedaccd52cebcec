"""``python -m napose``: the napose command line."""

from napose.tools.cli import main

raise SystemExit(main())
