"""Checks of options shared by several of napose's functions (their values are checked in C++)."""

from __future__ import annotations

import numpy as np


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
