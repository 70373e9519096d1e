"""The six-part prompt, its pictures, the text-only variant and the token estimate."""

from __future__ import annotations

import base64
import io
import json
import re
from difflib import SequenceMatcher

import pytest
from PIL import Image

from fixdrive_core.errors import FixdriveInputError
from fixdrive_core.localise import localise
from fixdrive_core.laws import law_statement, law_statements
from fixdrive_core.prompt import build_prompt, describe_scene, image_tokens
from fixdrive_core.scene import Weather
from mudrive.parameters import APOLLO_9_DEFAULTS

from front_helpers import (  # noqa: F401 (fixtures)
    lawbreaker_localised,
    lawbreaker_record,
    lawbreaker_record_path,
    lawbreaker_spec,
    lawbreaker_spec_path,
)

SHIPPED_LAWS = [
    "law38", "law44", "law45", "law46", "law47", "law50", "law51", "law52", "law53",
    "law57", "law58", "law59", "law62", "no_collision", "finish_journey",
]  # fmt: skip


@pytest.fixture(scope="module")
def law38(lawbreaker_localised):
    return lawbreaker_localised[0].law("law38")


@pytest.fixture(scope="module")
def prompt(lawbreaker_record, law38):
    return build_prompt(lawbreaker_record, law38)


# ------------------------------------------------------------------ laws_en.json


def test_every_shipped_law_has_a_plain_english_statement():
    table = law_statements()
    for name in SHIPPED_LAWS:
        stmt = table[name]
        assert stmt.title and len(stmt.text) > 60 and stmt.checks
    assert law_statement("law_46") is law_statement("law46")
    assert law_statement("law99") is None


def test_law_parts_name_definitions_of_the_shipped_spec(lawbreaker_spec):
    names = set(lawbreaker_spec.definitions) | set(lawbreaker_spec.laws)
    for stmt in law_statements().values():
        for part in stmt.parts:
            assert part in names, f"{stmt.name}: part {part!r} is not a definition of the spec"


def test_statements_are_our_own_words_not_the_article_texts(shared_reference):
    articles = json.loads((shared_reference / "lawbreaker/planguard/China_spec.json").read_text())
    ours = [s.text for s in law_statements().values()] + [p for s in law_statements().values() for p in s.parts.values()]
    for text in ours:
        for article in articles.values():
            m = SequenceMatcher(None, text, article, autojunk=False).find_longest_match(0, len(text), 0, len(article))
            assert m.size < 60, f"copied passage: {text[m.a : m.a + m.size]!r}"


# ------------------------------------------------------------------ the parts


def test_messages_carry_the_six_parts_in_order_and_two_pictures(prompt):
    messages = prompt.messages()
    assert [m["role"] for m in messages] == ["system", "user"]
    assert messages[0]["content"] == prompt.parts.identity and "driver" in prompt.parts.identity
    content = messages[1]["content"]
    texts = "\n".join(c["text"] for c in content if c["type"] == "text")
    order = [texts.index(getattr(prompt.parts, p)) for p in ("weather", "background", "rule", "sequence", "defaults", "task")]
    assert order == sorted(order)
    images = [c for c in content if c["type"] == "image_url"]
    assert len(images) == 2
    for part, expected in zip(images, prompt.images):
        url = part["image_url"]["url"]
        assert url.startswith("data:image/png;base64,")
        img = Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1])))
        assert img.format == "PNG" and img.size == (expected.width_px, expected.height_px)
        assert part["image_url"]["detail"] == "high"
    # the near-miss picture comes first, the violation second
    assert [im.label for im in prompt.images] == ["near-miss moment", "violation moment"]


def test_rule_part_states_the_law_and_the_broken_sub_rule(prompt):
    stmt = law_statement("law38")
    assert stmt.text in prompt.parts.rule
    assert "law38_sub2_2" in prompt.parts.rule
    assert stmt.parts["law38_sub2_2"] in prompt.parts.rule


def test_sequence_part_gives_the_time_between_the_pictures(prompt, lawbreaker_record, law38):
    t_near = lawbreaker_record.scenes[law38.shown_near_miss.index].time_s
    t_viol = lawbreaker_record.scenes[law38.violation.index].time_s
    assert f"{t_viol - t_near:.2f} s later" in prompt.parts.sequence
    assert "violation" in prompt.parts.sequence


