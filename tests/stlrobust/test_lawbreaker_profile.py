"""The ``lawbreaker`` robustness profile against rtamt 0.2.8 (LawBreaker's monitor).

Golden values come from ``fixtures/make_rtamt028_golden.py`` run with rtamt 0.2.8 in its
own environment: 400 random formulas on random piecewise-constant traces, and LawBreaker's
laws on LawBreaker's example record.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from stlrobust import ast
from stlrobust.dialects.lawbreaker import semantics as lawbreaker
from stlrobust.errors import StlEvaluationError, TraceError
from stlrobust.spec import Spec
from stlrobust.trace import Trace

FIXTURES = Path(__file__).parent / "fixtures"


def build(tree: list) -> ast.Node:
    kind = tree[0]
    if kind == "sig":
        return ast.Signal(tree[1])
    if kind == "const":
        return ast.Const(float(tree[1]))
    if kind == "arith":
        return ast.Arith(tree[1], build(tree[2]), build(tree[3]))
    if kind == "cmp":
        return ast.Compare(tree[1], build(tree[2]), build(tree[3]))
    if kind == "not":
        return ast.Not(build(tree[1]))
    if kind in ("and", "or", "implies"):
        cls = {"and": ast.And, "or": ast.Or, "implies": ast.Implies}[kind]
        return cls(build(tree[1]), build(tree[2]))
    if kind in ("always", "eventually"):
        cls = ast.Always if kind == "always" else ast.Eventually
        iv = None if tree[2] is None else ast.Interval(float(tree[2][0]), float(tree[2][1]))
        return cls(build(tree[1]), iv)
    if kind == "until":
        return ast.Until(build(tree[1]), build(tree[2]), ast.Interval(float(tree[3][0]), float(tree[3][1])))
    raise AssertionError(kind)


def trace_of(signals: dict) -> Trace:
    first = next(iter(signals.values()))
    return Trace([p[0] for p in first], {k: [p[1] for p in v] for k, v in signals.items()})


RANDOM = json.loads((FIXTURES / "rtamt028_random.json").read_text())["cases"]


@pytest.mark.parametrize("case", RANDOM, ids=[str(i) for i in range(len(RANDOM))])
def test_random_formulas_match_rtamt_028(case):
    node = build(case["tree"])
    trace = trace_of(case["signals"])
    got = lawbreaker.evaluate(node, trace)
    want = [tuple(p) for p in case["result"]]
    assert len(got) == len(want), case["rtamt"]
    np.testing.assert_allclose(np.array(got), np.array(want), rtol=0, atol=1e-12, err_msg=case["rtamt"])
    if want:
        assert lawbreaker.robustness(node, trace) == pytest.approx(want[0][1], abs=1e-12)
    else:  # LawBreaker's rob[0][1] fails on rtamt's empty answer; here it is a clear error
        with pytest.raises(TraceError, match="empty"):
            lawbreaker.robustness(node, trace)


def _y_gt(c: float) -> ast.Node:
    return ast.Compare(">", ast.Signal("y"), ast.Const(c))


def test_last_sample_is_not_seen_by_bounded_eventually():
    # rtamt 0.2.8: F[0,2](y > 0.5) with y = 0,0,0,0,0,1 is -0.5 everywhere
    trace = Trace([0, 1, 2, 3, 4, 5], {"y": [0, 0, 0, 0, 0, 1]})
    node = ast.Eventually(_y_gt(0.5), ast.Interval(0, 2))
    assert lawbreaker.evaluate(node, trace) == [(0.0, -0.5), (5.0, -0.5)]
    # ... while a top-level always does see it
    always = ast.Always(ast.Compare("<", ast.Signal("y"), ast.Const(0.5)))
    assert lawbreaker.robustness(always, trace) == -0.5


def test_piecewise_constant_without_interpolation():
    # rtamt 0.2.8: a >= 4 on [[0,0],[2,10]] is -4 on [0, 2)
    trace = Trace([0, 2], {"a": [0, 10]})
    node = ast.Compare(">=", ast.Signal("a"), ast.Const(4))
    assert lawbreaker.evaluate(node, trace) == [(0.0, -4.0), (2.0, 6.0)]
    sig = lawbreaker.robustness_signal(ast.Eventually(node, ast.Interval(0, 1)), trace)
    assert sig[0] == -4.0 and math.isnan(sig[1]) is False


def test_spec_dispatches_on_profile():
    trace = Trace([0, 1, 2, 3, 4, 5], {"y": [0, 0, 0, 0, 0, 1]})
    node = ast.Always(ast.Implies(_y_gt(-1.0), ast.Eventually(_y_gt(0.5), ast.Interval(0, 2))))
    spec = Spec(formula=node, kernel=node)
    assert spec.robustness(trace, semantics="lawbreaker") == -0.5
    rho = spec.prefix_robustness(trace, semantics="lawbreaker")
    np.testing.assert_array_equal(rho, [-0.5] * 6)
    assert spec.first_below(trace, 0.0, semantics="lawbreaker") == 0
    assert spec.first_below(trace, [-1.0, 0.0], semantics="lawbreaker") == [None, 0]


def test_prefix_is_the_robustness_of_each_prefix():
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.choice([0.2, 0.5, 1.0], size=15)) - 0.2
    trace = Trace(t, {"y": rng.choice([0.0, 1.0, 2.0], size=15)})
    node = ast.Always(ast.Implies(_y_gt(1.5), ast.Eventually(ast.Compare("<", ast.Signal("y"), ast.Const(0.5)), ast.Interval(0, 1))))
    rho = lawbreaker.prefix_robustness(node, trace)
    for k in range(1, 16):
        assert rho[k - 1] == lawbreaker.robustness(node, trace.prefix(k))


@pytest.mark.parametrize(
    "node",
    [
        ast.Next(_y_gt(0.0)),
        ast.Until(_y_gt(0.0), _y_gt(1.0)),  # rtamt 0.2.8's dense monitor fails on unbounded until
        ast.Once(_y_gt(0.0)),
        ast.Always(_y_gt(0.0), ast.Interval(1, math.inf)),
    ],
)
def test_unsupported_operators_are_refused_clearly(node):
    with pytest.raises(StlEvaluationError, match="rtamt 0.2.8"):
        lawbreaker.robustness(node, Trace([0, 1], {"y": [0, 1]}))


def test_missing_signal_and_options():
    with pytest.raises(TraceError, match="'y'"):
        lawbreaker.robustness(_y_gt(0.0), Trace([0, 1], {"x": [0, 1]}))
    with pytest.raises(StlEvaluationError, match="no option"):
        lawbreaker.robustness(_y_gt(0.0), Trace([0, 1], {"y": [0, 1]}), dt=0.1)


# ------------------------------------------------------- LawBreaker's laws, its record
LAW_INPUTS = json.loads((FIXTURES / "rtamt028_laws_inputs.json").read_text())
LAW_GOLDEN = json.loads((FIXTURES / "rtamt028_laws.json").read_text())["laws"]


@pytest.fixture(scope="module")
def law_spec(shared_reference):
    import stlrobust

    path = shared_reference / LAW_INPUTS["spec_file"]
    return stlrobust.compile(path.read_text(), dialect="lawbreaker", source_name=path.name)


@pytest.fixture(scope="module")
def example_signals():
    """The example record's signals by canonical name, as the goldens were computed on."""
    from stlrobust.dialects.lawbreaker.signals import LAWBREAKER_SIGNALS

    by_rtamt = {info.monitor_name: name for name, info in LAWBREAKER_SIGNALS.items()}
    sig = LAW_INPUTS["signals"]
    first = next(iter(sig.values()))
    return Trace([p[0] for p in first], {by_rtamt[k]: [p[1] for p in v] for k, v in sig.items()}, time_unit="lb")


