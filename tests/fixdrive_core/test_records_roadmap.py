"""The small map format and map-derived road context, on a hand-measured map."""

from __future__ import annotations

import json
import math

import pytest

from fixdrive_core.records import RecordError
from fixdrive_core.records.roadmap import load_road_map, parse_road_map, road_context, save_road_map, with_road_context
from fixdrive_core.records.signals import to_trace
from fixdrive_core.scene import Box, Ego, Record, Scene

# A road of two eastbound lanes (y = 0 and y = 3.5) ending at a junction x in [100, 130];
# the stop line is at x = 98, a crosswalk covers x in [92, 96].
MAP = {
    "format": "fixdrive-map",
    "version": 1,
    "lanes": [
        {"id": "l1", "centerline": [[0, 0], [100, 0]], "width_m": 3.5, "road_id": "r1", "speed_limit_kmh": 50},
        {"id": "l2", "centerline": [[0, 3.5], [100, 3.5]], "width_m": 3.5, "road_id": "r1", "turn": 1},
        {"id": "l3", "centerline": [[100, 0], [0, 0.01]], "width_m": 3.5, "road_id": "r2"},
    ],
    "junctions": [{"id": "j1", "polygon": [[100, -10], [130, -10], [130, 10], [100, 10]]}],
    "crosswalks": [{"id": "c1", "polygon": [[92, -2], [96, -2], [96, 6], [92, 6]]}],
    "stop_lines": [{"id": "s1", "line": [[98, -2], [98, 6]]}],
    "traffic_lights": [{"id": "tl1", "position": [99, 7], "stop_line": "s1"}],
}


def ego_at(x: float, y: float = 0.0, heading: float = 0.0) -> Box:
    return Box(x, y, heading, 4.0, 2.0)


def test_distances_ahead_on_the_hand_measured_map():
    m = parse_road_map(MAP)
    ctx = road_context(ego_at(50.0), m)  # front bumper at x = 52, rear at 48
    assert ctx.junction_ahead_m == pytest.approx(48.0)
    assert ctx.crosswalk_ahead_m == pytest.approx(40.0)
    assert ctx.stop_line_ahead_m == pytest.approx(46.0)
    assert ctx.stop_sign_ahead_m == math.inf  # no stop sign
    assert ctx.in_junction is False
    assert ctx.lane_number == 2 and ctx.speed_limit_kmh == 50 and ctx.lane_turn == 0
    # the second lane; facing west nothing is ahead and the westbound lane is chosen
    assert road_context(ego_at(50.0, 3.5), m).lane_turn == 1
    west = road_context(ego_at(50.0, heading=math.pi), m)
    assert west.junction_ahead_m == math.inf and west.lane_number == 1
    # over the stop line: 0; inside the junction: lane number 0
    assert road_context(ego_at(98.5), m).stop_line_ahead_m == 0.0
    inside = road_context(ego_at(115.0), m)
    assert inside.in_junction is True and inside.lane_number == 0 and inside.junction_ahead_m == 0.0


def test_nothing_beyond_the_look_ahead():
    assert road_context(ego_at(-200.0), parse_road_map(MAP)).junction_ahead_m == math.inf


def test_map_file_round_trip_and_record_context(tmp_path):
    m = parse_road_map(MAP)
    save_road_map(m, tmp_path / "m.json")
    assert load_road_map(tmp_path / "m.json") == m
    record = Record(scenes=tuple(Scene(float(i), Ego(ego_at(50.0 + 10 * i), 10.0)) for i in range(3)))
    filled = with_road_context(record, m)
    assert filled.meta.road_map == m
    assert [s.road.stop_line_ahead_m for s in filled.scenes] == pytest.approx([46.0, 36.0, 26.0])
    assert filled.scenes[0].ego.lane_id == "l1"
    trace = to_trace(filled, profile="lawbreaker")
    assert list(trace["stoplineAhead"]) == pytest.approx([46.0, 36.0, 26.0])
    assert list(trace["crosswalkAhead"]) == pytest.approx([40.0, 30.0, 20.0])


