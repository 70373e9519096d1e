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