def _law(law_spec, name):
    import stlrobust

    if name == "trace":
        return law_spec
    if name == "no_collision":
        return stlrobust.compile("G(~NearestNPC(0.1))", dialect="lawbreaker")
    return law_spec.laws[name]


@pytest.mark.parametrize("name", sorted(LAW_GOLDEN))
def test_every_law_on_the_example_record_matches_lawbreaker(law_spec, example_signals, name):
    from stlrobust.dialects.lawbreaker.printer import to_lawbreaker_rtamt
    from stlrobust.dialects.lawbreaker.signals import LAWBREAKER_SIGNALS

    spec = _law(law_spec, name)
    golden = LAW_GOLDEN[name]
    # the golden was computed on exactly this formula, as LawBreaker hands it to rtamt
    names = {n: info.monitor_name for n, info in LAWBREAKER_SIGNALS.items()}
    assert to_lawbreaker_rtamt(spec.formula, names) == golden["rtamt"]
    assert spec.robustness(example_signals, semantics="lawbreaker") == golden["robustness"]
    if "prefix" in golden:
        np.testing.assert_array_equal(spec.prefix_robustness(example_signals, semantics="lawbreaker"), golden["prefix"])


def test_the_example_record_facts_lawbreaker_reports(law_spec, example_signals):
    # LawBreaker's monitor: the full spec scores exactly 0.0 (the yellow-light sub-rule), every other
    # law above 0; the violation moment of law38 is the first yellow sample near the line
    assert law_spec.robustness(example_signals, semantics="lawbreaker") == 0.0
    others = {n: s.robustness(example_signals, semantics="lawbreaker") for n, s in law_spec.laws.items() if n != "law38"}
    assert all(v > 0 for v in others.values()), others
    k = law_spec.laws["law38"].first_below(example_signals, 0.0, semantics="lawbreaker")
    first_yellow = int(np.flatnonzero(example_signals["trafficLightAhead.color"] == 2)[0])
    assert k == first_yellow == 44
    assert _law(law_spec, "no_collision").robustness(example_signals, semantics="lawbreaker") == pytest.approx(
        28.82561805418092 - 0.1, abs=1e-12
    )


