"""Writes ``yellow_light.csv``: a small synthetic LawBreaker-style trace in which the ego
car runs a yellow light.

Run ``python src/stlrobust/examples/make_yellow_light.py``; the output is deterministic.

The ego drives at about 32 km/h towards a junction with a traffic light. The light turns
yellow when the car is 3 m before the stop line (within LawBreaker's "close to the line"
band, 0.5 .. 3.5 m, on a two-lane road), and the car keeps going through the junction:
article 38's yellow rule (stop within 3 time units) is broken, and scores exactly 0 (the
``==`` atoms of the premise are true, docs/semantics.md §2).

Time is in LawBreaker's unit (one unit = 10 localization messages, about 0.8 s) with the
irregular steps of its recorder (0.2 .. 1.5 units); every signal of
``stlrobust.LAWBREAKER_SIGNALS`` is present, with LawBreaker's defaults where the scene
does not set it (200 m to map features, 1000 m to other vehicles, green when no light).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def build():
    from stlrobust import LAWBREAKER_SIGNALS, Trace

    rng = np.random.default_rng(38)
    n = 70
    dt = rng.choice([0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0], size=n, p=[0.1, 0.15, 0.2, 0.25, 0.15, 0.1, 0.05])
    time = np.round(np.concatenate([[0.0], np.cumsum(dt[1:])]), 1)
    cols = {name: np.full(n, float(LAWBREAKER_SIGNALS[name].default)) for name in LAWBREAKER_SIGNALS}
    m_per_unit_at_1kmh = 0.8 / 3.6  # metres per time unit at 1 km/h
    line_m = 60.0  # the stop line is 60 m ahead at the start
    junction_len_m = 15.0
    pos_m = 0.0
    speed = 20.0
    yellow_at = None
    for i in range(n):
        if i:
            pos_m += speed * m_per_unit_at_1kmh * dt[i]
        to_line = line_m - pos_m
        # accelerate to ~32 km/h and keep going: the driver does not brake for the yellow
        speed = min(speed + 2.5 * dt[i], 31.7) + (0.2 * np.sin(i) if speed >= 31.7 else 0.0)
        if yellow_at is None and 0.5 < to_line <= 3.5:
            yellow_at = time[i]
        if yellow_at is None:
            color = 3.0
        else:
            color = 2.0 if time[i] < yellow_at + 4.0 else 1.0
        in_junction = -junction_len_m < to_line <= 0.0
        past = to_line <= -junction_len_m
        cols["speed"][i] = speed
        cols["engineOn"][i] = 1.0
        cols["gear"][i] = 1.0  # DRIVE
        cols["signalAhead"][i] = 0.0 if past else 1.0
        cols["trafficLightAhead.color"][i] = 3.0 if past else color
        cols["stoplineAhead"][i] = 200.0 if past else max(to_line, 0.0)
        cols["junctionAhead"][i] = 200.0 if past else max(to_line - 1.5, 0.0)
        cols["crosswalkAhead"][i] = 200.0 if past else max(to_line - 3.0, 0.0)
        cols["currentLane.number"][i] = 0.0 if in_junction else 2.0
        cols["NPCAhead"][i] = 45.0 + 0.5 * i  # a vehicle far ahead, pulling away
        cols["NPCAhead.speed"][i] = 10.0
        cols["NearestNPC"][i] = min(cols["NPCAhead"][i], 18.0 + 0.3 * i)
        cols["NearestNPC.speed"][i] = 9.0
    return Trace(time, cols, time_unit="lb")  # LawBreaker's unit, written as time[lb]


def main() -> None:
    trace = build()
    out = HERE / "yellow_light.csv"
    trace.to_csv(out)
    print(f"wrote {out.name}: {len(trace)} samples, {len(trace.names)} signals")


if __name__ == "__main__":
    main()
