"""The two surfaces: what each construct means as a tree (LawBreaker's AVScenarios.g4 and its shipped law files)."""

from __future__ import annotations

import math

import pytest

import stlrobust as stl
from stlrobust import ast
from stlrobust.parser import parse_document


def P(text: str) -> ast.Node:
    return stl.parse(text, dialect="plain")


def LB(text: str) -> ast.Node:
    return stl.parse(text, dialect="lawbreaker")


def sig(name: str) -> ast.Signal:
    return ast.Signal(name)


def c(value: float) -> ast.Const:
    return ast.Const(value)


def b(name: str) -> ast.Compare:
    """LawBreaker's reading of a boolean API: ``name == 1``."""
    return ast.Compare("==", sig(name), c(1.0))


# ------------------------------------------------------------------ LawBreaker precedence


def test_unary_temporal_binds_tighter_than_implication() -> None:
    # `G a -> b` is `(G a) -> b` (AVScenarios.g4): the shipped laws always write G( ... -> ... )
    assert LB("G a -> b") == ast.Implies(ast.Always(b("a")), b("b"))


def test_binary_operators_are_left_associative() -> None:
    assert LB("a -> b -> c") == ast.Implies(ast.Implies(b("a"), b("b")), b("c"))
    assert LB("a & b & c") == ast.And(ast.And(b("a"), b("b")), b("c"))
    assert LB("a U b U c") == ast.Until(ast.Until(b("a"), b("b")), b("c"))


def test_precedence_order_not_temporal_until_and_or_implies() -> None:
    got = LB("~a U F b & c | d -> e")
    expected = ast.Implies(ast.Or(ast.And(ast.Until(ast.Not(b("a")), ast.Eventually(b("b"))), b("c")), b("d")), b("e"))
    assert got == expected


def test_comparison_is_an_atom_inside_conjunctions() -> None:
    assert LB("a & x > 0") == ast.And(b("a"), ast.Compare(">", sig("x"), c(0.0)))


def test_dotted_arithmetic_is_one_left_associative_level() -> None:
    # `.+` and `.*` share one level: a .+ b .* c is (a + b) * c
    got = LB("a .+ b .* c == 0")
    assert got == ast.Compare("==", ast.Arith("*", ast.Arith("+", sig("a"), sig("b")), sig("c")), c(0.0))
    assert LB("currentLane.number .+ 1 == 0") == ast.Compare(
        "==", ast.Arith("+", sig("currentLane.number"), c(1.0)), c(0.0)
    )


@pytest.mark.parametrize(
    ("text", "lo", "hi"),
    [("F[0,2] a", 0, 2), ("F[0, 10] a", 0, 10), ("F[-1,2] a", -1, 2), ("F[ 0.5 , 3.5 ] a", 0.5, 3.5), ("F[+1,2] a", 1, 2)],
)
def test_interval_bounds_are_signed_decimals_with_spaces(text: str, lo: float, hi: float) -> None:
    assert LB(text) == ast.Eventually(b("a"), ast.Interval(lo, hi))


def test_temporal_operators_with_and_without_intervals() -> None:
    assert LB("G[0,3] a") == ast.Always(b("a"), ast.Interval(0, 3))
    assert LB("X a") == ast.Next(b("a"))
    assert LB("a U[1,2] b") == ast.Until(b("a"), b("b"), ast.Interval(1, 2))


# ------------------------------------------------------------------------- LawBreaker atoms


def test_boolean_and_distance_apis() -> None:
    assert LB("isLaneChanging") == b("isLaneChanging")
    assert LB("trafficLightAhead.isBlinking") == b("trafficLightAhead.isBlinking")
    assert LB("NPCAhead(8)") == ast.Compare("<=", sig("NPCAhead"), c(8.0))
    assert LB("~stoplineAhead(0.5)") == ast.Not(ast.Compare("<=", sig("stoplineAhead"), c(0.5)))
    assert LB("dest(5)") == ast.Compare("<=", sig("dest"), c(5.0))


