"""``python -m napose``: the napose command line."""

from napose.cli import main

raise SystemExit(main())