# ------------------------------------------- windowed prefixes against whole prefixes
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_sig = st.sampled_from(["x", "y"]).map(ast.Signal)
_atom = st.builds(
    ast.Compare, st.sampled_from(["<", "<=", ">", ">=", "==", "!="]), _sig, st.sampled_from([-1.0, 0.0, 0.5, 1.0, 2.0]).map(ast.Const)
)
_interval = st.tuples(st.sampled_from([0.0, 0.0, 0.5, 1.0, -1.0]), st.sampled_from([0.0, 0.5, 1.0, 2.0, 3.0])).map(
    lambda p: ast.Interval(p[0], p[0] + p[1])
)
_psi = st.recursive(
    _atom,
    lambda inner: st.one_of(
        st.builds(ast.Not, inner),
        st.builds(ast.And, inner, inner),
        st.builds(ast.Or, inner, inner),
        st.builds(ast.Implies, inner, inner),
        st.builds(ast.Eventually, inner, _interval),
        st.builds(ast.Always, inner, _interval),
    ),
    max_leaves=5,
)
_laws = st.lists(_psi.map(ast.Always), min_size=1, max_size=3).map(
    lambda laws: laws[0] if len(laws) == 1 else __import__("functools").reduce(ast.And, laws)
)


@st.composite
def _traces(draw):
    n = draw(st.integers(1, 40))
    steps = draw(st.lists(st.sampled_from([0.2, 0.3, 0.5, 1.0, 1.5]), min_size=n - 1, max_size=n - 1))
    t = np.concatenate([[0.0], np.cumsum(steps)]) if n > 1 else np.array([0.0])
    values = st.lists(st.sampled_from([-1.0, 0.0, 0.5, 1.0, 2.0, 3.0]), min_size=n, max_size=n)
    return Trace(np.round(t, 6), {"x": draw(values), "y": draw(values)}, time_unit="lb")


@settings(max_examples=150)
@given(_laws, _traces() | _traces().map(lambda tr: Trace(tr.time + 5.0, tr.signals)))
def test_windowed_prefixes_equal_whole_prefix_evaluation(node, trace):
    slow = []
    for k in range(1, len(trace) + 1):
        try:
            slow.append(lawbreaker.robustness(node, trace.prefix(k)))
        except TraceError:  # an empty result (rtamt 0.2.8's too): LawBreaker has no answer
            slow.append(math.nan)
    fast = lawbreaker.prefix_robustness(node, trace)
    np.testing.assert_array_equal(fast, slow)  # NaN where LawBreaker has no answer
    first = next((k for k, v in enumerate(slow) if v <= 0.0), None)
    assert lawbreaker.first_below(node, trace, 0.0) == first


def test_a_prefix_lawbreaker_cannot_evaluate_has_no_answer():
    # rtamt 0.2.8 (run on this trace) gives [] for the one-sample prefix of a bounded until,
    # so LawBreaker's rob[0][1] fails there; from two samples on it gives -1, -1, -1
    node = ast.Until(
        ast.Compare(">", ast.Signal("x"), ast.Const(0.0)), ast.Compare(">", ast.Signal("x"), ast.Const(0.0)), ast.Interval(1.0, 2.0)
    )
    trace = Trace([0.0, 1.0, 2.0, 3.0], {"x": [-1.0, 1.0, 1.0, 1.0]}, time_unit="lb")
    np.testing.assert_array_equal(lawbreaker.prefix_robustness(node, trace), [math.nan, -1.0, -1.0, -1.0])
    assert lawbreaker.first_below(node, trace, 0.0) == 1  # not 0: the first prefix has no answer
    with pytest.raises(TraceError, match="empty"):
        lawbreaker.robustness(node, trace.prefix(1))
