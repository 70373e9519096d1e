"""The recipes of docs/stlrobust.md ("Property-based testing of specs"), each a test.

Every section between ``# --- recipe: NAME`` and ``# --- end`` is printed verbatim in the
docs (``test_the_docs_show_these_recipes`` holds the two to the same text), and each
section stands alone: its own imports, its own names.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


# --- recipe: differential
import stlrobust as stl
from hypothesis import given, strategies as st
from stlrobust import strategies as sts

SPEED_LAW = stl.compile("always ((speed > 50) -> eventually[0,3] (speed < 40))")


def my_monitor(time, speed):
    """The monitor under test: does the drive keep the law? (Boolean, plain loops.)"""
    for i in range(len(time)):
        if speed[i] > 50:
            window = [j for j in range(i, len(time)) if time[j] <= time[i] + 3]
            if not any(speed[j] < 40 for j in window):
                return False
    return True


@given(st.one_of(sts.satisfying_traces(SPEED_LAW), sts.violating_traces(SPEED_LAW), sts.boundary_traces(SPEED_LAW)))
def test_my_monitor_agrees_with_stlrobust(trace):
    rho = SPEED_LAW.robustness(trace)
    verdict = my_monitor(trace.time, trace["speed"])
    # the sign of ρ decides the Boolean verdict; at ρ = 0 (a value on a threshold) a
    # Boolean monitor may go either way, so boundary traces show that choice, not a bug
    if rho > 0:
        assert verdict
    elif rho < 0:
        assert not verdict
# --- end


# --- recipe: driving-log
from pathlib import Path

import pytest
import stlrobust as stl

EXAMPLES = Path(stl.__file__).parent / "examples"
LAW_FILE = stl.compile(EXAMPLES / "traffic_laws.txt")
DRIVE = stl.Trace.from_csv(EXAMPLES / "yellow_light.csv")
# laws the drive is known to break, and why (remove an entry when the drive is fixed)
KNOWN_VIOLATIONS = {"law38": "enters the junction on yellow"}


@pytest.mark.parametrize("name", list(LAW_FILE.laws))
def test_the_drive_keeps_the_law(name):
    law = LAW_FILE.laws[name]
    k = law.first_below(DRIVE, 0.0)  # the first prefix with ρ <= 0, or None
    if name in KNOWN_VIOLATIONS:
        assert k is not None, f"{name} now holds: drop it from KNOWN_VIOLATIONS"
    else:
        assert k is None, f"{name} is violated from t = {DRIVE.time[k]} ({law.robustness(DRIVE):+g})"
# --- end


# --- recipe: intended-examples
import numpy as np
import pytest
import stlrobust as stl
from hypothesis import given
from stlrobust import strategies as sts

LAW46 = stl.compile("""
law_46_sub2 = G((direction == left | direction == right | isTurningAround) -> (speed <= 30));
law_46_sub3 = G((rain >= 0.5 | fog >= 0.5 | snow >= 0.5 | visibility <= 50) -> (speed <= 30));
law46 = law_46_sub2 & law_46_sub3;
trace |= law46;
""").laws["law46"]


def breaks_the_intent(trace):
    """What law 46 means in plain words: 30 km/h or more while turning or in bad weather."""
    turning = np.isin(trace["direction"], (1, 2)) | (trace["isTurningAround"] == 1)
    weather = (trace["rain"] >= 0.5) | (trace["fog"] >= 0.5) | (trace["snow"] >= 0.5) | (trace["visibility"] <= 50)
    return bool(np.any((turning | weather) & (trace["speed"] >= 30)))


def drive(**values):
    """Two samples, every signal of the law at its default except the ones given."""
    cols = {name: [stl.LAWBREAKER_SIGNALS[name].default] * 2 for name in LAW46.signals}
    cols.update({name: [value] * 2 for name, value in values.items()})
    return stl.Trace([0.0, 1.0], cols)


@pytest.mark.parametrize(
    "example, keeps",
    [
        (drive(speed=25, fog=0.6), True),  # slow in fog
        (drive(speed=30, fog=0.6), False),  # 30 km/h is already too fast in fog
        (drive(speed=45, fog=0.2), True),  # light fog: no limit
        (drive(speed=45, fog=0.5), False),  # fog of 0.5 counts as fog
        (drive(speed=45, direction=1), False),  # turning left at 45
    ],
)
def test_law46_on_its_intended_examples(example, keeps):
    assert (LAW46.robustness(example) > 0) == keeps
    assert breaks_the_intent(example) != keeps


@given(sts.violating_traces(LAW46))
def test_every_violation_of_law46_breaks_the_intent(trace):
    assert breaks_the_intent(trace)


@given(sts.satisfying_traces(LAW46))
def test_every_drive_keeping_law46_keeps_the_intent(trace):
    assert not breaks_the_intent(trace)
# --- end


def _sections(text: str) -> dict[str, str]:
    found = re.findall(r"^# --- recipe: (\S+)\n(.*?)^# --- end\n", text, re.S | re.M)
    return {name: body.strip() for name, body in found}


def test_the_docs_show_these_recipes() -> None:
    docs = (ROOT / "docs" / "stlrobust.md").read_text(encoding="utf-8")
    shown = {
        name: body.strip()
        for name, body in re.findall(r"<!-- recipe: (\S+) -->\n```python\n(.*?)```", docs, re.S)
    }
    here = _sections(Path(__file__).read_text(encoding="utf-8"))
    assert set(here) == {"differential", "driving-log", "intended-examples"}
    assert shown == here
