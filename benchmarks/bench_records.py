"""Records to traces: how long the first step of FixDrive takes.

    python benchmarks/bench_records.py [--states 30000] [--minutes 5] [--no-write]

* a synthetic 30,000-state LawBreaker JSON record (``make_lawbreaker_record.py``; about
  140 MB, the per-state payload of LawBreaker's example record) -> scenes -> the 50
  signals, under both profiles (target: <= 3 s), with the ``fast`` extra's msgspec parse
  and with the standard library's ``json.loads`` alone;
* 30,000 simulator-like scenes with 6 agents each -> signals, the agent roles derived from
  the geometry (distances given, and measured polygon to polygon);
* a 5-minute Apollo cyber record (localisation and chassis at 100 Hz, perception, traffic
  light and planning at 10 Hz; ``tests/fixdrive_core/fixtures/make_apollo_records.py``)
  -> scenes -> signals (target: <= 10 s; needs the ``apollo`` extra);
* LawBreaker's 13-law spec under the ``lawbreaker`` robustness profile on a synthetic
  record's signals, side by side with rtamt 0.4.10's dense-time monitor on the same data.

The FixDrive paper reports 61-529 s per record for this step. The times are medians of
3 runs, CPU time of this process and wall clock (the machine may be shared); the section
of docs/benchmarks.md between the ``records`` markers is rewritten unless ``--no-write``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import ROOT, fmt, machine, write_section  # noqa: E402

from fixdrive_core.records import _fastjson  # noqa: E402
from fixdrive_core.records._gc import gc_paused  # noqa: E402
from fixdrive_core.records.lawbreaker_json import read_lawbreaker_json  # noqa: E402
from fixdrive_core.records.signals import to_trace  # noqa: E402
from make_lawbreaker_record import write_record as write_lawbreaker_record  # noqa: E402


def timed(fn, repeat: int = 3):
    """(median wall seconds, median CPU seconds of this process, last result).

    The machine is shared: CPU time is what the conversion costs, wall time what it took."""
    import statistics
    import time

    walls, cpus, out = [], [], None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return statistics.median(walls), statistics.median(cpus), out


def _apollo_generator():
    path = ROOT / "tests" / "fixdrive_core" / "fixtures" / "make_apollo_records.py"
    spec = importlib.util.spec_from_file_location("make_apollo_records", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def bench_lawbreaker(folder: Path, states: int) -> list[str]:
    path = folder / "synthetic.json"
    write_lawbreaker_record(path, states)
    size_mb = path.stat().st_size / 1e6
    rows = []
    for profile in ("lawbreaker", "corrected"):
        wall, cpu, trace = timed(lambda: to_trace(read_lawbreaker_json(path), profile=profile))
        rows.append(
            f"| LawBreaker JSON, {states:,} states ({size_mb:.0f} MB) | {profile} | {fmt(cpu)} | {fmt(wall)} "
            f"| {len(trace):,} x {len(trace.names)} |"
        )
    wall, cpu, record = timed(lambda: read_lawbreaker_json(path))
    rows.append(f"| ... of which reading the JSON into scenes | | {fmt(cpu)} | {fmt(wall)} | {len(record):,} scenes |")
    text = path.read_text()
    if _fastjson.decode(text) is not None:
        wall, cpu, _ = timed(lambda: _paused(lambda: _fastjson.decode(text)))
        rows.append(f"| ... of which the `fast` extra's msgspec parse | | {fmt(cpu)} | {fmt(wall)} | |")
    with _standard_library_only():
        wall, cpu, trace = timed(lambda: to_trace(read_lawbreaker_json(path), profile="lawbreaker"))
    rows.append(
        f"| LawBreaker JSON, same record, without the `fast` extra (`json.loads`) | lawbreaker | {fmt(cpu)} "
        f"| {fmt(wall)} | {len(trace):,} x {len(trace.names)} |"
    )
    wall, cpu, _ = timed(lambda: _paused(lambda: json.loads(text)))
    rows.append(f"| ... of which `json.loads` alone (collector paused, as the reader runs it) | | {fmt(cpu)} | {fmt(wall)} | |")
    return rows


def _paused(fn):
    with gc_paused():
        return fn()


@contextlib.contextmanager
def _standard_library_only():
    """Read as an installation without the ``fast`` extra does."""
    saved = _fastjson._decoder
    _fastjson._decoder = False
    try:
        yield
    finally:
        _fastjson._decoder = saved


def bench_agent_roles(states: int, agents: int) -> list[str]:
    """``to_trace`` on simulator-like scenes: ``agents`` agents per scene and no producer
    extras, so ``NPCAhead`` / ``NearestNPC`` / ``NPCOpposite`` come from the geometry."""
    import math
    import random

    from fixdrive_core.scene import Agent, AgentType, Box, Ego, Record, Scene

    rng = random.Random(0)
    kinds = [AgentType.VEHICLE] * (agents - 2) + [AgentType.PEDESTRIAN, AgentType.CYCLIST]
    rows = []
    for given in (True, False):
        scenes = []
        for i in range(states):
            x = 0.8 * i
            crowd = tuple(
                Agent(
                    id=f"a{k}", type=kinds[k % len(kinds)],
                    box=Box(x + rng.uniform(-20, 100), rng.choice([0.0, 3.5, -3.5]), rng.choice([0.0, math.pi]), 4.5, 2.0),
                    speed_mps=rng.uniform(0, 12), distance_to_ego_m=rng.uniform(0, 80) if given else None,
                )
                for k in range(agents)
            )
            scenes.append(Scene(time_s=0.1 * i, ego=Ego(box=Box(x, 0.0, 0.0, 4.7, 2.06), speed_mps=8.0), agents=crowd))
        record = Record(scenes=tuple(scenes))
        wall, cpu, trace = timed(lambda: to_trace(record, profile="corrected"))
        what = "distances given (simulator)" if given else "distances measured polygon to polygon"
        rows.append(
            f"| scenes, {states:,} x {agents} agents, {what} | corrected | {fmt(cpu)} | {fmt(wall)} "
            f"| {len(trace):,} x {len(trace.names)} |"
        )
    return rows


def bench_apollo(folder: Path, minutes: float) -> list[str]:
    try:
        import cyber_record  # noqa: F401
        import wheelos_msgs  # noqa: F401
    except ImportError as exc:
        return [f"| Apollo record, {minutes:g} min | | not run: {exc} | | |"]
    from fixdrive_core.records.apollo_record import read_apollo_record

    gen = _apollo_generator()
    path = folder / "long.record"
    messages = gen.write_long_record(path, minutes)
    size_mb = path.stat().st_size / 1e6
    wall, cpu, trace = timed(lambda: to_trace(read_apollo_record(path), profile="corrected"))
    return [
        f"| Apollo record, {minutes:g} min ({messages:,} messages, {size_mb:.0f} MB) | corrected | {fmt(cpu)} "
        f"| {fmt(wall)} | {len(trace):,} x {len(trace.names)} |"
    ]


def _load() -> str:
    import os

    try:
        return " / ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - not on every platform
        return "unknown"


def bench_lawbreaker_profile(states: int) -> list[str]:
    """LawBreaker's 13-law spec on a synthetic record's signals: the ``lawbreaker`` profile
    against rtamt 0.4.10's dense-time monitor (the installed peer; LawBreaker's 0.2.8
    cannot share the environment), on the same data in this process."""
    import stlrobust
    from stlrobust.dialects.lawbreaker.printer import to_lawbreaker_rtamt

    from fixdrive_core.records.lawbreaker_json import from_lawbreaker_dict
    from fixdrive_core.records.signals import RTAMT_NAMES
    from make_lawbreaker_record import make_record

    spec_path = ROOT.parent / "shared" / "reference" / "lawbreaker" / "test_cases" / "traffic_rule_tests" / "intersection_go_straight.txt"
    if not spec_path.exists():
        spec_path = ROOT / "src" / "stlrobust" / "examples" / "traffic_laws.txt"
    spec = stlrobust.compile(spec_path.read_text(), dialect="lawbreaker")
    trace = to_trace(from_lawbreaker_dict(make_record(states)), profile="lawbreaker")
    wall, cpu, ours = timed(lambda: spec.robustness(trace, semantics="lawbreaker"))
    rows = [f"| lawbreaker profile, 13 laws, {states:,} states | | {fmt(cpu)} | {fmt(wall)} | rho = {ours:g} |"]
    try:
        import rtamt
    except ImportError:
        return rows
    if not hasattr(rtamt, "StlDenseTimeSpecification"):
        return rows
    text = to_lawbreaker_rtamt(spec.formula, dict(RTAMT_NAMES))
    t = trace.time.tolist()
    data = [[rt, [[a, b] for a, b in zip(t, trace[name].tolist())]] for name, rt in RTAMT_NAMES.items()]

    def peer():
        monitor = rtamt.StlDenseTimeSpecification()
        for rt in RTAMT_NAMES.values():
            monitor.declare_var(rt, "float")
        monitor.spec = text
        monitor.parse()
        return monitor.evaluate(*data)[0][1]

    wall_p, cpu_p, theirs = timed(peer, repeat=1)
    rows.append(
        f"| rtamt {rtamt.__version__ if hasattr(rtamt, '__version__') else '0.4.10'} dense time, same spec and data | "
        f"| {fmt(cpu_p)} | {fmt(wall_p)} | rho = {theirs:g}; ours {cpu_p / cpu:.1f}x faster |"
    )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=30_000)
    parser.add_argument("--minutes", type=float, default=5.0)
    parser.add_argument("--profile-states", type=int, default=3_000, help="states for the robustness comparison")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        rows = bench_lawbreaker(folder, args.states) + bench_apollo(folder, args.minutes)
    rows += bench_agent_roles(args.states, 6)
    rows += bench_lawbreaker_profile(args.profile_states)
    body = "\n".join(
        [
            "## Records to traces (`benchmarks/bench_records.py`)",
            "",
            f"Machine: {machine()}, shared with other jobs (load average {_load()}); medians of 3",
            "runs. CPU is this process's CPU time (what the conversion costs), wall the elapsed time.",
            "The FixDrive paper reports 61-529 s per record for this step; targets here: <= 3 s for",
            "30,000 LawBreaker states, <= 10 s for a 5-minute Apollo record.",
            "",
            "| input | profile | CPU | wall | trace |",
            "|---|---|---|---|---|",
            *rows,
        ]
    )
    print(body)
    if not args.no_write:
        write_section("records", body)


if __name__ == "__main__":
    main()
