"""The repair report: JSON, a self-contained offline HTML page, Markdown, the pictures and the chosen program."""

from __future__ import annotations

import json
import re

import mudrive
from repair_helpers import s5_report  # noqa: F401 (fixture)


def test_save_writes_every_file_and_the_json_is_strict(tmp_path, s5_report):
    page = s5_report.save(tmp_path)
    assert page == tmp_path / "report.html"
    for name in ("report.json", "report.html", "report.md", "near_miss.png", "violation.png", "repair.mud"):
        assert (tmp_path / name).is_file(), name
    data = json.loads((tmp_path / "report.json").read_text(), parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    assert data["scenario"] == "s5_fast_lane_static_obstacle" and data["law"] == "law44"
    assert data["repaired"] is True and data["pass_rate"] == 1.0 and data["regressions"] == []
    assert data["fix_rate"] == s5_report.fix_rate and 0 < data["fix_rate"] <= 1
    assert data["candidates_tried"] >= len(data["candidates"]) > 0
    assert {c["verdict"] for c in data["candidates"]} <= {"passes", "sometimes", "fails", "regresses"}
    assert all(len(c["runs"]) == 3 for c in data["candidates"])
    assert data["regression"]["before"]["runs"] == data["regression"]["after"]["runs"] == 3
    assert {s["step"] for s in data["steps"]} >= {"baseline", "localise", "propose", "verify", "regression"}
    assert data["localisation"]["broken"] == ["law44"]


def test_the_chosen_program_file_is_the_chosen_program(tmp_path, s5_report):
    s5_report.save(tmp_path)
    chosen = s5_report.chosen_result.candidate
    assert mudrive.parse((tmp_path / "repair.mud").read_text()) == chosen.program


def test_the_html_page_is_self_contained(s5_report):
    page = s5_report.html()
    assert "<script" not in page.lower()
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:)""", page), "every resource must be embedded"
    assert "http://" not in page and "https://" not in page
    assert page.count("data:image/png;base64,") == 2
    chosen = s5_report.chosen_result.candidate.text
    assert chosen.splitlines()[0].replace('"', "&quot;") in page
    for r in s5_report.candidates:
        assert r.verdict in page
    assert "Regression suite" in page and "finish_rate" in page


def test_the_markdown_has_the_figures_and_links_the_pictures(s5_report):
    md = s5_report.markdown(images={"near_miss": "near_miss.png", "violation": "violation.png"})
    assert "![near miss moment](near_miss.png)" in md and "![violation moment](violation.png)" in md
    assert "| Pass (chosen repair over every seed) | 100% |" in md
    assert "## Every candidate" in md and "## Cost of each step" in md
    assert s5_report.chosen_result.candidate.text.strip().splitlines()[0] in md


def test_hostile_text_in_a_program_name_is_escaped(s5_report):
    from dataclasses import replace

    from fixdrive_core.report import CandidateResult

    c = s5_report.candidates[0]
    evil = replace(c.candidate, text='rule "<img src=x onerror=alert(1)>" trigger always then stop end\n', rationale="<b>bold</b>")
    rep = replace(s5_report, candidates=(CandidateResult(evil, c.summary, c.fixes, c.regression),), chosen=0)
    page = rep.html()
    assert "<img src=x" not in page and "&lt;img src=x" in page and "<b>bold</b>" not in page
