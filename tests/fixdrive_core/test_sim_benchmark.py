"""The FixDrive benchmark situations S1–S8: Apollo-at-defaults violates each spec, for the reason the paper names."""

from __future__ import annotations

import pytest

import stlrobust as stl
from fixdrive_core.records.signals import to_trace
from fixdrive_core.scenarios import benchmark_names, load
from fixdrive_core.sim import simulate

PAPER_IDS = ["S1", "S2", "S3", "S4", "S5", "S6", "S7", "S8"]


def _violates(scenario, seed: int, controller=None) -> tuple[bool, object]:
    out = simulate(scenario, seed, controller)
    rho = stl.compile(scenario.spec).robustness(to_trace(out.record))
    return rho <= 0.0, out


def test_the_eight_benchmark_scenarios_ship_with_their_paper_ids():
    ids = sorted(load(n).paper_id for n in benchmark_names())
    assert ids == PAPER_IDS
    for pid in PAPER_IDS:
        scen = load(pid)
        assert scen.kind == "benchmark" and scen.spec.strip() and scen.description


@pytest.mark.parametrize("pid", PAPER_IDS)
def test_defaults_violate_the_spec_on_a_few_seeds(pid):
    scen = load(pid)
    results = [_violates(scen, seed)[0] for seed in (0, 7, 13)]
    assert all(results), f"{pid}: violations on seeds 0, 7, 13: {results}"


@pytest.mark.slow
@pytest.mark.parametrize("pid", PAPER_IDS)
def test_defaults_violate_the_spec_in_at_least_90_percent_of_20_seeds(pid):
    scen = load(pid)
    violations = sum(_violates(scen, seed)[0] for seed in range(20))
    assert violations >= 18, f"{pid}: {violations}/20"


def test_seeds_change_the_world_but_a_seed_replays_identically():
    scen = load("S1")
    a, b, c = simulate(scen, 3), simulate(scen, 3), simulate(scen, 4)
    assert a.record.scenes == b.record.scenes
    assert a.record.scenes != c.record.scenes


def test_s1_the_collision_follows_an_ignored_prediction_not_a_yield():
    # the ego never yields: the creeping vehicle's constant-velocity prediction stays out of the 5 s horizon
    out = simulate(load("S1"), 0)
    assert out.outcome == "collision"
    assert "yield-vehicle" not in out.decisions


def test_s3_the_ego_crosses_the_stop_line_on_yellow_after_skipping_the_light():
    out = simulate(load("S3"), 0)
    yellow = [s for s in out.record.scenes if s.traffic_lights and s.traffic_lights[0].color == 2]
    assert yellow, "the light turned yellow during the run"
    # moving over the line while yellow: stopping would have needed more than 4 m/s²
    first = yellow[0]
    need = first.ego.speed_mps**2 / (2 * first.traffic_lights[0].stop_line_distance_m)
    assert need > 4.0
    assert any(s.road.stop_line_ahead_m == 0.0 and s.ego.speed_mps > 5 for s in yellow)


def test_s5_and_s8_end_stuck_behind_the_stationary_vehicle():
    for pid in ("S5", "S8"):
        out = simulate(load(pid), 0)
        assert out.outcome == "stuck"
        assert out.decisions[-1] == "stop-obstacle"
        last = out.record.scenes[-1]
        nearest = min(a.distance_to_ego_m for a in last.agents if a.is_static)
        assert 5.0 < nearest < 7.0  # min_stop_distance_obstacle: 6 m behind


def test_s6_cruises_above_30_kmh_in_fog():
    out = simulate(load("S6"), 0)
    assert out.record.scenes[0].weather.fog >= 0.5
    assert out.metrics.max_speed_mps * 3.6 > 39.0


def test_s7_enters_the_junction_while_it_is_jammed():
    out = simulate(load("S7"), 0)
    jammed_inside = [s for s in out.record.scenes if s.road.is_traffic_jam and s.road.in_junction and s.ego.speed_mps > 1.0]
    assert jammed_inside
