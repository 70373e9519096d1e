"""The repair report: JSON, a self-contained offline HTML page, Markdown, the pictures and the chosen program."""

from __future__ import annotations

import json
import re

import math
import xml.etree.ElementTree as ET

import mudrive
import pytest
from repair_helpers import s5_report  # noqa: F401 (fixture)

from fixdrive_core.report import NOT_CHECKED, VERDICTS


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
    assert {c["verdict"] for c in data["candidates"]} <= set(VERDICTS) == set(data["verdicts"])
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
    assert "(regression suite)" in page and "finish rate (%)" in page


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


# ------------------------------------------------------------------ issue 18: what a reader sees


_SVG = ""  # inline SVG in HTML carries no namespace


def _svgs(page: str) -> list[ET.Element]:
    """Every inline <svg> element of the page, parsed as XML."""
    return [ET.fromstring(m.group(0)) for m in re.finditer(r"<svg\b.*?</svg>", page, flags=re.S)]


def _classes(el: ET.Element) -> set[str]:
    return set(el.get("class", "").split())


def _find(svg: ET.Element, *classes: str) -> list[ET.Element]:
    return [el for el in svg.iter() if set(classes) <= _classes(el)]


def _axis(svg: ET.Element, marks: list[ET.Element], value_of) -> tuple[float, float]:
    """(offset, scale) of the plot's axis from its labelled ticks: pixel = offset + scale * value."""
    (a, pa), (b, pb) = (value_of(m) for m in (marks[0], marks[-1]))
    scale = (pb - pa) / (b - a)
    return pa - scale * a, scale


def test_the_page_plots_robustness_over_time_with_zero_delta_and_both_moments(s5_report):
    page = s5_report.html()
    svgs = _svgs(page)
    laws = {svg.get("data-law") for svg in svgs}
    spec_laws = {tl.law for tl in s5_report.timelines}
    assert s5_report.law in laws and laws == spec_laws  # the broken law, and every law of the spec in small multiples
    main = next(svg for svg in svgs if svg.get("data-law") == s5_report.law)
    delta = s5_report.localisation.delta

    # the y axis: tick labels at their pixel heights give the scale the marks are checked against
    ticks = [t for t in main.iter(f"{_SVG}text") if "ytick" in _classes(t)]
    assert len(ticks) >= 3
    off, k = _axis(main, ticks, lambda t: (float(t.text.replace("−", "-")), float(t.get("y")) - 4))
    (zero,) = _find(main, "threshold", "zero")
    (dline,) = _find(main, "threshold", "delta")
    assert float(zero.get("y1")) == float(zero.get("y2")) == pytest.approx(off, abs=1.0)
    assert float(dline.get("data-rho")) == delta
    assert float(dline.get("y1")) == pytest.approx(off + k * delta, abs=1.0)
    assert {t.text for t in main.iter(f"{_SVG}text")} >= {"time (s)", f"δ = {delta:g}", "ρ = 0"}

    # both moments, where the localisation found them, at their time on the x axis
    xt = [t for t in main.iter(f"{_SVG}text") if "xtick" in _classes(t)]
    xoff, xk = _axis(main, xt, lambda t: (float(t.text.replace("−", "-")), float(t.get("x"))))
    lm = s5_report.moments
    for cls, moment in (("near-miss", lm.shown_near_miss), ("violation", lm.violation)):
        (g,) = _find(main, "moment", cls)
        assert int(g.get("data-index")) == moment.index
        line = g.find(f"{_SVG}line")
        assert float(line.get("x1")) == pytest.approx(xoff + xk * float(g.get("data-time-s")), abs=1.0)
        assert float(g.get("data-time-s")) == pytest.approx(s5_report.timeline.before_time_s[moment.index], abs=1e-6)

    # before, after and the band over every seed after the repair
    assert _find(main, "series", "before") and _find(main, "series", "after")
    (band,) = _find(main, "band", "after")
    assert int(band.get("data-seeds")) == s5_report.chosen_result.summary.runs


def test_the_timeline_series_are_the_prefix_robustness_of_the_runs(s5_report):
    import numpy as np

    tl = s5_report.timeline
    lm = s5_report.moments
    # before: the violating record's prefix robustness, the quantity the moments come from
    assert np.allclose(np.asarray(tl.before), np.asarray(lm.prefix, dtype=float), equal_nan=True)
    assert tl.before[lm.violation.index] <= 0.0
    # the band holds the after line, and after the repair the law holds on every seed
    assert len(tl.band_lo) == len(tl.band_hi) >= len(tl.after)
    assert all(lo <= a <= hi for lo, a, hi in zip(tl.band_lo, tl.after, tl.band_hi))
    assert tl.band_lo[-1] > 0 and not any(m.kind == "violation" for m in tl.after_moments)
    data = s5_report.to_dict()["timelines"]
    assert [t["law"] for t in data] == [t.law for t in s5_report.timelines]


def test_no_candidate_reads_passes_without_a_regression_check(s5_report):
    for r in s5_report.candidates:
        if r.regression is None and r.summary.passes:
            assert r.verdict.endswith(NOT_CHECKED), r.verdict
        if r.verdict == "passes":
            assert r.regression is not None and r.regression.ok and r.summary.passes == r.summary.runs
    assert s5_report.chosen_result.verdict == "passes"


def test_every_candidate_tried_is_listed_or_said_to_be_left_out(s5_report):
    page = s5_report.html()
    tried = s5_report.tried
    listed = len(s5_report.candidates) + len(s5_report.screened_only)
    assert listed == tried
    if s5_report.screened_only:
        assert "Screened by the proposer only" in page
        for t in s5_report.screened_only:
            assert html_escape(" ".join(t["program"].split())) in page


def html_escape(text: str) -> str:
    import html

    return html.escape(text)


def test_the_cost_rows_have_distinct_names_and_normal_driving_shows_the_change(s5_report):
    labels = s5_report._step_labels()
    assert len(labels) == len(set(labels))
    rows = s5_report.normal_driving_rows()
    reg = s5_report.chosen_result.regression
    assert [k for k, *_ in rows] == list(reg.before_metrics)  # every metric the check reports, none dropped
    for k, _label, b, a, change in rows:
        if isinstance(b, (int, float)) and isinstance(a, (int, float)) and not isinstance(b, bool) and b and math.isfinite(b) and math.isfinite(a):
            assert float(change.replace("−", "-").rstrip(" %")) == pytest.approx((a - b) / abs(b) * 100, abs=0.06)
    md = s5_report.markdown()
    assert "| metric | defaults | with the repair | change |" in md


def test_a_new_metric_is_rendered_without_code_changes(s5_report):
    from dataclasses import replace

    from fixdrive_core.pipeline import RegressionResult

    c = s5_report.chosen_result
    reg = c.regression
    grown = RegressionResult(
        reg.program, reg.scenarios, reg.before, reg.after, reg.regressions,
        {**reg.before_metrics, "footprint_m2": 120.0, "travel_time_change_s": 0.0},
        {**reg.after_metrics, "footprint_m2": 150.0, "travel_time_change_s": 4.5},
    )
    from fixdrive_core.report import CandidateResult

    results = list(s5_report.candidates)
    results[s5_report.chosen] = CandidateResult(c.candidate, c.summary, c.fixes, grown)
    page = replace(s5_report, candidates=tuple(results)).html()
    assert "footprint (m²)" in page and "+25.0 %" in page and "travel time change (s)" in page
