"""The online monitor: equal to the prefix robustness, chunked or not, across buffer
growth and reset; an unbounded top-level always; clear errors for bad samples."""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np
import pytest

import stlrobust as stl

PHI1 = "always ((dist > 5) or eventually[0, 20] (speed > 0.5))"


@pytest.fixture(scope="module")
def drive():
    rng = np.random.default_rng(7)
    n = 300
    time = np.cumsum(rng.choice([0.5, 1.0, 1.5], n))
    speed = np.clip(np.cumsum(rng.normal(0, 1.0, n)), 0.0, None)
    dist = 5.0 + np.cumsum(rng.normal(0, 0.5, n))
    return stl.Trace(time, {"speed": speed, "dist": dist})


def test_update_returns_the_prefix_robustness(drive):
    spec = stl.compile(PHI1)
    mon = spec.monitor(capacity=16)  # forces the buffers to grow several times
    got = [mon.update(t, {"speed": s, "dist": d}) for t, s, d in zip(drive.time, drive["speed"], drive["dist"])]
    np.testing.assert_array_equal(got, spec.prefix_robustness(drive))
    assert len(mon) == len(drive)


def test_update_many_in_chunks_and_reset(drive):
    spec = stl.compile(PHI1)
    expected = spec.prefix_robustness(drive)
    mon = spec.monitor()
    parts = [mon.update_many(drive.time[a:b], {"speed": drive["speed"][a:b], "dist": drive["dist"][a:b]})
             for a, b in ((0, 1), (1, 100), (100, 100), (100, 300))]
    np.testing.assert_array_equal(np.concatenate(parts), expected)
    mon.reset()
    assert len(mon) == 0
    np.testing.assert_array_equal(mon.update_many(drive.time, drive.signals), expected)


def test_interval_mode_returns_pairs(drive):
    spec = stl.compile(PHI1)
    mon = spec.monitor(mode="interval")
    lo, hi = mon.update(0.0, {"speed": 0.0, "dist": 9.0})
    assert lo == -math.inf and hi == math.inf
    box = spec.monitor(mode="interval").update_many(drive.time, drive.signals)
    np.testing.assert_array_equal(box, spec.prefix_robustness(drive, mode="interval"))


def test_an_unbounded_top_level_always_is_accepted():
    # rtamt's online monitor refuses this formula ("Cannot pastify")
    mon = stl.compile("always (speed < 60)").monitor()
    assert [mon.update(float(k), {"speed": float(k)}) for k in (0, 30, 70)] == [60.0, 30.0, -10.0]


def test_the_papers_example_online():
    mon = stl.compile("always (speed < 60)").monitor()
    values = [mon.update(float(k), {"speed": float(k)}) for k in range(91)]
    assert next(k for k, v in enumerate(values) if v <= 5) == 55
    assert next(k for k, v in enumerate(values) if v <= 0) == 60
    assert values[-1] == -30.0


def test_bad_samples_are_trace_errors():
    mon = stl.compile(PHI1).monitor()
    with pytest.raises(stl.TraceError) as info:
        mon.update(0.0, {"speed": 1.0})
    assert info.value.signal == "dist"
    with pytest.raises(stl.TraceError, match="NaN"):
        mon.update(0.0, {"speed": math.nan, "dist": 1.0})
    with pytest.raises(stl.TraceError, match="not a number"):
        mon.update(0.0, {"speed": "fast", "dist": 1.0})
    mon.update(1.0, {"speed": 1.0, "dist": 9.0})
    with pytest.raises(stl.TraceError, match="not after"):
        mon.update(1.0, {"speed": 1.0, "dist": 9.0})
    with pytest.raises(stl.TraceError, match="not after"):
        mon.update_many([2.0, 2.0], {"speed": [1.0, 1.0], "dist": [9.0, 9.0]})
    with pytest.raises(stl.TraceError, match="no column"):
        mon.update_many([3.0], {"speed": [1.0]})
    # a rejected sample leaves the monitor as it was
    assert len(mon) == 1
    assert mon.update(2.0, {"speed": 1.0, "dist": 9.0}) == stl.compile(PHI1).prefix_robustness(
        stl.Trace([1.0, 2.0], {"speed": [1.0, 1.0], "dist": [9.0, 9.0]})
    )[-1]


def test_unknown_mode_is_an_evaluation_error():
    with pytest.raises(stl.StlEvaluationError):
        stl.compile(PHI1).monitor(mode="dense")


