"""Offline robustness: golden cases (fixtures/robustness.txt), the op table, bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import stlrobust as stl
from stlrobust import ast, offline
from stlrobust.program import OPS, compile_program

FIXTURES = Path(__file__).parent / "fixtures" / "robustness.txt"


def _numbers(text: str) -> list[float]:
    return [float(tok) for tok in text.split()]


def _cases() -> list[dict]:
    cases = []
    for block in FIXTURES.read_text(encoding="utf-8").split("\n\n"):
        lines = [ln for ln in block.strip().splitlines() if ln.strip()]
        case: dict = {"signals": {}}
        for ln in lines:
            if ln.startswith("# name:"):
                case["name"] = ln.split(":", 1)[1].strip()
            elif ln.startswith("#"):
                continue
            else:
                key, value = (s.strip() for s in ln.split(":", 1))
                if key == "formula":
                    case["formula"] = value
                elif key in ("time", "signal", "prefix"):
                    case[key] = _numbers(value)
                else:
                    case["signals"][key] = _numbers(value)
        if "formula" in case:
            cases.append(case)
    return cases


CASES = _cases()


def test_the_fixture_file_has_cases():
    assert len(CASES) >= 20


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_golden_case(case):
    spec = stl.compile(case["formula"], dialect="plain")
    trace = stl.Trace(case["time"], case["signals"])
    np.testing.assert_array_equal(spec.robustness_signal(trace), np.array(case["signal"]))
    assert spec.robustness(trace) == case["signal"][0]
    if "prefix" in case:
        np.testing.assert_array_equal(spec.prefix_robustness(trace), np.array(case["prefix"]))


def test_op_table_covers_the_kernel_operators():
    assert set(OPS) == set(ast.KERNEL_NODES)
    assert len({spec.code for spec in OPS.values()}) == len(OPS)


def test_derived_connectives_are_lowered():
    x = ast.Compare(">", ast.Signal("x"), ast.Const(0.0))
    y = ast.Compare(">", ast.Signal("y"), ast.Const(0.0))
    trace = stl.Trace([0.0, 1.0], {"x": [1.0, -2.0], "y": [-3.0, 4.0]})
    np.testing.assert_array_equal(offline.robustness_signal(ast.Implies(x, y), trace), [-1.0, 4.0])
    # iff = min(max(-x, y), max(x, -y))
    np.testing.assert_array_equal(offline.robustness_signal(ast.Iff(x, y), trace), [-1.0, -2.0])


def test_the_papers_example_offline():
    spec = stl.compile("always (speed < 60)")
    speed = np.arange(91.0)
    assert spec.robustness(stl.Trace(np.arange(91.0), {"speed": speed})) == -30.0


def test_a_missing_signal_is_a_trace_error_naming_it():
    spec = stl.compile("always (speed < 60 and gap_m > 2)")
    with pytest.raises(stl.TraceError) as info:
        spec.robustness(stl.Trace([0.0, 1.0], {"speed": [1.0, 2.0]}))
    assert info.value.signal == "gap_m"
    assert "gap_m" in str(info.value)


def test_nan_and_unsorted_traces_are_rejected_with_the_index():
    with pytest.raises(stl.TraceError) as info:
        stl.Trace([0.0, 1.0, 2.0], {"speed": [1.0, math.nan, 2.0]})
    assert (info.value.signal, info.value.index) == ("speed", 1)
    with pytest.raises(stl.TraceError) as info:
        stl.Trace([0.0, 2.0, 1.0], {"speed": [1.0, 1.0, 2.0]})
    assert info.value.index == 2


def test_ill_formed_intervals_are_evaluation_errors():
    x = ast.Compare(">", ast.Signal("x"), ast.Const(0.0))
    with pytest.raises(stl.StlEvaluationError, match="negative lower bound"):
        compile_program(ast.Until(x, x, ast.Interval(-1.0, 2.0)))
    with pytest.raises(stl.StlEvaluationError, match="ill-formed interval"):
        compile_program(ast.Eventually(x, ast.Interval(3.0, 2.0)))


def test_unknown_options_and_non_traces_are_rejected():
    spec = stl.compile("x > 0")
    trace = stl.Trace([0.0], {"x": [1.0]})
    with pytest.raises(stl.StlEvaluationError, match="unexpected option"):
        spec.robustness(trace, window=3)
    with pytest.raises(stl.StlEvaluationError, match="unknown semantics 'dense'"):
        spec.robustness(trace, semantics="dense")
    with pytest.raises(stl.TraceError, match="expected a stlrobust.Trace"):
        spec.robustness({"x": [1.0]})


def test_infinite_values_are_meaningful():
    spec = stl.compile("always (x > 0)")
    trace = stl.Trace([0.0, 1.0], {"x": [math.inf, 5.0]})
    assert spec.robustness(trace) == 5.0
    both = stl.Trace([0.0], {"x": [math.inf]})
    assert stl.compile("x > y").robustness(stl.Trace([0.0], {"x": [math.inf], "y": [math.inf]})) == 0.0
    assert spec.robustness(both) == math.inf


# --- the sliding-window kernel against a brute-force scan, bit for bit ----------------
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

# signed zeros often: they tie in value but not in bits
_VALUES = st.one_of(st.sampled_from([-0.0, 0.0]), st.sampled_from([-0.0, 0.0, 1.0, -1.0, 2.5, math.inf, -math.inf, 0.5]))


def _window_reference(src, t, k, lo_i, hi_i, a, b, is_max):
    """Eqs. 9-11 literally: the value of the last sample attaining the max (min) over
    {j <= k : t_i + a <= t_j <= t_i + b}; -inf (+inf) for an empty window."""
    out = []
    for i in range(lo_i, hi_i + 1):
        best = None
        for j in range(k + 1):
            if t[i] + a <= t[j] <= t[i] + b:
                if best is None or (src[j] >= best if is_max else src[j] <= best):
                    best = src[j]  # ties: the later sample (-0.0 and 0.0 tie)
        out.append((-math.inf if is_max else math.inf) if best is None else best)
    return np.array(out)


@given(
    st.lists(st.tuples(st.sampled_from([0.25, 0.5, 1.0, 1.5]), _VALUES), min_size=1, max_size=40),
    st.sampled_from([-3.0, -1.0, 0.0, 0.5, 2.0]),
    st.sampled_from([0.0, 0.5, 1.0, 2.5, 8.0, math.inf]),
    st.booleans(),
    st.data(),
)
def test_sliding_window_kernel_equals_the_brute_force_scan_bit_for_bit(rows, a, width, is_max, data):
    from stlrobust.kernels import slide

    t = np.cumsum([dt for dt, _ in rows]) - 2.0
    src = np.array([v for _, v in rows])
    n = len(rows)
    k = data.draw(st.integers(0, n - 1))
    lo_i = data.draw(st.integers(0, k))
    hi_i = data.draw(st.integers(lo_i, k))
    dst = np.full(n, 7.0)
    slide(src, dst, t, k, lo_i, hi_i, a, a + width, is_max, np.empty(n + 1))
    expected = _window_reference(src, t, k, lo_i, hi_i, a, a + width, is_max)
    np.testing.assert_array_equal(dst[lo_i : hi_i + 1].view(np.int64), expected.view(np.int64))
