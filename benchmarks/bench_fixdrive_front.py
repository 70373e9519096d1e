"""FixDrive's front half on a 30,000-scene record: localise, draw both moments, build the prompt.

The FixDrive paper (arXiv 2502.08260, its cost per violation) spends 134–205 s on localisation
and 0.16–0.24 s on the prompt per violation, 210–708 s in all before the query (trace
building 61–529 s included). The target here: localise + render both moments + prompt
≤ 1 s after warm-up (numba compiles on first use; that time is reported on its own line).

The record is synthetic and deterministic: the ego drives 30,000 scenes (0.1 s apart, 50
minutes) along a two-lane road with a signalised junction every ~150 m (the record carries
the map: lanes, junctions, crosswalks, stop lines) and six other road users around it; at
one junction it keeps going on yellow a few metres before the stop line.
It is checked against LawBreaker's 13-law file (or the shipped copy of the law block).

Run: ``python benchmarks/bench_fixdrive_front.py`` (writes its section of docs/benchmarks.md).
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from common import fmt, lawbreaker_spec_path, machine, write_section

import stlrobust
from fixdrive_core.localise import localise
from fixdrive_core.prompt import build_prompt
from fixdrive_core.records.signals import to_trace
from fixdrive_core.render import png_bytes, render_moment
from fixdrive_core.scene import (
    Agent,
    AgentType,
    Box,
    Crosswalk,
    Ego,
    Junction,
    Lane,
    LightColor,
    Record,
    RecordMeta,
    RoadContext,
    RoadMap,
    Scene,
    StopLine,
    TrafficLightState,
)

N = 30_000
DT_S = 0.1
SEED = 20250212
RUN_AT_JUNCTION = 7  # the junction whose yellow light the ego runs


def synthetic_record(n: int = N, seed: int = SEED) -> Record:
    rng = np.random.default_rng(seed)
    scenes = []
    pos, v = 0.0, 0.0  # m, m/s along the road (heading north)
    line, junction = 150.0, 0
    lines = [line]
    cycle_s = 60.0
    for k in range(n):
        t = k * DT_S
        phase = (t % cycle_s) / cycle_s
        colour = LightColor.GREEN if phase < 0.55 else LightColor.YELLOW if phase < 0.65 else LightColor.RED
        to_line = line - pos
        careless = junction == RUN_AT_JUNCTION
        must_stop = not careless and (
            (colour == LightColor.RED and to_line < 40.0) or (colour == LightColor.YELLOW and 3.0 < to_line < 25.0)
        )
        target = 0.0 if must_stop else 11.0 + 2.0 * math.sin(t / 120.0)
        v = max(0.0, v + float(np.clip(target - v, -4.0 * DT_S, 2.0 * DT_S)))
        if must_stop and to_line < 1.0:
            v = 0.0
        pos += v * DT_S
        if pos >= line + 20.0:  # through the junction: the next one
            line += float(rng.uniform(120.0, 220.0))
            junction += 1
            lines.append(line)
        to_line = line - pos
        ego = Ego(box=Box(0.0, pos, math.pi / 2, 4.7, 2.06), speed_mps=v, accel_mps2=target - v)
        agents = tuple(
            Agent(
                f"npc{i}",
                AgentType.PEDESTRIAN if i == 5 else AgentType.VEHICLE,
                Box(3.5 * ((i % 3) - 1) + (0 if i < 5 else 6.0), pos + 15.0 * (i - 2) + 3.0 * math.sin(t / 7 + i), math.pi / 2, 4.5 if i < 5 else 0.6, 2.0 if i < 5 else 0.6),
                8.0 if i < 5 else 1.2,
                predicted_path=tuple((3.5 * ((i % 3) - 1), pos + 15.0 * (i - 2) + 2.0 * j) for j in range(8)) if i < 5 else (),
            )
            for i in range(6)
        )
        scenes.append(
            Scene(
                time_s=t,
                ego=ego,
                agents=agents,
                traffic_lights=(TrafficLightState(f"tl{junction}", colour, stop_line_distance_m=to_line),) if to_line < 200 else (),
                road=RoadContext(
                    junction_ahead_m=max(to_line - 1.0, 0.0),
                    stop_line_ahead_m=max(to_line, 0.0),
                    crosswalk_ahead_m=max(to_line + 2.0, 0.0),
                    stop_sign_ahead_m=math.inf,
                    lane_number=2,
                ),
            )
        )
    return Record(tuple(scenes), RecordMeta(source="benchmark", scenario="synthetic yellow-light run", road_map=road_map(lines, pos)))


def road_map(stop_lines_m: list[float], length_m: float) -> RoadMap:
    """Two northbound lanes along the whole drive and, at every stop line, a junction with
    two crossing lanes, a crosswalk before it and the stop line itself."""
    ys = np.arange(-50.0, length_m + 250.0, 10.0)
    lanes = [Lane(f"main{i}", tuple((x, float(y)) for y in ys), 3.5) for i, x in enumerate((0.0, 3.5))]
    junctions, crosswalks, stops = [], [], []
    for j, y0 in enumerate(stop_lines_m):
        lanes += [Lane(f"cross{j}_{i}", ((-60.0, y0 + 6.0 + 3.5 * i), (60.0, y0 + 6.0 + 3.5 * i)), 3.5) for i in range(2)]
        junctions.append(Junction(f"j{j}", ((-2.0, y0 + 4.0), (5.5, y0 + 4.0), (5.5, y0 + 13.0), (-2.0, y0 + 13.0))))
        crosswalks.append(Crosswalk(f"c{j}", ((-2.0, y0 + 0.5), (5.5, y0 + 0.5), (5.5, y0 + 3.5), (-2.0, y0 + 3.5))))
        stops.append(StopLine(f"s{j}", ((-1.75, y0), (5.25, y0))))
    return RoadMap(lanes=tuple(lanes), junctions=tuple(junctions), crosswalks=tuple(crosswalks), stop_lines=tuple(stops))


def best_of(fn, repeat: int):
    """(fastest seconds, last result): on a shared machine the minimum is the closest
    estimate of the uncontended cost (the load average is printed with the figures)."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    t0 = time.perf_counter()
    record = synthetic_record()
    t_build = time.perf_counter() - t0
    spec = stlrobust.compile(lawbreaker_spec_path())
    t0 = time.perf_counter()
    trace = to_trace(record)
    t_trace = time.perf_counter() - t0

    def front():
        loc = localise(spec, trace)
        lm = loc.law("law38")
        prompt = build_prompt(record, lm)
        return loc, lm, prompt

    t0 = time.perf_counter()
    loc, lm, prompt = front()  # first call: numba compiles the kernels
    t_first = time.perf_counter() - t0
    t_front, (loc, lm, prompt) = best_of(front, 7)
    t_loc, _ = best_of(lambda: localise(spec, trace), 7)
    t_engine, _ = best_of(lambda: [law.prefix_robustness(trace) for law in spec.laws.values()], 7)
    v, nm = lm.violation, lm.near_miss
    t_render, img = best_of(lambda: render_moment(record, v.index, moment="violation moment", law="law38", robustness=0.0), 20)
    t_png, _ = best_of(lambda: png_bytes(img), 20)
    t_prompt, _ = best_of(lambda: build_prompt(record, lm), 7)

    broken = ", ".join(f"{b.law}@{b.violation.index}" for b in loc.broken)
    rows = [
        ("synthetic record (30,000 scenes, 6 road users each): build", t_build),
        ("scenes -> LawBreaker signal trace (records.signals.to_trace)", t_trace),
        ("first front call (includes numba compilation)", t_first),
        ("localise: 13 laws, every prefix, sub-rules of broken laws", t_loc),
        ("  of which stlrobust prefix robustness of the 13 laws", t_engine),
        ("render one moment (bird's-eye view with the map + dashboard)", t_render),
        ("PNG encoding of one picture", t_png),
        ("build_prompt: both pictures + six parts", t_prompt),
        ("front total: localise + render both moments + prompt", t_front),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [f"{name:<{width}}  {fmt(sec):>10}" for name, sec in rows]
    summary = (
        f"broken laws (law@violation index): {broken}; law38 near-miss index {nm.index if nm else None}, "
        f"violation index {v.index} ({v.sub_rule}); prompt ≈ {prompt.token_estimate.total - prompt.token_estimate.tools} "
        f"input tokens without the tool schema"
    )
    print("\n".join(lines))
    print(summary)
    verdict = "meets" if t_front <= 1.0 else "MISSES"
    print(f"front total {fmt(t_front)} {verdict} the 1 s target (paper: 210–708 s per violation before the query)")
    body = "\n".join(
        [
            "## FixDrive front half (`benchmarks/bench_fixdrive_front.py`)",
            "",
            f"Machine: {machine()}; load average {os.getloadavg()[0]:.1f} during the run. Fastest of repeated runs after warm-up.",
            "",
            "| step | time |",
            "|---|---|",
            *[f"| {name} | {fmt(sec)} |" for name, sec in rows],
            "",
            summary + ".",
            "",
            f"Target: front total ≤ 1 s ({verdict.lower()}). The paper reports 134–205 s for localisation, "
            "0.16–0.24 s for the prompt and 210–708 s in all per violation before the LLM query.",
        ]
    )
    write_section("bench_fixdrive_front", body)


if __name__ == "__main__":
    main()
