"""The mudrive command line: check, fmt, schema, compile."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

import mudrive
from mudrive.cli import app

runner = CliRunner()


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_check_ok_warnings_and_errors(tmp_path: Path, reference_programs: dict[str, str]) -> None:
    good = _write(tmp_path, "s1.mud", reference_programs["fixdrive_s1_repair.mud"])
    result = runner.invoke(app, ["check", str(good)])
    assert result.exit_code == 0, result.output
    assert "ok: 1 program checked" in result.output
    bad = _write(tmp_path, "bad.mud", 'rule "x" trigger always then follow_dist(500) end')
    result = runner.invoke(app, ["check", str(good), str(bad)])
    assert result.exit_code == 1
    assert "bad.mud:1:42: error: follow_dist(distance_m) = 500 is out of range 0..100 m" in result.output


def test_check_json_output_and_werror(tmp_path: Path) -> None:
    path = _write(tmp_path, "w.mud", 'rule "a" trigger always then stop end rule "a" trigger always then wait end')
    result = runner.invoke(app, ["check", "--json", str(path)])
    assert result.exit_code == 0
    assert [d["code"] for d in json.loads(result.stdout)] == ["duplicate-name"]
    assert runner.invoke(app, ["check", "--werror", str(path)]).exit_code == 1


def test_check_reads_llm_answers_and_syntax_errors(tmp_path: Path) -> None:
    answer = _write(tmp_path, "answer.json", json.dumps({"rules": []}))
    result = runner.invoke(app, ["check", str(answer)])
    assert result.exit_code == 1 and "$.rules: error: a program needs at least one rule" in result.output
    broken = _write(tmp_path, "broken.mud", 'rule "x" trigger always then stop')
    result = runner.invoke(app, ["check", str(broken)])
    assert result.exit_code == 1 and "broken.mud:1:34: error: unexpected end of input" in result.output
    missing = runner.invoke(app, ["check", str(tmp_path / "nope.mud")])
    assert missing.exit_code == 2 and "cannot read" in missing.output


def test_fmt_prints_checks_and_writes(tmp_path: Path) -> None:
    path = _write(tmp_path, "p.mud", 'rule "x" trigger always then stop_dist (8)   # note\nend')
    result = runner.invoke(app, ["fmt", str(path)])
    assert result.exit_code == 0
    assert result.stdout == 'rule "x"\ntrigger\n  always\nthen\n  stop_dist(8)\nend\n'
    assert runner.invoke(app, ["fmt", "--check", str(path)]).exit_code == 1
    refused = runner.invoke(app, ["fmt", "--write", str(path)])
    assert refused.exit_code == 1 and "would drop 1 comment(s)" in refused.output
    assert "# note" in path.read_text()
    assert runner.invoke(app, ["fmt", "--write", "--drop-comments", str(path)]).exit_code == 0
    assert runner.invoke(app, ["fmt", "--check", str(path)]).exit_code == 0
    assert mudrive.parse(path.read_text()) == mudrive.parse('rule "x" trigger always then stop_dist(8) end')


def test_schema_outputs(mudrive_fixtures: Path) -> None:
    result = runner.invoke(app, ["schema"])
    assert result.exit_code == 0
    assert json.loads(result.stdout) == json.loads((mudrive_fixtures / "schema.strict.json").read_text())
    assert json.loads(runner.invoke(app, ["schema", "--tool"]).stdout)["function"]["strict"] is True
    assert json.loads(runner.invoke(app, ["schema", "--response-format"]).stdout)["type"] == "json_schema"
    names = runner.invoke(app, ["schema", "--names"]).stdout
    assert "  obstacle_stop_dist(distance_m)  (= dynamic_obstacle_stop_dist, stop_dist)" in names


def test_compile_apollo(tmp_path: Path, reference_programs: dict[str, str], shared_reference: Path) -> None:
    src = _write(tmp_path, "s1.mud", reference_programs["fixdrive_s1_repair.mud"])
    out = tmp_path / "once.txt"
    result = runner.invoke(app, ["compile", str(src), "--target", "apollo", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_text() == (shared_reference / "mudrive" / "apollo_backend" / "s1.txt").read_text()
    latched = _write(tmp_path, "u.mud", 'rule "u" trigger always then stop until launch end')
    result = runner.invoke(app, ["compile", str(latched), "--target", "apollo"])
    assert result.exit_code == 1 and "'until' cannot be compiled" in result.output
    assert runner.invoke(app, ["compile", str(latched), "--target", "carla"]).exit_code == 2


def test_check_reads_markdown_code_blocks_with_the_file_s_line_numbers(shared_reference: Path) -> None:
    path = shared_reference / "mudrive" / "programs" / "udriver_rules.md"
    result = runner.invoke(app, ["check", "--json", str(path)])
    assert result.exit_code == 0
    units = [d for d in json.loads(result.stdout) if d["code"] == "unit"]
    lines = path.read_text(encoding="utf-8").splitlines()
    assert units and all("ego_speed_leq(0.5)" in lines[d["span"]["line"] - 1] for d in units)


# ------------------------------------------------------------------ issue 17: files and paths

PROGRAM = 'rule "slow" trigger always then max_plan_speed(20) end\n'


def test_issue_17_compile_refuses_an_output_it_cannot_write_before_compiling(tmp_path: Path) -> None:
    path = _write(tmp_path, "p.mud", PROGRAM)
    missing = runner.invoke(app, ["compile", str(path), "-o", str(tmp_path / "missing-dir" / "x.txt")])
    assert missing.exit_code == 2 and isinstance(missing.exception, SystemExit)
    assert "missing-dir does not exist" in missing.output
    folder = runner.invoke(app, ["compile", str(path), "-o", str(tmp_path)])
    assert folder.exit_code == 2 and "it is a folder" in folder.output


def test_issue_17_fmt_write_reports_a_file_it_cannot_write(tmp_path: Path, monkeypatch) -> None:
    path = _write(tmp_path, "p.mud", 'rule "slow" trigger always then max_plan_speed(20)   end')

    def read_only(self, *args, **kwargs):  # the file system refuses, as for a read-only file
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "write_text", read_only)
    result = runner.invoke(app, ["fmt", "--write", str(path)])
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit)
    assert f"cannot write {path}: Permission denied" in result.output


def test_issue_17_replay_takes_the_time_column_of_a_trace_or_names_the_accepted_ones(tmp_path: Path) -> None:
    program = _write(tmp_path, "p.mud", PROGRAM)
    trace = _write(tmp_path, "t.csv", "time,ego_speed_kmh\n0,10\n0.1,12\n")
    ok = runner.invoke(app, ["replay", str(program), str(trace), "--json"])
    assert ok.exit_code == 0, ok.output
    timeline = json.loads(ok.stdout)
    assert timeline["ticks"] == 2 and timeline["segments"][0]["end_s"] == 0.1
    untimed = runner.invoke(app, ["replay", str(program), str(_write(tmp_path, "u.csv", "t,ego_speed_kmh\n0,10\n"))])
    assert untimed.exit_code == 1 and "time_s or time" in untimed.output
    unknown = runner.invoke(app, ["replay", str(program), str(_write(tmp_path, "s.csv", "time,speed\n0,10\n"))])
    assert unknown.exit_code == 1 and "s.csv: " in unknown.output and "'speed'" in unknown.output
    plot = runner.invoke(app, ["replay", str(program), str(trace), "--plot", str(tmp_path / "nope" / "p.png")])
    assert plot.exit_code == 2 and "nope does not exist" in plot.output


def test_replay_of_an_unreadable_trace_names_the_file(tmp_path: Path) -> None:
    program = _write(tmp_path, "p.mud", PROGRAM)
    binary = tmp_path / "t.csv"
    binary.write_bytes(b"time,ego_speed_kmh\n0,\xff\xfe\n")  # not UTF-8
    result = runner.invoke(app, ["replay", str(program), str(binary)])
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit), result.output
    assert f"cannot read {binary}" in result.output
