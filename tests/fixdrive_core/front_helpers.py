"""Fixtures shared by the localise / render / prompt / LLM tests (imported by those modules)."""

from __future__ import annotations

from pathlib import Path

import pytest

# LawBreaker's example record starts in lane_540 (ego.start): the scenario of this spec file
# (the law block is the same in every file of LawBreaker's traffic_rule_tests).
LB_SPEC = "lawbreaker/test_cases/traffic_rule_tests/Intersection_with_Double-Direction_Roads.txt"
LB_RECORD = "lawbreaker/example_trace/test.json"


@pytest.fixture(scope="session")
def lawbreaker_record_path(shared_reference: Path) -> Path:
    return shared_reference / LB_RECORD


@pytest.fixture(scope="session")
def lawbreaker_spec_path(shared_reference: Path) -> Path:
    return shared_reference / LB_SPEC


@pytest.fixture(scope="session")
def lawbreaker_record(lawbreaker_record_path: Path):
    from fixdrive_core.records.lawbreaker_json import read_lawbreaker_json

    return read_lawbreaker_json(lawbreaker_record_path)


@pytest.fixture(scope="session")
def lawbreaker_spec(lawbreaker_spec_path: Path):
    import stlrobust

    return stlrobust.compile(lawbreaker_spec_path)


@pytest.fixture(scope="session")
def lawbreaker_localised(lawbreaker_record, lawbreaker_spec):
    """(Localisation, Trace) of the example record against the whole 13-law file, δ = 15."""
    from fixdrive_core.localise import localise_record

    return localise_record(lawbreaker_record, lawbreaker_spec)
