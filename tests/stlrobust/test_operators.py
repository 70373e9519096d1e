"""The operators rise, fall, xor, sqrt, exp, log / ln, pow and unless (W): syntax in both
surfaces, located errors for malformed uses, the domain-error rule (docs/semantics.md eq.
2a) and the ``semantics`` keyword (textbook / rtamt / lawbreaker) on the API and the CLI.
The values themselves are checked against the reference evaluator in test_properties.py
and test_past.py, and against rtamt 0.4.10 in test_rtamt.py."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import stlrobust as stl
from stlrobust import ast
from stlrobust.cli import app
from stlrobust.dialects.lawbreaker.printer import to_lawbreaker

EXAMPLES = Path(stl.__file__).parent / "examples"
x, y = ast.Signal("x"), ast.Signal("y")
x_pos, y_pos = ast.Compare(">", x, ast.Const(0.0)), ast.Compare(">", y, ast.Const(0.0))


@pytest.mark.parametrize(
    "text, tree",
    [
        ("rise (x > 0)", ast.Rise(x_pos)),
        ("fall x > 0", ast.Fall(x_pos)),
        ("x > 0 xor y > 0", ast.Xor(x_pos, y_pos)),
        ("x > 0 unless[0, 2] y > 0", ast.Unless(x_pos, y_pos, ast.Interval(0.0, 2.0))),
        ("(x > 0) W (y > 0)", ast.Unless(x_pos, y_pos)),
        ("sqrt(x) > 0", ast.Compare(">", ast.Sqrt(x), ast.Const(0.0))),
        ("exp(x) > 0", ast.Compare(">", ast.Exp(x), ast.Const(0.0))),
        ("log(x) > 0", ast.Compare(">", ast.Log(x), ast.Const(0.0))),
        ("ln(x) > 0", ast.Compare(">", ast.Log(x), ast.Const(0.0))),
        ("pow(x, y) > 0", ast.Compare(">", ast.Pow(x, y), ast.Const(0.0))),
        ("-sqrt(x) < pow(x, 2)", ast.Compare("<", ast.Neg(ast.Sqrt(x)), ast.Pow(x, ast.Const(2.0)))),
    ],
)
def test_plain_surface_parses_and_prints_back(text, tree):
    parsed = stl.parse(text, dialect="plain")
    assert parsed == tree
    assert stl.parse(str(parsed), dialect="plain") == parsed


def test_lawbreaker_dialect_has_the_functions_and_rise_fall_as_calls():
    # the call syntax name(...) has room for them; no LawBreaker API has these names
    doc = stl.parse("trace |= rise(speed > 1) & sqrt(a .* a) <= pow(b, 2) & ln(c) > exp(d);", dialect="lawbreaker")
    kinds = {type(n) for n in _nodes(doc)}
    assert {ast.Rise, ast.Sqrt, ast.Pow, ast.Log, ast.Exp} <= kinds
    assert stl.parse(to_lawbreaker(doc), dialect="lawbreaker") == doc


def _nodes(node):
    yield node
    for c in ast.children(node):
        yield from _nodes(c)


@pytest.mark.parametrize(
    "text, dialect, where, message, hint",
    [
        ("rise[0,1] (x > 0)", "plain", "1:5", "unexpected '['", "rise and fall take no interval"),
        ("sqrt(x, y) > 0", "plain", "1:7", "unexpected ','", "sqrt(...) takes one argument"),
        ("pow(x) > 1", "plain", "1:6", "unexpected ')'", "pow(base, exponent)"),
        ("a xor b xor c", "plain", "1:9", "unexpected 'xor'", "xor is not associative"),
        ("(x > 0) W (y > 0) W (z > 0)", "plain", "1:19", "unexpected 'W'", "not associative"),
        ("sqrt(x > 1) > 0", "plain", "1:8", "unexpected '>'", None),
        ("rise 3", "plain", "1:6", "expected a formula in the operand of rise", None),
        ("x > 0 unless[2, 1] y > 0", "plain", "1:13", "is empty", None),
        ("trace |= pow(a) > 1;", "lawbreaker", "1:10", "pow(...) takes exactly 2 arguments, got 1", "pow(base, exponent)"),
        ("trace |= rise(a > 1, b);", "lawbreaker", "1:10", "rise(...) takes exactly 1 argument, got 2", None),
        ("trace |= sqrt(a > 1) > 0;", "lawbreaker", "1:15", "expected a number in the argument of sqrt", None),
        ("trace |= a > 1 xor b > 1;", "lawbreaker", "1:16", "unexpected name 'xor'", "LawBreaker has no xor"),
        ("trace |= (a > 1) W (b > 1);", "lawbreaker", "1:18", "unexpected name 'W'", "LawBreaker has no weak until"),
    ],
)
def test_malformed_uses_are_located_errors(text, dialect, where, message, hint):
    with pytest.raises(stl.StlError) as info:
        stl.compile(text, dialect=dialect)
    rendered = str(info.value)
    assert rendered.startswith(f"<string>:{where}: error:"), rendered
    assert message in rendered
    if hint is not None:
        assert f"hint: {hint}" in rendered or hint in rendered.splitlines()[-1], rendered


# ------------------------------------------------------------------ domain errors (eq. 2a)


def test_domain_errors_follow_ieee_and_score_zero_in_every_engine():
    # sqrt / log of a negative value is NaN and an atom whose difference is NaN scores 0
    # (eq. 4); log(0) is -inf, an ordinary value
    trace = stl.Trace([0.0, 1.0, 2.0], {"x": [-4.0, 0.0, 4.0]})
    cases = {
        "sqrt(x) > 1": [0.0, -1.0, 1.0],
        "log(x) > 0": [0.0, -math.inf, math.log(4.0)],
        "pow(x, 0.5) > 1": [0.0, -1.0, 1.0],
        "exp(x) > 1": [math.exp(-4.0) - 1.0, 0.0, math.exp(4.0) - 1.0],
    }
    for text, expected in cases.items():
        spec = stl.compile(text)
        np.testing.assert_array_equal(spec.robustness_signal(trace), expected, err_msg=text)
        past = stl.PastMonitor([spec])
        np.testing.assert_array_equal(past.evaluate(trace.time, {"x": trace["x"]})[:, 0], expected, err_msg=text)
    always = stl.compile("always (sqrt(x) >= 0)")
    assert always.robustness(trace) == 0.0  # the domain error at sample 0 is a violation
    np.testing.assert_array_equal(always.prefix_robustness(trace), [0.0, 0.0, 0.0])
    mon = always.monitor()
    assert [mon.update(t, {"x": v}) for t, v in zip(trace.time, trace["x"])] == [0.0, 0.0, 0.0]


def test_pow_takes_any_exponent():
    trace = stl.Trace([0.0, 1.0, 2.0], {"x": [2.0, -8.0, 0.0], "y": [3.0, 1.0 / 3.0, -1.0]})
    got = stl.compile("pow(x, y) > 0").robustness_signal(trace)
    # C's pow: 2^3, (-8)^(1/3) is a domain error (NaN, scored 0), 0^-1 is +inf
    np.testing.assert_array_equal(got, [8.0, 0.0, math.inf])


def test_rise_and_fall_compare_with_the_previous_sample():
    trace = stl.Trace([0.0, 1.0, 2.0, 3.0], {"x": [1.0, -2.0, 3.0, 4.0]})
    rise = stl.compile("rise (x > 0)").robustness_signal(trace)
    fall = stl.compile("fall (x > 0)").robustness_signal(trace)
    # eq. 16a: min(-ρ(φ, i-1), ρ(φ, i)) with ρ(φ, -1) = -inf; fall: min(ρ(φ, i-1), -ρ(φ, i))
    np.testing.assert_array_equal(rise, [1.0, -2.0, 2.0, -3.0])
    np.testing.assert_array_equal(fall, [-1.0, 1.0, -3.0, -4.0])


# ------------------------------------------------------------------- the semantics keyword


def test_profile_is_refused_on_evaluations_with_the_word_to_use():
    spec = stl.compile("always (x < 1)")
    trace = stl.Trace([0.0, 1.0], {"x": [0.0, 2.0]})
    for call in (spec.robustness, spec.robustness_signal, spec.prefix_robustness, spec.first_below):
        with pytest.raises(stl.StlError, match="signal profile") as info:
            call(trace, profile="lawbreaker")
        assert info.value.hint == "write semantics='lawbreaker'"
    with pytest.raises(stl.StlError, match="unknown semantics 'dense'"):
        spec.robustness(trace, semantics="dense")
    with pytest.raises(stl.StlError, match="rtamt semantics has no 'interval' prefix mode"):
        spec.prefix_robustness(trace, mode="interval", semantics="rtamt")
    with pytest.raises(stl.StlError, match="no online monitor"):
        spec.monitor(semantics="lawbreaker")


def test_rtamt_semantics_changes_only_the_operators_where_rtamt_departs():
    trace = stl.Trace([0.0, 1.0, 2.0], {"x": [1.0, -1.0, -1.0], "y": [-1.0, 1.0, -1.0]})
    until = stl.compile("(x > 0) until[0, 1] (y > 0)")
    assert until.robustness(trace) == -1.0  # x over [t, t1] = {0, 1}
    assert until.robustness(trace, semantics="rtamt") == 1.0  # x over [t, t1) = {0}
    iff = stl.compile("(x > 0) iff (y > 0)")
    np.testing.assert_array_equal(iff.robustness_signal(trace, semantics="rtamt"), [-2.0, -2.0, 0.0])
    np.testing.assert_array_equal(iff.robustness_signal(trace), [-1.0, -1.0, 1.0])
    plain = stl.compile("always[0, 1] (x > 0) or rise (y > 0)")
    np.testing.assert_array_equal(plain.prefix_robustness(trace, semantics="rtamt"), plain.prefix_robustness(trace))


def test_eval_cli_semantics_option_matches_the_api(tmp_path):
    spec_path, trace_path = EXAMPLES / "traffic_laws.txt", EXAMPLES / "yellow_light.csv"
    spec, trace = stl.compile(spec_path), stl.Trace.read(trace_path)
    for semantics in ("lawbreaker", "rtamt", "textbook"):
        result = CliRunner().invoke(app, ["eval", str(spec_path), str(trace_path), "--prefix", "--json", "--semantics", semantics])
        assert result.exit_code == 0, result.output
        data = json.loads(result.output)
        assert data["semantics"] == semantics
        law38 = next(law for law in data["laws"] if law["name"] == "law38")
        assert law38["robustness"] == spec.laws["law38"].robustness(trace, semantics=semantics)
        assert law38["moments"][0]["k"] == spec.laws["law38"].first_below(trace, 0.0, semantics=semantics)


def test_eval_cli_refuses_a_bad_semantics_before_any_work():
    spec_path = EXAMPLES / "traffic_laws.txt"
    result = CliRunner().invoke(app, ["eval", str(spec_path), "missing.csv", "--semantics", "dense"])
    assert result.exit_code == 2
    assert "unknown semantics 'dense'" in result.output and "missing.csv" not in result.output
    result = CliRunner().invoke(app, ["eval", str(spec_path), "missing.csv", "--semantics", "rtamt", "--prefix", "--mode", "interval"])
    assert result.exit_code == 2 and "no 'interval' prefix mode" in result.output
