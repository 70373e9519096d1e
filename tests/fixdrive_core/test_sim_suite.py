"""The normal regression suite, scenario files, metrics, executors and the command line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

import stlrobust as stl
from fixdrive_core.protocols import Executor, SimulationRequest, Simulator
from fixdrive_core.records.signals import to_trace
from fixdrive_core.scenarios import ScenarioError, benchmark_names, load, load_file, names, normal_names
from fixdrive_core.scenarios.schema import Scenario
from fixdrive_core.sim import BuiltinSimulator, LocalExecutor, SerialExecutor, compute_metrics, simulate, suite_metrics
from fixdrive_core.sim.metrics import VEHICLE_MASS_KG

NORMAL = normal_names()
FIXED, SAMPLED = normal_names("fixed"), normal_names("sampled")
# the default run checks the fixed subset and every eighth sampled scenario; the slow tests all of them
DEFAULT_NORMALS = FIXED + SAMPLED[::8]


def test_the_normal_suite_has_at_least_100_scenarios_covering_every_template():
    assert len(NORMAL) >= 100 and len(set(names())) == len(names())
    assert len(FIXED) == 45 and NORMAL == FIXED + SAMPLED and set(FIXED).isdisjoint(SAMPLED)
    # sampled geometry, speeds and traffic: the sampled scenarios differ from each other and from the fixed ones
    bodies = {load(n).model_copy(update={"name": ""}).model_dump_json() for n in FIXED + SAMPLED}
    assert len(bodies) == len(FIXED) + len(SAMPLED)
    # multi-lane junctions are part of the suite (a red light on a two-lane approach is no law44 violation)
    assert any(load(n).layout.kind == "four_way" and load(n).layout.lanes >= 2 for n in SAMPLED)
    from fixdrive_core.scenarios.templates import sampled_suite

    assert tuple(s.name for s in sampled_suite()) == SAMPLED  # deterministic
    with pytest.raises(ScenarioError, match="unknown normal subset"):
        normal_names("some")
    for prefix in ("straight_", "through_", "left_", "right_", "t_junction_", "following_", "pass_", "pedestrian_", "fog_", "lane_change_"):
        assert any(n.startswith(prefix) for n in NORMAL), prefix
    assert all(load(n).kind == "normal" for n in NORMAL)


@pytest.mark.parametrize("name", DEFAULT_NORMALS)
def test_normal_scenario_finishes_without_a_violation_at_the_defaults(name):
    scen = load(name)
    out = simulate(scen, 0)
    assert out.outcome == "arrived"
    spec = stl.compile(scen.spec)
    trace = to_trace(out.record)
    worst = {law: s.robustness(trace) for law, s in spec.laws.items()}
    assert min(worst.values()) > 0, worst


def test_issue_14_a_stop_at_a_red_light_on_a_two_lane_approach_keeps_law44():
    # law44 reads speed >= speedLimit.lowerLimit on roads of two or more lanes; a violation is
    # ρ ≤ 0, so a lower limit of 0 km/h made every stop there a violation at ρ = 0
    stops = 0
    for name in [n for n in SAMPLED if n.endswith("_2lane") and "straight" not in n]:
        scen = load(name)
        trace = to_trace(simulate(scen, 0).record)
        assert np.all(np.isneginf(trace["speedLimit.lowerLimit"]))  # no minimum speed is no lower bound
        assert stl.compile(scen.spec).laws["law44"].robustness(trace) > 0, name
        stops += bool(((trace["speed"] < 0.5) & (trace["currentLane.number"] >= 2)).any())
    assert stops  # some of them stand still on the two-lane approach (a light, a stop sign, traffic)
    # a road with a minimum speed keeps it as the bound (S5's fast lane)
    s5 = to_trace(simulate(load("S5"), 0).record)
    assert np.nanmax(s5["speedLimit.lowerLimit"]) == 20.0


# ------------------------------------------------------------------ scenario files


def test_a_bad_scenario_file_names_the_json_path(tmp_path):
    data = load("S6").model_dump(mode="json")
    data["ego"]["start_speed_kmh"] = -3
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(ScenarioError) as err:
        load_file(bad)
    assert err.value.path == "ego.start_speed_kmh" and "bad.json" in str(err.value)
    (tmp_path / "typo.json").write_text(json.dumps({**load("S6").model_dump(mode="json"), "duraton_s": 3}))
    with pytest.raises(ScenarioError, match="duraton_s"):
        load_file(tmp_path / "typo.json")
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(ScenarioError, match="not JSON"):
        load_file(tmp_path / "broken.json")
    wrong_lane = load("S6").model_dump(mode="json")
    wrong_lane["agents"][0]["route"]["lane"] = 3
    (tmp_path / "lane.json").write_text(json.dumps(wrong_lane))
    with pytest.raises(ScenarioError, match="lane 3 does not exist"):
        load_file(tmp_path / "lane.json")


def test_scenarios_round_trip_through_json_and_load_by_paper_id(tmp_path):
    for name in benchmark_names():
        scen = load(name)
        path = tmp_path / f"{name}.json"
        path.write_text(scen.model_dump_json())
        assert load_file(path) == scen
    assert load("s6").name == load("S6").name
    with pytest.raises(ScenarioError, match="unknown scenario"):
        load("no_such_scenario")
    assert "properties" in Scenario.model_json_schema()


# ------------------------------------------------------------------ metrics


def test_metrics_follow_their_definitions():
    v = np.array([0.0, 1.0, 3.0, 3.0, 0.05])
    a = np.array([10.0, 20.0, 0.0, -29.5, 0.0]) / 10
    obs = np.array([np.inf, 9.0, 5.0, 7.0, np.inf])
    m = compute_metrics(v, a, obs, 0.1, "arrived")
    assert m.finished and not m.accident
    assert m.avg_speed_mps == pytest.approx(v.mean()) and m.max_speed_mps == 3.0
    assert m.max_accel_mps2 == pytest.approx(2.95) and m.avg_accel_mps2 == pytest.approx(np.abs(a).mean())
    assert m.min_obstacle_distance_m == 5.0 and m.avg_obstacle_distance_m == pytest.approx(7.0)
    assert m.stop_time_s == pytest.approx(0.2)
    assert m.energy_j == pytest.approx(0.5 * VEHICLE_MASS_KG * (0.05**2 - 0.0))  # the paper's sum telescopes
    assert m.traction_energy_j == pytest.approx(0.5 * VEHICLE_MASS_KG * 9.0)
    assert m.avg_jerk_mps3 == pytest.approx(np.abs(np.diff(a)).mean() / 0.1) and m.max_jerk_mps3 == pytest.approx(29.5)
    assert m.max_decel_mps2 == pytest.approx(2.95) and m.junction_stop_time_s == 0.0
    inside = compute_metrics(v, a, obs, 0.1, "arrived", in_junction=np.array([True, True, False, False, False]), decision_ticks=1, planned_ticks=4)
    assert inside.junction_stop_time_s == pytest.approx(0.1)  # only the first tick is both stopped and inside
    s = suite_metrics([m, compute_metrics(v, a, obs, 0.1, "collision"), inside])
    assert s.runs == 3 and s.finish_rate == pytest.approx(2 / 3) and s.accidents == 1 and s.min_obstacle_distance_m == 5.0
    assert s.footprint == pytest.approx(1 / 4) and s.travel_time_s == pytest.approx(3 * 0.4)
    assert s.traction_energy_j == pytest.approx(3 * m.traction_energy_j)
    assert math.isinf(compute_metrics(v, a, np.full(5, np.inf), 0.1, "timeout").min_obstacle_distance_m)


def test_the_hardest_braking_leaves_out_the_last_tick_into_standstill():
    # 2 m/s² down to 0.45 m/s, then one tick to 0 (4.5 m/s² on paper): below Apollo's near_stop_speed
    # (0.5 m/s) that is the stop itself, not braking; a 6 m/s² tick at speed still counts
    v = np.array([1.25, 1.05, 0.85, 0.65, 0.45, 0.0])
    a = np.array([0.0, -2.0, -2.0, -2.0, -2.0, -4.5])
    assert compute_metrics(v, a, np.full(6, np.inf), 0.1, "arrived").max_decel_mps2 == pytest.approx(2.0)
    hard = np.array([0.0, -6.0, -2.0, -2.0, -2.0, -4.5])
    assert compute_metrics(v, hard, np.full(6, np.inf), 0.1, "arrived").max_decel_mps2 == pytest.approx(6.0)


# ------------------------------------------------------------------ executors


def _requests():
    return [SimulationRequest(scenario=n, seed=s) for n, s in (("S6", 0), ("S8", 1), ("following_20kmh_gap40", 2))]


def test_the_builtin_simulator_and_executors_satisfy_their_protocols():
    assert isinstance(BuiltinSimulator(), Simulator)
    assert isinstance(SerialExecutor(), Executor) and isinstance(LocalExecutor(2), Executor)


def test_results_are_identical_whatever_the_executor():
    sim = BuiltinSimulator()
    serial = sim.run_many(_requests(), SerialExecutor())
    pooled = sim.run_many(_requests(), LocalExecutor(2))
    for a, b in zip(serial, pooled):
        assert (a.scenario, a.seed, a.outcome, dict(a.metrics)) == (b.scenario, b.seed, b.outcome, dict(b.metrics))
        assert a.record.scenes == b.record.scenes


def test_a_failing_run_is_reported_and_the_batch_goes_on():
    reqs = [SimulationRequest(scenario="no_such_scenario"), SimulationRequest(scenario="S6", time_budget_s=1e-9), *_requests()[:1]]
    results = BuiltinSimulator().run_many(reqs, LocalExecutor(2))
    assert results[0].outcome == "error" and "unknown scenario" in results[0].error
    assert results[1].outcome == "error" and "time budget" in results[1].error
    assert results[2].ok and results[2].outcome == "arrived"


def _explode(x: int) -> int:
    if x == 2:
        raise RuntimeError("boom")
    return x * 10


def test_executors_report_a_raising_call_for_its_item_only():
    for ex in (SerialExecutor(), LocalExecutor(2)):
        out = ex.map(_explode, [1, 2, 3], on_error=lambda item, exc: f"failed {item}: {exc}")
        assert out == [10, "failed 2: boom", 30]


_WARM_UP_CHECK = """
import json, numba
from fixdrive_core.scenarios import benchmark_names, load, normal_names
from fixdrive_core.sim import kernels, simulate
from fixdrive_core.sim.mudrive_controller import ProgramController
kernels.warm_up()
names = [n for n in dir(kernels) if isinstance(getattr(kernels, n), numba.core.registry.CPUDispatcher)]
before = {n: set(getattr(kernels, n).signatures) for n in names}
for name in list(benchmark_names()) + list(normal_names())[:12]:
    simulate(load(name), 0)
