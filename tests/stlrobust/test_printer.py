"""The canonical printer: its output parses back to an equal tree (Hypothesis round trip)."""

from __future__ import annotations

import math

import pytest
from formula_gen import formulas, lawbreaker_formulas, terms
from hypothesis import given

import stlrobust as stl
from stlrobust import ast
from stlrobust.normalize import normalize
from stlrobust.dialects.lawbreaker.printer import to_lawbreaker, to_lawbreaker_rtamt
from stlrobust.printer import format_number, to_text


@given(formulas())
def test_printed_formula_parses_back_to_an_equal_tree(formula: ast.Node) -> None:
    text = to_text(formula)
    assert stl.parse(text, dialect="plain") == formula, text
    assert str(formula) == text


@given(formulas())
def test_auto_dialect_reads_printed_formulas_as_plain(formula: ast.Node) -> None:
    assert stl.parse(str(formula)) == formula


@given(formulas())
def test_printing_is_a_fixed_point(formula: ast.Node) -> None:
    text = to_text(formula)
    assert to_text(stl.parse(text, dialect="plain")) == text


@given(formulas())
def test_normalised_formula_round_trips_too(formula: ast.Node) -> None:
    kernel = normalize(formula)
    assert stl.parse(str(kernel), dialect="plain") == kernel


@given(terms())
def test_terms_round_trip_inside_a_comparison(term: ast.Node) -> None:
    formula = ast.Compare("<", term, ast.Const(0.0))
    assert stl.parse(str(formula), dialect="plain") == formula


@pytest.mark.parametrize(
    ("value", "text"),
    [(2.0, "2"), (0.5, "0.5"), (-3.0, "-3"), (1e-7, "1e-07"), (math.inf, "inf"), (-math.inf, "-inf"), (-0.0, "-0")],
)
def test_format_number_is_short_and_exact(value: float, text: str) -> None:
    assert format_number(value) == text
    assert float(text) == value


def test_prefix_operands_are_parenthesised_and_sign_literals_kept_apart() -> None:
    f = ast.Always(ast.Compare(">", ast.Neg(ast.Const(1.0)), ast.Const(-1.0)), ast.Interval(0.0, 2.0))
    assert str(f) == "always[0, 2] (-(1) > -1)"
    g = ast.Eventually(ast.Compare(">", ast.Signal("x"), ast.Const(0.0)), ast.Interval(1.0, math.inf))
    assert str(g) == "eventually[1, inf) (x > 0)"


def test_associativity_shows_in_parentheses() -> None:
    a, b, c = (ast.Compare("==", ast.Signal(n), ast.Const(1.0)) for n in "abc")
    assert str(ast.And(ast.And(a, b), c)) == "a == 1 and b == 1 and c == 1"
    assert str(ast.And(a, ast.And(b, c))) == "a == 1 and (b == 1 and c == 1)"
    assert str(ast.Implies(ast.Implies(a, b), c)) == "(a == 1 implies b == 1) implies c == 1"
    assert str(ast.Arith("-", ast.Signal("x"), ast.Arith("-", ast.Signal("y"), ast.Const(1.0)))) == "x - (y - 1)"


def test_rtamt_form_uses_lawbreaker_variable_names() -> None:
    spec = stl.compile("law = G(~NearestNPC(0.1) & trafficLightAhead.color == red);\ntrace |= law;")
    names = {n: i.monitor_name for n, i in stl.LAWBREAKER_SIGNALS.items()}
    assert to_lawbreaker_rtamt(spec.formula, names) == (
        "(always ((not (NearestNPCAhead<=0.1)) and (trafficLightAheadcolor==1)))"
    )


# ------------------------------------------------------------------------------ normaliser


def _nodes(node: ast.Node) -> list[ast.Node]:
    out, stack = [], [node]
    while stack:
        current = stack.pop()
        out.append(current)
        stack.extend(ast.children(current))
    return out


