"""``napose bench``: benchmarks of napose against its peers (OpenCV, PoseLib; ``napose[peers]``), one module per suite (not tests)."""

from __future__ import annotations

import argparse


def command_line(args: argparse.Namespace) -> str:
    """The ``napose bench <suite> --option value ...`` command that repeats a run, from its parsed
    arguments (options left empty are left out)."""
    options = " ".join(
        f"--{k.replace('_', '-')} {' '.join(map(str, v)) if isinstance(v, list) else v}"
        for k, v in vars(args).items()
        if k not in ("command", "bench", "run") and v != ""
    )
    return f"napose bench {args.bench} {options}"
