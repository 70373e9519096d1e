"""Shared test configuration: Hypothesis profiles and the path to the reference data.

Profiles (select with ``HYPOTHESIS_PROFILE``): ``ci`` (default, a bounded sample that keeps the
suite fast on 2 cores), ``thorough`` (the long runs the docs quote, e.g. 100,000 fuzz inputs).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], print_blob=True
)
settings.register_profile("dev", max_examples=200, deadline=None)
settings.register_profile(
    "thorough",
    max_examples=100_000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# The engine's tests run its compiled tier (the path of every long job); the Python tier that
# small jobs take is checked against it in tests/stlrobust/test_tier.py. Subprocesses the tests
# start inherit this unless they set it themselves.
os.environ.setdefault("STLROBUST_TIER", "compiled")

REPO_ROOT = Path(__file__).resolve().parents[1]
# The public reference material (specs, records, programs) lives beside the project; a
# user's clone does not have it, so tests that need it skip and say why.
SHARED = REPO_ROOT.parent / "shared" / "reference"


@pytest.fixture(scope="session")
def shared_reference() -> Path:
    if not SHARED.is_dir():
        pytest.skip(f"reference data not found at {SHARED} (it sits beside the repository, not in it)")
    return SHARED


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT
