"""Apollo cyber records -> scenes -> signals, on records written with the cyber_record writer.

The records come from ``fixtures/make_apollo_records.py`` (written into a temporary folder
per test session); its ``scenario`` gives the ground truth the reader must recover.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cyber_record", reason="the apollo extra (cyber_record) is not installed")
pytest.importorskip("wheelos_msgs", reason="the apollo extra (wheelos-msgs) is not installed")

from fixdrive_core.records import RecordError  # noqa: E402
from fixdrive_core.records.apollo_record import read_apollo_record  # noqa: E402
from fixdrive_core.records.io import read_record, record_kind  # noqa: E402
from fixdrive_core.records.roadmap import parse_road_map  # noqa: E402
from fixdrive_core.records.signals import to_trace  # noqa: E402

FIXTURES = Path(__file__).parent / "fixtures"
spec = importlib.util.spec_from_file_location("make_apollo_records", FIXTURES / "make_apollo_records.py")
gen = importlib.util.module_from_spec(spec)
spec.loader.exec_module(gen)

HALF_EGO = 4.7 / 2


@pytest.fixture(scope="module")
def record_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("apollo") / "junction.record"
    gen.write_record(path)
    return path


@pytest.fixture(scope="module")
def record(record_path):
    return read_apollo_record(record_path, road_map=parse_road_map(gen.junction_map()))


def held_time_s(t_s: float, offset_ns: int, hz: float = 10.0) -> float | None:
    """The time of the latest message of a `hz` topic written offset_ns after its tick."""
    t_ns = round(t_s * 1e9)
    period_ns = round(1e9 / hz)
    j = (t_ns - offset_ns) // period_ns
    return None if j < 0 else j * period_ns / 1e9


def test_one_scene_per_localisation_message_on_its_clock(record):
    assert len(record) == 120 and record.meta.source == "apollo-record"
    times = [s.time_s - record.scenes[0].time_s for s in record.scenes]
    np.testing.assert_allclose(times, np.arange(120) / 20.0, atol=1e-6)
    for i, s in enumerate(record.scenes):
        truth = gen.scenario(i / 20.0)
        assert s.ego.box.x_m == pytest.approx(truth["ego_x"])
        assert s.sequence_num == i


def test_sampled_and_held_topics(record):
    for i, s in enumerate(record.scenes):
        t = i / 20.0
        t_light = held_time_s(t, 3000)
        assert [int(tl.color) for tl in s.traffic_lights] == ([] if t_light is None else [gen.light_color(t_light)])
        t_chassis = held_time_s(t, 1000, hz=20.0)
        if t_chassis is not None:
            assert int(s.ego.turn_signal) == gen.scenario(t_chassis)["turn_signal"]
            assert s.ego.low_beam is True
        t_plan = held_time_s(t, 4000)
        assert int(s.ego.planned_turn) == (0 if t_plan is None else gen.scenario(t_plan)["planned_turn"])


def test_agent_distances_polygon_to_polygon(record):
    trace = to_trace(record, profile="corrected")
    for i, s in enumerate(record.scenes):
        t = i / 20.0
        t_obs = held_time_s(t, 2000)
        if t_obs is None:
            assert s.agents == () and trace["NPCAhead"][i] == math.inf
            continue
        lead = {a.id: a for a in s.agents}["1"]
        gap = (gen.scenario(t_obs)["lead_x"] - 4.5 / 2) - (gen.scenario(t)["ego_x"] + HALF_EGO)
        assert lead.distance_to_ego_m == pytest.approx(gap)
        assert trace["NPCAhead"][i] == pytest.approx(gap)
        assert trace["NPCAhead.speed"][i] == pytest.approx(gen.LEAD_SPEED)
        assert {a.type.value for a in s.agents} == {"vehicle", "pedestrian"}


def test_map_and_routing_signals(record):
    trace = to_trace(record, profile="lawbreaker")
    for i, s in enumerate(record.scenes):
        front = gen.scenario(i / 20.0)["ego_x"] + HALF_EGO
        assert trace["stoplineAhead"][i] == pytest.approx(gen.STOP_LINE_X - front)
        assert trace["dest"][i] == pytest.approx(gen.DEST_XY[0] - front)
        assert trace["junctionAhead"][i] == pytest.approx(75.0 - front)
        assert trace["currentLane.number"][i] == 1
        if s.traffic_lights:
            assert s.traffic_lights[0].stop_line_distance_m == pytest.approx(gen.STOP_LINE_X - front)
    assert record.meta.destination == gen.DEST_XY
    # LawBreaker's time base: sequence numbers / 10
    np.testing.assert_allclose(trace.time, np.arange(120) / 10.0)


def test_read_record_dispatch(record_path):
    assert record_kind(record_path) == "apollo"
    assert len(read_record(record_path)) == 120


def test_truncated_record(record_path, tmp_path):
    cut = tmp_path / "cut.record"
    cut.write_bytes(record_path.read_bytes()[:5000])
    with pytest.raises(RecordError):
        read_apollo_record(cut)


def test_record_without_ego_messages(tmp_path):
    from cyber_record.record import Record as CyberRecord
    from wheelos_msgs.chassis_msgs import chassis_pb2

    path = tmp_path / "no_ego.record"
    with CyberRecord(str(path), mode="w") as rec:
        rec.write("/apollo/canbus/chassis", chassis_pb2.Chassis(speed_mps=1.0), 10**9)
    with pytest.raises(RecordError, match="no ego messages") as err:
        read_apollo_record(path)
    assert err.value.path == "/apollo/localization/pose"


def test_unexpected_message_type_is_named(tmp_path):
    from cyber_record.record import Record as CyberRecord
    from wheelos_msgs.chassis_msgs import chassis_pb2

    path = tmp_path / "wrong.record"
    with CyberRecord(str(path), mode="w") as rec:
        rec.write("/apollo/localization/pose", chassis_pb2.Chassis(speed_mps=1.0), 10**9)
    with pytest.raises(RecordError, match="apollo.canbus.Chassis") as err:
        read_apollo_record(path)
    assert err.value.path == "/apollo/localization/pose"


def test_a_folder_of_segments_is_one_record(record_path, tmp_path):
    from cyber_record.record import Record as CyberRecord

    folder = tmp_path / "segments"
    folder.mkdir()
    messages = list(gen._messages(6.0, 20.0, 10.0))
    half = gen.T0_NS + 3 * 10**9
    for name, part in (("r.record.00000", [m for m in messages if m[2] < half]), ("r.record.00001", [m for m in messages if m[2] >= half])):
        with CyberRecord(str(folder / name), mode="w") as rec:
            for topic, msg, t_ns in part:
                rec.write(topic, msg, t_ns)
    assert record_kind(folder) == "apollo"
    assert read_record(folder).scenes == read_apollo_record(record_path).scenes
