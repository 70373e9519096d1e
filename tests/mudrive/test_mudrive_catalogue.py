"""The catalogue data file: complete, consistent with the planner-parameter contract and Apollo 9.0."""

from __future__ import annotations

import dataclasses
import json

import pytest

from mudrive import catalogue as catalogue_module
from mudrive.catalogue import default_catalogue, load_catalogue
from mudrive.errors import MudriveCatalogueError
from mudrive.parameters import APOLLO_9_DEFAULTS, Manoeuvre, PlannerParameters, mps_to_kmh


def test_aliases_seen_in_the_wild_resolve_to_one_record() -> None:
    cat = default_catalogue()
    # docs/mudrive.md §2
    assert cat.action("obstacle_stop_dist") is cat.action("dynamic_obstacle_stop_dist") is cat.action("stop_dist")
    assert cat.action("obstacle_decrease_ratio") is cat.action("dynamic_obstacle_decrease_ratio")
    assert cat.condition("is_traffic_light") is cat.condition("traffic_light_color")
    color = cat.condition("is_traffic_light").params[0]
    assert set(color.enum) == {"green", "yellow", "red", "black"}
    assert cat.action("change_lane").params[0].resolve_enum("r") == "right"


def test_every_action_names_a_planner_field_or_a_manoeuvre() -> None:
    fields = {f.name for f in dataclasses.fields(PlannerParameters)}
    for spec in default_catalogue().actions:
        assert spec.fields_set() or spec.requests is not None, spec.name
        assert set(spec.fields_set()) <= fields, spec.name
        if spec.requests is not None:
            assert isinstance(spec.requests.manoeuvre, Manoeuvre)


def test_every_manoeuvre_is_requested_by_some_action() -> None:
    requested = {s.requests.manoeuvre for s in default_catalogue().actions if s.requests is not None}
    assert requested == set(Manoeuvre)


def _as_field_unit(value, unit: str, field: str):
    if value is None or isinstance(value, bool):
        return value
    return mps_to_kmh(value) if unit == "m/s" and field.endswith("_kmh") else value


def test_apollo_defaults_match_the_planner_parameter_defaults() -> None:
    # The catalogue documents Apollo 9.0's value; PlannerParameters is what the planner starts from.
    for spec in default_catalogue().actions:
        if spec.apollo is None:
            continue
        for field in spec.fields_set():
            expected = _as_field_unit(spec.apollo.default, spec.apollo.default_unit, field)
            actual = getattr(APOLLO_9_DEFAULTS, field)
            assert actual == pytest.approx(expected), (spec.name, field)


def test_headline_apollo_defaults() -> None:
    cat = default_catalogue()
    assert cat.action("max_plan_speed").apollo.default == 20.0  # 72 km/h
    assert APOLLO_9_DEFAULTS.max_planning_speed_kmh == 72.0
    assert cat.action("cruise_speed").apollo.default == 11.18
    assert cat.action("follow_dist").apollo.default == 3.0
    assert cat.action("yield_dist").apollo.default == 5.0
    assert cat.action("overtake_dist").apollo.default == 10.0
    assert cat.action("stop_dist").apollo.default == 6.0
    assert cat.action("traffic_light_stop_dist").apollo.default == 1.0


def test_units_follow_the_language_convention() -> None:
    cat = default_catalogue()
    for spec in (*cat.conditions, *cat.actions):
        for p in spec.params:
            if p.name.endswith("_kmh"):
                assert p.unit == "km/h"
            if p.name.endswith("_m"):
                assert p.unit == "m"
            if p.unit == "ratio":
                assert (p.min, p.max) == (0, 1)


def test_conditions_read_declared_sensed_variables_with_a_comparison() -> None:
    cat = default_catalogue()
    for spec in cat.conditions:
        assert cat.sensed_variable(spec.sensed.sensed) is not None, spec.name
        assert spec.sensed.comparison in ("<=", ">=", "==")


def _mutated(tmp_path, mutate):
    data = json.loads(catalogue_module.resources.files("mudrive").joinpath("catalogue.json").read_text())
    mutate(data)
    path = tmp_path / "cat.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d["actions"][0]["aliases"].append(d["actions"][1]["name"]), "defined twice"),
        (lambda d: d["actions"][0]["sets"][0].update(parameter="no_such_field_m"), "PlannerParameters does not have"),
        (lambda d: d["conditions"][0]["sensed"].update(sensed="nowhere"), "undeclared sensed variable"),
        (lambda d: d["actions"][0]["params"][0].pop("max"), "needs a min and a max"),
        (lambda d: d["actions"][0]["params"][0].update(unit="furlong"), "unit"),
        (lambda d: d["actions"][0]["params"][0].update(name="negated"), "reserved"),
        (lambda d: d["events"][2]["params"].append(d["actions"][0]["params"][0]), "events take none"),
        (lambda d: d["actions"][0].update(sets=[], requests=None), "neither a PlannerParameters field nor a Manoeuvre"),
    ],
)
def test_a_broken_catalogue_is_rejected_with_the_reason(tmp_path, mutate, message) -> None:
    with pytest.raises(MudriveCatalogueError, match=message):
        load_catalogue(_mutated(tmp_path, mutate))