simulate(load("S8"), 0, ProgramController('rule "pass" trigger always condition static_front_dist_leq(15) then borrow_lane end'))
print(json.dumps(sorted(n for n in names if set(getattr(kernels, n).signatures) - before[n])))
"""


@pytest.mark.slow
def test_warm_up_compiles_what_a_run_uses():
    # a forked worker pool inherits what warm_up compiled; a kernel version it missed (e.g. a
    # different array layout) is compiled again in every worker
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _WARM_UP_CHECK], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []


def test_ray_gives_the_same_results_as_serial():
    pytest.importorskip("ray", reason="the `ray` extra is not installed")
    from fixdrive_core.sim import RayExecutor

    # a run that fails inside a worker is reported for its item only
    requests = [SimulationRequest(scenario="no_such_scenario"), *_requests()[:3]]
    with RayExecutor(num_cpus=2) as ray_executor:
        assert ray_executor.workers == 2
        ray_results = BuiltinSimulator().run_many(requests, ray_executor)
    serial = BuiltinSimulator().run_many(requests, SerialExecutor())
    assert ray_results[0].outcome == "error" and "unknown scenario" in ray_results[0].error
    assert [r.outcome for r in ray_results] == [r.outcome for r in serial]
    assert [dict(r.metrics) for r in ray_results[1:]] == [dict(r.metrics) for r in serial[1:]]
    assert [r.record.scenes for r in ray_results[1:]] == [r.record.scenes for r in serial[1:]]


# ------------------------------------------------------------------ command line


def test_cli_lists_and_simulates(tmp_path):
    from fixdrive_core.cli import app
    from fixdrive_core.records.format import load_record

    runner = CliRunner()
    listed = runner.invoke(app, ["scenarios", "--kind", "benchmark"])
    assert listed.exit_code == 0 and "S8" in listed.output
    res = runner.invoke(app, ["simulate", "S6", "--seeds", "2", "-o", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "passed 0/2" in res.output and "finish rate 100%" in res.output
    files = sorted(tmp_path.glob("*.jsonl"))
    assert len(files) == 2
    rec = load_record(files[0])
    assert rec.meta.outcome == "arrived" and rec.meta.source == "fixdrive-sim" and len(rec) > 100


def test_cli_runs_a_program_and_rejects_a_broken_one(tmp_path):
    from fixdrive_core.cli import app

    runner = CliRunner()
    good = tmp_path / "fog.mud"
    good.write_text('rule "fog" trigger always then max_plan_speed(29.988) end\n')
    res = runner.invoke(app, ["simulate", "S6", "--seeds", "1", "--program", str(good)])
    assert res.exit_code == 0, res.output
    assert "passed 1/1" in res.output
    bad = tmp_path / "bad.mud"
    bad.write_text('rule "x" trigger always then fly(3) end\n')
    res = runner.invoke(app, ["simulate", "S6", "--program", str(bad)])
    assert res.exit_code == 1 and "bad.mud" in res.output
    res = runner.invoke(app, ["simulate", "nope"])
    assert res.exit_code == 1 and "unknown scenario" in res.output


def test_simulated_records_render_with_their_map():
    from fixdrive_core.render import render_moment

    out = simulate(load("S1"), 0)
    assert out.record.meta.road_map is not None and out.record.meta.road_map.junctions
    image = render_moment(out.record, len(out.record) - 1, moment="violation moment")
    assert image.size[0] > 200 and image.size[1] > 200
    # the picture is not blank: the road, the boxes and the dashboard are drawn
    small = image.convert("RGB").resize((64, 40))
    assert len({small.getpixel((x, y)) for x in range(64) for y in range(40)}) > 20


@pytest.mark.slow
@pytest.mark.parametrize("name", NORMAL)
def test_normal_scenarios_pass_on_more_seeds(name):
    # the regression check runs every normal scenario on seeds 0-2: each must pass there and beyond
    scen = load(name)
    spec = stl.compile(scen.spec)
    for seed in range(0, 6):
        out = simulate(scen, seed)
        assert out.outcome == "arrived"
        assert spec.robustness(to_trace(out.record)) > 0