def test_plain_arithmetic_is_allowed_in_api_arguments_only() -> None:
    assert LB("NPCAhead(2 + 3 * 2)") == ast.Compare("<=", sig("NPCAhead"), c(8.0))
    with pytest.raises(stl.StlSyntaxError, match="plain arithmetic"):
        LB("speed + 1 > 2")


def test_constants_and_clock_times() -> None:
    assert LB("trafficLightAhead.color == green") == ast.Compare("==", sig("trafficLightAhead.color"), c(3.0))
    assert [LB(f"direction == {n}").right.value for n in ("forward", "left", "right")] == [0, 1, 2]
    assert [LB(f"x == {n}").right.value for n in ("red", "yellow", "off")] == [1, 2, 0]
    assert LB("Time >= 20:00") == ast.Compare(">=", sig("Time"), c(20.0))
    assert LB("Time <= 7:30").right.value == 7.5


def test_clock_time_only_compares_with_time() -> None:
    with pytest.raises(stl.StlSyntaxError, match="time of day"):
        LB("speed <= 20:00")


def test_signed_literals_and_negation() -> None:
    assert LB("x == -1") == ast.Compare("==", sig("x"), c(-1.0))
    assert LB("x == -(1)") == ast.Compare("==", sig("x"), ast.Neg(c(1.0)))
    assert LB("-x < 0") == ast.Compare("<", ast.Neg(sig("x")), c(0.0))


def test_next_takes_no_interval() -> None:
    with pytest.raises(stl.StlSyntaxError, match="X takes no interval"):
        LB("X[0,1] a")


# ------------------------------------------------------------------------ LawBreaker files

FILE = """
// a scenario, as LawBreaker files open
map_name = "san_francisco";
ego_init_position = "lane_8"->5;
ego_init_state = (ego_init_position);
ego_vehicle = AV(ego_init_state, ("lane_40"->30), (car_model, green));
heading1 = 10 deg related to ego_vehicle;
npc1 = Vehicle((npc1_init_position, ,5.6), ,("lane_230"->30));
npc = {npc1};
time = 12:00;
weather = {rain:0.5, snow: 0.1, wetness: heavy};
evn = Environment(time, weather);
scenario0 = CreateScenario{load(map_name); ego_vehicle; npc; {}; {}; evn;};
Trace trace = EXE(scenario0);
/* the laws */
stop = 0.5;
sub1 = (trafficLightAhead.color == red) & stoplineAhead(2);
law1 = G(sub1 -> F[0,3](speed < stop));
law2 = G(~NearestNPC(0.1));
trace |= law1 & law2 & G(speed <= 120);
;
"""


def test_file_statements_macros_and_laws() -> None:
    doc = parse_document(FILE, dialect="lawbreaker")
    sub1 = ast.And(ast.Compare("==", sig("trafficLightAhead.color"), c(1.0)), ast.Compare("<=", sig("stoplineAhead"), c(2.0)))
    law1 = ast.Always(ast.Implies(sub1, ast.Eventually(ast.Compare("<", sig("speed"), c(0.5)), ast.Interval(0, 3))))
    law2 = ast.Always(ast.Not(ast.Compare("<=", sig("NearestNPC"), c(0.1))))
    law3 = ast.Always(ast.Compare("<=", sig("speed"), c(120.0)))
    assert doc.formula == ast.And(ast.And(law1, law2), law3)
    assert dict(doc.laws) == {"law1": law1, "law2": law2, "trace#3": law3}
    assert doc.traces == ("trace",)
    kinds = {d.name: d.kind for d in doc.definitions}
    assert kinds["stop"] == "term" and kinds["sub1"] == "formula" and kinds["law1"] == "formula"
    assert kinds["ego_vehicle"] == kinds["scenario0"] == kinds["time"] == kinds["ego_init_state"] == "scenario"


