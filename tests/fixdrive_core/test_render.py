"""The bird's-eye pictures: what a reader (person or model) needs is actually drawn."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fixdrive_core.errors import FixdriveInputError
from fixdrive_core.render import COLOURS, RenderOptions, render_moment, render_scene
from fixdrive_core.scene_facts import box_distance_m
from fixdrive_core.scene import (
    Agent,
    AgentType,
    Box,
    Crosswalk,
    Ego,
    Junction,
    Lane,
    LightColor,
    Record,
    RecordMeta,
    RoadContext,
    RoadMap,
    Scene,
    StopLine,
    TrafficLightState,
    Weather,
)

from front_helpers import lawbreaker_record, lawbreaker_record_path  # noqa: F401 (fixtures)

OPTS = RenderOptions()


def near(img: np.ndarray, colour: tuple[int, int, int], tol: int = 24) -> np.ndarray:
    """Mask of the pixels within ``tol`` of ``colour`` on every channel."""
    return np.all(np.abs(img.astype(int) - np.array(colour)) <= tol, axis=-1)


def to_px(forward_m: float, left_m: float, opts: RenderOptions = OPTS) -> tuple[int, int]:
    """Where a point of the ego frame lands in the picture (the view's documented layout:
    ego centre at mid-width, ``metres_ahead`` below the top edge, heading up)."""
    k = opts.px_per_m
    return int(round(opts.view_px / 2 - left_m * k)), int(round(opts.metres_ahead * k - forward_m * k))


def region(img: np.ndarray, centre: tuple[int, int], half: int) -> np.ndarray:
    x, y = centre
    return img[max(0, y - half) : y + half + 1, max(0, x - half) : x + half + 1]


def ego_at(x: float = 100.0, y: float = 50.0, heading: float = math.pi / 2, speed_kmh: float = 30.0) -> Ego:
    return Ego(box=Box(x, y, heading, 4.7, 2.06), speed_mps=speed_kmh / 3.6)


def scene_with(agents=(), light=None, road=None, weather=None, ego=None) -> Scene:
    return Scene(
        time_s=12.5,
        ego=ego or ego_at(),
        agents=tuple(agents),
        traffic_lights=() if light is None else (TrafficLightState("tl", light),),
        road=road or RoadContext(),
        weather=weather or Weather(),
    )


# ------------------------------------------------------------------ geometry


def test_box_distance_is_outline_to_outline_and_zero_on_overlap():
    a = Box(0.0, 0.0, 0.0, 4.0, 2.0)
    assert box_distance_m(a, Box(7.0, 0.0, 0.0, 4.0, 2.0)) == pytest.approx(3.0)
    assert box_distance_m(a, Box(0.0, 5.0, 0.0, 4.0, 2.0)) == pytest.approx(3.0)
    assert box_distance_m(a, Box(1.0, 0.5, 0.3, 4.0, 2.0)) == 0.0
    # a box turned by 90 degrees: its half-length now lies along y
    assert box_distance_m(a, Box(0.0, 6.0, math.pi / 2, 4.0, 2.0)) == pytest.approx(6.0 - 1.0 - 2.0)
    # symmetric
    b = Box(5.0, 4.0, 0.7, 3.0, 1.5)
    assert box_distance_m(a, b) == pytest.approx(box_distance_m(b, a))


# ------------------------------------------------------------------ the colour code


def test_every_road_user_is_drawn_in_its_colour_where_it_is():
    ego = ego_at()
    agents = [
        Agent("car", AgentType.VEHICLE, Box(100.0, 70.0, math.pi / 2, 4.5, 2.0), 5.0),  # 20 m ahead
        Agent("ped", AgentType.PEDESTRIAN, Box(94.0, 60.0, 0.0, 0.6, 0.6), 1.0),  # 10 m ahead, 6 m left
        Agent("bike", AgentType.CYCLIST, Box(104.0, 40.0, math.pi / 2, 1.8, 0.7), 4.0),  # 10 m behind, 4 m right
        Agent("thing", AgentType.UNKNOWN, Box(92.0, 80.0, 0.0, 2.0, 2.0), 0.0),  # 30 m ahead, 8 m left
    ]
    img = np.asarray(render_scene(scene_with(agents, ego=ego)))
    assert near(region(img, to_px(0, 0), 12), COLOURS["ego"]).sum() > 50
    assert near(region(img, to_px(20, 0), 30), COLOURS["vehicle"]).sum() > 40
    assert near(region(img, to_px(10, 6), 12), COLOURS["pedestrian"]).sum() > 20
    assert near(region(img, to_px(-10, -4), 16), COLOURS["cyclist"], tol=12).sum() > 20
    assert near(region(img, to_px(30, 8), 16), COLOURS["unknown"]).sum() > 20
    # and nothing green where no vehicle is (the empty road right of the ego)
    assert near(region(img, to_px(0, -15), 20), COLOURS["vehicle"]).sum() == 0


def test_view_turns_with_the_ego_so_ahead_is_always_up():
    # the same situation, the ego heading east instead of north: the car ahead is still drawn above it
    ego = ego_at(heading=0.0)
    car = Agent("car", AgentType.VEHICLE, Box(120.0, 50.0, 0.0, 4.5, 2.0), 5.0)
    img = np.asarray(render_scene(scene_with([car], ego=ego)))
    assert near(region(img, to_px(20, 0), 30), COLOURS["vehicle"]).sum() > 40


def test_predicted_path_is_drawn_as_a_line_in_the_agents_colour():
    path = tuple((100.0 + 1.5 * i, 75.0 - 1.5 * i) for i in range(12))  # from 25 m ahead, to the right and back
    car = Agent("car", AgentType.VEHICLE, Box(100.0, 75.0, 0.0, 4.5, 2.0), 8.0, predicted_path=path)
    img = np.asarray(render_scene(scene_with([car])))
    assert near(region(img, to_px(13, -12), 6), COLOURS["vehicle"], tol=40).sum() > 3
    plain = np.asarray(render_scene(scene_with([Agent("car", AgentType.VEHICLE, car.box, 8.0)])))
    assert near(region(plain, to_px(13, -12), 6), COLOURS["vehicle"], tol=40).sum() == 0


def _panel_top(img: np.ndarray) -> np.ndarray:
    # the dashboard's upper half (moment, time, light, speed): the legend is below it
    return img[: OPTS.view_px // 2, OPTS.view_px :]


@pytest.mark.parametrize("light", [LightColor.RED, LightColor.YELLOW, LightColor.GREEN])
def test_dashboard_lights_exactly_the_current_colour(light):
    img = np.asarray(render_scene(scene_with(light=light)))
    panel = _panel_top(img)
    counts = {c: int(near(panel, COLOURS[c.name.lower()], tol=10).sum()) for c in (LightColor.RED, LightColor.YELLOW, LightColor.GREEN)}
    assert counts[light] > 400  # the lit lamp and the colour's name
    for other, n in counts.items():
        if other != light:
            assert n < 40


def test_dashboard_without_a_light_lights_nothing():
    panel = _panel_top(np.asarray(render_scene(scene_with())))
    for name in ("red", "yellow", "green"):
        assert near(panel, COLOURS[name], tol=10).sum() < 40


def test_moment_caption_is_coloured_by_kind():
    v = _panel_top(np.asarray(render_scene(scene_with(), moment="violation moment")))
    n = _panel_top(np.asarray(render_scene(scene_with(), moment="near-miss moment")))
    assert near(v, COLOURS["violation"], tol=10).sum() > 200
    assert near(n, COLOURS["near_miss"], tol=10).sum() > 200
    assert near(n, COLOURS["violation"], tol=10).sum() < 20


# ------------------------------------------------------------------ the road


def test_recorded_stop_line_is_drawn_at_its_distance_without_a_map():
    d = 6.0
    img = np.asarray(render_scene(scene_with(road=RoadContext(stop_line_ahead_m=d))))
    # measured from the front bumper (LawBreaker's stoplineAhead), across the ego's path
    x, y = to_px(4.7 / 2 + d, 0)
    white = near(img[y - 4 : y + 5, x - 60 : x + 60], COLOURS["stop_line"], tol=12)
    assert white.any(axis=0).sum() > 100
    empty = np.asarray(render_scene(scene_with()))
    assert not near(empty[y - 4 : y + 5, x - 60 : x + 60], COLOURS["stop_line"], tol=12).any()


def test_map_lanes_junctions_crosswalks_and_stop_lines_are_drawn():
    lanes = (Lane("l", ((100.0, -50.0), (100.0, 58.0)), 3.5), Lane("r", ((103.5, -50.0), (103.5, 58.0)), 3.5))
    road_map = RoadMap(
        lanes=lanes,
        junctions=(Junction("j", ((95.0, 62.0), (110.0, 62.0), (110.0, 80.0), (95.0, 80.0))),),
        crosswalks=(Crosswalk("c", ((97.0, 58.5), (106.0, 58.5), (106.0, 61.5), (97.0, 61.5))),),
        stop_lines=(StopLine("s", ((98.0, 57.5), (102.0, 57.5))),),
    )
    img = np.asarray(render_scene(scene_with(), road_map=road_map))
    assert near(region(img, to_px(-10, 0), 4), COLOURS["road"], tol=4).sum() > 10  # lane surface behind the ego
    assert near(region(img, to_px(20, 0), 6), COLOURS["junction"], tol=4).sum() > 30  # junction 20 m ahead
    assert near(region(img, to_px(10, 0), 18), COLOURS["crosswalk"], tol=10).sum() > 60  # zebra stripes
    assert near(region(img, to_px(7.5, 0), 3), COLOURS["stop_line"], tol=12).sum() > 5
    # without the map none of it is there
    bare = np.asarray(render_scene(scene_with()))
    assert near(region(bare, to_px(20, 0), 6), COLOURS["junction"], tol=4).sum() == 0


def test_render_moment_rejects_an_index_outside_the_record():
    rec = Record((scene_with(),), RecordMeta())
    with pytest.raises(FixdriveInputError, match="outside the record"):
        render_moment(rec, 5)


def test_render_options_validate():
    with pytest.raises(ValueError):
        RenderOptions(view_px=10)


# ------------------------------------------------------------------ LawBreaker's example


def test_lawbreaker_violation_picture_shows_ego_yellow_light_and_stop_line(lawbreaker_record):
    rec = lawbreaker_record
    k = next(i for i, s in enumerate(rec.scenes) if s.traffic_lights and s.traffic_lights[0].color == LightColor.YELLOW)
    scene = rec.scenes[k]
    img = np.asarray(render_moment(rec, k, moment="violation moment", law="law38", robustness=0.0))
    assert img.shape == (OPTS.view_px, OPTS.view_px + OPTS.panel_px, 3)
    assert near(region(img, to_px(0, 0), 12), COLOURS["ego"]).sum() > 50
    panel = _panel_top(img)
    assert near(panel, COLOURS["yellow"], tol=10).sum() > 400
    assert near(panel, COLOURS["green"], tol=10).sum() < 40
    x, y = to_px(scene.ego.box.length_m / 2 + scene.road.stop_line_ahead_m, 0)
    assert near(img[y - 4 : y + 5, x - 60 : x + 60], COLOURS["stop_line"], tol=12).any(axis=0).sum() > 100


def test_cli_render_by_index_time_and_moment(tmp_path, lawbreaker_record_path, lawbreaker_record, shared_reference):
    from PIL import Image
    from typer.testing import CliRunner

    from fixdrive_core.cli import app
    from front_helpers import LB_SPEC

    runner = CliRunner()
    rec = str(lawbreaker_record_path)
    k = next(i for i, s in enumerate(lawbreaker_record.scenes) if s.traffic_lights and s.traffic_lights[0].color == LightColor.YELLOW)
    by_index = runner.invoke(app, ["render", rec, "--at", str(k), "-o", str(tmp_path / "a.png")])
    assert by_index.exit_code == 0, by_index.output
    t = lawbreaker_record.scenes[k].time_s
    by_time = runner.invoke(app, ["render", rec, "--at", f"{t + 0.0005:.3f}s", "-o", str(tmp_path / "b.png")])
    assert by_time.exit_code == 0 and f"scene {k} " in by_time.stdout
    moment = runner.invoke(app, ["render", rec, "--at", "violation", "--spec", str(shared_reference / LB_SPEC), "-o", str(tmp_path / "c.png")])
    assert moment.exit_code == 0 and f"scene {k} " in moment.stdout
    img = np.asarray(Image.open(tmp_path / "c.png").convert("RGB"))
    assert near(_panel_top(img), COLOURS["violation"], tol=10).sum() > 200  # captioned as the violation
    assert np.array_equal(np.asarray(Image.open(tmp_path / "a.png")), np.asarray(Image.open(tmp_path / "b.png")))
    bad = runner.invoke(app, ["render", rec, "--at", "violation", "-o", str(tmp_path / "d.png")])
    assert bad.exit_code == 1 and "needs --spec" in bad.output


# ------------------------------------------------------------------ any scene draws

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from fixdrive_core.prompt import describe_scene  # noqa: E402

_coord = st.floats(-1e4, 1e4, allow_nan=False)
_size = st.floats(0.0, 30.0, allow_nan=False)
_dist = st.none() | st.floats(-5.0, 1e4, allow_nan=False) | st.just(math.inf)
_box = st.builds(Box, _coord, _coord, st.floats(-10.0, 10.0, allow_nan=False), _size, _size)
_agent = st.builds(
    Agent,
    st.text(min_size=1, max_size=12),
    st.sampled_from(list(AgentType)),
    _box,
    st.floats(0.0, 100.0, allow_nan=False),
    predicted_path=st.lists(st.tuples(_coord, _coord), max_size=10).map(tuple),
    distance_to_ego_m=st.none() | st.floats(0.0, 1e4, allow_nan=False),
)


@settings(max_examples=40)
@given(
    ego_box=_box,
    agents=st.lists(_agent, max_size=8),
    colour=st.none() | st.sampled_from(list(LightColor)),
    road=st.builds(RoadContext, junction_ahead_m=_dist, stop_line_ahead_m=_dist, crosswalk_ahead_m=_dist),
    steering=st.floats(-720.0, 720.0, allow_nan=False),
    hour=st.floats(0.0, 23.99, allow_nan=False),
)
def test_any_scene_draws_and_describes(ego_box, agents, colour, road, steering, hour):
    from dataclasses import replace

    scene = Scene(
        time_s=1.0,
        ego=Ego(box=ego_box, speed_mps=5.0, steering_deg=steering),
        agents=tuple(agents),
        traffic_lights=() if colour is None else (TrafficLightState("tl", colour),),
        road=road,
        time_of_day_h=hour,
    )
    img = render_scene(scene, moment="violation moment", law="law38", robustness=-1.0)
    assert img.size == OPTS.size
    assert describe_scene(scene, label="violation moment").startswith("The violation moment")
    assert render_scene(replace(scene, agents=()), road_map=RoadMap()).size == OPTS.size


def test_a_road_user_touching_the_ego_is_ringed_in_red():
    touching = Agent("car", AgentType.VEHICLE, Box(100.0, 54.5, math.pi / 2, 4.5, 2.0), 5.0)  # overlaps the ego's front
    apart = Agent("car", AgentType.VEHICLE, Box(100.0, 70.0, math.pi / 2, 4.5, 2.0), 5.0)
    hit = np.asarray(render_scene(scene_with([touching])))[:, : OPTS.view_px]
    clear = np.asarray(render_scene(scene_with([apart])))[:, : OPTS.view_px]
    assert near(hit, COLOURS["violation"], tol=12).sum() > 100
    assert near(clear, COLOURS["violation"], tol=12).sum() == 0


def test_a_label_never_hides_under_the_ego():
    # a car right beside the ego on its left: its label goes to its left, not onto the ego
    car = Agent("car", AgentType.VEHICLE, Box(96.5, 50.0, math.pi / 2, 4.5, 2.0), 11.0)
    img = np.asarray(render_scene(scene_with([car])))
    x_car, y_car = to_px(0, 3.5)
    left_strip = img[y_car - 12 : y_car + 12, max(0, x_car - 200) : x_car - 20]
    assert near(left_strip, COLOURS["vehicle"], tol=40).sum() > 30  # the label's text


def test_culling_keeps_every_feature_that_reaches_the_picture():
    # the same junction drawn alone and inside a map of 400 far-away junctions: identical pixels
    near_j = Junction("near", ((95.0, 62.0), (110.0, 62.0), (110.0, 80.0), (95.0, 80.0)))
    corner = Junction("corner", ((60.0, 86.0), (75.0, 86.0), (75.0, 90.0), (60.0, 90.0)))  # in the picture's top-left corner
    far = tuple(Junction(f"far{i}", ((5000.0 + i, 0.0), (5001.0 + i, 0.0), (5001.0 + i, 1.0), (5000.0 + i, 1.0))) for i in range(400))
    alone = np.asarray(render_scene(scene_with(), road_map=RoadMap(junctions=(near_j, corner))))
    crowded = np.asarray(render_scene(scene_with(), road_map=RoadMap(junctions=(near_j, corner, *far))))
    assert np.array_equal(alone, crowded)
    assert near(alone[:40, :120], COLOURS["junction"], tol=4).sum() > 50  # the corner one is drawn


# ------------------------------------------------------------------ issue 18: what the dashboard says


def _braking_record(speeds_mps=(10.0, 9.7, 9.4), dt_s=0.1) -> Record:
    # the record holds the acceleration's magnitude (LawBreaker's acc): +3 m/s² while braking at 34 %
    scenes = tuple(
        Scene(time_s=i * dt_s, ego=Ego(box=Box(100.0, 50.0 + i, math.pi / 2, 4.7, 2.06), speed_mps=v, accel_mps2=3.0, brake_pct=34.0))
        for i, v in enumerate(speeds_mps)
    )
    return Record(scenes, RecordMeta())


def test_the_acceleration_shown_is_signed_and_longitudinal():
    from fixdrive_core.scene_facts import longitudinal_accel_mps2

    rec = _braking_record()
    assert longitudinal_accel_mps2(rec, 1) == pytest.approx(-3.0)
    assert longitudinal_accel_mps2(rec, 0) == pytest.approx(-3.0)  # one-sided at the ends
    drawn = np.asarray(render_moment(rec, 1))
    assert np.array_equal(drawn, np.asarray(render_scene(rec.scenes[1], accel_mps2=-3.0)))
    assert not np.array_equal(drawn, np.asarray(render_scene(rec.scenes[1], accel_mps2=3.0)))


def test_the_text_description_gives_the_signed_acceleration_too():
    from fixdrive_core.prompt import describe_scene
    from fixdrive_core.scene_facts import longitudinal_accel_mps2

    rec = _braking_record()
    text = describe_scene(rec.scenes[1], label="violation moment", accel_mps2=longitudinal_accel_mps2(rec, 1))
    assert "longitudinal acceleration -3.00 m/s^2" in text and "brake 34 %" in text
    assert "+3.00" not in text


@pytest.mark.parametrize(
    "value, digits, plus, text",
    [(-0.004, 2, False, "-0.004"), (-0.0, 2, False, "0.00"), (0.0, 1, True, "+0.0"), (-0.04, 1, True, "-0.04"), (1.234, 2, True, "+1.23"), (-2.5, 2, False, "-2.50")],
)
def test_numbers_never_read_minus_zero(value, digits, plus, text):
    from fixdrive_core.scene_facts import signed_text

    assert signed_text(value, digits, plus=plus) == text


def test_no_light_no_light_icon_and_a_stop_sign_ahead_is_drawn():
    casing = (40, 42, 46)  # the light icon's body, left of the light's words
    lit = _panel_top(np.asarray(render_scene(scene_with(light=LightColor.RED))))[:, :70]
    dark = _panel_top(np.asarray(render_scene(scene_with())))[:, :70]
    assert near(lit, casing, tol=2).sum() > 1000
    assert near(dark, casing, tol=2).sum() < 40  # (text antialiasing only)
    sign = _panel_top(np.asarray(render_scene(scene_with(road=RoadContext(stop_sign_ahead_m=12.0)))))
    assert near(sign, COLOURS["red"], tol=10).sum() > 600  # the octagon


def test_the_legend_names_stop_signs():
    img = np.asarray(render_scene(scene_with()))
    legend = img[OPTS.view_px - 60 :, OPTS.view_px :]
    assert near(legend, COLOURS["red"], tol=10).sum() > 60  # the stop-sign octagon of the legend
    assert near(legend, COLOURS["stop_line"], tol=8).sum() > 30