def test_a_sample_as_a_sequence_in_signal_order_equals_the_mapping(drive):
    spec, trace = stl.compile(PHI1), drive
    by_name, by_position = spec.monitor(), spec.monitor(capacity=16)
    names = by_position.signals
    for i in range(len(trace)):
        sample = {n: float(trace[n][i]) for n in names}
        ordered = [sample[n] for n in names]
        form = (tuple(ordered), ordered, np.array(ordered))[i % 3]
        assert by_position.update(trace.time[i], form) == by_name.update(trace.time[i], sample)
    np.testing.assert_array_equal(
        [by_name.update(trace.time[-1] + 1.0, {n: 0.0 for n in names})],
        [by_position.update(trace.time[-1] + 1.0, [0.0] * len(names))],
    )


def test_bad_sequence_samples_are_trace_errors():
    mon = stl.compile("always (x > 0 and y < 1)").monitor()
    assert mon.signals == ("x", "y")
    with pytest.raises(stl.TraceError, match="has 1 values, expected 2"):
        mon.update(0.0, [1.0])
    with pytest.raises(stl.TraceError, match="'y' is NaN"):
        mon.update(0.0, (1.0, math.nan))
    with pytest.raises(stl.TraceError, match="not a number"):
        mon.update(0.0, [1.0, "fast"])
    with pytest.raises(stl.TraceError, match="mapping or a sequence"):
        mon.update(0.0, 3.0)
    # nothing was stored by the failed updates
    assert len(mon) == 0 and mon.update(0.0, [2.0, 0.5]) == 0.5


def _error(mon, time, sample):
    with pytest.raises(stl.TraceError) as info:
        mon.update(time, sample)
    return str(info.value), info.value.signal, info.value.index


def test_samples_refused_by_the_compiled_step_raise_the_checked_messages():
    # update() hands a dict or a tuple straight to the compiled step, which checks the
    # sample itself; every refusal must raise what the checked path raises, and leave the
    # monitor unchanged
    spec = stl.compile("always (x > 0 and y < 1)")
    mon = spec.monitor()
    assert mon.update(1.0, (2.0, 0.5)) == 0.5
    prev = "1.0"  # the message shows the stored time stamp, as a plain number (issue 17)
    cases = [
        (2.0, {"x": math.nan, "y": 0.0}, "update 1: signal 'x' is NaN", "x"),
        (2.0, (1.0, math.nan), "update 1: signal 'y' is NaN", "y"),
        (math.inf, {"x": 1.0, "y": 0.0}, "time stamp inf of update 1 is not finite", "time"),
        (math.nan, (1.0, 0.0), "time stamp nan of update 1 is not finite", "time"),
        (-math.inf, (1.0, 0.0), "time stamp -inf of update 1 is not finite", "time"),
        (1.0, {"x": 1.0, "y": 0.0}, f"time stamp 1.0 of update 1 is not after the previous one ({prev})", "time"),
        (0.5, (1.0, 0.0), f"time stamp 0.5 of update 1 is not after the previous one ({prev})", "time"),
        (2.0, (1.0,), "update 1: the sample has 1 values, expected 2 (in the order of monitor.signals: x, y)", None),
        (2.0, (1.0, 0.0, 3.0), "update 1: the sample has 3 values, expected 2 (in the order of monitor.signals: x, y)", None),
        (2.0, (1.0, None), "update 1: signal 'y' is None, not a number", "y"),
        (2.0, {"x": "fast", "y": 0.0}, "update 1: signal 'x' is 'fast', not a number", "x"),
        (2.0, {"y": 0.0}, "update 1 has no value for signal 'x'", "x"),
        # lists, 1-D arrays and other mappings take the same compiled step
        (2.0, [1.0, math.nan], "update 1: signal 'y' is NaN", "y"),
        (2.0, np.array([math.nan, 0.0]), "update 1: signal 'x' is NaN", "x"),
        (2.0, np.array([[1.0, 0.0]]), "update 1: the sample has 1 values, expected 2 (in the order of monitor.signals: x, y)", None),
        (2.0, np.array(["1.0", "fast"]), "update 1: signal 'y' is 'fast', not a number", "y"),
        (2.0, MappingProxyType({"x": 1.0, "y": math.nan}), "update 1: signal 'y' is NaN", "y"),
        (2.0, MappingProxyType({"x": 1.0}), "update 1 has no value for signal 'y'", "y"),
        # the time is checked before the values
        (1.0, {"x": math.nan}, f"time stamp 1.0 of update 1 is not after the previous one ({prev})", "time"),
    ]
    for time, sample, message, signal in cases:
        text, sig, index = _error(mon, time, sample)
        assert (text, sig) == (message, signal), (time, sample)
        assert index == 1 or index is None
        assert len(mon) == 1
    assert mon.update(2.0, {"x": 0.25, "y": 0.0}) == 0.25
    assert len(mon) == 2


