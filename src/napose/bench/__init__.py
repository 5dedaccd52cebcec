"""napose bench: benchmarks of napose against its peers, one module per suite (``napose bench
SUITE``); each suite module has ``configure(parser)`` and ``run(args)``."""

import pkgutil

SUITES = tuple(sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")))
