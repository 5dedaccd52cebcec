"""Checks of options shared by several of napose's functions (their values are checked in C++)."""

from __future__ import annotations

import numpy as np


def check_robust_integers(min_trials, max_trials, min_inliers, seed) -> None:
    """The integer options of estimate(): a ValueError naming the first that is not an integer,
    or a seed outside [0, 2**64)."""
    for name, value in (("min_trials", min_trials), ("max_trials", max_trials),
                        ("min_inliers", min_inliers), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(f"{name}: must be an integer, got {value!r}")
    if not 0 <= seed < 2**64:
        raise ValueError(f"seed: must lie in [0, 2**64), got {seed}")


def final_refinement(refine, names: tuple[str, ...]) -> str:
    """The C++ final refinement of estimate() (RobustOptions::final_refinement) that ``refine``
    selects: True the maximum-likelihood one ("ml"), False "none", or one of ``names`` by name;
    a ValueError otherwise."""
    if isinstance(refine, (bool, np.bool_)):
        return "ml" if refine else "none"
    if isinstance(refine, str) and refine in names:
        return refine
    choices = ", ".join(repr(name) for name in names)
    raise ValueError(f"refine: must be True, False, {choices}, got {refine!r}")
