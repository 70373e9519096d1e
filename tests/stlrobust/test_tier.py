"""The Python tier gives the compiled engine's results bit for bit, and a small job never
imports numba.

The Python tier runs in a subprocess (``STLROBUST_TIER=python`` or the default ``auto``);
this process runs the compiled tier (tests/conftest.py). Both evaluate the same cases with
``tier_job.evaluate``: offline ρ, ρ at every sample, every prefix in both modes, the online
monitor sample by sample and by chunks in both modes, and the past-time monitor.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stlrobust
from formula_gen import kernel_formulas
from tier_job import evaluate

HERE = Path(__file__).resolve().parent
SRC = Path(stlrobust.__file__).resolve().parents[1]


def _in_subprocess(cases: list[dict], **env_extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("STLROBUST_TIER")}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), str(HERE)])
    env.update(env_extra)
    proc = subprocess.run([sys.executable, str(HERE / "tier_job.py")], input=json.dumps(cases), capture_output=True,
                          text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def _case(spec: str, t: np.ndarray, cols: dict[str, np.ndarray], past: list[str] | None = None) -> dict:
    return {"spec": spec, "time": [float(v).hex() for v in t], "columns": {n: [float(v).hex() for v in c] for n, c in cols.items()},
            "past": past}


def _anchor_cases() -> list[dict]:
    t = np.arange(70) * 0.1
    speed = np.abs(np.sin(t)) * 30
    dist = 10 + np.cos(t) * 8
    light = np.where(t % 3 < 1, 1.0, 3.0)
    cols = {"speed": speed, "dist": dist, "light": light}
    laws = (SRC / "stlrobust" / "examples" / "traffic_laws.txt").read_text()
    lt = np.arange(40) * 0.5
    rng = np.random.default_rng(7)
    law_cols = {name: rng.integers(0, 4, 40).astype(float) for name in stlrobust.compile(laws).signals}
    return [
        _case("always((dist > 5) or eventually[0,2](speed > 0.5))", t, cols,
              past=["historically[0,0.5](speed > 1)", "(speed > 0) since[0,1] (dist > 12)", "once(light == 1)"]),
        _case("always(light == 1 -> eventually[0,0.3](speed < 0.5))", t, cols),
        _case("(speed > 20) until[0.5,2] (dist < 4) and always[1,inf)(speed / (dist - 10) > -3)", t, cols),
        {**_case(laws, lt, law_cols), "dialect": "lawbreaker"},
    ]


def test_a_small_job_takes_the_python_tier_and_gives_the_compiled_results() -> None:
    cases = _anchor_cases()
    got = _in_subprocess(cases)  # the default tier: auto
    assert got["numba"] is False  # nothing compiled, numba not even imported
    assert got["results"] == evaluate(cases)


def test_a_job_past_the_python_budget_moves_to_the_compiled_tier_on_the_same_state() -> None:
    cases = _anchor_cases()[:1]
    got = _in_subprocess(cases, STLROBUST_PYTHON_BUDGET="2000")
    assert got["numba"] is True  # the budget ran out part way: the rest ran compiled
    assert got["results"] == evaluate(cases)


@st.composite
def _cases(draw: st.DrawFn) -> dict:
    formula = draw(kernel_formulas(max_leaves=6))
    text = str(formula)
    try:
        names = sorted(stlrobust.compile(text, dialect="plain").signals)
    except stlrobust.StlError:
        names = []  # a spec the checker refuses: both tiers must refuse it alike (no columns)
    n = draw(st.integers(1, 12))
    steps = draw(st.lists(st.sampled_from([0.25, 0.5, 1.0, 1.5, 3.0]), min_size=n, max_size=n))
    t = np.cumsum([0.0, *steps[1:]])
    values = st.one_of(st.sampled_from([-1.0, 0.0, 1.0, 2.5, math.inf, -math.inf]), st.floats(-5, 5, allow_nan=False))
    cols = {name: np.array(draw(st.lists(values, min_size=n, max_size=n))) for name in names}
    return _case(text, t, cols)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.lists(_cases(), min_size=10, max_size=25))
def test_the_python_tier_equals_the_compiled_engine_on_generated_specs_and_traces(cases: list[dict]) -> None:
    cases = [c for c in cases if c["columns"]]  # a spec that reads no signal has no online input
    if not cases:
        return
    got = _in_subprocess(cases, STLROBUST_TIER="python")
    assert got["numba"] is False
    assert got["results"] == evaluate(cases)


def test_a_long_online_run_leaves_the_python_tier_after_a_bounded_number_of_updates() -> None:
    # every update pays the Python tier's fixed cost of a call (~90 µs): a planner's monitor
    # must move to the compiled step within the budget's seconds, not after minutes
    job = (
        "import sys, stlrobust as stl\n"
        "mon = stl.compile('always((dist > 5) or eventually[0,200](speed > 0.5))').monitor()\n"
        "for k in range(20000):\n"
        "    mon.update(float(k), {'speed': 1.0, 'dist': 7.0})\n"
        "    if 'numba' in sys.modules:\n"
        "        print(k)\n"
        "        break\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("STLROBUST_TIER")}
    env["PYTHONPATH"] = str(SRC)
    proc = subprocess.run([sys.executable, "-c", job], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    moved_at = int(proc.stdout)  # empty (a ValueError) when it never moved
    assert 1000 < moved_at < 10_000
