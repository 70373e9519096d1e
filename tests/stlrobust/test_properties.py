"""Differential properties: the numba engine against the literal reference evaluator
(tests/stlrobust/reference.py, the equations of docs/semantics.md), on random formulas of
depth <= 5 over every operator and random traces (irregular stamps, ties, ±inf)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stlrobust import ast, offline, prefix
from stlrobust import strategies as sts
from stlrobust.online import OnlineMonitor

import reference

SIGNALS = ("x", "y")
pairs = st.tuples(sts.formulas(SIGNALS, max_depth=5), sts.traces(SIGNALS, max_size=9))


def _sig(trace):
    return {n: trace[n] for n in trace.names}


def _same(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    assert np.array_equal(a, b), f"\nengine    {a.tolist()}\nreference {b.tolist()}"


@given(pairs)
def test_offline_signal_equals_reference(case):
    phi, trace = case
    expected = reference.signal_at(phi, trace.time, _sig(trace))
    _same(offline.robustness_signal(phi, trace), expected)
    _same(offline.robustness(phi, trace), expected[0])


@given(pairs)
def test_truncated_prefix_equals_reference_on_every_prefix(case):
    phi, trace = case
    _same(prefix.prefix_robustness(phi, trace), reference.prefix_values(phi, trace.time, _sig(trace)))


@given(pairs)
def test_interval_prefix_equals_reference_and_is_ordered(case):
    phi, trace = case
    got = prefix.prefix_robustness(phi, trace, mode="interval")
    _same(got, reference.prefix_values(phi, trace.time, _sig(trace), "interval"))
    assert np.all(got[:, 0] <= got[:, 1])


@given(pairs)
def test_truncated_value_and_final_value_lie_in_every_interval(case):
    # soundness of eq. 20: the whole trace is one continuation of each of its prefixes
    phi, trace = case
    box = prefix.prefix_robustness(phi, trace, mode="interval")
    trunc = prefix.prefix_robustness(phi, trace)
    final = offline.robustness(phi, trace)
    assert np.all((box[:, 0] <= trunc) & (trunc <= box[:, 1]))
    assert np.all((box[:, 0] <= final) & (final <= box[:, 1]))


@given(pairs, st.sampled_from(["truncated", "interval"]))
def test_online_equals_prefix(case, mode):
    phi, trace = case
    expected = prefix.prefix_robustness(phi, trace, mode=mode)
    mon = OnlineMonitor(phi, mode=mode)
    names = trace.names
    got = []
    for i, t in enumerate(trace.time):
        got.append(mon.update(float(t), {n: float(trace[n][i]) for n in names}))
    _same(np.array(got), expected)
    mon.reset()
    _same(mon.update_many(trace.time, _sig(trace)), expected)


@given(pairs)
def test_negation_flips_the_sign(case):
    phi, trace = case
    _same(offline.robustness_signal(ast.Not(phi), trace), -offline.robustness_signal(phi, trace))
    _same(prefix.prefix_robustness(ast.Not(phi), trace), -prefix.prefix_robustness(phi, trace))


@pytest.mark.slow
@settings(max_examples=2000)
@given(pairs, st.sampled_from(["truncated", "interval"]))
def test_prefix_equals_reference_long_run(case, mode):
    phi, trace = case
    _same(prefix.prefix_robustness(phi, trace, mode=mode), reference.prefix_values(phi, trace.time, _sig(trace), mode))


# one temporal operator over small sub-formulas: every branch of every kernel is hit often
_sub = sts.formulas(SIGNALS, max_depth=2)
_one_op = st.one_of(
    st.builds(ast.Eventually, _sub, sts.intervals(allow_negative=True)),
    st.builds(ast.Always, _sub, sts.intervals(allow_negative=True)),
    st.builds(ast.Until, _sub, _sub, sts.intervals()),
    st.builds(ast.Since, _sub, _sub, sts.intervals()),
    st.builds(ast.Once, _sub, sts.intervals()),
    st.builds(ast.Historically, _sub, sts.intervals()),
    st.builds(ast.Next, _sub, st.booleans()),
    st.builds(ast.Previous, _sub, st.booleans()),
    st.builds(ast.Unless, _sub, _sub, sts.intervals()),
    st.builds(ast.Rise, _sub),
    st.builds(ast.Fall, _sub),
    st.builds(ast.Xor, _sub, _sub),
)
_wrapped = st.one_of(_one_op, st.builds(ast.Always, _one_op), st.builds(ast.Eventually, _one_op, sts.intervals()))


@settings(max_examples=150)
@given(_wrapped, sts.traces(SIGNALS, max_size=8), st.sampled_from(["truncated", "interval"]))
def test_each_operator_prefix_and_offline_equal_reference(phi, trace, mode):
    _same(prefix.prefix_robustness(phi, trace, mode=mode), reference.prefix_values(phi, trace.time, _sig(trace), mode))
    _same(offline.robustness_signal(phi, trace), reference.signal_at(phi, trace.time, _sig(trace)))


@functools.cache
def _spec():
    import stlrobust as stl

    return stl.compile("always (x < 1.5) or eventually[0, 1] (y > 0)")


@settings(max_examples=25)
@given(st.data())
def test_satisfying_and_violating_trace_strategies(data):
    spec = _spec()
    good = data.draw(sts.satisfying_traces(spec, max_size=6))
    bad = data.draw(sts.violating_traces(spec, max_size=6))
    assert spec.robustness(good) > 0 >= spec.robustness(bad)
    assert set(good.names) == set(spec.signals)


# semantics="rtamt" (docs/semantics.md §6): the engine against the reference's eqs. 8r, 13r,
# 17r on the same random formulas, offline, on every prefix and online
_rtamt_ops = st.one_of(
    st.builds(ast.Until, _sub, _sub, sts.intervals()),
    st.builds(ast.Since, _sub, _sub, sts.intervals()),
    st.builds(ast.Unless, _sub, _sub, sts.intervals()),
    st.builds(ast.Iff, _sub, _sub),
    st.builds(ast.Xor, _sub, _sub),
)
_rtamt_formulas = st.one_of(
    _rtamt_ops, st.builds(ast.Always, _rtamt_ops), st.builds(ast.Eventually, _rtamt_ops, sts.intervals()),
    sts.formulas(SIGNALS, max_depth=4),
)


@settings(max_examples=150)
@given(_rtamt_formulas, sts.traces(SIGNALS, max_size=8))
def test_rtamt_semantics_equals_reference_offline_every_prefix_and_online(phi, trace):
    from stlrobust.evaluation import evaluate

    sig = _sig(trace)
    got = evaluate("robustness_signal", phi, trace, "rtamt", {})
    _same(got, reference.signal_at(phi, trace.time, sig, rtamt=True))
    expected = reference.prefix_values(phi, trace.time, sig, rtamt=True)
    _same(evaluate("prefix_robustness", phi, trace, "rtamt", {}), expected)
    mon = OnlineMonitor(offline.rtamt_view(phi))
    _same(mon.update_many(trace.time, sig), expected)


# the streaming windows of bounded until / since (kernels._window_until, one kernel for both):
# long traces with dense stamps, so that windows hold many samples and a > 0 leaves a gap
_wide = st.builds(
    lambda lo, w: ast.Interval(lo, lo + w), st.sampled_from([0.0, 0.25, 1.0, 2.5]), st.sampled_from([0.0, 0.5, 3.0, 6.0])
)
_leaf = sts.formulas(SIGNALS, max_depth=2)
_windowed = st.one_of(st.builds(ast.Until, _leaf, _leaf, _wide), st.builds(ast.Since, _leaf, _leaf, _wide))


@settings(max_examples=60)
@given(_windowed, sts.traces(SIGNALS, max_size=40, steps=(0.1, 0.25, 0.5)), st.booleans())
def test_bounded_until_and_since_over_long_windows_equal_reference(phi, trace, rtamt):
    from stlrobust.evaluation import evaluate

    sig = _sig(trace)
    semantics = "rtamt" if rtamt else "textbook"
    _same(evaluate("robustness_signal", phi, trace, semantics, {}), reference.signal_at(phi, trace.time, sig, rtamt=rtamt))
    short = trace.prefix(min(len(trace), 14))
    wrapped = ast.Always(phi)
    _same(
        evaluate("prefix_robustness", wrapped, short, semantics, {}),
        reference.prefix_values(wrapped, short.time, _sig(short), rtamt=rtamt),
    )
    if not rtamt:
        _same(
            prefix.prefix_robustness(wrapped, short, mode="interval"),
            reference.prefix_values(wrapped, short.time, _sig(short), "interval"),
        )
    # online, one sample per update: the since window is resumed from the previous step
    # (kernels._window_until), the until row recomputed over its non-final tail
    nested = ast.Eventually(phi, ast.Interval(0.0, 1.0))
    view = offline.rtamt_view(nested) if rtamt else nested
    mon = OnlineMonitor(view, capacity=16)
    names = mon.signals
    got = [mon.update(float(t), tuple(float(short[n][i]) for n in names)) for i, t in enumerate(short.time)]
    _same(got, reference.prefix_values(getattr(view, "kernel", view), short.time, _sig(short), rtamt=rtamt))


# bounded once / historically (kernels._window_minmax): the window's monotone deque is
# resumed from the previous step when its samples are final (a pointwise operand), and
# rebuilt when they are not (an operand with a future window)
_past_op = st.sampled_from([ast.Once, ast.Historically])
_past_operand = st.one_of(_leaf, st.builds(lambda x: ast.Eventually(x, ast.Interval(0.0, 0.5)), _leaf))
_past_law = st.builds(lambda c, op, b, iv: ast.Always(ast.Or(c, op(b, iv))), _leaf, _past_op, _past_operand, _wide)


@settings(max_examples=80)
@given(st.one_of(_past_law, st.builds(lambda op, b, iv: op(b, iv), _past_op, _past_operand, _wide)),
       sts.traces(SIGNALS, max_size=40, steps=(0.1, 0.25, 0.5)), st.booleans(), st.sampled_from(["truncated", "interval"]))
def test_bounded_once_and_historically_online_equal_reference(phi, trace, rtamt, mode):
    from stlrobust.spec import evaluate

    if rtamt and mode == "interval":
        mode = "truncated"  # the rtamt semantics is truncated only
    sig = _sig(trace)
    semantics = "rtamt" if rtamt else "textbook"
    _same(evaluate("robustness_signal", phi, trace, semantics, {}), reference.signal_at(phi, trace.time, sig, rtamt=rtamt))
    view = offline.rtamt_view(phi) if rtamt else phi
    kernel = getattr(view, "kernel", view)
    expected = reference.prefix_values(kernel, trace.time, sig, mode, rtamt=rtamt)
    mon = OnlineMonitor(view, mode=mode, capacity=16)
    names = mon.signals
    got = [mon.update(float(t), tuple(float(trace[n][i]) for n in names)) for i, t in enumerate(trace.time)]
    _same(got, expected)
    # a chunk resumes the windows the updates left, and reset() forgets them
    mon.reset()
    half = len(trace) // 2
    first = [mon.update(float(t), tuple(float(trace[n][i]) for n in names)) for i, t in enumerate(trace.time[:half])]
    rest = mon.update_many(trace.time[half:], {n: v[half:] for n, v in sig.items()})
    _same(np.concatenate([np.asarray(first, dtype=float).reshape((-1,) + rest.shape[1:]), rest]), expected)
