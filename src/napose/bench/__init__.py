"""``napose bench``: benchmarks (not tests), one module per suite."""
