"""Inputs and helpers shared by the benchmark scripts (plain Python, no pytest).

* ``anchor_trace()``: 30,000 samples at 100 Hz (5 min), signals ``speed`` (km/h),
  ``dist`` (m, to the vehicle ahead) and ``light`` (1 red, 2 yellow, 3 green), fixed seed;
  time stamps are sample indices, so interval bounds count samples (as in
  docs/benchmarks.md). A car cruises, runs a red light at sample 1463, stops at three
  later red lights, and stands behind a stopped vehicle (dist 4 m) for 150 samples from
  sample 18700 before moving on.
* ``PHI1``, ``PHI2``: the two formulas of the anchors, in plain STL.
* ``lawbreaker_trace()``: a synthetic 30,000-state trace with every LawBreaker signal,
  irregular steps like LawBreaker's example record (0.2 .. 1.5 time units, mean ~0.53).
* ``lawbreaker_spec_path()``: LawBreaker's 13-law file from the reference data when it is
  present beside the repository, else the shipped ``traffic_laws.txt``.
* ``timed()``: the median wall time of a few runs; ``write_section()``: rewrites one
  section of docs/benchmarks.md between its markers, leaving the others alone.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
# the benchmarks measure the compiled engine against its peers (a short job's Python tier is
# bench_startup.py's subject, which sets the tier of each process it starts itself)
os.environ.setdefault("STLROBUST_TIER", "compiled")

from stlrobust import Trace  # noqa: E402
from stlrobust.dialects.lawbreaker.signals import LAWBREAKER_SIGNALS  # noqa: E402

N = 30_000
SEED = 20250212
PHI1 = "always((dist > 5) or eventually[0,200](speed > 0.5))"
PHI2 = "always(light == 1 -> eventually[0,300](speed < 0.5))"


def anchor_trace(n: int = N, seed: int = SEED) -> Trace:
    rng = np.random.default_rng(seed)
    idx = np.arange(n, dtype=np.float64)
    # speed keyframes (sample, km/h): cruise, four light stops / a red-light run, the jam stop
    keys = [
        (0, 0.0), (400, 40.0), (5900, 42.0), (6200, 0.0), (7850, 0.0), (8200, 38.0),
        (11900, 40.0), (12200, 0.0), (13550, 0.0), (13900, 41.0), (18500, 39.0), (18650, 1.5),
        (18700, 0.5), (18710, 0.0), (18850, 0.0), (18950, 10.0), (19300, 40.0), (23900, 42.0),
        (24200, 0.0), (25250, 0.0), (25600, 40.0), (n - 1, 40.0),
    ]
    kx, ky = zip(*keys)
    speed = np.interp(idx, kx, ky)
    moving = speed > 3.0
    speed = np.where(moving, speed + rng.normal(0.0, 0.3, n), speed)
    dist = 30.0 + np.cumsum(rng.normal(0.0, 0.05, n))
    dist = np.clip(dist, 12.0, 60.0)
    # the vehicle ahead: stopped in a jam from 18600; 4 m gap while the ego stands
    jam = (idx >= 18600) & (idx < 18900)
    dist[jam] = np.interp(idx[jam], [18600, 18690, 18850, 18899], [12.0, 4.0, 4.0, 6.0])
    # at red lights the ego stops 8 m behind the stop line's queue
    for a, b in ((6100, 7900), (12100, 13600), (24100, 25300)):
        w = (idx >= a) & (idx < b)
        dist[w] = 8.0 + rng.uniform(0.0, 0.5, w.sum())
    light = np.full(n, 3.0)
    light[(idx >= 1163) & (idx < 1463)] = 2.0
    light[(idx >= 1463) & (idx < 1900)] = 1.0  # run: the ego keeps 40 km/h
    for a, b in ((6000, 7800), (12000, 13500), (24000, 25200)):
        light[(idx >= a - 300) & (idx < a)] = 2.0
        light[(idx >= a) & (idx < b)] = 1.0
    return Trace(idx, {"speed": speed, "dist": dist, "light": light}, time_unit="sample")


def lawbreaker_trace(n: int = N, seed: int = SEED) -> Trace:
    """A drive through junctions: stop lines every ~150 m, lights cycling, a few lane
    changes, turns, rain and night segments; every signal of LAWBREAKER_SIGNALS."""
    rng = np.random.default_rng(seed)
    dt = rng.choice([0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 1.0, 1.5], size=n, p=[0.1, 0.15, 0.2, 0.2, 0.15, 0.1, 0.06, 0.04])
    time = np.concatenate([[0.0], np.cumsum(dt[1:])])
    cols = {name: np.full(n, float(LAWBREAKER_SIGNALS[name].default)) for name in LAWBREAKER_SIGNALS}
    # one LawBreaker time unit is ~0.8 s (docs/records.md §3)
    pos = 0.0
    v = 30.0
    next_line = 150.0
    cycle = 60.0
    for i in range(n):
        phase = (time[i] % cycle) / cycle
        color = 3.0 if phase < 0.55 else (2.0 if phase < 0.65 else 1.0)
        to_line = next_line - pos
        stop_needed = color == 1.0 and to_line < 40.0 or color == 2.0 and 3.0 < to_line < 25.0
        target = 0.0 if stop_needed and rng.random() > 0.02 else 35.0 + 10.0 * np.sin(time[i] / 300.0)
        v += np.clip(target - v, -8.0, 4.0) * min(dt[i], 1.0)
        v = max(v, 0.0)
        if stop_needed and to_line < 1.0:
            v = 0.0
        pos += v / 3.6 * dt[i] * 0.8
        if pos >= next_line:
            next_line += rng.uniform(120.0, 220.0)
        to_line = next_line - pos
        cols["speed"][i] = v
        cols["acc"][i] = abs(target - v) * 0.1
        cols["engineOn"][i] = 1.0
        cols["gear"][i] = 1.0
        cols["trafficLightAhead.color"][i] = color
        cols["signalAhead"][i] = 1.0
        cols["stoplineAhead"][i] = to_line if to_line < 200.0 else 200.0
        cols["junctionAhead"][i] = max(to_line - 2.0, 0.0) if to_line < 200.0 else 200.0
        cols["crosswalkAhead"][i] = max(to_line - 4.0, 0.0) if to_line < 200.0 else 200.0
        cols["currentLane.number"][i] = 0.0 if to_line > 190.0 else 2.0
    cols["direction"] = np.where(rng.random(n) < 0.02, rng.choice([1.0, 2.0], n), 0.0)
    cols["turnSignal"] = cols["direction"].copy()
    cols["isLaneChanging"] = (rng.random(n) < 0.01).astype(float)
    cols["isOverTaking"] = (rng.random(n) < 0.005).astype(float)
    cols["NPCAhead"] = np.clip(20.0 + np.cumsum(rng.normal(0.0, 0.5, n)), 0.3, 1000.0)
    cols["NPCAhead.speed"] = np.abs(rng.normal(8.0, 2.0, n))
    cols["NearestNPC"] = np.minimum(cols["NPCAhead"], 15.0 + rng.uniform(0.0, 5.0, n))
    cols["PriorityNPCAhead"] = (rng.random(n) < 0.01).astype(float)
    cols["rain"] = np.where((time > 3000) & (time < 4500), 0.6, 0.0)
    cols["Time"] = np.where(time > 12000, 21.0, 12.0)
    cols["speedLimit.upperLimit"] = np.full(n, 60.0)
    # the drive starts calmly: no random event in the first 50 states
    for name in ("direction", "turnSignal", "isLaneChanging", "isOverTaking", "PriorityNPCAhead"):
        cols[name][:50] = 0.0
    return Trace(time, cols, time_unit="LawBreaker unit (~0.8 s)")


def lawbreaker_spec_path() -> Path:
    shared = ROOT.parent / "shared" / "reference" / "lawbreaker" / "test_cases" / "traffic_rule_tests"
    for p in sorted(shared.glob("*.txt")) if shared.is_dir() else []:
        return p
    return ROOT / "src" / "stlrobust" / "examples" / "traffic_laws.txt"


def timed(fn: Callable[[], Any], repeat: int = 5) -> tuple[float, Any]:
    """(median seconds, last result) over ``repeat`` runs."""
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def fmt(seconds: float) -> str:
    if seconds < 1e-6:
        return f"{seconds * 1e9:.0f} ns"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} µs"
    if seconds < 1.0:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def machine() -> str:
    import os
    import platform

    load = ", load average {:.1f} (a shared machine: best-of-N times are the least disturbed runs)".format(os.getloadavg()[0])
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}{load}"


def write_section(name: str, body: str, doc: Path | None = None) -> None:
    """Replace the section ``name`` of docs/benchmarks.md, or of ``doc`` (markers created if missing)."""
    path = doc or ROOT / "docs" / "benchmarks.md"
    text = path.read_text(encoding="utf-8") if path.exists() else "# Benchmarks\n\n"
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    block = f"{begin}\n{body.rstrip()}\n{end}"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = head + block + tail
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    path.parent.mkdir(exist_ok=True)
    path.write_text(text, encoding="utf-8")


def rtamt_name(name: str) -> str:
    """A signal name rtamt accepts (LawBreaker's own translation drops the dots)."""
    return name.replace(".", "_")


def to_rtamt(node: Any) -> str:
    """A kernel formula in rtamt 0.4.10's syntax (discrete time: bounds count samples)."""
    from stlrobust import ast

    def term(t: Any) -> str:
        if isinstance(t, ast.Const):
            return repr(float(t.value))
        if isinstance(t, ast.Signal):
            return rtamt_name(t.name)
        if isinstance(t, ast.Arith):
            return f"({term(t.left)} {t.op} {term(t.right)})"
        if isinstance(t, ast.Neg):
            return f"(0.0 - {term(t.arg)})"
        if isinstance(t, ast.Abs):
            return f"abs({term(t.arg)})"
        raise TypeError(type(t).__name__)

    def iv(i: Any) -> str:
        if i is None:
            return ""
        hi = "inf" if math.isinf(i.hi) else repr(float(i.hi))
        return f"[{float(i.lo)!r},{hi}]"

    def f(n: Any) -> str:
        if isinstance(n, ast.Compare):
            op = {"==": "==", "!=": "!=="}.get(n.op, n.op)
            return f"({term(n.left)} {op} {term(n.right)})"
        if isinstance(n, ast.BoolConst):
            return "(1.0 > 0.0)" if n.value else "(1.0 < 0.0)"
        if isinstance(n, ast.Not):
            return f"(not {f(n.arg)})"
        if isinstance(n, ast.And):
            return f"({f(n.left)} and {f(n.right)})"
        if isinstance(n, ast.Or):
            return f"({f(n.left)} or {f(n.right)})"
        if isinstance(n, ast.Always):
            return f"(always{iv(n.interval)} {f(n.arg)})"
        if isinstance(n, ast.Eventually):
            return f"(eventually{iv(n.interval)} {f(n.arg)})"
        if isinstance(n, ast.Next):
            return f"(next {f(n.arg)})"
        raise TypeError(type(n).__name__)

    return f(node)


def rtamt_spec(formula: Any, names: Any, online: bool = False) -> Any:
    import rtamt

    spec = rtamt.StlDiscreteTimeSpecification()
    for n in names:
        spec.declare_var(rtamt_name(n), "float")
    spec.spec = to_rtamt(formula)
    spec.parse()
    if online:
        spec.pastify()
    return spec


def rtamt_dataset(trace: Trace, names: Any, k: int | None = None) -> dict[str, list[float]]:
    """rtamt's offline input: time = the sample index (its bounds count samples)."""
    n = len(trace) if k is None else k
    data = {"time": list(range(n))}
    for name in names:
        data[rtamt_name(name)] = trace[name][:n].tolist()
    return data


def optional(module: str) -> Any:
    try:
        return __import__(module)
    except ImportError:
        return None