def test_spec_laws_and_definitions() -> None:
    spec = stl.compile(FILE)
    assert list(spec.laws) == ["law1", "law2", "trace#3"]
    assert spec.laws["law2"].name == "law2"
    assert str(spec.laws["law2"]) == "always (not (NearestNPC <= 0.1))"
    assert spec.laws["law2"].kernel == spec.laws["law2"].formula  # already kernel
    assert "sub1" in spec.definitions and "ego_vehicle" not in spec.definitions
    assert spec.signals == {"trafficLightAhead.color", "stoplineAhead", "speed", "NearestNPC"}
    assert isinstance(spec.laws["law1"].kernel.arg, ast.Or)  # -> rewritten for the engine


def test_single_anonymous_assertion_has_no_laws() -> None:
    spec = stl.compile("trace |= G(speed < 60);")
    assert dict(spec.laws) == {} and str(spec) == "always (speed < 60)"
    assert list(stl.compile("law = G(speed < 60); trace |= law;").laws) == ["law"]


def test_macro_used_before_its_definition_is_an_error() -> None:
    with pytest.raises(stl.StlSyntaxError, match="used before its definition on line 2") as info:
        LB("a = G b;\nb = speed > 1;\ntrace |= a;")
    assert info.value.line == 1 and info.value.column == 7


def test_macros_are_inlined_as_trees_not_text() -> None:
    # a macro is a whole sub-tree: `m & y` keeps m's own grouping
    got = LB("m = x | z; trace |= m & y;")
    assert got == ast.And(ast.Or(b("x"), b("z")), b("y"))


def test_numeric_names_are_inlined_as_values() -> None:
    assert LB("limit = 30; trace |= speed <= limit;") == ast.Compare("<=", sig("speed"), c(30.0))


def test_redefinition_and_assigning_the_trace_are_errors() -> None:
    with pytest.raises(stl.StlSyntaxError, match="defined twice"):
        LB("a = x > 1; a = x > 2; trace |= a;")
    with pytest.raises(stl.StlSyntaxError, match="names the trace"):
        LB("Trace trace = EXE(s); trace = G(x > 1);")


def test_a_file_must_assert_something() -> None:
    with pytest.raises(stl.StlSyntaxError, match="no assertion"):
        LB("a = G(x > 1);")


def test_malformed_assertion_after_good_statements_is_not_swallowed() -> None:
    # LawBreaker's optional EOF ignores everything after the last good statement
    with pytest.raises(stl.StlSyntaxError) as info:
        LB("law = G(speed < 60);\ntrace |= law;\ntrace |= G(speed < );\n")
    assert info.value.line == 3


def test_scenario_values_cannot_enter_formulas() -> None:
    with pytest.raises(stl.StlSyntaxError, match="scenario value"):
        LB('s = "lane_1"->3; trace |= G(s);')
    with pytest.raises(stl.StlSyntaxError, match="expected a number"):
        LB('trace |= G(speed > "30");')


def test_multiple_assertions_are_conjoined() -> None:
    got = LB("a = x > 1; b2 = y > 1; trace |= a; trace |= b2;")
    assert got == ast.And(ast.Compare(">", sig("x"), c(1.0)), ast.Compare(">", sig("y"), c(1.0)))


# --------------------------------------------------------------------------- plain surface


def test_plain_keywords_and_letters_mean_the_same() -> None:
    pairs = [
        ("always[0, 2] (x > 1)", "G[0,2] x > 1"),
        ("eventually (x > 1)", "F x > 1"),
        ("historically[1, 3] (x > 1)", "H[1,3] x > 1"),
        ("once (x > 1)", "O x > 1"),
        ("next (x > 1)", "X x > 1"),
        ("previous (x > 1)", "Y x > 1"),
        ("a until[0, 5] b", "a U[0,5] b"),
        ("a since b", "a S b"),
        ("not a and b or c", "!a && b || c"),
        ("a implies b", "a -> b"),
        ("a iff b", "a <-> b"),
    ]
    for words, letters in pairs:
        assert P(words) == P(letters), (words, letters)


def test_plain_precedence_and_non_associativity() -> None:
    assert P("a and b or c implies d iff e") == ast.Iff(
        ast.Implies(ast.Or(ast.And(b("a"), b("b")), b("c")), b("d")), b("e")
    )
    assert P("always a until b") == ast.Until(ast.Always(b("a")), b("b"))
    for chained in ("a -> b -> c", "a iff b iff c", "a until b until c", "x < y < z"):
        with pytest.raises(stl.StlSyntaxError):
            P(chained)


