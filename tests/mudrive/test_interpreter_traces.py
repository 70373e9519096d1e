"""The public programs replayed over a real record, the CLI, and the docs' planner loop.

Expected activations are computed here from the record's own LawBreaker signals (what a
reader of each rule expects), never typed in.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import mudrive
from mudrive.cli import app
from fixdrive_core.cli import app as fixdrive_app
from mudrive.replay import replay
from mudrive.state import lawbreaker_columns

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def example_trace(shared_reference):
    from fixdrive_core.records.lawbreaker_json import read_lawbreaker_json
    from fixdrive_core.records.signals import to_trace

    path = shared_reference / "lawbreaker" / "example_trace" / "test.json"
    return path, to_trace(read_lawbreaker_json(path))


def edges(mask: np.ndarray) -> tuple[tuple[int, ...], tuple[int, ...]]:
    prev = np.concatenate(([False], mask[:-1]))
    return tuple(np.flatnonzero(mask & ~prev).tolist()), tuple(np.flatnonzero(~mask & prev).tolist())


def udriver_program(reference_programs) -> mudrive.Program:
    return mudrive.parse(reference_programs["udriver_rules.md"])


def test_udriver_rules_over_lawbreakers_example_record(example_trace, reference_programs):
    _, trace = example_trace
    program = udriver_program(reference_programs)
    tl = replay(program, lawbreaker_columns(trace), trace.time)
    lanes = trace["currentLane.number"]
    in_junction = lanes == 0
    junction_m = np.where(in_junction, 0.0, trace["junctionAhead"])
    speed = trace["speed"]
    light_m = np.where(trace["signalAhead"] > 0.5, trace["stoplineAhead"], np.inf)
    green = (trace["signalAhead"] > 0.5) & (trace["trafficLightAhead.color"] == 3)
    jam = trace["isTrafficJam"] > 0.5
    stopped = speed < 0.5
    stop_sign_m = trace["stopSignAhead"]
    expected = {
        "Be cautious of obstacles near intersections.": junction_m <= 10,
        "Reduce speed near intersections.": (lanes > 0) & (junction_m <= 50),
        "Avoid entering congested intersections.": (lanes > 0) & (light_m <= 5) & jam & ~stopped,
        "Start the vehicle once the intersection is no longer congested.": (lanes > 0) & (light_m <= 5) & ~jam & stopped & green,
        "Wait for vehicles within the intersection.": (lanes > 0) & (stop_sign_m <= 3) & (speed <= 0.5) & (trace["NPCAhead"] <= 25),
    }
    # LawBreaker has no signal for side vehicles, static obstacles or the fast lane
    # (mudrive.state.lawbreaker_columns): the rules that read them never fire here
    never = np.zeros(len(trace), dtype=bool)
    for j, rule in enumerate(program.rules):
        reads = {c.name for c in rule.conditions}
        unsensed = reads & {"vehicle_left_dist_leq", "vehicle_right_dist_leq", "static_front_dist_leq", "is_fast_lane"}
        want = never if unsensed else expected[rule.name]
        assert np.array_equal(tl.active[:, j], want), (j, rule.name)
        assert (tl.on_ticks(j), tl.off_ticks(j)) == edges(want), (j, rule.name)
    # the record does drive through both junction zones: the test is not vacuous
    assert tl.on_ticks(0) and tl.on_ticks(1) and tl.off_ticks(0)
    assert np.array_equal(tl.parameters["expected_speed_kmh"] == 20.0, expected["Reduce speed near intersections."])
    near = expected["Be cautious of obstacles near intersections."]
    assert np.array_equal(tl.parameters["follow_min_distance_m"], np.where(near, 15.0, 3.0))
    assert np.array_equal(tl.parameters["obstacle_stop_distance_m"], np.where(near, 8.0, 6.0))


def test_fixdrive_s1_repair_over_the_record_and_a_synthetic_approach(example_trace, reference_programs):
    _, trace = example_trace
    program = mudrive.parse(reference_programs["fixdrive_s1_repair.mud"])
    cols = lawbreaker_columns(trace)
    tl = replay(program, cols, trace.time)
    rule1 = trace["NPCAhead"] <= 10
    rule2 = (trace["signalAhead"] > 0.5) & (trace["trafficLightAhead.color"] == 1) & (trace["stoplineAhead"] <= 10)
    assert np.array_equal(tl.active[:, 0], rule1) and np.array_equal(tl.active[:, 1], rule2)
    # the same record with a vehicle ahead closing in from 30 m and the light turning red
    n = len(trace)
    gap = np.linspace(30.0, 2.0, n)
    colors = cols["traffic_light_color"].copy()
    colors[cols["junction_has_traffic_light"]] = "red"
    tl = replay(program, {**cols, "front_vehicle_distance_m": gap, "traffic_light_color": colors}, trace.time)
    rule1 = gap <= 10
    rule2 = cols["junction_has_traffic_light"] & (cols["traffic_light_distance_m"] <= 10)
    assert tl.on_ticks(0) == edges(rule1)[0] and tl.on_ticks(0)
    assert np.array_equal(tl.active[:, 1], rule2) and tl.on_ticks(1)
    p = tl.parameters
    assert np.array_equal(p["follow_min_distance_m"], np.where(rule1, 10.0, 3.0))
    assert np.array_equal(p["overtake_min_distance_m"], np.where(rule1, 20.0, 10.0))
    assert np.array_equal(p["traffic_light_stop_distance_m"], np.where(rule2, 5.0, 1.0))


def test_a_latched_rule_over_the_record(example_trace):
    _, trace = example_trace
    program = mudrive.parse(
        'rule "approach" trigger approaching_junction condition ego_speed_geq(10) '
        "then prep_dist(100) expect_speed(15) until entering_junction end"
    )
    tl = replay(program, lawbreaker_columns(trace), trace.time)
    near = trace["junctionAhead"] <= 100
    first = int(np.flatnonzero(near[1:] & ~near[:-1])[0]) + 1  # the rising edge
    assert trace["speed"][first] >= 10
    # entering_junction never fires on this record (currentLane.number is never 0), so the
    # rule stays on to the end, although the ego passes the junction and the distance grows
    assert (trace["currentLane.number"] > 0).all()
    assert tl.on_ticks(0) == (first,) and tl.off_ticks(0) == ()
    assert tl.active[first:, 0].all() and not tl.active[:first, 0].any()
    assert (np.asarray(trace["junctionAhead"])[first:] > 100).any()


def test_online_commands_of_rule_md_v1(reference_programs):
    program = mudrive.parse(reference_programs["udriver_rules_v1.md"])
    names = [r.name for r in program.rules]
    n = 30
    commands = [()] * n
    commands[5] = ("stopping",)
    commands[12] = ("launching_vehicle",)
    states = [mudrive.SensedState(in_lane=True)] * n
    tl = replay(program, states, commands=commands)
    stop, launch = names.index("Stop"), names.index("Vehicle launch")
    assert tl.on_ticks(stop) == (5,) and tl.off_ticks(stop) == (12,)
    assert tl.on_ticks(launch) == (12,) and tl.off_ticks(launch) == (13,)
    assert [m.kind.value for m in tl.decision(8).manoeuvres] == ["stop"]


# ----------------------------------------------------------------------------- CLI


def test_cli_replay_table_and_json(example_trace, reference_programs, tmp_path):
    # a record is replayed by fixdrive (mudrive does not read records), on the record's clock
    path, trace = example_trace
    prog = tmp_path / "udriver.mud"
    prog.write_text(reference_programs["udriver_rules.md"], encoding="utf-8")
    runner = CliRunner()
    res = runner.invoke(fixdrive_app, ["replay", str(prog), str(path)])
    assert res.exit_code == 0, res.output
    assert "Reduce speed near" in res.output and "expected_speed_kmh=20 km/h" in res.output
    res = runner.invoke(fixdrive_app, ["replay", str(prog), str(path), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    tl = replay(mudrive.parse(reference_programs["udriver_rules.md"]), lawbreaker_columns(trace), trace.time)
    assert [s["start_tick"] for s in doc["segments"]] == [s.start for s in tl.segments()]
    on = [s["start_tick"] for s in doc["segments"] if 1 in s["switched_on"]]
    assert on == list(tl.on_ticks(1))


def test_cli_replay_of_sensed_states_with_commands(tmp_path):
    prog = tmp_path / "stop.mud"
    prog.write_text('rule "Stop" trigger stopping then stop until launch end', encoding="utf-8")
    rows = [{"time_s": 0.1 * k, "in_lane": True, "commands": ["stopping"] if k == 2 else (["launch"] if k == 6 else [])} for k in range(9)]
    trace = tmp_path / "run.jsonl"
    trace.write_text("\n".join(json.dumps(r) for r in rows), encoding="utf-8")
    res = CliRunner().invoke(app, ["replay", str(prog), str(trace), "--json"])
    assert res.exit_code == 0, res.output
    segs = json.loads(res.output)["segments"]
    assert [(s["start_tick"], s["end_tick"], s["manoeuvres"]) for s in segs] == [(0, 1, []), (2, 5, ["stop"]), (6, 8, [])]


def test_cli_replay_reports_bad_input_without_a_traceback(tmp_path):
    prog = tmp_path / "p.mud"
    prog.write_text('rule "r" trigger always then follow_dist(3) end', encoding="utf-8")
    bad = tmp_path / "run.jsonl"
    bad.write_text('{"time_s": 0, "front_vehicle_distanse_m": 3}\n', encoding="utf-8")
    res = CliRunner().invoke(app, ["replay", str(prog), str(bad)])
    assert res.exit_code == 1 and "front_vehicle_distance_m" in res.output
    assert not isinstance(res.exception, Exception) or isinstance(res.exception, SystemExit)
    res = CliRunner().invoke(app, ["replay", str(prog), str(tmp_path / "missing.csv")])
    assert res.exit_code == 2
    odd = tmp_path / "run.txt"
    odd.write_text("x", encoding="utf-8")
    res = CliRunner().invoke(app, ["replay", str(prog), str(odd)])
    assert res.exit_code == 1 and "unknown trace format" in res.output


def test_cli_replay_plot(example_trace, reference_programs, tmp_path):
    pytest.importorskip("matplotlib")
    path, _ = example_trace
    prog = tmp_path / "udriver.mud"
    prog.write_text(reference_programs["udriver_rules.md"], encoding="utf-8")
    out = tmp_path / "timeline.png"
    res = CliRunner().invoke(fixdrive_app, ["replay", str(prog), str(path), "--plot", str(out)])
    assert res.exit_code == 0, res.output
    assert out.stat().st_size > 1000


def test_mudrive_replay_sends_a_record_to_fixdrive_replay(example_trace, tmp_path):
    path, _ = example_trace
    prog = tmp_path / "p.mud"
    prog.write_text('rule "r" trigger always then follow_dist(3) end', encoding="utf-8")
    res = CliRunner().invoke(app, ["replay", str(prog), str(path)])
    assert res.exit_code == 1 and "fixdrive replay" in res.output
    missing = CliRunner().invoke(fixdrive_app, ["replay", str(prog), str(tmp_path / "missing.json")])
    assert missing.exit_code == 2 and "no such file" in missing.output


def test_replay_refuses_a_trace_whose_time_is_not_in_seconds(example_trace, tmp_path):
    # a trace written with LawBreaker's time base (sequence/10, about 0.8 s) is not in the
    # seconds μDrive's durations count; the record's own clock is
    from fixdrive_core.records.lawbreaker_json import read_lawbreaker_json
    from fixdrive_core.records.signals import to_trace

    path, _ = example_trace
    record = read_lawbreaker_json(path)
    table = tmp_path / "lb.csv"
    to_trace(record, profile="lawbreaker").to_csv(table)
    prog = tmp_path / "p.mud"
    prog.write_text('rule "r" trigger always then follow_dist(3) end', encoding="utf-8")
    res = CliRunner().invoke(app, ["replay", str(prog), str(table)])
    assert res.exit_code == 1 and "'lb', not seconds" in res.output
    res = CliRunner().invoke(fixdrive_app, ["replay", str(prog), str(path), "--profile", "lawbreaker", "--json"])
    assert res.exit_code == 0, res.output
    seconds = [s.time_s - record.scenes[0].time_s for s in record.scenes]
    segments = json.loads(res.output)["segments"]
    assert segments[-1]["end_s"] == pytest.approx(seconds[-1])


# ----------------------------------------------------------------------------- docs


def planner_loop():
    text = (REPO / "docs" / "interpreter.md").read_text(encoding="utf-8")
    block = re.search(r"```python\n# planner-loop example\n(.*?)```", text, re.S)
    assert block, "docs/interpreter.md lost its planner-loop example"
    namespace: dict = {}
    exec(compile(block.group(1), "docs/interpreter.md", "exec"), namespace)  # our own docs, not input
    return namespace


def test_docs_planner_loop_reads_its_parameters_every_tick():
    ns = planner_loop()
    log = ns["follow"](ns["CLOSE"])
    _, gap, speed, follow_min = map(np.array, zip(*log))
    # the parameter is the rule's exactly on the ticks the leader is within 40 m
    assert np.array_equal(follow_min == 20.0, gap <= 40.0)
    # steady state: the leader's speed at the rule's 20 m gap (Apollo's default would be 12.5 m)
    assert speed[-1] == pytest.approx(5.0, abs=1e-3) and gap[-1] == pytest.approx(20.0, abs=1e-2)
    never = mudrive.parse('rule "jam only" trigger always condition is_jam(true) then follow_dist(20) end')
    _, gap0, _, follow0 = map(np.array, zip(*ns["follow"](never)))
    assert (follow0 == 3.0).all() and gap0[-1] == pytest.approx(5.0 * 2.5, abs=1e-2)


def test_cli_replay_reads_signal_and_state_tables(example_trace, reference_programs, tmp_path):
    path, trace = example_trace
    prog = tmp_path / "udriver.mud"
    prog.write_text(reference_programs["udriver_rules.md"], encoding="utf-8")
    runner = CliRunner()
    from_record = json.loads(runner.invoke(fixdrive_app, ["replay", str(prog), str(path), "--json"]).output)
    table = tmp_path / "signals.csv"
    trace.to_csv(table)
    res = runner.invoke(app, ["replay", str(prog), str(table), "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["segments"] == from_record["segments"]
    states = tmp_path / "states.csv"
    states.write_text(
        "time_s,front_vehicle_distance_m,traffic_light_color,commands\n"
        "0.0,20,green,\n0.1,8,green,\n0.2,8,red,stopping\n0.3,inf,red,\n",
        encoding="utf-8",
    )
    prog2 = tmp_path / "s1.mud"
    prog2.write_text(reference_programs["fixdrive_s1_repair.mud"] + '\nrule "Stop" trigger stopping then stop until launch end\n', encoding="utf-8")
    res = runner.invoke(app, ["replay", str(prog2), str(states), "--json"])
    assert res.exit_code == 0, res.output
    segs = json.loads(res.output)["segments"]
    assert [(s["start_tick"], [a["rule"] for a in s["active"]]) for s in segs] == [(0, []), (1, [0]), (2, [0, 2]), (3, [2])]


def test_docs_opening_example_shows_state_defaults_and_set_by():
    text = (REPO / "docs" / "interpreter.md").read_text(encoding="utf-8")
    block = re.search(r"```python\n# interpreter-opening example\n(.*?)```", text, re.S)
    assert block, "docs/interpreter.md lost its opening example"
    ns: dict = {}
    exec(compile(block.group(1), "docs/interpreter.md", "exec"), ns)  # our own docs, not input
    decision = ns["decision"]
    # the planner's own defaults apply where no rule writes; the rule's value where one does
    assert decision.parameters.cruise_speed_kmh == 90.0 != mudrive.APOLLO_9_DEFAULTS.cruise_speed_kmh
    assert decision.parameters.follow_min_distance_m == 20.0
    assert dict(decision.set_by) == {"follow_min_distance_m": 0}


def test_readme_library_snippet_runs():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Using the libraries\n\n```python\n(.*?)```", text, re.S)
    assert block, "the README lost its library snippet"
    t = np.arange(0.0, 5.0, 0.5)
    ns: dict = {
        "time_s": t,
        "speed_kmh": np.full(t.shape, 50.0),
        "t": 5.0,
        "v": 51.0,
        "now_s": 0.0,
        "text": 'rule "close" trigger always condition front_vehicle_closer_than(40) then follow_dist(20) end',
    }
    exec(compile(block.group(1), "README.md", "exec"), ns)  # our own README, not input
    decision = ns["decision"]
    assert decision.parameters.cruise_speed_kmh == 90.0 and dict(decision.set_by) == {"follow_min_distance_m": 0}
