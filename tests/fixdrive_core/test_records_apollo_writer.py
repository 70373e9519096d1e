"""Simulated runs -> Apollo cyber records -> the Apollo reader: the same signals come back.

The writer is ``fixdrive_core.records.apollo_writer``; the reader is the one real Apollo
drives go through (``apollo_record.read_apollo_record``), so a round trip that keeps the
signals means the pipeline treats simulated and real records alike. Compared: the
LawBreaker signals that need no map (a map-free Apollo record carries no road context).
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import stlrobust as stl

pytest.importorskip("cyber_record", reason="the apollo extra (cyber_record) is not installed")
pytest.importorskip("wheelos_msgs", reason="the apollo extra (wheelos-msgs) is not installed")

from typer.testing import CliRunner  # noqa: E402

from fixdrive_core.errors import FixdriveError  # noqa: E402
from fixdrive_core.records import RecordError  # noqa: E402
from fixdrive_core.records.apollo_record import read_apollo_record  # noqa: E402
from fixdrive_core.records.apollo_writer import obstacles_message, write_apollo_record  # noqa: E402
from fixdrive_core.records.format import load_record  # noqa: E402
from fixdrive_core.records.io import read_record, record_kind  # noqa: E402
from fixdrive_core.records.signals import to_trace  # noqa: E402
from fixdrive_core.scenarios import load  # noqa: E402
from fixdrive_core.scene import Agent, AgentType, Box, Ego, Record, Scene  # noqa: E402
from fixdrive_core.sim import simulate  # noqa: E402

# chassis speed and pedals are floats in Apollo's proto: ~7 significant digits survive
SPEED_RTOL = 1e-6
FLOAT32 = ("speed", "brake")
DIST_ATOL_M = 1e-6
EXACT = ("gear", "turnSignal", "direction", "lowBeamOn", "highBeamOn", "hornOn", "engineOn", "manualIntervention",
         "trafficLightAhead.color", "trafficLightAhead.isBlinking", "isOverTaking", "signalAhead")
CLOSE = ("acc", "NPCAhead", "NPCAhead.speed", "NearestNPC", "NearestNPC.speed", "NPCOpposite", "NPCOpposite.speed")


def _short_run(name: str, duration_s: float):
    scen = load(name).model_copy(update={"duration_s": duration_s})
    return simulate(scen, seed=0).record


@pytest.fixture(scope="module", params=[("S4", 15.0), ("S1", 15.0)], ids=["S4", "S1"])
def round_trip(request, tmp_path_factory):
    name, duration_s = request.param
    original = _short_run(name, duration_s)
    path = tmp_path_factory.mktemp("apollo_writer") / f"{name}.record"
    written = write_apollo_record(original, path)
    box = original.scenes[0].ego.box
    back = read_apollo_record(path, ego_length_m=box.length_m, ego_width_m=box.width_m)
    return name, original, written, back


def test_scenes_come_back_on_the_same_clock_with_the_same_ego(round_trip):
    _, original, written, back = round_trip
    assert len(back) == len(original) and back.meta.source == "apollo-record" and back.meta.warnings == ()
    assert written.messages == 5 * len(original) + 1  # five topics per scene and the routing response
    np.testing.assert_allclose([s.time_s for s in back.scenes], [s.time_s for s in original.scenes], atol=1e-9)
    for a, b in zip(original.scenes, back.scenes):
        assert (b.ego.box.x_m, b.ego.box.y_m, b.ego.box.heading_rad) == pytest.approx((a.ego.box.x_m, a.ego.box.y_m, a.ego.box.heading_rad), abs=1e-9)
    # LawBreaker's time base (localisation sequence numbers / 10) is the simulator's 0.1 s tick
    np.testing.assert_allclose(to_trace(back, profile="lawbreaker").time, [s.time_s for s in original.scenes], atol=1e-9)


def test_map_free_signals_survive(round_trip):
    name, original, _, back = round_trip
    for profile in ("corrected", "lawbreaker"):
        want, got = to_trace(original, profile=profile), to_trace(back, profile=profile)
        for signal in FLOAT32:
            np.testing.assert_allclose(got[signal], want[signal], rtol=SPEED_RTOL, atol=1e-9, err_msg=f"{profile} {signal}")
        for signal in EXACT:
            np.testing.assert_array_equal(got[signal], want[signal], err_msg=f"{profile} {signal}")
        for signal in CLOSE:
            np.testing.assert_allclose(got[signal], want[signal], atol=DIST_ATOL_M, rtol=1e-9, err_msg=f"{profile} {signal}")
    # the runs exercise what is compared (no vacuous equality)
    trace = to_trace(original)
    if name == "S4":
        assert {1.0, 2.0, 3.0} <= set(trace["trafficLightAhead.color"]) and trace["isOverTaking"].max() == 1.0
    else:
        assert trace["turnSignal"].max() == 1.0 and trace["direction"].max() == 1.0


def test_agents_keep_type_speed_and_polygon_distance(round_trip):
    _, original, written, back = round_trip
    apollo_id = dict(written.obstacle_ids)
    assert sorted(apollo_id.values()) == list(range(1, len(apollo_id) + 1))  # the simulator's ids are names
    n_agents = 0
    for a, b in zip(original.scenes, back.scenes):
        got = {ag.id: ag for ag in b.agents}
        assert len(got) == len(a.agents)
        for agent in a.agents:
            twin = got[str(apollo_id[agent.id])]
            assert twin.type == agent.type
            assert twin.speed_mps == pytest.approx(agent.speed_mps, abs=1e-9)
            assert twin.distance_to_ego_m == pytest.approx(agent.distance_to_ego_m, abs=DIST_ATOL_M)
            n_agents += 1
    assert n_agents > 0


def test_destination_comes_back(round_trip):
    name, original, _, back = round_trip
    assert back.meta.destination == pytest.approx(original.meta.destination)
    want = np.array([s.destination_distance_m for s in original.scenes])
    got = np.array([s.destination_distance_m for s in back.scenes])
    # the simulator measures along its route, Apollo's reader in a straight line: the same on
    # S4's straight route, never longer on S1's left turn
    if name == "S4":
        np.testing.assert_allclose(got, want, atol=DIST_ATOL_M)
    else:
        assert np.all(got <= want + DIST_ATOL_M) and np.any(got < want - 1.0)


def test_with_the_scenario_map_the_spec_gives_the_same_robustness(round_trip):
    name, original, written, _ = round_trip
    spec = stl.compile(load(name).spec)
    back = read_apollo_record(written.path, road_map=original.meta.road_map)
    rho = spec.robustness(to_trace(original))
    assert rho <= 0  # the benchmark situation is violated within the short run
    assert spec.robustness(to_trace(back)) == pytest.approx(rho, abs=1e-6)


def _scene(t_s: float, agents=(), x_m: float = 0.0) -> Scene:
    return Scene(time_s=t_s, ego=Ego(box=Box(x_m, 0.0, 0.0, 4.7, 2.06), speed_mps=5.0), agents=agents)


def test_whole_number_ids_are_kept_and_names_numbered_the_same_in_every_scene(tmp_path):
    ped = Agent("walker", AgentType.PEDESTRIAN, Box(20.0, 3.0, 1.5, 0.6, 0.6), 1.0)
    car = Agent("7", AgentType.VEHICLE, Box(30.0, 0.0, 0.0, 4.5, 2.0), 4.0)
    bike = Agent("bike", AgentType.CYCLIST, Box(40.0, 0.0, 0.0, 1.8, 0.7), 3.0)
    box = Agent("crate", AgentType.UNKNOWN, Box(50.0, 0.0, 0.0, 1.0, 1.0), 0.0, is_static=True)
    record = Record((_scene(0.0, (car, ped)), _scene(0.1, (ped, bike, box, car), 0.5)))
    written = write_apollo_record(record, tmp_path / "ids.record")
    ids = dict(written.obstacle_ids)
    assert ids["7"] == 7 and len(set(ids.values())) == 4
    back = read_apollo_record(written.path)
    for scene, orig in zip(back.scenes, record.scenes):
        assert [(a.id, a.type) for a in scene.agents] == [(str(ids[a.id]), a.type) for a in orig.agents]
    assert {a.id: a.is_static for a in back.scenes[1].agents}[str(ids["crate"])] is True
    assert back.meta.destination is None and back.scenes[0].destination_distance_m is None
    with pytest.raises(RecordError, match="int32"):
        obstacles_message([ped], 0.0)


def test_wall_clock_start_and_apollo_pose_conventions(tmp_path):
    from cyber_record.record import Record as CyberRecord

    start_ns = 1_700_000_000 * 10**9
    heading = 2.0
    record = Record(tuple(Scene(time_s=0.1 * k, ego=Ego(box=Box(10.0 + k, 5.0, heading, 4.7, 2.06), speed_mps=3.0, accel_mps2=1.5)) for k in range(3)))
    written = write_apollo_record(record, tmp_path / "clock.record", start_ns=start_ns)
    back = read_apollo_record(written.path)
    np.testing.assert_allclose([s.time_s for s in back.scenes], [start_ns / 1e9 + 0.1 * k for k in range(3)], rtol=0, atol=1e-6)
    assert [s.ego.accel_mps2 for s in back.scenes] == pytest.approx([1.5] * 3)
    with CyberRecord(str(written.path)) as rec:
        poses = [msg for topic, msg, _ in rec.read_messages() if topic == "/apollo/localization/pose"]
    assert len(poses) == 3
    for k, loc in enumerate(poses):
        q = loc.pose.orientation
        # Apollo's QuaternionToHeading (modules/common/math/quaternion.h): yaw + pi/2
        yaw = math.atan2(2.0 * (q.qw * q.qz + q.qx * q.qy), 1.0 - 2.0 * (q.qy**2 + q.qz**2))
        assert math.remainder(yaw + math.pi / 2 - heading, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        # the rear axle, 1.348649 m behind the box centre
        assert math.hypot(loc.pose.position.x - (10.0 + k), loc.pose.position.y - 5.0) == pytest.approx(1.348649)
        assert loc.header.sequence_num == k


@pytest.mark.parametrize("times", [(0.0, 0.1, 0.1), (0.0, 0.2, 0.1), (0.0, math.nan), (-1.0, 0.0)])
def test_bad_scene_times_are_named_and_leave_no_file(tmp_path, times):
    path = tmp_path / "bad.record"
    with pytest.raises(RecordError) as err:
        write_apollo_record(Record(tuple(_scene(t) for t in times)), path)
    assert err.value.path is not None and err.value.path.startswith("scenes[") and err.value.path.endswith("].time_s")
    assert err.value.source == str(path) and not path.exists()


def test_a_missing_apollo_extra_is_named(tmp_path, monkeypatch):
    # the outside world without the package: an import of it fails
    monkeypatch.setitem(sys.modules, "cyber_record.record", None)
    with pytest.raises(FixdriveError, match="cyber_record") as err:
        write_apollo_record(Record((_scene(0.0),)), tmp_path / "x.record")
    assert "apollo" in err.value.hint and isinstance(err.value, ValueError)
    assert not (tmp_path / "x.record").exists()


def test_cli_writes_an_apollo_record_beside_each_record(tmp_path):
    from fixdrive_core.cli import app

    runner = CliRunner()
    res = runner.invoke(app, ["simulate", "S4", "--seeds", "1", "-o", str(tmp_path), "--apollo-record"])
    assert res.exit_code == 0, res.output
    jsonl = sorted(tmp_path.glob("*.jsonl"))
    assert [p.with_suffix(".record").name for p in jsonl] == sorted(p.name for p in tmp_path.glob("*.record"))
    assert len(jsonl) == 1
    scen = load("S4")
    spec = stl.compile(scen.spec)
    road_map = tmp_path / f"{scen.name}.map.json"
    assert road_map.exists()
    for path in jsonl:
        sim = load_record(path)
        apollo = path.with_suffix(".record")
        assert record_kind(apollo) == "apollo"
        back = read_record(apollo, road_map=road_map)
        assert len(back) == len(sim)
        np.testing.assert_allclose(to_trace(back)["speed"], to_trace(sim)["speed"], rtol=SPEED_RTOL)
        np.testing.assert_array_equal(to_trace(back)["trafficLightAhead.color"], to_trace(sim)["trafficLightAhead.color"])
        # the scenario's law (yellow / red light rules: map signals included) judges both alike
        assert spec.robustness(to_trace(back)) == pytest.approx(spec.robustness(to_trace(sim)), abs=1e-6)
    res = runner.invoke(app, ["simulate", "S4", "--seeds", "1", "--apollo-record"])
    assert res.exit_code == 1 and "-o DIR" in res.output


def test_a_record_without_scenes_writes_an_empty_file_the_reader_rejects(tmp_path):
    written = write_apollo_record(Record(()), tmp_path / "empty.record")
    assert written.messages == 0
    with pytest.raises(RecordError, match="no ego messages"):
        read_apollo_record(written.path)

