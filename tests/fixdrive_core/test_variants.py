"""Issue 14, evidence beyond the shipped eight: scenarios of the eight situations with other
geometry, speeds and timing (``fixtures/variants``, files the search has never been tuned on),
each broken at the defaults and each repaired by the search; and the truck with oncoming
traffic every 6 s, which no program can pass safely at its speeds."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import stlrobust
from fixdrive_core.localise import localise_record
from fixdrive_core.protocols import RepairRequest
from fixdrive_core.scenarios.catalog import load_file, parse_scenario
from fixdrive_core.search import SearchProposer
from fixdrive_core.sim import ProgramController, simulate
from fixdrive_core.sim.planner import MAX_ACCEL_MPS2
from fixdrive_core.verify import Task, Verifier, run_task
from mudrive.parameters import APOLLO_9_DEFAULTS

VARIANTS = Path(__file__).parent / "fixtures" / "variants"
# one per situation S1-S8 (v8b is the 6 s truck below, which is not repairable)
REPAIRABLE = sorted(p.stem for p in VARIANTS.glob("v[1-8]_*.json"))
# the law each situation breaks (the shipped scenario's)
LAWS = {"v1": "no_collision", "v2": "no_collision", "v3": "law38", "v4": "law38", "v5": "law44", "v6": "law46", "v7": "law53", "v8": "finish_journey"}


def _load(stem: str):
    return load_file(VARIANTS / f"{stem}.json")


def test_there_is_a_variant_of_every_situation():
    assert sorted(s.split("_")[0] for s in REPAIRABLE) == [f"v{i}" for i in range(1, 9)]


@pytest.mark.parametrize("stem", REPAIRABLE)
def test_each_variant_breaks_its_law_at_the_defaults(stem):
    scen = _load(stem)
    for seed in (0, 1, 2):
        verdict = run_task(Task(scen, seed, None, scen.spec))
        assert not verdict.passed, (stem, seed, verdict.outcome)
        assert LAWS[stem.split("_")[0]] in verdict.violated, (stem, seed, verdict.violated)


@pytest.mark.slow
@pytest.mark.parametrize("stem", REPAIRABLE)
def test_each_variant_is_repaired_by_the_search(stem):
    scen = _load(stem)
    for seed in range(5):
        record = simulate(scen, seed).record
        loc, _ = localise_record(record, stlrobust.compile(scen.spec))
        if loc.broken:
            break
    request = RepairRequest(record=record, moments=loc.broken[0], defaults=APOLLO_9_DEFAULTS, formula=scen.spec)
    ver = Verifier(scen, scen.spec, law=request.law, seeds=tuple(range(10)))
    proposals = SearchProposer(ver).propose(request, 3)
    # the pipeline verifies every proposed candidate on every seed and chooses among those that pass
    summaries = ver.evaluate([c.text for c in proposals.candidates])
    assert any(s.passes == s.runs == 10 for s in summaries), (stem, [(c.text, s.passes) for c, s in zip(proposals.candidates, summaries)])


def test_issue_14_a_truck_with_oncoming_traffic_every_6_s_is_not_passed_and_not_hit():
    data = json.loads((VARIANTS / "v8b_stationary_truck_oncoming_every_6s.json").read_text(encoding="utf-8"))
    scen = parse_scenario(data, "v8b")
    # the physics: from its stop behind the truck the ego must clear the stretch beside it (the stop
    # gap, the truck, its own length) from standstill at the vehicle's maximum acceleration, while each
    # oncoming car occupies that stretch for (stretch + its length) / speed of every 6 s
    truck = next(a for a in scen.agents if a.id == "truck")
    oncoming = [a for a in scen.agents if a.id.startswith("oncoming")]
    v_mps = max(a.speed_kmh for a in oncoming) / 3.6
    stretch_m = APOLLO_9_DEFAULTS.obstacle_stop_distance_m + truck.length_m + scen.ego.length_m
    t_clear_s = math.sqrt(2.0 * stretch_m / MAX_ACCEL_MPS2)
    t_free_s = 6.0 - (stretch_m + 4.7) / v_mps
    assert t_clear_s > t_free_s + 0.5  # even without any buffer the pass does not fit in a gap
    # so the gap test never lets a forced borrow start, whatever the catalogue's buffers: no collision
    for program in (
        'rule "pass" trigger always condition static_front_dist_leq(15) then borrow_lane end',
        'rule "pass" trigger always then borrow_lane overtake_dist(0) back_buffer_dist(0) lat_buffer_dist(0.1) end',
    ):
        for seed in range(3):
            out = simulate(scen, seed, ProgramController(program))
            assert out.outcome == "stuck", (program, seed, out.outcome)
            assert out.metrics.wrong_way_s == 0.0