def test_a_near_miss_within_delta_from_the_start_is_replaced_by_the_documented_rule(prompt, lawbreaker_record, law38):
    # ρ(law38) <= δ = 15 at scene 0 of the example record: the first picture is not the empty start
    # of the drive but the start of the final descent (localise.NEAR_MISS_RULES), and the text says so
    assert law38.near_miss.index == 0 and law38.shown_near_miss.index > 0
    assert prompt.images[0].scene_index == law38.shown_near_miss.index
    assert "already within 15 of breaking the rule at the start of the drive" in prompt.parts.sequence
    assert "the start of the final descent" in prompt.parts.sequence


def test_sequence_says_so_when_the_two_moments_coincide(lawbreaker_record, lawbreaker_localised, lawbreaker_spec):
    _, trace = lawbreaker_localised
    small = localise(lawbreaker_spec, trace, delta=1.0, laws=["law38"]).laws[0]
    assert small.near_miss.index == small.violation.index
    p = build_prompt(lawbreaker_record, small)
    assert "coincide" in p.parts.sequence


def test_defaults_part_lists_the_ads_settings_with_units(prompt, lawbreaker_record, law38):
    d = APOLLO_9_DEFAULTS
    assert f"maximum planning speed: {d.max_planning_speed_kmh:g} km/h" in prompt.parts.defaults
    assert f"stop distance before a traffic light's stop line: {d.traffic_light_stop_distance_m:g} m" in prompt.parts.defaults
    custom = build_prompt(lawbreaker_record, law38, defaults=d.replace(max_planning_speed_kmh=50.0), text_only=True)
    assert "maximum planning speed: 50 km/h" in custom.parts.defaults


def test_weather_part_says_nothing_noteworthy_in_clear_weather(prompt):
    assert "nothing noteworthy" in prompt.parts.weather


def test_weather_part_names_rain_and_poor_visibility(lawbreaker_record, law38):
    from dataclasses import replace

    from fixdrive_core.scene import Record

    wet = Record(
        tuple(replace(s, weather=Weather(rain=0.8, visibility_m=40.0)) for s in lawbreaker_record.scenes),
        lawbreaker_record.meta,
    )
    text = build_prompt(wet, law38, text_only=True).parts.weather
    assert "heavy rain" in text and "visibility 40 m" in text and "noteworthy" not in text


# ------------------------------------------------------------------ text-only and tokens


def test_text_only_variant_describes_both_moments_in_words(lawbreaker_record, law38):
    p = build_prompt(lawbreaker_record, law38, text_only=True)
    content = p.messages()[1]["content"]
    assert all(c["type"] == "text" for c in content)
    words = "\n".join(c["text"] for c in content)
    assert "The near-miss moment" in words and "The violation moment" in words
    assert "traffic light ahead: yellow" in words
    stop = lawbreaker_record.scenes[law38.violation.index].road.stop_line_ahead_m
    assert f"stop line {stop:.1f} m ahead" in words
    assert p.token_estimate.images == 0 and p.images == ()


def test_scene_description_places_road_users_relative_to_the_ego(lawbreaker_record, law38):
    scene = lawbreaker_record.scenes[law38.violation.index]
    text = describe_scene(scene, label="violation moment")
    for agent in scene.agents:
        if agent.distance_to_ego_m <= 80:
            assert f"{agent.id}:" in text and f"{agent.distance_to_ego_m:.1f} m away" in text
    assert re.search(r"\d+\.\d m (ahead|behind), \d+\.\d m to the (left|right)", text)


def test_image_token_formula_matches_openais_published_examples():
    assert image_tokens(1024, 1024, "high") == 765
    assert image_tokens(2048, 4096, "high") == 1105
    assert image_tokens(4096, 8192, "low") == 85


def test_token_estimate_adds_text_images_and_tools(lawbreaker_record, law38):
    tools = [{"type": "function", "function": {"name": "t", "parameters": {"type": "object", "description": "x" * 4000}}}]
    p = build_prompt(lawbreaker_record, law38, tools=tools)
    est = p.token_estimate
    assert est.images == sum(image_tokens(im.width_px, im.height_px) for im in p.images)
    assert est.tools >= 1000 and est.text > 300
    assert est.total == est.text + est.images + est.tools
    assert p.tool_name == "t" and "call the function t" in p.parts.task


