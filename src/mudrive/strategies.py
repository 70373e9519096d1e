"""Hypothesis strategies for μDrive programs (public: reuse them in your own tests).

* ``programs()``: programs that pass ``mudrive.check`` against the catalogue (canonical names
  and enum values unless ``aliases=True``), with arguments spread over each parameter's range;
* ``syntax_programs()``: any program the grammar can express (arbitrary names and
  arguments), for parser/formatter properties;
* ``rules()``, ``calls(kind)``, ``args(param)`` are the building blocks.

Example::

    from hypothesis import given
    from mudrive.strategies import programs

    @given(programs())
    def test_my_planner_accepts_every_program(program): ...

Importing this module imports Hypothesis; ``import mudrive`` does not.
"""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st

from . import ast
from .catalogue import Catalogue, ParamSpec, default_catalogue

__all__ = ["programs", "rules", "calls", "args", "syntax_programs", "rule_names"]

_RESERVED_WORDS = ast.KEYWORDS | {"true", "false", "True", "False"}

rule_names = st.text(
    alphabet=st.characters(blacklist_categories=("Cs",)),
    max_size=40,
)


def args(param: ParamSpec, *, aliases: bool = False) -> st.SearchStrategy[Any]:
    """Valid argument nodes for ``param`` (numbers inside the inclusive range)."""
    if param.type == "bool":
        return st.booleans().map(lambda b: ast.Bool(value=b))
    if param.type == "enum":
        values = list(param.enum or ())
        if aliases:
            values += list(param.enum_aliases)
        return st.sampled_from(values).map(lambda w: ast.Word(value=w))
    assert param.min is not None and param.max is not None
    lo, hi = param.min, param.max
    ints = st.integers(int(-(-lo // 1)), int(hi // 1))
    if param.type == "integer":
        return ints.map(lambda v: ast.Number(value=v))
    floats = st.floats(lo, hi, allow_nan=False, allow_infinity=False).map(lambda v: ast.Number(value=v))
    return st.one_of(ints.map(lambda v: ast.Number(value=v)), floats)


def _name_for(spec: Any, aliases: bool) -> st.SearchStrategy[str]:
    return st.sampled_from([spec.name, *spec.aliases]) if aliases else st.just(spec.name)


def calls(kind: str, *, catalogue: Catalogue | None = None, aliases: bool = False, negatable_only: bool = False) -> st.SearchStrategy[Any]:
    """Valid ``Event``/``Condition``/``Action``/``Until`` nodes (kind = "event", "condition", "action", "until")."""
    cat = catalogue or default_catalogue()
    node_type = {"event": ast.Event, "condition": ast.Condition, "action": ast.Action, "until": ast.Until}[kind]
    table = cat.specs("event" if kind in ("event", "until") else kind)  # type: ignore[arg-type]
    if kind in ("event", "until"):
        table = tuple(s for s in table if s.name != "always")
    if negatable_only:
        table = tuple(s for s in table if getattr(s, "negatable", True))

    @st.composite
    def build(draw: st.DrawFn) -> Any:
        spec = draw(st.sampled_from(table))
        name = draw(_name_for(spec, aliases))
        values = tuple(draw(args(p, aliases=aliases)) for p in spec.params)
        extra: dict[str, Any] = {}
        if kind == "condition":
            extra["negated"] = draw(st.booleans())
        if kind == "until":
            extra["negated"] = getattr(spec, "negatable", False) and draw(st.booleans())
        return node_type(name=name, args=values, **extra)

    return build()


def rules(*, catalogue: Catalogue | None = None, aliases: bool = False) -> st.SearchStrategy[ast.Rule]:
    cat = catalogue or default_catalogue()
    trigger = st.one_of(st.just(ast.Always()), calls("event", catalogue=cat, aliases=aliases))
    return st.builds(
        ast.Rule,
        name=rule_names,
        trigger=trigger,
        conditions=st.lists(calls("condition", catalogue=cat, aliases=aliases), max_size=3).map(tuple),
        actions=st.lists(calls("action", catalogue=cat, aliases=aliases), min_size=1, max_size=4).map(tuple),
        until=st.none() | calls("until", catalogue=cat, aliases=aliases),
    )


def programs(*, catalogue: Catalogue | None = None, aliases: bool = False, max_rules: int = 4) -> st.SearchStrategy[ast.Program]:
    """Programs that pass ``mudrive.check`` (they may earn warnings: conflicts, dead rules)."""
    return st.lists(rules(catalogue=catalogue, aliases=aliases), min_size=1, max_size=max_rules).map(
        lambda rs: ast.Program(rules=tuple(rs))
    )


# ----------------------------------------------------------------------------- syntax only

_identifiers = st.from_regex(r"\A[A-Za-z_][A-Za-z0-9_\-]{0,12}\Z").filter(lambda s: s not in _RESERVED_WORDS)
_any_arg = st.one_of(
    st.integers(-(10**12), 10**12).map(lambda v: ast.Number(value=v)),
    st.floats(allow_nan=False, allow_infinity=False).map(lambda v: ast.Number(value=v)),
    st.booleans().map(lambda v: ast.Bool(value=v)),
    _identifiers.map(lambda v: ast.Word(value=v)),
    rule_names.map(lambda v: ast.String(value=v)),
)
_call_names = st.from_regex(r"\A[A-Za-z_][A-Za-z0-9_\-]{0,12}\Z").filter(lambda s: s not in ast.KEYWORDS)
_arg_tuples = st.lists(_any_arg, max_size=3).map(tuple)


def syntax_programs(max_rules: int = 3) -> st.SearchStrategy[ast.Program]:
    """Any program the grammar can express; names need not be in the catalogue."""
    rule = st.builds(
        ast.Rule,
        name=rule_names,
        trigger=st.one_of(st.just(ast.Always()), st.builds(ast.Event, name=_call_names, args=_arg_tuples)),
        conditions=st.lists(
            st.builds(ast.Condition, name=_call_names, args=_arg_tuples, negated=st.booleans()), max_size=3
        ).map(tuple),
        actions=st.lists(st.builds(ast.Action, name=_call_names, args=_arg_tuples), min_size=1, max_size=3).map(tuple),
        until=st.none() | st.builds(ast.Until, name=_call_names, args=_arg_tuples, negated=st.booleans()),
    )
    return st.lists(rule, min_size=1, max_size=max_rules).map(lambda rs: ast.Program(rules=tuple(rs)))