@given(formulas())
def test_normalised_formula_uses_kernel_operators_only(formula: ast.Node) -> None:
    kernel = normalize(formula)
    kinds = {type(n) for n in _nodes(kernel) if type(n) in ast.FORMULA_NODES}
    assert kinds <= set(ast.KERNEL_NODES)
    assert normalize(kernel) == kernel  # idempotent


def test_implies_and_iff_are_rewritten() -> None:
    a, b2 = ast.Compare(">", ast.Signal("a"), ast.Const(0.0)), ast.Compare(">", ast.Signal("b"), ast.Const(0.0))
    assert normalize(ast.Implies(a, b2)) == ast.Or(ast.Not(a), b2)
    assert normalize(ast.Iff(a, b2)) == ast.And(ast.Or(ast.Not(a), b2), ast.Or(ast.Not(b2), a))
    assert normalize(ast.Implies(ast.Not(a), b2)) == ast.Or(a, b2)  # not not a -> a


def test_constant_folding_is_exact_only() -> None:
    f = stl.parse("x > 2 * 3 - abs(-1) and true", dialect="plain")
    assert normalize(f) == ast.Compare(">", ast.Signal("x"), ast.Const(5.0))
    assert normalize(stl.parse("x > 1 / 0", dialect="plain")).right == ast.Arith("/", ast.Const(1.0), ast.Const(0.0))
    assert normalize(stl.parse("x > 0 or false", dialect="plain")) == ast.Compare(">", ast.Signal("x"), ast.Const(0.0))
    assert normalize(stl.parse("x > 0 and false", dialect="plain")) == ast.BoolConst(False)
    # temporal operators over constants stay: an empty window decides on a finite trace
    assert normalize(stl.parse("always true", dialect="plain")) == ast.Always(ast.BoolConst(True))
    assert normalize(stl.parse("F[0, inf) (x > 0)", dialect="plain")).interval is None


@given(formulas())
def test_parsed_nodes_all_carry_spans_into_the_text(formula: ast.Node) -> None:
    text = str(formula)
    tree = stl.parse(text, dialect="plain")
    assert (tree.span.start, tree.span.end) == (0, len(text))
    for node in _nodes(tree):
        assert node.span is not None and 0 <= node.span.start < node.span.end <= len(text)
        interval = getattr(node, "interval", None)
        if interval is not None:
            assert text[interval.span.start] == "["


# ------------------------------------------------------------------------ LawBreaker form


@given(lawbreaker_formulas())
def test_lawbreaker_form_parses_back_to_an_equal_tree(formula: ast.Node) -> None:
    # exercises the LawBreaker grammar's precedence tower and left associativity
    text = to_lawbreaker(formula)
    assert stl.parse(text, dialect="lawbreaker") == formula, text


def test_lawbreaker_form_of_the_shipped_laws_round_trips() -> None:
    from pathlib import Path

    spec = stl.compile(Path(stl.__file__).parent / "examples" / "traffic_laws.txt")
    for law in spec.laws.values():
        assert stl.parse(to_lawbreaker(law.formula), dialect="lawbreaker") == law.formula
    assert to_lawbreaker(spec.laws["no_collision"].formula) == "G(~(NearestNPC <= 0.1))"


def test_lawbreaker_form_writes_numbers_without_exponents_and_rejects_the_rest() -> None:
    small = ast.Compare(">", ast.Signal("x"), ast.Const(1e-7))
    assert to_lawbreaker(small) == "x > 0.0000001"
    left_deep = ast.Implies(ast.Implies(small, small), small)
    assert to_lawbreaker(left_deep) == "x > 0.0000001 -> x > 0.0000001 -> x > 0.0000001"
    for bad in (
        ast.Historically(small),
        ast.Iff(small, small),
        ast.BoolConst(True),
        ast.Always(small, ast.Interval(0, math.inf)),
        ast.Compare("<", ast.Abs(ast.Signal("x")), ast.Const(1.0)),
        ast.Compare("<", ast.Signal("x"), ast.Const(math.inf)),
        ast.Next(small, strong=True),
    ):
        with pytest.raises(ValueError):
            to_lawbreaker(bad)