def test_prompt_json_round_trips_with_tools(tmp_path, prompt):
    tools = [{"type": "function", "function": {"name": prompt.tool_name, "parameters": {"type": "object"}}}]
    path = prompt.write_json(tmp_path / "prompt.json", tools=tools)
    data = json.loads(path.read_text())
    assert data["tool_choice"] == {"type": "function", "function": {"name": prompt.tool_name}}
    assert data["messages"] == prompt.messages()
    assert data["token_estimate"]["total"] == prompt.token_estimate.total


def test_a_law_that_holds_cannot_be_prompted(lawbreaker_record, lawbreaker_localised):
    with pytest.raises(FixdriveInputError, match="not violated"):
        build_prompt(lawbreaker_record, lawbreaker_localised[0].law("law44"))


def test_cli_prompt_writes_messages_tools_and_pictures(tmp_path, lawbreaker_record_path, lawbreaker_spec_path):
    import mudrive
    from typer.testing import CliRunner

    from fixdrive_core.cli import app

    out, pics = tmp_path / "prompt.json", tmp_path / "pics"
    args = ["prompt", str(lawbreaker_record_path), "--spec", str(lawbreaker_spec_path), "-o", str(out), "--images", str(pics)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert data["law"] == "law38" and data["tools"] == [mudrive.tool_definition()]
    assert sum(p["type"] == "image_url" for p in data["messages"][1]["content"]) == 2
    assert sorted(p.name for p in pics.iterdir()) == ["near-miss-moment.png", "violation-moment.png"]
    text = CliRunner().invoke(app, [*args[:4], "-o", str(tmp_path / "t.json"), "--text-only"])
    assert text.exit_code == 0
    assert json.loads((tmp_path / "t.json").read_text())["text_only"] is True
    low = CliRunner().invoke(app, [*args[:4], "-o", str(tmp_path / "low.json"), "--image-detail", "low"])
    assert low.exit_code == 0
    data = json.loads((tmp_path / "low.json").read_text())
    assert data["token_estimate"]["images"] == 2 * 85
    assert {p["image_url"]["detail"] for p in data["messages"][1]["content"] if p["type"] == "image_url"} == {"low"}


def test_both_pictures_show_the_yellow_light_at_the_stop_line_when_the_moments_coincide(
    lawbreaker_record, lawbreaker_localised, lawbreaker_spec
):
    import numpy as np

    from fixdrive_core.render import COLOURS, RenderOptions

    _, trace = lawbreaker_localised
    law = localise(lawbreaker_spec, trace, delta=1.0, laws=["law38"]).laws[0]
    p = build_prompt(lawbreaker_record, law)
    opts = RenderOptions()
    for image in p.images:
        img = np.asarray(Image.open(io.BytesIO(image.png)).convert("RGB")).astype(int)
        ego = img[int(opts.metres_ahead * opts.px_per_m) - 12 :][:24, opts.view_px // 2 - 12 : opts.view_px // 2 + 12]
        assert (np.abs(ego - COLOURS["ego"]) <= 24).all(axis=-1).sum() > 50
        panel = img[: opts.view_px // 2, opts.view_px :]
        assert (np.abs(panel - COLOURS["yellow"]) <= 10).all(axis=-1).sum() > 400
        assert image.scene_index == law.violation.index


def test_a_property_without_a_statement_is_shown_by_its_formula(lawbreaker_record, law38):
    from dataclasses import replace

    own = replace(law38, law="my_rule", violation=replace(law38.violation, law="my_rule"))
    p = build_prompt(lawbreaker_record, own, formula="G(speed < 50)", text_only=True)
    assert "'my_rule'" in p.parts.rule and "G(speed < 50)" in p.parts.rule
    assert "G(speed < 50)" not in build_prompt(lawbreaker_record, law38, formula="G(speed < 50)", text_only=True).parts.rule


def test_inside_a_junction_the_distances_ahead_are_not_reported(lawbreaker_record, law38):
    from dataclasses import replace

    scene = lawbreaker_record.scenes[law38.violation.index]
    inside = replace(scene, road=replace(scene.road, in_junction=True, stop_line_ahead_m=0.0, junction_ahead_m=0.0))
    text = describe_scene(inside, label="violation moment")
    assert "inside the junction" in text and "stop line" not in text and "junction 0.0 m" not in text