def test_plain_arithmetic_numbers_and_constants() -> None:
    got = P("abs(x - 2 * y) / 1e3 >= -.5")
    expected = ast.Compare(
        ">=",
        ast.Arith("/", ast.Abs(ast.Arith("-", sig("x"), ast.Arith("*", c(2.0), sig("y")))), c(1000.0)),
        c(-0.5),
    )
    assert got == expected
    assert P("true and not false") == ast.And(ast.BoolConst(True), ast.Not(ast.BoolConst(False)))


def test_plain_intervals() -> None:
    assert P("F[2, inf) a").interval == ast.Interval(2, math.inf)
    assert P("F[2, inf] a").interval == ast.Interval(2, math.inf)
    assert P("F a").interval is None
    with pytest.raises(stl.StlSyntaxError, match="open at infinity"):
        P("F[0, 2) a")
    with pytest.raises(stl.StlSyntaxError) as info:
        P("F[0, 2s] a")
    assert "time unit" in (info.value.diagnostics[0].hint or "")


def test_strong_next_and_previous() -> None:
    assert P("strong next a") == ast.Next(b("a"), strong=True)
    assert P("strong previous a") == ast.Previous(b("a"), strong=True)


def test_every_node_has_a_span_pointing_into_the_text() -> None:
    text = "G[0, 2] (speed > 0.5 -> F x .+ 1 == 0 & NPCAhead(2))"
    tree = LB(text)
    stack = [tree]
    while stack:
        node = stack.pop()
        assert node.span is not None, node
        assert 0 <= node.span.start < node.span.end <= len(text)
        stack.extend(ast.children(node))
    assert text[tree.span.start : tree.span.end] == text


def test_auto_dialect() -> None:
    assert stl.parse("always (speed < 60)") == P("always (speed < 60)")
    assert stl.parse("G(~NearestNPC(0.1))") == LB("G(~NearestNPC(0.1))")  # plain fails, LawBreaker reads it
    assert stl.parse("law = x > 1; trace |= law;") == ast.Compare(">", sig("x"), c(1.0))
    with pytest.raises(stl.StlSyntaxError):
        stl.parse("always (speed < 60", dialect="auto")


def test_unknown_dialect_is_an_stl_error() -> None:
    with pytest.raises(stl.StlError):
        stl.parse("x > 1", dialect="rtamt")  # type: ignore[arg-type]


@pytest.mark.parametrize("dialect", ["lawbreaker", "plain"])
def test_grammars_have_no_conflicts(dialect: str) -> None:
    from lark import Lark

    from stlrobust.parser import _lark, grammar_text

    # strict=True turns every LALR conflict and terminal collision into an error
    Lark(grammar_text(dialect), parser="lalr", propagate_positions=True, maybe_placeholders=True, strict=True)
    assert _lark(dialect) is _lark(dialect)  # built once


def test_importing_the_package_builds_no_grammar() -> None:
    import subprocess
    import sys

    code = "import stlrobust, sys; stlrobust.Spec; print('lark' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_auto_never_reads_a_plain_chain_the_lawbreaker_way() -> None:
    # plain rejects `a -> b -> c`; LawBreaker would read (a -> b) -> c: auto must not guess
    with pytest.raises(stl.StlSyntaxError, match="unexpected '->'"):
        stl.parse("G(a) -> b -> c")
    assert stl.parse("G(a) -> b -> c", dialect="lawbreaker") == ast.Implies(
        ast.Implies(ast.Always(b("a")), b("b")), b("c")
    )
    # with a LawBreaker-only construct the text is LawBreaker's
    assert stl.parse("G(~NPCAhead(2)) -> b -> c") == LB("G(~NPCAhead(2)) -> b -> c")
    assert stl.parse("x .+ 1 > 0") == LB("x .+ 1 > 0")
    assert stl.parse("Time <= 20:00") == LB("Time <= 20:00")
