"""``fixdrive trace``: records to trace files that stlrobust reads back."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from fixdrive_core.cli import app
from fixdrive_core.records.format import save_record
from fixdrive_core.records.io import read_record, record_kind
from fixdrive_core.records.lawbreaker_json import read_lawbreaker_json
from fixdrive_core.records.signals import to_trace
from stlrobust.trace import Trace

runner = CliRunner()


@pytest.fixture(scope="module")
def example(shared_reference):
    return shared_reference / "lawbreaker" / "example_trace" / "test.json"


@pytest.mark.parametrize(("suffix", "profile"), [(".csv", "lawbreaker"), (".parquet", "corrected")])
def test_trace_command_writes_what_stlrobust_reads(example, tmp_path, suffix, profile):
    out = tmp_path / f"trace{suffix}"
    result = runner.invoke(app, ["trace", str(example), "--profile", profile, "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "68 samples x 50 signals" in result.output
    written = Trace.read(out)
    expected = to_trace(read_lawbreaker_json(example), profile=profile)
    assert written.names == expected.names
    # the time unit travels with the file: LawBreaker's sequence/10 is not seconds
    assert written.time_unit == expected.time_unit == ("lb" if profile == "lawbreaker" else "s")
    np.testing.assert_array_equal(written.time, expected.time)
    for name in expected.names:
        np.testing.assert_array_equal(written[name], expected[name], err_msg=name)


def test_stlrobust_eval_accepts_the_trace(example, tmp_path, shared_reference):
    from stlrobust.cli import app as stl_app

    out = tmp_path / "trace.csv"
    assert runner.invoke(app, ["trace", str(example), "--profile", "lawbreaker", "-o", str(out)]).exit_code == 0
    spec = shared_reference / "lawbreaker" / "test_cases" / "traffic_rule_tests" / "intersection_go_straight.txt"
    # (the engine compiles its kernels on the first evaluation in a process: a slow call alone)
    result = runner.invoke(stl_app, ["eval", str(spec), str(out), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["overall"]["robustness"] == 0.0  # the yellow-light violation
    assert [law["name"] for law in report["laws"]][:2] == ["law38", "law44"] and len(report["laws"]) == 13
    assert report["time_unit"] == "lb"
    text = runner.invoke(stl_app, ["eval", str(spec), str(out), "--prefix"]).output
    assert "t = 0 .. 35.7 lb" in text and " s)" not in text


def test_bad_input_gives_a_message_not_a_traceback(example, tmp_path):
    bad = tmp_path / "bad.json"
    text = example.read_text()
    bad.write_text(text[: len(text) // 3])
    result = runner.invoke(app, ["trace", str(bad), "-o", str(tmp_path / "t.csv")])
    assert result.exit_code == 1 and "malformed JSON" in result.output and "Traceback" not in result.output
    result = runner.invoke(app, ["trace", str(example), "--profile", "rtamt", "-o", str(tmp_path / "t.csv")])
    assert result.exit_code == 2 and "lawbreaker" in result.output


def test_read_record_chooses_the_reader_by_content(example, tmp_path):
    record = read_lawbreaker_json(example)
    assert record_kind(example) == "lawbreaker-json"
    for name in ("r.jsonl", "r.jsonl.gz", "r.any"):
        save_record(record, tmp_path / name)
        assert record_kind(tmp_path / name) == "fixdrive"
        assert read_record(tmp_path / name) == record
    (tmp_path / "x.bin").write_bytes(b"\x00\x01garbage")
    from fixdrive_core.records import RecordError

    with pytest.raises(RecordError, match="unknown record format"):
        read_record(tmp_path / "x.bin")
    assert json.loads((tmp_path / "r.jsonl").read_text().splitlines()[0])["scenes"] == 68
