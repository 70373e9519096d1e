"""The multimodal prompt of FixDrive step 2: six text parts and two pictures.

The paper's parts (the FixDrive paper, arXiv 2502.08260, step 2; docs/fixdrive.md §3), in order:

1. **identity**: the model acts as a driver (and writes μDrive rules);
2. **weather**: one sentence on rain, fog, snow and visibility ("nothing noteworthy" when
   there is none and visibility is above 50 m);
3. **background**: how to read the pictures (colour code, labels, paths, dashboard);
4. **rule**: the broken property in plain English, from ``laws_en.json`` (written for this
   project; the sub-rule that broke is named and explained);
5. **sequence**: the time between the two pictures, and that the second shows the violation;
6. **default**: the ADS's current settings (``mudrive.APOLLO_9_DEFAULTS`` by default).

Then the two pictures (near-miss, violation) as PNG data URLs, and the task: call the
μDrive tool. ``text_only=True`` replaces the pictures by a description of the two moments
in words (the paper's RQ4 comparison). ``Prompt.token_estimate`` estimates the input size.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mudrive.parameters import APOLLO_9_DEFAULTS, PARAMETER_UNITS, PlannerParameters

from .errors import FixdriveInputError
from .laws import LawStatement, law_statement
from .localise import NEAR_MISS_RULES, LawMoments
from .render import RenderOptions, data_url, png_bytes, render_moment
from .scene import Agent, AgentType, LightColor, Record, Scene, TurnSignal
from .scene_facts import box_distance_m, describe_weather, light_ahead, longitudinal_accel_mps2, signed_text

__all__ = [
    "PromptParts",
    "PromptImage",
    "TokenEstimate",
    "Prompt",
    "build_prompt",
    "estimate_text_tokens",
    "image_tokens",
    "describe_scene",
    "DEFAULT_TOOL_NAME",
]

#: The tool the prompt asks the model to call when no tool definition is given.
DEFAULT_TOOL_NAME = "mudrive_program"


def _part_text(stmt: LawStatement, sub_rule: str | None) -> str | None:
    if sub_rule is None:
        return None
    if sub_rule in stmt.parts:
        return stmt.parts[sub_rule]
    # "law38_sub2_2" falls back to its parent "law38_sub2"
    parent = sub_rule
    while "_" in parent:
        parent = parent.rsplit("_", 1)[0]
        if parent in stmt.parts:
            return stmt.parts[parent]
    return None


# ------------------------------------------------------------------ token estimates


def estimate_text_tokens(text: str) -> int:
    """About four characters per token (OpenAI's rule of thumb for English text).

    An estimate for budgeting, not a tokenizer: real counts vary by model.
    """
    return math.ceil(len(text) / 4)


def image_tokens(width_px: int, height_px: int, detail: str = "high") -> int:
    """OpenAI's published image cost: 85 tokens at ``low`` detail; at ``high``, the image is
    fitted into 2048×2048, then its short side scaled to 768 px, and each 512-px tile
    costs 170 tokens on top of the 85."""
    if detail == "low":
        return 85
    w, h = float(width_px), float(height_px)
    scale = min(1.0, 2048.0 / max(w, h))
    w, h = w * scale, h * scale
    scale = min(1.0, 768.0 / min(w, h))
    w, h = w * scale, h * scale
    tiles = math.ceil(w / 512.0) * math.ceil(h / 512.0)
    return 85 + 170 * tiles


@dataclass(frozen=True, slots=True)
class TokenEstimate:
    text: int
    images: int
    tools: int

    @property
    def total(self) -> int:
        return self.text + self.images + self.tools

    def to_dict(self) -> dict[str, int]:
        return {"text": self.text, "images": self.images, "tools": self.tools, "total": self.total}


# ------------------------------------------------------------------ the prompt


@dataclass(frozen=True, slots=True)
class PromptParts:
    identity: str
    weather: str
    background: str
    rule: str
    sequence: str
    defaults: str
    task: str

    def to_dict(self) -> dict[str, str]:
        return {
            "identity": self.identity,
            "weather": self.weather,
            "background": self.background,
            "rule": self.rule,
            "sequence": self.sequence,
            "defaults": self.defaults,
            "task": self.task,
        }


@dataclass(frozen=True, slots=True)
class PromptImage:
    """One picture of the prompt (PNG bytes) and what it shows."""

    label: str  # "near-miss moment" | "violation moment"
    scene_index: int
    time_s: float
    width_px: int
    height_px: int
    png: bytes = field(repr=False)

    @property
    def data_url(self) -> str:
        return data_url(self.png)

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "scene_index": self.scene_index,
            "time_s": self.time_s,
            "width_px": self.width_px,
            "height_px": self.height_px,
            "bytes": len(self.png),
        }


@dataclass(frozen=True)
class Prompt:
    """A ready prompt. ``messages()`` builds fresh OpenAI chat messages every call."""

    law: str
    parts: PromptParts
    images: tuple[PromptImage, ...]
    moment_texts: tuple[str, ...]  # the text-only description of each moment
    text_only: bool
    tool_name: str
    image_detail: str
    token_estimate: TokenEstimate

    def messages(self) -> list[dict[str, Any]]:
        p = self.parts
        intro = "\n\n".join((p.weather, p.background, p.rule, p.sequence, p.defaults))
        content: list[dict[str, Any]] = [{"type": "text", "text": intro}]
        if self.text_only:
            content.append({"type": "text", "text": "\n\n".join(self.moment_texts)})
        else:
            for i, image in enumerate(self.images, start=1):
                content.append({"type": "text", "text": f"Image {i}: the {image.label} (t = {image.time_s:.2f} s)."})
                content.append({"type": "image_url", "image_url": {"url": image.data_url, "detail": self.image_detail}})
        content.append({"type": "text", "text": p.task})
        return [{"role": "system", "content": p.identity}, {"role": "user", "content": content}]

    def text(self) -> str:
        """Every text part in order (images replaced by their captions), for reading and hashing."""
        p = self.parts
        middle = (
            list(self.moment_texts)
            if self.text_only
            else [f"[image: the {im.label}, scene {im.scene_index}, t = {im.time_s:.2f} s]" for im in self.images]
        )
        return "\n\n".join([p.identity, p.weather, p.background, p.rule, p.sequence, p.defaults, *middle, p.task])

    @property
    def sha256(self) -> str:
        h = hashlib.sha256(self.text().encode("utf-8"))
        for im in self.images:
            h.update(im.png)
        return h.hexdigest()

    def to_dict(self, *, tools: list[dict[str, Any]] | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {
            "law": self.law,
            "text_only": self.text_only,
            "tool_name": self.tool_name,
            "parts": self.parts.to_dict(),
            "images": [im.to_dict() for im in self.images],
            "token_estimate": self.token_estimate.to_dict(),
            "sha256": self.sha256,
            "messages": self.messages(),
        }
        if tools is not None:
            out["tools"] = tools
            out["tool_choice"] = {"type": "function", "function": {"name": self.tool_name}}
        return out

    def write_json(self, path: str | Path, *, tools: list[dict[str, Any]] | None = None) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(tools=tools), indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
        return path


# ------------------------------------------------------------------ the parts

_IDENTITY = (
    "You are an experienced, careful driver and an expert in the planning module of autonomous "
    "driving systems. An autonomous vehicle (the ego) broke a traffic rule in the situation shown "
    "below. Think about how a good human driver would have acted, then write μDrive rules: small "
    "event-condition-action rules that adjust the ego's planner parameters while a situation "
    "holds, so that the ego obeys the rule the next time it meets this situation and still "
    "reaches its destination."
)

_BACKGROUND = (
    "How to read the images: each image is a bird's-eye view centred on the ego, turned so that "
    "the ego's heading points up (ahead is up, the ego's left is left); the faint grid lines are "
    "10 m apart and the scale bar shows 10 m. The ego is the solid blue box with a white outline "
    "and a white arrow, labelled EGO. Other road users are boxes: vehicles green, pedestrians "
    "yellow, cyclists blue (outlined, lighter than the ego), unknown objects purple; small ones "
    "are drawn as circles. Each box is labelled with its distance to the ego (outline to "
    "outline, in metres) and its speed (km/h); the white edge of a box is its front; a road "
    "user touching the ego is ringed in red and labelled CONTACT. Lines with "
    "dots in a road user's colour are its predicted path. Roads are grey with dashed lane "
    "markings, junctions lighter grey, stop lines thick white lines, crosswalks white stripes; "
    "features marked '(from record)' were measured by the vehicle ahead of it rather than taken "
    "from a map. The dashboard on the right shows which moment the image is, the time, the "
    "traffic light ahead (icon and colour) with the distance to its stop line and to the "
    "junction (or the stop sign ahead, drawn as a red octagon), the ego's speed, steering angle "
    "(positive = left), longitudinal acceleration (signed: negative while the ego slows down), gear and brake, "
    "turn signal, planned turn, lights, the weather, and the law being checked with its robustness (how far "
    "from being broken: at or below 0 means broken)."
)


def _weather_text(scene: Scene) -> str:
    w = scene.weather
    hour = scene.time_of_day_h
    night = hour < 7.0 or hour >= 20.0
    issues = []
    for name, value in (("rain", w.rain), ("fog", w.fog), ("snow", w.snow)):
        if value >= 0.05:
            strength = "heavy" if value >= 0.7 else "moderate" if value >= 0.3 else "light"
            issues.append(f"{strength} {name} ({value:.1f} on a 0-1 scale)")
    when = "night" if night else "daytime"
    if not issues and w.visibility_m > 50:
        return f"Weather: nothing noteworthy ({when}, no rain, fog or snow, visibility {w.visibility_m:.0f} m)."
    what = ", ".join(issues) if issues else "no precipitation"
    return f"Weather: {what}; visibility {w.visibility_m:.0f} m; {when}."


def _rule_text(law: str, sub_rule: str | None, formula: str | None) -> str:
    stmt = law_statement(law)
    if stmt is None:
        head = f"Rule: the ego must satisfy the property {law!r}."
        if formula:
            head += f" Formally (Signal Temporal Logic): {formula}"
        return head
    parts = [f"Rule ({stmt.article}, {stmt.title}): {stmt.text}", f"What is checked: {stmt.checks}"]
    part = _part_text(stmt, sub_rule)
    if part:
        parts.append(f"The part that was broken ({sub_rule}): {part}")
    if formula:
        parts.append(f"Formally (LawBreaker STL): {formula}")
    return "\n".join(parts)


def _sequence_text(moments: "LawMoments", record: Record, text_only: bool) -> str:
    what = "description" if text_only else "image"
    violation = moments.violation
    near = moments.shown_near_miss
    assert violation is not None
    v_t = record.scenes[violation.index].time_s
    if near is None or near.index == violation.index:
        why = "the rule went from comfortably satisfied to broken in one step"
        if moments.starts_within_delta:
            why = (
                f"robustness was already within {violation.threshold if near is None else near.threshold:g} of breaking "
                "the rule at the first moment of the drive and gave no earlier warning"
            )
        return (
            f"Sequence: the near-miss and the violation moment coincide at t = {v_t:.2f} s ({why}), so both "
            f"{what}s show that moment; the rule is broken there."
        )
    n_t = record.scenes[near.index].time_s
    if near.rule == "first":
        when = f"when the ego first came within {near.threshold:g} of breaking the rule"
    else:
        # the documented rule (localise.NEAR_MISS_RULES): the first sample says nothing here
        when = (
            f"robustness was already within {near.threshold:g} of breaking the rule at the start of the drive, so this "
            f"{what} shows instead {NEAR_MISS_RULES[near.rule].split('; shown instead: ')[-1]}"
        )
    return (
        f"Sequence: the first {what} shows the near-miss moment at t = {n_t:.2f} s, {when} (robustness "
        f"{signed_text(near.robustness)}). The second {what}, {v_t - n_t:.2f} s later at t = {v_t:.2f} s, shows the "
        f"violation moment: the rule is broken there (robustness {signed_text(violation.robustness)})."
    )


_PARAMETER_PHRASES: dict[str, str] = {
    "max_planning_speed_kmh": "maximum planning speed",
    "cruise_speed_kmh": "cruise speed",
    "follow_min_distance_m": "minimum following distance (the gap is the larger of this and speed × the follow time buffer)",
    "follow_time_buffer_s": "follow time buffer",
    "yield_distance_m": "yield distance to other vehicles",
    "overtake_min_distance_m": "minimum overtake distance",
    "obstacle_stop_distance_m": "stop distance to an obstacle",
    "dynamic_nudge_speed_ratio": "speed ratio when nudging past a moving obstacle (1 = no slow-down)",
    "static_nudge_speed_ratio": "speed ratio when nudging past a static obstacle",
    "traffic_light_stop_distance_m": "stop distance before a traffic light's stop line",
    "lon_start_buffer_m": "longitudinal buffer in front of obstacles",
    "lat_buffer_m": "lateral buffer to obstacles",
    "lon_end_buffer_m": "longitudinal buffer behind obstacles",
    "expected_speed_kmh": "expected speed override",
    "allow_lane_change_left": "lane changes to the left allowed",
    "allow_lane_change_right": "lane changes to the right allowed",
    "allow_lane_borrow": "borrowing a neighbouring lane allowed",
    "scenario_preparation_distance_m": "preparation distance before a stop sign or traffic-light scenario",
    "speed_reduction_ratio": "speed reduction ratio (0 = none)",
    "distance_expansion_ratio": "distance expansion ratio (0 = none)",
}


# what an unset (None) parameter means, where "off" would mislead
_NONE_TEXT = {"scenario_preparation_distance_m": "each scenario's own default"}


def _defaults_text(defaults: "PlannerParameters") -> str:
    lines = ["Default: the ADS's current planner settings are"]
    for name, value in defaults.to_dict().items():
        # a parameter added later without a phrase still reads well: its name without the unit
        phrase = _PARAMETER_PHRASES.get(name) or re.sub(r"_(kmh|m|s)$", "", name).replace("_", " ")
        unit = PARAMETER_UNITS.get(name, "")
        if value is None:
            shown = _NONE_TEXT.get(name, "off")
        elif isinstance(value, bool):
            shown = "yes" if value else "no"
        elif unit in ("km/h", "m", "s"):
            shown = f"{value:.4g} {unit}"
        else:
            shown = f"{value:.4g}"
        lines.append(f"- {phrase}: {shown}")
    return "\n".join(lines)


def _task_text(tool_name: str) -> str:
    return (
        f"Task: call the function {tool_name} exactly once with a μDrive program of one or more rules. "
        "Each rule has a name, one trigger, zero or more conditions, one or more actions and at most one "
        "exit event. Use only the events, conditions and actions the function's schema offers, with the "
        "units it states, and change as few settings as the situation needs. Do not explain the answer."
    )


# ------------------------------------------------------------------ moments in words


def _relative(scene: Scene, agent: Agent) -> tuple[float, float]:
    """(metres ahead, metres to the left) of the agent's centre in the ego frame."""
    ego = scene.ego.box
    dx, dy = agent.box.x_m - ego.x_m, agent.box.y_m - ego.y_m
    c, s = math.cos(ego.heading_rad), math.sin(ego.heading_rad)
    return dx * c + dy * s, -dx * s + dy * c


_TYPE_WORD = {
    AgentType.VEHICLE: "vehicle",
    AgentType.PEDESTRIAN: "pedestrian",
    AgentType.CYCLIST: "cyclist",
    AgentType.UNKNOWN: "unknown object",
}


def describe_scene(
    scene: Scene, *, label: str, max_agents: int = 12, range_m: float = 80.0, accel_mps2: float | None = None
) -> str:
    """The content of one picture in words: the text-only variant of the prompt.

    ``accel_mps2`` is the signed longitudinal acceleration (``scene_facts.longitudinal_accel_mps2``);
    without it the scene's magnitude is given as such.
    """
    ego = scene.ego
    lines = [f"The {label} (t = {scene.time_s:.2f} s):"]
    steer = ego.steering_deg
    side = "left" if steer > 0.5 else "right" if steer < -0.5 else "straight"
    sig = {TurnSignal.NONE: "off", TurnSignal.LEFT: "left", TurnSignal.RIGHT: "right", TurnSignal.HAZARD: "hazard"}
    lines.append(
        f"- ego: speed {ego.speed_mps * 3.6:.1f} km/h, "
        + (
            f"longitudinal acceleration {signed_text(accel_mps2, 2, plus=True)} m/s^2"
            if accel_mps2 is not None
            else f"acceleration magnitude {ego.accel_mps2:.2f} m/s^2"
        )
        + f", brake {ego.brake_pct:.0f} %, steering "
        f"{signed_text(steer, 1, plus=True)} degrees ({side}), turn signal {sig.get(ego.turn_signal, str(ego.turn_signal))}, "
        f"planned turn {ego.planned_turn.name.lower()}, "
        f"gear {'reverse' if ego.gear == 2 else 'drive' if ego.gear == 1 else ego.gear}"
    )
    tl = light_ahead(scene)
    if tl is None:
        lines.append("- traffic light ahead: none")
    else:
        colour = tl.color.name.lower() if tl.color in (LightColor.RED, LightColor.YELLOW, LightColor.GREEN) else "unknown/off"
        lines.append(f"- traffic light ahead: {colour}" + (" (blinking)" if tl.blink else ""))
    road = scene.road
    ahead = (
        ("stop line", road.stop_line_ahead_m),
        ("junction", road.junction_ahead_m),
        ("crosswalk", road.crosswalk_ahead_m),
        ("stop sign", road.stop_sign_ahead_m),
    )
    if road.in_junction:
        # inside, the stop line and the junction entrance are behind the ego
        lines.append("- the ego is inside the junction")
        ahead = ahead[2:]
    for name, value in ahead:
        if value is not None and math.isfinite(value) and value < range_m:
            lines.append(f"- {name} {value:.1f} m ahead")
    lines.append(f"- weather: {describe_weather(scene)}")
    near = []
    for agent in scene.agents:
        dist = agent.distance_to_ego_m if agent.distance_to_ego_m is not None else box_distance_m(agent.box, ego.box)
        if dist <= range_m:
            near.append((dist, agent))
    near.sort(key=lambda p: p[0])
    if not near:
        lines.append(f"- no other road users within {range_m:.0f} m")
    for dist, agent in near[:max_agents]:
        fwd, left = _relative(scene, agent)
        where = f"{abs(fwd):.1f} m {'ahead' if fwd >= 0 else 'behind'}, {abs(left):.1f} m to the {'left' if left >= 0 else 'right'}"
        rel_heading = math.degrees((agent.box.heading_rad - ego.box.heading_rad + math.pi) % (2 * math.pi) - math.pi)
        motion = "static" if agent.is_static or agent.speed_mps < 0.1 else f"{agent.speed_mps * 3.6:.0f} km/h, heading {rel_heading:+.0f} degrees relative to the ego"
        lines.append(f"- {_TYPE_WORD.get(agent.type, 'object')} {agent.id}: {where}, {dist:.1f} m away (outline to outline), {motion}")
    if len(near) > max_agents:
        lines.append(f"- and {len(near) - max_agents} more road users further away")
    return "\n".join(lines)


# ------------------------------------------------------------------ build


def build_prompt(
    record: Record,
    moments: "LawMoments",
    *,
    defaults: "PlannerParameters | None" = None,
    text_only: bool = False,
    tool_name: str | None = None,
    tools: list[dict[str, Any]] | None = None,
    include_formula: bool = False,
    formula: str | None = None,
    image_detail: str = "high",
    render_options: "RenderOptions | None" = None,
) -> Prompt:
    """Build the prompt for one broken law of ``record``.

    ``moments`` is that law's entry of a ``Localisation`` (it must have a violation moment;
    a missing near-miss moment, or one equal to the violation, is said in the sequence part).
    ``tools`` (the function definitions the request will carry) only feeds the token
    estimate and the tool name; ``formula`` (the law's STL text) is added to the rule part
    when ``include_formula`` is true, and always for a property ``laws_en.json`` does not state.
    """
    if moments.violation is None:
        raise FixdriveInputError(
            f"law {moments.law!r} is not violated on this record: there is nothing to repair",
            hint="localise the record first and pick a law from Localisation.broken",
        )
    if image_detail not in ("high", "low", "auto"):
        raise FixdriveInputError(f"image_detail must be 'high', 'low' or 'auto', got {image_detail!r}")
    n = len(record.scenes)
    for m in (moments.near_miss, moments.violation):
        if m is not None and not 0 <= m.index < n:
            raise FixdriveInputError(f"the {m.kind} moment (index {m.index}) is outside the record's {n} scenes")
    if defaults is None:
        defaults = APOLLO_9_DEFAULTS
    if tool_name is None:
        tool_name = tools[0]["function"]["name"] if tools else DEFAULT_TOOL_NAME
    violation = moments.violation
    shown_near = moments.shown_near_miss  # the documented near-miss rule (localise.NEAR_MISS_RULES)
    near = shown_near if shown_near is not None else violation
    shown = (("near-miss moment", near), ("violation moment", violation))
    vscene = record.scenes[violation.index]

    parts = PromptParts(
        identity=_IDENTITY,
        weather=_weather_text(vscene),
        background=_BACKGROUND if not text_only else _BACKGROUND_TEXT,
        # a property without an English statement is shown by its formula
        rule=_rule_text(
            moments.law, violation.sub_rule, formula if include_formula or law_statement(moments.law) is None else None
        ),
        sequence=_sequence_text(moments, record, text_only),
        defaults=_defaults_text(defaults),
        task=_task_text(tool_name),
    )
    texts = tuple(
        describe_scene(record.scenes[m.index], label=label, accel_mps2=longitudinal_accel_mps2(record, m.index)) for label, m in shown
    )
    images: list[PromptImage] = []
    if not text_only:
        for label, m in shown:
            img = render_moment(record, m.index, moment=label, law=moments.law, robustness=m.robustness, options=render_options)
            images.append(PromptImage(label, m.index, record.scenes[m.index].time_s, img.width, img.height, png_bytes(img)))
    text_tokens = sum(
        estimate_text_tokens(t) for t in (*parts.to_dict().values(), *(texts if text_only else ()))
    )
    image_total = sum(image_tokens(im.width_px, im.height_px, "high" if image_detail == "auto" else image_detail) for im in images)
    tool_tokens = estimate_text_tokens(json.dumps(tools)) if tools else 0
    return Prompt(
        law=moments.law,
        parts=parts,
        images=tuple(images),
        moment_texts=texts,
        text_only=text_only,
        tool_name=tool_name,
        image_detail=image_detail,
        token_estimate=TokenEstimate(text=text_tokens, images=image_total, tools=tool_tokens),
    )


_BACKGROUND_TEXT = (
    "How to read the descriptions: each moment lists the ego's state (speed, longitudinal acceleration "
    "(negative while slowing down), "
    "steering angle with positive = left, turn signal, planned turn, gear), the traffic light ahead, the "
    "distances to the stop line, junction, crosswalk and stop sign ahead, the weather, and every "
    "other road user nearby: its type, where it is relative to the ego (metres ahead or behind, "
    "metres to the left or right), its distance to the ego (outline to outline) and its speed "
    "and heading relative to the ego."
)
