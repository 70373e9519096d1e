"""Issue 17: the fixdrive commands check files, paths and options before the work starts,
and say what is wrong (no tracebacks, the real file names, no internal locations)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fixdrive_core.cli import app
from fixdrive_core.config import PipelineConfig
from fixdrive_core.errors import FixdriveError, FixdriveInputError
from fixdrive_core.pipeline import Pipeline, resolve_target
from fixdrive_core.verify import run_task
from front_helpers import LB_RECORD, LB_SPEC

BAD_SPEC = "law1 = G(speed < );\ntrace |= law1;\n"


def invoke(*args: str):
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result


class _Counting:
    """Counts the simulator runs the pipeline asks for (the real runs, through run_task)."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, task):
        self.calls += 1
        return run_task(task)


def test_issue_17_an_unknown_law_is_refused_before_any_run():
    runs = _Counting()
    with Pipeline(config=PipelineConfig(law="law99", seeds=1, workers=1), run=runs) as pipe:
        with pytest.raises(FixdriveInputError, match="no law named 'law99'") as err:
            pipe.run("S4")
    assert runs.calls == 0 and "law38" in str(err.value)


def test_issue_17_repair_names_a_missing_target_or_spec_file(tmp_path):
    result = invoke("repair", tmp_path / "nope.json", "-o", tmp_path / "r")
    assert result.exit_code == 1 and "nope.json: no such file" in result.output
    result = invoke("repair", "S4", "--spec", tmp_path / "nope.txt", "-o", tmp_path / "r")
    assert result.exit_code == 1 and "nope.txt: no such file" in result.output and "lacks signal" not in result.output
    assert not (tmp_path / "r").exists()


def test_issue_17_spec_errors_carry_the_file_name_and_no_internal_location(tmp_path):
    spec = tmp_path / "bad_spec.txt"
    spec.write_text(BAD_SPEC, encoding="utf-8")
    result = invoke("repair", "S4", "--spec", spec, "-o", tmp_path / "r", "--seeds", "1")
    assert result.exit_code == 1
    assert f"{spec}:1:18: error: unexpected ')'" in result.output
    assert "<string>" not in result.output and "parser.py" not in result.output


def test_issue_17_resolve_target_tells_a_spec_file_from_a_formula(tmp_path):
    with pytest.raises(FixdriveInputError, match="no such file"):
        resolve_target("S4", "nope.txt")
    with pytest.raises(FixdriveInputError, match="no such file"):
        resolve_target("S4", tmp_path / "law_file")
    target = resolve_target("S4", "trace |= G(speed < 200);")
    assert target.spec_name == "<spec>"


def test_issue_17_a_lawbreaker_record_given_to_repair_is_explained(shared_reference, tmp_path):
    result = invoke("repair", shared_reference / LB_RECORD, "-o", tmp_path / "r")
    assert result.exit_code == 1
    assert "lawbreaker-json record" in result.output and "'scenario0'" in result.output
    assert "fixdrive localise" in result.output  # where such a record can go


def test_issue_17_repair_refuses_an_existing_file_as_its_folder(tmp_path):
    existing = tmp_path / "EXISTING"
    existing.write_text("keep me")
    result = invoke("repair", "S4", "-o", existing)
    assert result.exit_code == 1 and "is a file, expected a folder" in result.output
    assert existing.read_text() == "keep me"


def test_issue_17_simulate_checks_its_folder_and_names_a_bad_program(tmp_path):
    existing = tmp_path / "EXISTING"
    existing.write_text("")
    result = invoke("simulate", "S4", "--seeds", "1", "-o", existing)
    assert result.exit_code == 1 and "is a file, expected a folder" in result.output
    bad = tmp_path / "bad.mud"
    bad.write_text('rule "a" trigger always then max_plan_speed(20 end\n')
    result = invoke("simulate", "S4", "--seeds", "1", "--program", bad)
    assert result.exit_code == 1 and f"{bad}:1:48: error:" in result.output and "<string>" not in result.output
    result = invoke("simulate", tmp_path / "nope.json", "--seeds", "1")
    assert result.exit_code == 1 and "no such file" in result.output


def test_issue_17_localise_checks_options_first_and_says_error_once(shared_reference, tmp_path):
    spec = shared_reference / LB_SPEC
    result = invoke("localise", tmp_path / "no_record.json", "--spec", spec, "--mode", "foo")
    assert result.exit_code == 1 and "unknown mode 'foo'" in result.output
    result = invoke("localise", tmp_path / "no_record.json", "--spec", spec, "--delta", "nan")
    assert result.exit_code == 1 and "delta" in result.output
    result = invoke("localise", tmp_path / "no_record.json", "--spec", spec, "--law", "law99")
    assert result.exit_code == 1 and "no law named 'law99'" in result.output
    result = invoke("localise", tmp_path / "no_record.json", "--spec", spec)
    assert result.exit_code == 1 and "no_record.json: no such file" in result.output
    bad = tmp_path / "bad_spec.txt"
    bad.write_text(BAD_SPEC)
    result = invoke("localise", shared_reference / LB_RECORD, "--spec", bad)
    assert result.exit_code == 1 and result.output.count("error:") == 1 and result.output.startswith(f"{bad}:1:18: error:")
    result = invoke("localise", shared_reference / LB_RECORD, "--spec", tmp_path / "none.txt")
    assert result.exit_code == 1 and "none.txt: no such file" in result.output


def test_issue_17_render_prompt_and_trace_refuse_outputs_they_cannot_write(shared_reference, tmp_path):
    record = shared_reference / LB_RECORD
    result = invoke("render", record, "--at", "3", "-o", tmp_path / "x.txt")
    assert result.exit_code == 1 and ".png" in result.output and not (tmp_path / "x.txt").exists()
    result = invoke("prompt", record, "--spec", shared_reference / LB_SPEC, "-o", tmp_path / "missing" / "p.json")
    assert result.exit_code == 1 and "missing does not exist" in result.output
    result = invoke("trace", record, "-o", tmp_path / "missing" / "t.csv")
    assert result.exit_code == 1 and "missing does not exist" in result.output


def test_issue_17_propose_checks_the_model_before_reading_the_record(tmp_path, monkeypatch):
    monkeypatch.delenv("FIXDRIVE_MODEL", raising=False)
    result = invoke("propose", tmp_path / "no_record.json", "--spec", tmp_path / "no_spec.txt", "-o", tmp_path / "out")
    assert result.exit_code == 1 and "no model name" in result.output


def test_issue_17_pipeline_errors_are_fixdrive_errors():
    # the message of a spec that does not compile, raised through the library as well
    with pytest.raises(FixdriveError) as err:
        resolve_target("S4", Path(__file__).parent / "no_such_spec.txt")
    assert "no_such_spec.txt" in str(err.value)


def test_issue_17_a_scenario_file_with_a_bad_spec_is_reported_at_load(tmp_path):
    import fixdrive_core.scenarios as scenarios

    data = json.loads((Path(scenarios.__file__).parent / "data" / "s4_passes_on_red.json").read_text())
    data["spec"] = BAD_SPEC
    path = tmp_path / "bad_scenario.json"
    path.write_text(json.dumps(data))
    for command in ("simulate", "repair"):
        result = invoke(command, path, "--seeds", "1", *(["-o", tmp_path / "r"] if command == "repair" else []))
        assert result.exit_code == 1, command
        assert result.output.startswith(f"{path} (spec):1:18: error: unexpected ')'"), result.output