@pytest.mark.parametrize(
    ("edit", "path"),
    [
        (lambda d: d["lanes"][0].update(centerline=[[0, 0]]), "$.lanes[0].centerline"),
        (lambda d: d["lanes"][1].update(width_m="wide"), "$.lanes[1].width_m"),
        (lambda d: d["traffic_lights"][0].update(stop_line="s9"), "$.traffic_lights[0].stop_line"),
        (lambda d: d["junctions"][0].update(shape=[]), "$.junctions[0].shape"),
    ],
)
def test_bad_maps_name_the_json_path(edit, path):
    data = json.loads(json.dumps(MAP))
    edit(data)
    with pytest.raises(RecordError) as err:
        parse_road_map(data)
    assert err.value.path == path


def _apollo_map():
    map_pb2 = pytest.importorskip("wheelos_msgs.map_msgs.map_pb2", reason="the apollo extra is not installed")
    m = map_pb2.Map()

    def curve(target, points):
        seg = target.segment.add()
        for x, y in points:
            p = seg.line_segment.point.add()
            p.x, p.y = x, y

    for lane_id, pts, turn in (("l1", [(0, 0), (50, 0), (100, 0)], 1), ("l2", [(0, 3.5), (100, 3.5)], 2)):
        lane = m.lane.add()
        lane.id.id = lane_id
        curve(lane.central_curve, pts)
        lane.speed_limit = 12.5
        lane.turn = turn
        for _ in range(3):
            lane.left_sample.add(s=0.0, width=1.75)
            lane.right_sample.add(s=0.0, width=1.75)
    m.lane[0].left_neighbor_forward_lane_id.add(id="l2")
    road = m.road.add()
    road.id.id = "r1"
    section = road.section.add()
    section.lane_id.add(id="l1")
    section.lane_id.add(id="l2")
    for kind, ident, poly in (("junction", "j1", MAP["junctions"][0]["polygon"]), ("crosswalk", "c1", MAP["crosswalks"][0]["polygon"])):
        item = getattr(m, kind).add()
        item.id.id = ident
        for x, y in poly:
            item.polygon.point.add(x=x, y=y)
    signal = m.signal.add()
    signal.id.id = "tl1"
    curve(signal.stop_line.add(), [(98, -2), (98, 6)])
    for x, y in ((99, 7), (99.5, 7), (99.5, 8), (99, 8)):
        signal.boundary.point.add(x=x, y=y)
    return m


def test_apollo_hd_map_conversion(tmp_path):
    from fixdrive_core.records.roadmap import read_apollo_map

    m = _apollo_map()
    (tmp_path / "base_map.bin").write_bytes(m.SerializeToString())
    from google.protobuf import text_format

    (tmp_path / "base_map.txt").write_text(text_format.MessageToString(m))
    converted = read_apollo_map(tmp_path / "base_map.bin")
    assert load_road_map(tmp_path / "base_map.txt") == converted
    l1, l2 = converted.lanes
    assert l1.centerline == ((0, 0), (50, 0), (100, 0)) and l1.width_m == 3.5
    assert (l1.road_id, l1.speed_limit_kmh, l1.turn, l1.left_neighbour) == ("r1", 45.0, 0, "l2")
    assert l2.turn == 1
    assert converted.traffic_lights[0].stop_line == "tl1/stop_line0"
    assert converted.traffic_lights[0].position == pytest.approx((99.25, 7.5))
    # the converted map measures the distances the hand-written one (same geometry) does
    for x in (50.0, 98.5, 115.0):
        a, b = road_context(ego_at(x), converted), road_context(ego_at(x), parse_road_map(MAP))
        for field in ("junction_ahead_m", "stop_line_ahead_m", "crosswalk_ahead_m", "in_junction", "lane_number"):
            assert getattr(a, field) == getattr(b, field), (x, field)


def test_apollo_map_that_is_not_one(tmp_path):
    pytest.importorskip("wheelos_msgs.map_msgs.map_pb2", reason="the apollo extra is not installed")
    from fixdrive_core.records.roadmap import read_apollo_map

    (tmp_path / "junk.bin").write_bytes(b"\xff\xfe not a protobuf")
    with pytest.raises(RecordError, match="not an Apollo HD map"):
        read_apollo_map(tmp_path / "junk.bin")
