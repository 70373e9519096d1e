"""Violation and near-miss moments: the paper's definitions, against a plain reference."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlrobust
from fixdrive_core.errors import FixdriveInputError
from fixdrive_core.localise import NEAR_MISS_RULES, localise, plot_robustness, shown_near_miss_index, split_sub_rules
from fixdrive_core.scene import LightColor

from front_helpers import (  # noqa: F401 (fixtures)
    lawbreaker_localised,
    lawbreaker_record,
    lawbreaker_record_path,
    lawbreaker_spec,
    lawbreaker_spec_path,
)


def reference_moment(spec, trace, threshold: float) -> int | None:
    """The definition, literally: recompute ρ of each prefix from scratch (offline engine).
    A violation moment (threshold 0) must be confirmed by the whole run (docs/repair.md)."""
    if threshold == 0.0 and spec.robustness(trace) > 0.0:
        return None
    for k in range(len(trace)):
        if spec.robustness(trace.prefix(k + 1)) <= threshold:
            return k
    return None


def _first_prefix_at_most(spec, trace, threshold: float) -> int | None:
    for k in range(len(trace)):
        if spec.robustness(trace.prefix(k + 1)) <= threshold:
            return k
    return None


def test_issue_14_a_cut_off_eventually_is_no_violation_when_the_whole_run_satisfies_it():
    # x holds at t = 3 and y follows at t = 5, inside F[0,2]: the run satisfies the law (ρ = 1),
    # but the truncated prefixes ending at t = 3 and 4 cut the window off and score ρ = -1
    spec = stlrobust.compile("always ((x > 0) -> eventually[0,2] (y > 0))")
    x = np.full(10, -1.0)
    x[3] = 1.0
    y = np.full(10, -1.0)
    y[5] = 1.0
    trace = stlrobust.Trace(np.arange(10.0), {"x": x, "y": y})
    assert spec.robustness(trace) > 0 and spec.robustness(trace.prefix(4)) <= 0
    for mode in ("truncated", "interval"):
        (law,) = localise(spec, trace, delta=0.5, mode=mode).laws
        assert law.violation is None and not law.violated, mode
    # the near miss is still reported: the prefix came within δ
    assert localise(spec, trace, delta=0.5).laws[0].near_miss.index == 3
    # the same law broken for real (y never follows) is localised where the truncated prefix first fails
    broken = stlrobust.Trace(np.arange(10.0), {"x": x, "y": np.full(10, -1.0)})
    assert localise(spec, broken).laws[0].violation.index == 3


def test_the_papers_worked_example():
    # the FixDrive paper's example: G(speed < 60) on 0, 1, ..., 90 km/h; δ = 5 -> near-miss 55, violation 60
    spec = stlrobust.compile("always (speed < 60)")
    trace = stlrobust.Trace(np.arange(91.0), {"speed": np.arange(91.0)})
    loc = localise(spec, trace, delta=5)
    (law,) = loc.laws
    assert law.violation.index == reference_moment(spec, trace, 0.0)
    assert law.near_miss.index == reference_moment(spec, trace, 5.0)
    assert (law.near_miss.index, law.violation.index) == (55, 60)
    assert law.robustness == pytest.approx(spec.robustness(trace))
    assert law.violation.robustness <= 0 < spec.robustness(trace.prefix(law.violation.index))


_FORMULAS = [
    "always (x < 3)",
    "always ((x > 2) -> eventually[0, 2] (y > 1))",
    "always ((x > 1) -> always[0, 1.5] (y < 4))",
    "eventually[0, 3] (x > 4) and always (y > -2)",
]


@settings(max_examples=40)
@given(
    formula=st.sampled_from(_FORMULAS),
    steps=st.lists(st.floats(0.1, 1.5), min_size=1, max_size=25),
    data=st.data(),
    delta=st.sampled_from([0.0, 0.5, 1.0, 3.0]),
)
def test_moments_equal_a_prefix_by_prefix_scan(formula, steps, data, delta):
    n = len(steps)
    values = st.lists(st.floats(-5, 5, allow_nan=False), min_size=n, max_size=n)
    trace = stlrobust.Trace(np.cumsum(steps), {"x": data.draw(values), "y": data.draw(values)})
    spec = stlrobust.compile(formula)
    (law,) = localise(spec, trace, delta=delta).laws
    v = reference_moment(spec, trace, 0.0)
    nm = reference_moment(spec, trace, delta) if delta > 0 else _first_prefix_at_most(spec, trace, 0.0)
    assert (law.violation.index if law.violation else None) == v
    assert (law.near_miss.index if law.near_miss else None) == nm
    if law.violation is not None:
        assert law.violation.time == trace.time[v]


def _two_law_spec():
    return stlrobust.compile(
        "slow = G(speed <= 30);\n"
        "stop = G((trafficLightAhead.color == red & stoplineAhead(2)) -> F[0,1](speed < 0.5));\n"
        "trace |= slow & stop;\n"
    )


def _two_law_trace():
    n = 12
    speed = np.array([10, 20, 25, 28, 31, 35, 20, 10, 5, 3, 3, 3], dtype=float)
    colour = np.full(n, 3.0)
    colour[2:] = 1.0  # red from sample 2
    stopline = np.array([50, 40, 30, 1.5, 1.0, 0.5, 0.2, 0, 0, 0, 0, 0], dtype=float)
    return stlrobust.Trace(np.arange(n, dtype=float), {"speed": speed, "trafficLightAhead.color": colour, "stoplineAhead": stopline})


def test_every_broken_law_is_reported_earliest_first():
    spec, trace = _two_law_spec(), _two_law_trace()
    loc = localise(spec, trace, delta=2.0)
    assert [lm.law for lm in loc.laws] == ["slow", "stop"]
    broken = loc.broken
    assert {lm.law for lm in broken} == {"slow", "stop"}
    assert [lm.violation.index for lm in broken] == sorted(lm.violation.index for lm in broken)
    for lm in broken:
        assert lm.violation.index == reference_moment(spec.laws[lm.law], trace, 0.0)
        assert lm.near_miss.index == reference_moment(spec.laws[lm.law], trace, 2.0)
    only = localise(spec, trace, laws=["stop"])
    assert [lm.law for lm in only.laws] == ["stop"]


def test_unknown_law_name_is_an_input_error_with_a_suggestion():
    with pytest.raises(FixdriveInputError, match="no law named 'stp'") as err:
        localise(_two_law_spec(), _two_law_trace(), laws=["stp"])
    assert "did you mean 'stop'" in str(err.value)


@pytest.mark.parametrize("kwargs, message", [({"mode": "lazy"}, "unknown mode"), ({"delta": -1.0}, "delta"), ({"delta": float("nan")}, "delta")])
def test_bad_options_are_input_errors(kwargs, message):
    with pytest.raises(FixdriveInputError, match=message):
        localise(_two_law_spec(), _two_law_trace(), **kwargs)


def test_interval_mode_reports_the_moment_the_violation_becomes_certain():
    spec, trace = _two_law_spec(), _two_law_trace()
    truncated = localise(spec, trace, laws=["stop"]).laws[0]
    interval = localise(spec, trace, laws=["stop"], mode="interval").laws[0]
    assert interval.prefix.shape == (len(trace), 2)
    assert np.all(interval.prefix[:, 0] <= interval.prefix[:, 1])
    lo, hi = interval.violation.robustness_interval
    assert lo <= hi == interval.violation.robustness <= 0
    # certainty can only come at or after the truncated-prefix verdict
    assert interval.violation.index >= truncated.violation.index
    assert np.flatnonzero(interval.prefix[:, 1] <= 0)[0] == interval.violation.index


def test_results_are_read_only_and_json_ready():
    loc = localise(_two_law_spec(), _two_law_trace())
    with pytest.raises(ValueError):
        loc.laws[0].prefix[0] = 1.0
    data = json.loads(json.dumps(loc.to_dict(include_prefix=True)))
    assert data["broken"] == [lm.law for lm in loc.broken]
    assert len(data["laws"][0]["prefix"]) == 12


def test_sub_rules_split_conjunctions_and_distribute_always(lawbreaker_spec):
    parts = split_sub_rules(lawbreaker_spec.laws["law38"].formula, lawbreaker_spec.definitions, "law38")
    names = [name for name, _ in parts]
    assert names == ["law38_sub1", "law38_sub2_1", "law38_sub2_2", "law38_sub3_1", "law38_sub3_2"]
    # each part is a law of its own: min over the parts is the law (ρ(a ∧ b) = min)
    trace = _two_law_trace()
    signals = {n: np.zeros(len(trace)) for n in lawbreaker_spec.laws["law38"].signals}
    signals.update({k: v for k, v in trace.signals.items() if k in signals})
    tr = stlrobust.Trace(trace.time, signals)
    whole = lawbreaker_spec.laws["law38"].robustness(tr)
    assert whole == pytest.approx(min(stlrobust.compile(node).robustness(tr) for _, node in parts))


# ------------------------------------------------------------------ LawBreaker's example


def test_lawbreaker_example_violation_is_the_first_yellow_sample_near_the_stop_line(
    lawbreaker_localised, lawbreaker_record, lawbreaker_spec
):
    loc, trace = lawbreaker_localised
    assert [lm.law for lm in loc.broken] == ["law38"]
    v = loc.law("law38").violation
    scenes = lawbreaker_record.scenes
    first_yellow = next(i for i, s in enumerate(scenes) if s.traffic_lights and s.traffic_lights[0].color == LightColor.YELLOW)
    assert v.index == first_yellow
    assert 0.5 < scenes[v.index].road.stop_line_ahead_m < 3.5  # the yellow rule's "close to the line" band
    assert v.sub_rule == "law38_sub2_2"  # stop before the line on yellow
    assert v.robustness == 0.0  # LawBreaker's laws score exactly 0 when broken
    assert v.index == reference_moment(lawbreaker_spec.laws["law38"], trace, 0.0)
    # the culprit is the part with the smallest prefix robustness at the moment (full prefix engine)
    parts = split_sub_rules(lawbreaker_spec.laws["law38"].formula, lawbreaker_spec.definitions, "law38")
    at_k = {name: float(stlrobust.compile(node).prefix_robustness(trace)[v.index]) for name, node in parts}
    assert at_k[v.sub_rule] == pytest.approx(v.sub_rule_robustness) == min(at_k.values())


@pytest.mark.parametrize("backend", ["pillow", "matplotlib"])
def test_plot_writes_a_png_with_the_curve(tmp_path, lawbreaker_localised, backend):
    from PIL import Image

    if backend == "matplotlib":
        pytest.importorskip("matplotlib", reason="the plot extra is not installed")
    loc, _ = lawbreaker_localised
    out = plot_robustness(loc, tmp_path / "rho.png", backend=backend)
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape[0] > 200 and img.shape[1] > 400
    # the law's curve colour is present (the first palette colour)
    assert np.all(np.abs(img.astype(int) - (31, 119, 180)) <= 30, axis=-1).sum() > 100


# ------------------------------------------------------------------ the command


def test_cli_localise_json_and_plot(tmp_path, lawbreaker_record_path, lawbreaker_spec_path, lawbreaker_localised):
    from typer.testing import CliRunner

    from fixdrive_core.cli import app

    plot = tmp_path / "rho.png"
    args = ["localise", str(lawbreaker_record_path), "--spec", str(lawbreaker_spec_path), "--json", "--plot", str(plot)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    expected = lawbreaker_localised[0]
    assert data["broken"] == [lm.law for lm in expected.broken]
    law38 = next(entry for entry in data["laws"] if entry["law"] == "law38")
    assert law38["violation"]["index"] == expected.law("law38").violation.index
    assert law38["violation"]["sub_rule"] == "law38_sub2_2"
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_localise_table_and_errors(lawbreaker_record_path, lawbreaker_spec_path, tmp_path, lawbreaker_localised):
    from typer.testing import CliRunner

    from fixdrive_core.cli import app

    runner = CliRunner()
    table = runner.invoke(app, ["localise", str(lawbreaker_record_path), "--spec", str(lawbreaker_spec_path), "--law", "law38"])
    assert table.exit_code == 0 and "broken: law38" in table.stdout and "law38_sub2_2" in table.stdout
    law38 = lawbreaker_localised[0].law("law38")
    start = law38.prefix[0]
    shown = law38.shown_near_miss
    assert f"note: law38: ρ ≤ δ already holds at the first sample (ρ = {start:.3g} ≤ 15)" in table.stdout
    assert f"shown instead (prompt, report, plot): scene {shown.index}," in table.stdout
    assert f"{shown.index}*" in table.stdout  # the table's near-miss column shows the same moment
    bad = runner.invoke(app, ["localise", str(lawbreaker_record_path), "--spec", str(lawbreaker_spec_path), "--law", "law83"])
    assert bad.exit_code == 1 and "no law named 'law83'" in bad.output
    missing = runner.invoke(app, ["localise", str(tmp_path / "none.json"), "--spec", str(lawbreaker_spec_path)])
    assert missing.exit_code == 1 and "error:" in missing.output and "Traceback" not in missing.output


def test_cli_reads_project_format_records_too(tmp_path, lawbreaker_record, lawbreaker_spec_path, lawbreaker_localised):
    from typer.testing import CliRunner

    from fixdrive_core.cli import app
    from fixdrive_core.records.format import save_record

    path = tmp_path / "record.jsonl.gz"
    save_record(lawbreaker_record, path)
    result = CliRunner().invoke(app, ["localise", str(path), "--spec", str(lawbreaker_spec_path), "--law", "law38", "--json"])
    assert result.exit_code == 0, result.output
    (law38,) = json.loads(result.stdout)["laws"]
    assert law38["violation"]["index"] == lawbreaker_localised[0].law("law38").violation.index


def test_lawbreaker_semantics_gives_lawbreakers_violation_moment(lawbreaker_localised, lawbreaker_spec):
    # under LawBreaker's own monitor law38 drops to 0 at the
    # first yellow sample with the stop line a few metres ahead
    _, trace = lawbreaker_localised
    lb = localise(lawbreaker_spec, trace, laws=["law38"], semantics="lawbreaker").laws[0]
    std = lawbreaker_localised[0].law("law38")
    assert lb.violation.index == std.violation.index
    assert lb.violation.robustness == 0.0 and lb.violation.sub_rule == "law38_sub2_2"
    expected = lawbreaker_spec.laws["law38"].prefix_robustness(trace, semantics="lawbreaker")
    assert np.array_equal(lb.prefix, expected)
    with pytest.raises(FixdriveInputError, match="no interval mode"):
        localise(lawbreaker_spec, trace, laws=["law38"], semantics="lawbreaker", mode="interval")
    with pytest.raises(FixdriveInputError, match="unknown semantics"):
        localise(lawbreaker_spec, trace, semantics="standard")


def test_a_sub_rule_has_one_name_in_stlrobust_eval_localise_and_the_scenario_specs(lawbreaker_record, lawbreaker_spec):
    # issue 17: the yellow-light rule was `law38_yellow` (stlrobust eval), `yellow_before`
    # (fixdrive localise) and `law38_sub2_2` (the report) on one record
    from pathlib import Path

    from fixdrive_core.localise import localise_record
    from fixdrive_core.records.signals import to_trace
    from fixdrive_core.scenarios.specs import spec_text
    from stlrobust.results import evaluate_laws

    example = stlrobust.compile(Path(stlrobust.__file__).parent / "examples" / "traffic_laws.txt")
    scenario = stlrobust.compile(spec_text("law38"))
    names = {
        label: [n for n, _ in split_sub_rules(spec.laws["law38"].formula, spec.definitions, "law38")]
        for label, spec in (("example", example), ("scenario", scenario), ("lawbreaker", lawbreaker_spec))
    }
    assert names["example"] == names["scenario"] == names["lawbreaker"]
    assert "law38_sub2_2" in names["example"]
    loc, _ = localise_record(lawbreaker_record, example, delta=15.0)
    by_localise = next(lm for lm in loc.laws if lm.law == "law38").violation.sub_rule
    report = evaluate_laws(example, to_trace(lawbreaker_record), (0.0,))
    by_eval = report.law("law38").moment(0.0).rule
    assert by_localise == by_eval == "law38_sub2_2"
    assert [r.name for r in report.law("law38").subrules] == names["example"]


# ------------------------------------------------------------------ the near miss shown (issue 18)


def reference_shown_near_miss(rho: list[float], delta: float, violation: int | None) -> tuple[int | None, str]:
    """The rule of docs/fixdrive.md ("The near miss shown"), written out sample by sample."""
    first = next((k for k, v in enumerate(rho) if v <= delta), None)
    if first != 0 or violation is None or violation == 0:
        return first, "first"
    last_above = None
    for k in range(violation):
        if rho[k] > delta:
            last_above = k
    if last_above is not None:
        return last_above + 1, "last_crossing"
    start = violation  # the longest run ending at the violation over which ρ never rises
    for k in range(violation - 1, -1, -1):
        if rho[k] >= rho[k + 1]:
            start = k
        else:
            break
    for k in range(start, violation + 1):
        if rho[k] < rho[start]:
            return k, "descent"
    return violation, "descent"


@settings(max_examples=200)
@given(
    rho=st.lists(st.sampled_from([-2.0, -0.5, 0.0, 0.5, 1.0, 3.0, 5.0, 7.9, 15.0, 20.0]), min_size=1, max_size=30),
    delta=st.sampled_from([0.0, 1.0, 5.0, 15.0]),
)
def test_the_shown_near_miss_follows_the_documented_rule(rho, delta):
    arr = np.asarray(rho)
    hits = np.flatnonzero(arr <= 0.0)
    violation = int(hits[0]) if hits.size else None
    got = shown_near_miss_index(arr, delta, violation)
    assert got == reference_shown_near_miss(rho, delta, violation)
    k, rule = got
    assert rule in NEAR_MISS_RULES
    if violation is not None and k is not None:
        assert k <= violation and arr[k] <= delta  # never after the violation, always a near miss


def test_the_near_miss_of_a_record_within_delta_from_the_start_is_the_start_of_the_final_descent(lawbreaker_localised):
    # the example record: ρ(law38) starts at 5 <= δ = 15, rises to 7.93, drops to 6.09 one sample
    # before the violation: the first sample says nothing, the drop does
    loc, trace = lawbreaker_localised
    law38 = loc.law("law38")
    assert law38.near_miss.index == 0 and law38.starts_within_delta
    shown = law38.shown_near_miss
    rho = np.asarray(law38.prefix)
    assert shown.rule == "descent" and shown.index < law38.violation.index
    assert rho[shown.index] < rho[shown.index - 1]  # ρ has just started to fall
    assert np.all(np.diff(rho[shown.index - 1 : law38.violation.index + 1]) <= 0)  # and falls until the violation
    assert law38.to_dict()["near_miss_shown"]["rule"] == "descent"


def test_the_shown_near_miss_is_the_near_miss_when_the_start_is_clear():
    spec = stlrobust.compile("always (speed < 60)")
    trace = stlrobust.Trace(np.arange(91.0), {"speed": np.arange(91.0)})
    (law,) = localise(spec, trace, delta=5).laws
    assert law.shown_near_miss is law.near_miss and law.near_miss.rule == "first"
