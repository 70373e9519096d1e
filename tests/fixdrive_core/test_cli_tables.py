"""Terminal tables at 80 columns: the names a user types next are never cut or wrapped (issue 18)."""

from __future__ import annotations

import re

from typer.testing import CliRunner

from fixdrive_core.cli import app
from fixdrive_core.scenarios import benchmark_names, normal_names


def _lines(output: str) -> list[str]:
    return output.splitlines()


def test_scenarios_prints_every_name_whole_on_one_line_at_80_columns():
    res = CliRunner(env={"COLUMNS": "80"}).invoke(app, ["scenarios"])
    assert res.exit_code == 0, res.output
    lines = _lines(res.output)
    assert max(len(line) for line in lines) <= 80
    for name in benchmark_names() + normal_names():
        assert any(re.match(rf"\s*{re.escape(name)}\s", line) for line in lines), name
    assert "…" not in res.output
    # a spec of many laws wraps between law names, so every law name appears whole
    assert re.search(r"\blaw53\b", res.output)


def test_scenarios_shows_titles_when_they_fit():
    from fixdrive_core.scenarios import load

    res = CliRunner(env={"COLUMNS": "80"}).invoke(app, ["scenarios", "--kind", "benchmark"])
    assert res.exit_code == 0 and "…" not in res.output
    words = set(res.output.split())
    assert "title" in words and set(load("S2").title.split()) <= words  # wrapped between words, none cut


def test_simulate_keeps_outcome_and_verdict_words_whole_and_explains_the_energy():
    res = CliRunner(env={"COLUMNS": "80"}).invoke(app, ["simulate", "S4", "--seeds", "1"])
    assert res.exit_code == 0, res.output
    assert "…" not in res.output
    assert max(len(line) for line in _lines(res.output)) <= 80
    row = next(line for line in _lines(res.output) if re.match(r"\s+0\s", line))
    assert "arrived" in row and "VIOLATED" in row
    assert "outcome" in res.output and "verdict" in res.output
    assert "ΔKE kJ: the paper's energy" in res.output and "change in kinetic energy" in res.output
