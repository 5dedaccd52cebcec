"""Shared pytest configuration for napose's Python tests."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

# scenes.py is a test-only helper module beside this file; make it importable whatever pytest's
# import mode is.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

# Hypothesis: deterministic, no deadline (the machine is small and shared), modest example counts.
settings.register_profile(
    "napose",
    derandomize=True,
    deadline=None,
    max_examples=150,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("napose")


@pytest.fixture
def rng(request) -> np.random.Generator:
    """A generator seeded from the test's name: fixed across runs, different across tests."""
    seed = sum(ord(c) * (i + 1) for i, c in enumerate(request.node.name)) % (2**32)
    return np.random.default_rng(seed)
