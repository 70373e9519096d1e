"""The grammar and parser: every published program parses; format and parse are inverses."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given
from lark import Lark

import mudrive
from mudrive import ast
from mudrive.parser import grammar_text
from mudrive.strategies import programs, syntax_programs

FIXDRIVE_PAPER_ONE_LINE = (
    'rule "Yield in junction" trigger entering_junction condition obstacle_distance_leq(10) '
    "then follow_dist(10) yield_dist(15) until exiting_junction end"
)


def test_grammar_has_no_conflicts() -> None:
    # strict=True turns LALR conflicts and colliding terminals into errors.
    Lark(grammar_text(), parser="lalr", propagate_positions=True, maybe_placeholders=True, strict=True)


def test_repository_grammar_is_the_one_loaded(repo_root: Path) -> None:
    assert grammar_text() == (repo_root / "grammars" / "mudrive.lark").read_text(encoding="utf-8")


def test_s1_repair_parses_to_the_expected_tree(reference_programs: dict[str, str]) -> None:
    program = mudrive.parse(reference_programs["fixdrive_s1_repair.mud"])
    assert [r.name for r in program.rules] == ["S1 rule1", "S1 rule2"]
    first = program.rules[0]
    assert isinstance(first.trigger, ast.Always)
    assert first.conditions == (ast.Condition(name="front_vehicle_closer_than", args=(ast.Number(value=10),)),)
    assert [a.name for a in first.actions] == [
        "follow_dist",
        "yield_dist",
        "overtake_dist",
        "dynamic_obstacle_stop_dist",
        "dynamic_obstacle_decrease_ratio",
    ]
    assert program.rules[1].conditions[0].args == (ast.Word(value="red"),)


@pytest.mark.parametrize("name", ["fixdrive_s1_repair.mud", "udriver_rules.md", "udriver_rules_v1.md"])
def test_every_public_program_parses_formats_and_round_trips(reference_programs: dict[str, str], name: str) -> None:
    program = mudrive.parse(reference_programs[name], source_name=name)
    text = mudrive.format(program)
    assert mudrive.parse(text) == program
    assert mudrive.format(mudrive.parse(text)) == text  # the canonical form is a fixed point
    assert mudrive.from_json(mudrive.to_json(program)) == mudrive.normalize(program)


def test_rule_md_counts(reference_programs: dict[str, str]) -> None:
    assert len(mudrive.parse(reference_programs["udriver_rules.md"]).rules) == 11
    assert len(mudrive.parse(reference_programs["udriver_rules_v1.md"]).rules) == 9


def test_v1_features_percent_comment_negated_exit_and_abbreviated_enum(reference_programs: dict[str, str]) -> None:
    rules = mudrive.parse(reference_programs["udriver_rules_v1.md"]).rules
    by_name = {r.name: r for r in rules}
    assert by_name["Speed management in rainy"].actions[0].args == (ast.Number(value=0.5),)
    assert by_name["Speed management in rainy"].until == ast.Until(name="is_raining", negated=True)
    assert by_name["Change lane"].conditions[0].negated
    assert by_name["Change lane"].actions[0].args == (ast.Word(value="r"), ast.Number(value=1))
    assert by_name["Stop"].conditions == ()


def test_one_line_rule_from_the_fixdrive_paper() -> None:
    program = mudrive.parse(FIXDRIVE_PAPER_ONE_LINE)
    assert mudrive.check(program) == ()
    rule = program.rules[0]
    assert rule.trigger == ast.Event(name="entering_junction")
    assert rule.until == ast.Until(name="exiting_junction")
    assert len(rule.actions) == 2


def test_layout_comments_and_spaces_before_parentheses() -> None:
    text = """
    // a comment
    rule 'single quoted' trigger always   # another
    condition end_dist (3) until_x rule_1()
    then follow_dist (10) then_x
    end
    """
    rule = mudrive.parse(text).rules[0]
    assert rule.name == "single quoted"
    # identifiers that start with a keyword stay identifiers (docs/mudrive.md §1)
    assert [c.name for c in rule.conditions] == ["end_dist", "until_x", "rule_1"]
    assert rule.conditions[2].args == ()  # rule_1() is the bare call rule_1
    assert [a.name for a in rule.actions] == ["follow_dist", "then_x"]


def test_numbers_percent_booleans_strings() -> None:
    rule = mudrive.parse('rule "n" trigger always then f(-2, 2.50, 7%, .5, 1e3, true, False, "a \\"q\\"") end').rules[0]
    values = [a.value for a in rule.actions[0].args]
    assert values == [-2, 2.5, 0.07, 0.5, 1000.0, True, False, 'a "q"']
    assert isinstance(values[0], int) and isinstance(values[1], float)


def test_spans_are_kept_but_not_compared() -> None:
    a = mudrive.parse('rule "x" trigger always then stop end')
    b = mudrive.parse('\n\n   rule "x"\ntrigger always\nthen\n stop\nend')
    assert a == b and hash(a) == hash(b)
    assert a.rules[0].actions[0].span.column == 30
    assert b.rules[0].actions[0].span.line == 6
    assert "span" not in ast.Program.model_json_schema()["properties"]


def test_generic_pydantic_dump_round_trips() -> None:
    program = mudrive.parse(FIXDRIVE_PAPER_ONE_LINE)
    assert ast.Program.model_validate(program.model_dump()) == program
    assert ast.Program.model_validate_json(program.model_dump_json()) == program


def test_nodes_are_frozen_and_strict() -> None:
    node = ast.Number(value=1)
    with pytest.raises(Exception):
        node.value = 2  # type: ignore[misc]
    with pytest.raises(Exception):
        ast.Number(value=1, unit="m")  # type: ignore[call-arg]
    with pytest.raises(Exception):
        ast.Number(value=float("nan"))
    with pytest.raises(Exception):
        ast.Action(name="end")
    with pytest.raises(Exception):
        ast.Rule(name="r", trigger=ast.Always(), actions=())


@given(syntax_programs())
def test_parse_format_round_trip_on_any_program(program: ast.Program) -> None:
    assert mudrive.parse(mudrive.format(program)) == program


@given(programs(aliases=True))
def test_parse_format_round_trip_on_catalogue_programs(program: ast.Program) -> None:
    text = mudrive.format(program)
    assert mudrive.parse(text) == program
    mudrive.check(mudrive.parse(text))  # generated programs are valid


def test_public_verbs_survive_importing_every_submodule() -> None:
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(mudrive.__path__):
        importlib.import_module(f"mudrive.{info.name}")
    for verb in ("parse", "format", "check", "diagnose", "normalize"):
        assert callable(getattr(mudrive, verb)), verb


def test_import_is_silent_and_builds_nothing() -> None:
    import subprocess
    import sys

    code = (
        "import sys, mudrive; "
        "print(','.join(m for m in ('lark', 'pydantic', 'hypothesis', 'jsonschema') if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == "" and proc.stderr == ""


def test_comments_are_found_outside_strings() -> None:
    from mudrive.parser import comments

    text = "rule \"a # not a comment\" trigger always # one\nthen stop // two\nend"
    assert comments(text) == ["# one", "// two"]
    assert mudrive.parse(text).rules[0].name == "a # not a comment"
