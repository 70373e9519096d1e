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
    assert spec.robustness(trace, semantics="lawbreaker") == laws["trace"]["robustness"] == 0.0
    for name, law in spec.laws.items():
        assert law.robustness(trace, semantics="lawbreaker") == laws[name]["robustness"], name
    assert spec.laws["law38"].first_below(trace, 0.0, semantics="lawbreaker") == 44
    np.testing.assert_array_equal(
        spec.laws["law38"].prefix_robustness(trace, semantics="lawbreaker"), laws["law38"]["prefix"]
    )


def test_trace_cli_then_eval_cli_with_lawbreaker_semantics_gives_lawbreakers_numbers(
    shared_reference, golden, tmp_path
):
    # the two commands a user runs: fixdrive trace --profile lawbreaker, then stlrobust eval
    # --semantics lawbreaker on the CSV it wrote (one keyword per meaning: the signal
    # profile on the record, the semantics on the evaluation)
    from typer.testing import CliRunner

    from fixdrive_core.cli import app as fixdrive_app
    from stlrobust.cli import app as stlrobust_app

    inputs, laws = golden
    csv = tmp_path / "t.csv"
    record = shared_reference / "lawbreaker" / "example_trace" / "test.json"
    made = CliRunner().invoke(fixdrive_app, ["trace", str(record), "--profile", "lawbreaker", "-o", str(csv)])
    assert made.exit_code == 0, made.output
    spec_path = shared_reference / inputs["spec_file"]
    result = CliRunner().invoke(
        stlrobust_app, ["eval", str(spec_path), str(csv), "--semantics", "lawbreaker", "--prefix", "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["semantics"] == "lawbreaker"
    assert data["overall"]["robustness"] == laws["trace"]["robustness"] == 0.0
    for law in data["laws"]:
        assert law["robustness"] == laws[law["name"]]["robustness"], law["name"]
    law38 = next(law for law in data["laws"] if law["name"] == "law38")
    assert law38["moments"][0]["k"] == 44
