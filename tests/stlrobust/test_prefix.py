"""Every-prefix robustness: the paper's example, several thresholds, both modes, the
law-shape kernel against the reference, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference
import stlrobust as stl
from stlrobust import ast
from stlrobust import strategies as sts
from stlrobust.lawshape import decompose
from stlrobust.prefix import prefix_robustness


@pytest.fixture(scope="module")
def paper():
    # FixDrive's worked example: always (speed < 60) on speed 0, 1, ..., 90 km/h
    speed = np.arange(91.0)
    return stl.compile("always (speed < 60)"), stl.Trace(np.arange(91.0), {"speed": speed})


def test_the_papers_near_miss_and_violation_moments(paper):
    spec, trace = paper
    assert spec.first_below(trace, 5.0) == 55
    assert spec.first_below(trace, 0.0) == 60
    assert spec.first_below(trace, [5, 0]) == {5.0: 55, 0.0: 60}
    assert spec.first_below(trace, (15.0,)) == {15.0: 45}
    assert spec.first_below(trace, -31.0) is None
    values = spec.prefix_robustness(trace)
    # the prefix ending at k is as robust as its fastest sample allows: 60 - k
    np.testing.assert_array_equal(values, 60.0 - np.arange(91.0))


def test_truncated_prefix_is_not_monotone_so_no_binary_search():
    # phi1's situation in small: a prefix ending while the car stands close is "violated",
    # the whole trace is not (the car moves on within the window)
    spec = stl.compile("always ((dist > 5) or eventually[0, 2] (speed > 0.5))")
    trace = stl.Trace([0, 1, 2, 3], {"dist": [9.0, 4.0, 4.0, 9.0], "speed": [10.0, 0.0, 3.0, 5.0]})
    values = spec.prefix_robustness(trace)
    np.testing.assert_array_equal(values, [9.5, -0.5, 2.5, 4.5])
    assert spec.first_below(trace, 0.0) == 1
    assert spec.robustness(trace) > 0
    box = spec.prefix_robustness(trace, mode="interval")
    # the interval mode never calls the violation inevitable here
    assert np.all(box[:, 1] > 0) and np.all(box[:, 0] == -math.inf)
    assert spec.first_below(trace, 0.0, mode="interval") is None


def test_interval_mode_shape_and_inevitable_violation():
    spec = stl.compile("always (x > 0)")
    trace = stl.Trace([0.0, 1.0, 2.0], {"x": [2.0, -1.0, 3.0]})
    box = spec.prefix_robustness(trace, mode="interval")
    assert box.shape == (3, 2)
    np.testing.assert_array_equal(box[:, 1], [2.0, -1.0, -1.0])
    assert spec.first_below(trace, 0.0, mode="interval") == 1
    bounded = stl.compile("eventually[0, 1] (x > 0)")
    box = bounded.prefix_robustness(trace, mode="interval")
    # after sample 1 the window [0, 1] is closed: the interval collapses to the value
    np.testing.assert_array_equal(box, [[2.0, math.inf], [2.0, 2.0], [2.0, 2.0]])


def test_bad_mode_and_delta_are_evaluation_errors(paper):
    spec, trace = paper
    with pytest.raises(stl.StlEvaluationError, match="unknown mode"):
        spec.prefix_robustness(trace, mode="dense")
    with pytest.raises(stl.StlEvaluationError, match="threshold"):
        spec.first_below(trace, "zero")
    with pytest.raises(stl.StlEvaluationError, match="NaN"):
        spec.first_below(trace, math.nan)


def test_thirteen_law_file_decomposes_into_law_shapes(shared_reference):
    path = shared_reference / "lawbreaker" / "test_cases" / "traffic_rule_tests" / "Double-Direction-1.txt"
    spec = stl.compile(path)
    parts = decompose(spec.kernel)
    assert parts is not None
    fast = [shape for shape, _ in parts if shape is not None]
    assert len(fast) >= 20 and len(parts) - len(fast) <= 6


# --- the law-shape kernel against the literal reference, on longer random traces -----
_pw = st.recursive(
    sts.atoms(("x", "y")),
    lambda sub: st.one_of(st.builds(ast.Not, sub), st.builds(ast.And, sub, sub), st.builds(ast.Or, sub, sub)),
    max_leaves=4,
)
_inner = st.sampled_from([ast.Eventually, ast.Always])
_shape_iv = st.builds(
    lambda lo, w: ast.Interval(lo, lo + w), st.sampled_from([0.0, 0.5, 1.0, 2.0]), st.sampled_from([0.0, 1.0, 3.0, 6.0, math.inf])
)
_law = st.builds(
    lambda a, op, b, iv: ast.Always(ast.Implies(a, op(b, iv))), _pw, _inner, _pw, _shape_iv
)
_laws = st.one_of(_law, st.builds(ast.And, _law, _law))


@settings(max_examples=120)
@given(_laws, sts.traces(("x", "y"), max_size=30, values=st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 2.0, math.inf])),
       st.sampled_from(["truncated", "interval"]))
def test_law_shape_kernel_equals_reference_on_every_prefix(phi, trace, mode):
    assert all(shape is not None for shape, _ in decompose(phi))
    signals = {n: trace[n] for n in trace.names}
    expected = reference.prefix_values(phi, trace.time, signals, mode)
    np.testing.assert_array_equal(prefix_robustness(phi, trace, mode=mode), expected)
    # the online monitor runs the same fused kernel one chunk at a time
    mon = stl.OnlineMonitor(phi, mode=mode, capacity=16)
    half = len(trace) // 2
    got = [mon.update_many(trace.time[:half], {n: v[:half] for n, v in signals.items()}),
           mon.update_many(trace.time[half:], {n: v[half:] for n, v in signals.items()})]
    np.testing.assert_array_equal(np.concatenate(got), expected)


_law_trees = st.recursive(
    _law, lambda sub: st.one_of(st.builds(ast.Not, sub), st.builds(ast.And, sub, sub), st.builds(ast.Or, sub, sub)),
    max_leaves=3,
)


@settings(max_examples=80)
@given(_law_trees, sts.traces(("x", "y"), max_size=24, values=st.sampled_from([-2.0, -1.0, -0.0, 0.0, 0.5, 2.0, math.inf])),
       st.integers(1, 5))
def test_online_connectives_over_law_rows_equal_reference(phi, trace, cut):
    # the fused law rows and the connectives over them are stepped a chunk at a time
    # without the per-sample loop (kernels._law_tree): one sample per update, and chunks
    from stlrobust.kernels import PH_LAWTREE

    signals = {n: trace[n] for n in trace.names}
    expected = reference.prefix_values(phi, trace.time, signals, "truncated")
    mon = stl.OnlineMonitor(phi, capacity=16)
    if isinstance(phi, ast.And) and isinstance(phi.left, ast.Always) and isinstance(phi.right, ast.Always):
        assert mon._st.packed_int[PH_LAWTREE] == 1
    names = mon.signals
    one = [mon.update(float(t), tuple(float(signals[n][i]) for n in names)) for i, t in enumerate(trace.time)]
    np.testing.assert_array_equal(one, expected)
    mon.reset()
    parts = [mon.update_many(trace.time[a:a + cut], {n: v[a:a + cut] for n, v in signals.items()})
             for a in range(0, len(trace), cut)]
    np.testing.assert_array_equal(np.concatenate(parts).view(np.int64), np.array(one).view(np.int64))


# --- conjuncts with temporal operators inside the premise (kernels.tail_skip) ----------
_tail_iv = st.builds(
    lambda lo, w: ast.Interval(lo, lo + w), st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0]), st.sampled_from([0.0, 1.0, 2.5, 4.0])
)
_tail_body = st.recursive(
    _pw,
    lambda sub: st.one_of(
        st.builds(ast.Not, sub), st.builds(ast.And, sub, sub), st.builds(ast.Or, sub, sub),
        st.builds(ast.Implies, sub, sub),
        st.builds(ast.Eventually, sub, _tail_iv), st.builds(ast.Always, sub, _tail_iv),
    ),
    max_leaves=6,
)
_tail_laws = st.builds(lambda body: ast.Always(body), _tail_body)


@settings(max_examples=150)
@given(st.one_of(_tail_laws, st.builds(ast.And, _tail_laws, _law)),
       sts.traces(("x", "y"), max_size=30, values=st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 2.0, math.inf, -math.inf])))
def test_tail_skip_conjuncts_equal_reference_on_every_prefix(phi, trace):
    from stlrobust.lawshape import tail_plan

    parts = decompose(phi)
    assert parts is not None
    for shape, conj in parts:
        # every non-law conjunct drawn here runs the tail-skip path
        assert shape is not None or tail_plan(conj.arg) is not None
    signals = {n: trace[n] for n in trace.names}
    expected = reference.prefix_values(phi, trace.time, signals, "truncated")
    np.testing.assert_array_equal(prefix_robustness(phi, trace), expected)
    # the same with every chunk a single prefix, every chunk after the first on a slice of
    # the trace and the offline values computed in blocks of two samples (the defaults
    # only do so on long traces)
    from stlrobust import lawshape

    saved = lawshape._MERGE_GAP, lawshape._SLICE_GAP, lawshape._BLOCK, lawshape._BLOCK_MIN_ROWS
    try:
        lawshape._MERGE_GAP, lawshape._SLICE_GAP, lawshape._BLOCK, lawshape._BLOCK_MIN_ROWS = 0, 0, 2, 0
        np.testing.assert_array_equal(prefix_robustness(phi, trace), expected)
    finally:
        lawshape._MERGE_GAP, lawshape._SLICE_GAP, lawshape._BLOCK, lawshape._BLOCK_MIN_ROWS = saved


@pytest.mark.parametrize(
    "text",
    [
        "always (x > 0 or eventually[-3,0] (y > 0) or eventually[0,3] (x > 1))",
        "always (not (eventually[-2,1] (y > 0)) or eventually[0,2] (x > 0))",
        "always ((x > 0) -> eventually[-2, 2] (y > 0) and always[0, 1] (x > -1))",
    ],
)
def test_tail_skip_slices_equal_reference_on_longer_traces(text):
    # windows reaching behind the current sample, on traces long enough that chunks of
    # prefixes lie far apart: every chunk after the first runs on a slice of the trace
    from stlrobust import lawshape

    spec = stl.compile(text)
    rng = np.random.default_rng(7)
    saved = lawshape._MERGE_GAP, lawshape._SLICE_GAP
    try:
        lawshape._MERGE_GAP, lawshape._SLICE_GAP = 0, 0
        for _ in range(60):
            n = 40
            time = np.cumsum(rng.choice([0.5, 1.0, 1.5], n))
            signals = {"x": rng.choice([-2.0, -1.0, 0.5, 1.0, 2.0, 3.0], n), "y": rng.choice([-2.0, -1.0, 0.5, 1.0, 2.0], n)}
            trace = stl.Trace(time, signals)
            expected = reference.prefix_values(spec.kernel, time, signals)
            np.testing.assert_array_equal(spec.prefix_robustness(trace), expected)
    finally:
        lawshape._MERGE_GAP, lawshape._SLICE_GAP = saved


@settings(max_examples=60)
@given(sts.traces(("x", "y"), max_size=25, values=st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 2.0, math.inf])),
       st.sampled_from(["truncated", "interval"]))
def test_law_conjuncts_sharing_b_are_merged_and_equal_reference(trace, mode):
    from stlrobust.lawshape import _analysis

    text = ("always ((x > 0) -> eventually[0, 2] (y > 0)) and always ((x < 1) -> eventually[0, 2] (y > 0)) "
            "and always (x > -1) and always (y < 3) and always ((y > 1) -> always[0, 1] (x > 0)) "
            "and always (eventually[0, 2] (y > 0) or x > 2)")
    spec = stl.compile(text)
    parts, _, merged = _analysis(spec.kernel)
    assert len(merged) < len([s for s, _ in parts if s is not None])
    signals = {n: trace[n] for n in trace.names}
    expected = reference.prefix_values(spec.kernel, trace.time, signals, mode)
    np.testing.assert_array_equal(spec.prefix_robustness(trace, mode=mode), expected)
    # the online monitor fuses the merged groups (truncated mode)
    if mode == "truncated":
        np.testing.assert_array_equal(spec.monitor(capacity=16).update_many(trace.time, signals), expected)


# --- until laws G (A | L U[a,b] B) (kernels.until_fold) and since conjuncts -------------
_until_iv = st.one_of(st.none(), st.builds(lambda lo, w: ast.Interval(lo, lo + w), st.sampled_from([0.0, 0.0, 0.25, 0.5, 1.0, 2.0]),
                                           st.sampled_from([0.0, 0.5, 1.0, 2.5, 6.0, math.inf])))
_until_law = st.builds(
    lambda a, l, b, iv: ast.Always(ast.Implies(a, ast.Until(l, b, iv)) if a is not None else ast.Until(l, b, iv)),
    st.one_of(st.none(), _pw), _pw, _pw, _until_iv,
)
_since_law = st.builds(
    lambda a, l, b, iv: ast.Always(ast.Or(a, ast.Since(l, b, iv))),
    _pw, _pw, _pw, st.builds(lambda lo, w: ast.Interval(lo, lo + w), st.sampled_from([0.0, 0.5, 1.0]), st.sampled_from([0.0, 1.0, 3.0, math.inf])),
)
_zeros = st.sampled_from([-2.0, -1.0, -0.0, 0.0, 0.5, 1.0, 2.0, math.inf, -math.inf])


@settings(max_examples=150)
@given(st.one_of(_until_law, _since_law, st.builds(ast.And, _until_law, _law), st.builds(ast.And, _until_law, _since_law)),
       sts.traces(("x", "y"), max_size=30, values=_zeros, steps=(0.25, 0.5, 1.0)), st.booleans())
def test_until_laws_and_since_conjuncts_equal_reference_on_every_prefix_and_online(phi, trace, rtamt):
    # G (A | L U[a,b] B) runs the law kernel of F[a,b] B and the clamp fold (docs/engine.md
    # §3a), a since conjunct the running minimum of its offline values (§3b), in O(n)
    # whatever the window; the online monitor fuses the until laws and resumes the since
    # windows, one sample per update
    from stlrobust import offline
    from stlrobust.lawshape import _analysis
    from stlrobust.spec import evaluate

    semantics = "rtamt" if rtamt else "textbook"
    view = offline.rtamt_view(phi) if rtamt else phi
    kernel = getattr(view, "kernel", view)
    parts, plans, merged = _analysis(kernel, rtamt)
    assert parts is not None and all(shape is not None or pos in plans for pos, (shape, _) in enumerate(parts))
    signals = {n: trace[n] for n in trace.names}
    expected = reference.prefix_values(kernel, trace.time, signals, rtamt=rtamt)
    np.testing.assert_array_equal(evaluate("prefix_robustness", phi, trace, semantics, {}), expected)
    mon = stl.OnlineMonitor(view, capacity=16)
    names = mon.signals
    one = [mon.update(float(t), tuple(float(signals[n][i]) for n in names)) for i, t in enumerate(trace.time)]
    np.testing.assert_array_equal(one, expected)
    mon.reset()
    half = len(trace) // 2
    got = [mon.update_many(trace.time[:half], {n: v[:half] for n, v in signals.items()}),
           mon.update_many(trace.time[half:], {n: v[half:] for n, v in signals.items()})]
    np.testing.assert_array_equal(np.concatenate(got), expected)


def test_until_laws_are_fused_online_and_merge_when_l_b_and_window_agree():
    from stlrobust.program import LAW_U, LAW_U_RTAMT, OP_LAW

    spec = stl.compile("always ((x > 0) -> (y > 0) until[1, 3] (x > 1)) and always ((x < 2) -> (y > 0) until[1, 3] (x > 1))"
                       " and always ((y > 0) until[0, 3] (x > 1))")
    prog = spec.monitor()._prog
    assert [int(f) for o, f in zip(prog.op, prog.flag) if o == OP_LAW] == [LAW_U, LAW_U]
    prog = spec.monitor(semantics="rtamt")._prog
    assert [int(f) for o, f in zip(prog.op, prog.flag) if o == OP_LAW] == [LAW_U_RTAMT, LAW_U_RTAMT]


def test_until_law_with_a_window_start_below_the_time_stamps_spacing():
    # t_k + a rounds to t_k: sample k lies in its own window, so the left operand before
    # the window start is empty for it (eq. 13 read literally, as the reference does)
    time = np.array([1e16, 1e16 + 2, 1e16 + 4, 1e16 + 6])
    signals = {"x": np.array([1.0, -1.0, 2.0, 0.5]), "y": np.array([-1.0, 2.0, -2.0, 1.0])}
    phi = stl.compile("always ((x > 0) until[0.5, 3] (y > 0))")
    expected = reference.prefix_values(phi.kernel, time, signals)
    trace = stl.Trace(time, signals)
    np.testing.assert_array_equal(phi.prefix_robustness(trace), expected)
    np.testing.assert_array_equal(phi.monitor().update_many(time, signals), expected)
