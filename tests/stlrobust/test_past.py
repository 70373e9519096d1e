"""``stlrobust.PastMonitor`` against the offline engine: the same ρ at every sample (online
and batch) on random past-time formulas and irregular traces with ties and ±inf; ring
growth under dense stamps; shared sub-formulas; clear errors for bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlrobust as stl
from stlrobust import ast
from stlrobust import strategies as sts


# the past-time operators, and the binary ones each formula set adds (Implies and Fall in the
# default semantics; Iff and Xor, which semantics="rtamt" scores differently)
_PAST_UNARY = (ast.Not, ast.Rise)
_PAST_BINARY = (ast.And, ast.Or)


def past_formulas(signals=("x", "y"), max_depth: int = 4, unary=(ast.Fall,), binary=(ast.Implies,)) -> st.SearchStrategy:
    """Random formulas over the past-time operators only (every interval kind)."""
    leaf = sts.atoms(signals)
    if max_depth <= 1:
        return leaf
    sub = past_formulas(signals, max_depth - 1, unary, binary)
    return st.deferred(
        lambda: st.one_of(
            leaf,
            *(st.builds(op, sub) for op in _PAST_UNARY + tuple(unary)),
            *(st.builds(op, sub, sub) for op in _PAST_BINARY + tuple(binary)),
            st.builds(ast.Once, sub, sts.intervals()),
            st.builds(ast.Historically, sub, sts.intervals()),
            st.builds(ast.Previous, sub, st.booleans()),
            st.builds(ast.Since, sub, sub, sts.intervals()),
        )
    )


def _offline(formula: ast.Node, trace: stl.Trace) -> np.ndarray:
    return stl.compile(formula).robustness_signal(trace)


def _check(formulas, trace):
    mon = stl.PastMonitor(formulas)
    cols = [trace[name] for name in mon.signals]
    online = np.array([mon.update(t, [c[k] for c in cols]) for k, t in enumerate(trace.time)])
    batch = mon.evaluate(trace.time, {name: trace[name] for name in mon.signals})
    for j, f in enumerate(formulas):
        expected = _offline(f, trace)
        np.testing.assert_array_equal(online[:, j], expected, err_msg=f"online, formula {j}: {f}")
        np.testing.assert_array_equal(batch[:, j], expected, err_msg=f"batch, formula {j}: {f}")
    return mon, online


@given(st.lists(past_formulas(), min_size=1, max_size=3), sts.traces(max_size=16))
def test_update_and_evaluate_equal_the_offline_engine(formulas, trace):
    _check(formulas, trace)


@pytest.mark.slow
@settings(max_examples=1000)
@given(
    st.lists(past_formulas(max_depth=5), min_size=1, max_size=4),
    sts.traces(max_size=40, steps=(0.1, 0.25, 0.5, 1.0, 1.5)),
)
def test_update_and_evaluate_equal_the_offline_engine_long(formulas, trace):
    _check(formulas, trace)


@given(past_formulas(), sts.traces(max_size=12))
def test_update_holds_is_rho_above_zero(formula, trace):
    mon = stl.PastMonitor([formula, ast.Not(formula)])
    for k, t in enumerate(trace.time):
        holds = mon.update_holds(t, [trace[name][k] for name in mon.signals])
        rho = mon.latest
        assert holds == bytes(int(v > 0.0) for v in rho)


def test_the_rings_grow_under_dense_stamps():
    # 0.01 s apart with windows of 3 s: about 300 samples inside each window
    rng = np.random.default_rng(3)
    n = 1500
    time = np.cumsum(rng.choice([0.005, 0.01, 0.02], n))
    x = rng.choice([-math.inf, -1.0, 0.0, 1.0, 2.0, math.inf], n)
    y = np.round(rng.normal(size=n), 1)  # ties
    trace = stl.Trace(time, {"x": x, "y": y})
    formulas = [
        "once[0.5, 3] (x > 0.5)",
        "historically[0, 3] (y < 1)",
        "(x > -1) since[1, 3] (y > 0)",
        "(y > -1) since[2, inf] (x > 1)",
        "once[2, inf] (y > 1)",
    ]
    _check([stl.compile(f).kernel for f in formulas], trace)


def test_memory_follows_the_windows_not_the_run():
    mon = stl.PastMonitor(["(x > 0) since (y < 1)", "previous (x > 1)", "once[0, 1] (y > 0)"])
    for k in range(50):
        mon.update(0.1 * k, [float(k % 3), float(k % 5)])
    early = mon.nbytes
    for k in range(50, 20_000):
        mon.update(0.1 * k, [float(k % 3), float(k % 5)])
    assert mon.nbytes == early


def test_equal_sub_formulas_are_evaluated_once():
    phi = stl.parse("(x > 0) since[1, 2] (once[0, 1] (y < 1))")
    one = stl.PastMonitor([phi])
    two = stl.PastMonitor([phi, ast.And(phi, ast.Compare(">", ast.Signal("x"), ast.Const(1.0)))])
    assert two.nodes == one.nodes + 2  # the atom x > 1 and the and


def test_text_specs_and_signal_order():
    spec = stl.compile("previous (speed > 50)")
    mon = stl.PastMonitor([spec, "once (gap < 2)"], signals=["gap", "unused", "speed"])
    assert mon.signals == ("gap", "unused", "speed")
    np.testing.assert_array_equal(mon.update(0.0, [3.0, 7.0, 60.0]), [math.inf, -1.0])
    np.testing.assert_array_equal(mon.update(1.0, {"gap": 1.0, "speed": 40.0, "unused": 0.0}), [10.0, 1.0])
    assert len(mon) == 2
    mon.reset()
    assert len(mon) == 0
    np.testing.assert_array_equal(mon.update(5.0, [3.0, 0.0, 40.0]), [math.inf, -1.0])


def test_future_operators_are_rejected_by_name():
    with pytest.raises(stl.StlCheckError, match=r"formula 1 .*'eventually'"):
        stl.PastMonitor(["once (x > 0)", "(y > 0) since (eventually[0, 1] (x > 0))"])
    for text, name in (("always (x > 0)", "always"), ("next (x > 0)", "next"), ("(x > 0) until (y > 0)", "until")):
        with pytest.raises(stl.StlCheckError, match=f"'{name}'"):
            stl.PastMonitor([text])


def test_missing_signal_and_bad_formula_type():
    with pytest.raises(stl.StlCheckError, match="'y'"):
        stl.PastMonitor(["x > 0 and y > 0"], signals=["x"])
    with pytest.raises(TypeError, match="formula 0"):
        stl.PastMonitor([3.5])


def test_bad_samples_raise_and_leave_the_state_alone():
    mon = stl.PastMonitor(["once[0, 2] (x > y)", "previous (x > 0)"])
    assert mon.signals == ("x", "y")
    first = mon.update(0.0, [1.0, 0.0])
    with pytest.raises(stl.TraceError, match="'y' is NaN") as err:
        mon.update(1.0, [1.0, math.nan])
    assert err.value.signal == "y" and err.value.index == 1
    with pytest.raises(stl.TraceError, match="not after the previous one"):
        mon.update(0.0, [1.0, 0.0])
    with pytest.raises(stl.TraceError, match="not finite"):
        mon.update(math.inf, [1.0, 0.0])
    with pytest.raises(stl.TraceError, match="1 values given, expected 2"):
        mon.update(1.0, [1.0])
    with pytest.raises(stl.TraceError, match="no value for signal 'y'"):
        mon.update(1.0, {"x": 1.0})
    with pytest.raises(stl.TraceError, match="'x' is 'fast', not a number"):
        mon.update(1.0, ["fast", 1.0])
    assert len(mon) == 1
    # the failed calls changed nothing: the next sample is sample 1
    other = stl.PastMonitor(["once[0, 2] (x > y)", "previous (x > 0)"])
    np.testing.assert_array_equal(other.update(0.0, [1.0, 0.0]), first)
    np.testing.assert_array_equal(mon.update(1.0, [-1.0, 0.0]), other.update(1.0, [-1.0, 0.0]))


def test_evaluate_takes_arrays_as_they_come():
    rng = np.random.default_rng(5)
    times = np.cumsum(rng.choice([0.5, 1.0], 50))
    cols = rng.normal(size=(50, 2)).T  # a transposed (Fortran-ordered) view
    frozen = np.array(times)
    frozen.flags.writeable = False
    mon = stl.PastMonitor(["(x > 0) since[1, 3] (y < 0.5)", "once[0, 2] (y > x)"])
    expected = mon.evaluate(times, {"x": cols[0], "y": cols[1]})
    np.testing.assert_array_equal(mon.evaluate(frozen, cols), expected)
    inplace = np.ascontiguousarray(cols)
    before = inplace.copy()
    np.testing.assert_array_equal(mon.evaluate(times, inplace), expected)
    np.testing.assert_array_equal(inplace, before)  # read, never written


def test_evaluate_rejects_bad_batches():
    mon = stl.PastMonitor(["once (x > 0)"])
    with pytest.raises(stl.TraceError, match="not after the previous one"):
        mon.evaluate([0.0, 1.0, 1.0], {"x": [0.0, 1.0, 2.0]})
    with pytest.raises(stl.TraceError, match="NaN at sample 2"):
        mon.evaluate([0.0, 1.0, 2.0], {"x": [0.0, 1.0, math.nan]})
    with pytest.raises(stl.TraceError, match="shape"):
        mon.evaluate([0.0, 1.0], np.zeros((2, 2)))


# semantics="rtamt" (docs/semantics.md §6): since over (t1, t] (eq. 17r), iff -|a - b| and
# xor |a - b| (eq. 8r); against the literal reference evaluator (and against rtamt 0.4.10
# in test_rtamt.py)
def _rtamt_past(max_depth: int = 4) -> st.SearchStrategy:
    return past_formulas(max_depth=max_depth, unary=(), binary=(ast.Iff, ast.Xor))


@settings(max_examples=150)
@given(st.lists(_rtamt_past(), min_size=1, max_size=3), sts.traces(max_size=16, steps=(0.25, 0.5, 1.0, 1.5)))
def test_rtamt_semantics_equals_the_reference_online_and_batch(formulas, trace):
    import reference
    from stlrobust import offline

    mon = stl.PastMonitor(formulas, semantics="rtamt")
    assert mon.semantics == "rtamt"
    cols = [trace[name] for name in mon.signals]
    online = np.array([mon.update(t, [c[k] for c in cols]) for k, t in enumerate(trace.time)])
    batch = mon.evaluate(trace.time, {name: trace[name] for name in mon.signals})
    signals = {n: trace[n] for n in trace.names}
    for j, f in enumerate(formulas):
        view = offline.rtamt_view(f)
        expected = reference.signal_at(getattr(view, "kernel", view), trace.time, signals, rtamt=True)
        np.testing.assert_array_equal(online[:, j], expected, err_msg=f"online, formula {j}: {f}")
        np.testing.assert_array_equal(batch[:, j], expected, err_msg=f"batch, formula {j}: {f}")


def test_rtamt_since_and_iff_differ_from_the_textbook_as_documented():
    # x since[0, 1] y at t = 1: y holds only at t1 = 0, where x is false; the textbook takes
    # x over [t1, t] = {0, 1}, rtamt over (t1, t] = {1}
    texts = ["(x > 0) since[0, 1] (y > 0)", "(x > 0) <-> (y > 0)"]
    sample = [(0.0, [-1.0, 1.0]), (1.0, [1.0, -1.0])]
    textbook, rtamt = stl.PastMonitor(texts), stl.PastMonitor(texts, semantics="rtamt")
    for t, values in sample:
        a, b = textbook.update(t, values), rtamt.update(t, values)
    assert a[0] == -1.0 and b[0] == 1.0
    # iff at t = 1: textbook min(max(-x, y), max(x, -y)) = -1, rtamt -|x - y| = -2
    assert a[1] == -1.0 and b[1] == -2.0
    # a spec compiled from text keeps its iff under rtamt (normalize(formula, "rtamt"))
    spec = stl.compile(texts[1])
    mon = stl.PastMonitor([spec], semantics="rtamt")
    assert mon.update(0.0, [3.0, 1.0])[0] == -2.0


def test_a_bad_semantics_is_an_error_naming_the_keyword():
    with pytest.raises(stl.StlEvaluationError, match=r"PastMonitor\(semantics='dense'\): unknown semantics") as err:
        stl.PastMonitor(["x > 0"], semantics="dense")
    assert "'textbook'" in str(err.value) and "'rtamt'" in str(err.value)
    with pytest.raises(stl.StlEvaluationError, match="no past-time monitor"):
        stl.PastMonitor(["x > 0"], semantics="lawbreaker")