def test_values_convert_as_float_does():
    # the compiled step converts each value as float() does (ints, bools, numpy scalars,
    # numeric strings); the result equals the monitor fed the converted floats
    from decimal import Decimal

    spec = stl.compile("always (x > 0 and y < 1)")
    odd, plain = spec.monitor(capacity=16), spec.monitor(capacity=16)
    samples = [(3, True), (np.float32(0.1), np.int64(-2)), ("2.5", Decimal("0.75")), (False, 0.0), (7, np.float64(1.5))]
    for i, (x, y) in enumerate(samples * 5):
        time = i if i % 2 else float(i)  # int time stamps too
        as_dict = odd.update(time, {"x": x, "y": y}) if i % 2 else odd.update(time, (x, y))
        assert as_dict == plain.update(float(time), (float(x), float(y)))
        assert type(as_dict) is float
    assert len(odd) == len(plain) == 25


def test_one_signal_and_no_signal_specs_online():
    one = stl.compile("always (speed < 60)").monitor(capacity=16)
    assert [one.update(float(k), {"speed": float(k)}) for k in range(40)] == [60.0 - k for k in range(40)]
    assert one.update(40.0, (70.0,)) == -10.0
    none = stl.compile("always true").monitor()
    assert none.signals == ()
    assert [none.update(0.0, {}), none.update(1.0, ()), none.update(2.0, {"unused": 1.0})] == [math.inf] * 3
    with pytest.raises(stl.TraceError, match="has 1 values, expected 0"):
        none.update(3.0, (1.0,))


def test_interval_mode_updates_one_by_one_equal_the_chunk(drive):
    spec = stl.compile(PHI1)
    mon = spec.monitor(mode="interval", capacity=16)
    names = mon.signals
    got = [mon.update(t, tuple(float(drive[n][i]) for n in names) if i % 2 else {n: float(drive[n][i]) for n in names})
           for i, t in enumerate(drive.time.tolist())]
    np.testing.assert_array_equal(np.array(got), spec.prefix_robustness(drive, mode="interval"))


def test_bad_chunks_raise_the_checked_messages_and_change_nothing():
    # update_many stores a chunk and checks it in one compiled pass; a refused chunk is
    # reported by the checked path and leaves the monitor as it was
    spec = stl.compile("always (x > 0 and y < 1)")
    mon = spec.monitor(capacity=16)
    first = mon.update_many([0.0, 1.0], {"x": [1.0, 2.0], "y": [0.0, 0.5]})
    ok = {"x": [1.0, 1.0, 1.0], "y": [0.0, 0.0, 0.0]}
    prev = "1.0"  # time stamps print as plain numbers, never np.float64(...) (issue 17)
    cases = [
        ([2.0, math.inf, 4.0], ok, "time stamp inf of update 3 is not finite"),
        ([2.0, 3.0, math.nan], ok, "time stamp nan of update 4 is not finite"),
        ([1.0, 3.0, 4.0], ok, f"time stamp 1.0 of update 2 is not after the previous one ({prev})"),
        ([2.0, 3.0, 3.0], ok, "time stamp 3.0 of update 4 is not after the previous one"),
        ([2.0, 3.0, 4.0], {"x": [1.0, 1.0, 1.0], "y": [0.0, math.nan, 0.0]}, "signal 'y' is NaN at update 3"),
        ([2.0, 3.0, 4.0], {"x": [1.0, 1.0], "y": [0.0, 0.0, 0.0]}, "column 'x' has shape (2,), expected (3,)"),
        ([2.0, 3.0, 4.0], {"y": [0.0, 0.0, 0.0]}, "the chunk has no column for signal 'x'"),
        ([[2.0, 3.0]], ok, "times must be a one-dimensional sequence"),
        # the times are checked before the columns
        ([2.0, 2.0, 4.0], {"y": [0.0]}, "time stamp 2.0 of update 3 is not after the previous one"),
    ]
    for times, cols, message in cases:
        with pytest.raises(stl.TraceError) as info:
            mon.update_many(times, cols)
        assert str(info.value) == message
        assert len(mon) == 2
    rest = mon.update_many(np.arange(2.0, 40.0), {"x": np.linspace(1, 2, 38), "y": np.zeros(38)})
    trace = stl.Trace(np.arange(40.0), {"x": np.r_[1.0, 2.0, np.linspace(1, 2, 38)], "y": np.r_[0.0, 0.5, np.zeros(38)]})
    np.testing.assert_array_equal(np.r_[first, rest], spec.prefix_robustness(trace))
