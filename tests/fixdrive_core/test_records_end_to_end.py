"""LawBreaker's example record, end to end: JSON -> scenes -> signals -> LawBreaker's numbers.

The goldens are rtamt 0.2.8's values (tests/stlrobust/fixtures/make_rtamt028_golden.py).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import stlrobust
from fixdrive_core.records.format import load_record, save_record
from fixdrive_core.records.lawbreaker_json import read_lawbreaker_json
from fixdrive_core.records.signals import RTAMT_NAMES, to_trace


@pytest.fixture(scope="module")
def golden(repo_root):
    fixtures = repo_root / "tests" / "stlrobust" / "fixtures"
    return (
        json.loads((fixtures / "rtamt028_laws_inputs.json").read_text()),
        json.loads((fixtures / "rtamt028_laws.json").read_text())["laws"],
    )


@pytest.fixture(scope="module")
def record(shared_reference, tmp_path_factory):
    # through the project's own record format, as a user's pipeline would store it
    path = tmp_path_factory.mktemp("rec") / "example.jsonl"
    save_record(read_lawbreaker_json(shared_reference / "lawbreaker" / "example_trace" / "test.json"), path)
    return load_record(path)


def test_converter_gives_the_signals_lawbreaker_monitored(record, golden):
    inputs, _ = golden
    trace = to_trace(record, profile="lawbreaker")
    for canonical, rtamt_name in RTAMT_NAMES.items():
        points = inputs["signals"][rtamt_name]
        np.testing.assert_array_equal(trace.time, [p[0] for p in points])
        np.testing.assert_array_equal(trace[canonical], [p[1] for p in points], err_msg=canonical)


def test_every_law_and_the_violation_moment(record, golden, shared_reference):
    inputs, laws = golden
    spec = stlrobust.compile((shared_reference / inputs["spec_file"]).read_text(), dialect="lawbreaker")
    trace = to_trace(record, profile="lawbreaker")
    assert spec.robustness(trace, profile="lawbreaker") == laws["trace"]["robustness"] == 0.0
    for name, law in spec.laws.items():
        assert law.robustness(trace, profile="lawbreaker") == laws[name]["robustness"], name
    assert spec.laws["law38"].first_below(trace, 0.0, profile="lawbreaker") == 44
    np.testing.assert_array_equal(
        spec.laws["law38"].prefix_robustness(trace, profile="lawbreaker"), laws["law38"]["prefix"]
    )
