"""Compile a μDrive program to the ``once.txt`` format of the μDrive Apollo fork (docs/mudrive.md §5).

The format, as read by ``UserIntercation::Read_real``
(AnonymouName/PlanGuard ``planning/planning_base/common/user_intercation.cc``)::

    [v_f_disL(10)&trafficlight_color(3)]{
    real:obstacle:Dynamic_Obstacle_Follow_distance=10
    }

A header is a conjunction of atoms ``key(value)``: a key ending in ``L`` means sensed <=
value, ``H`` sensed >= value, otherwise equality. ``[always:]`` puts an unconditional rule
into the always-rule list. The body writes ``real:<category>:<param>=<value>`` lines.
Every rule of the program becomes one block, in program order. The catalogue gives each
event, condition and action its atom or lines and the value format (``as_written``: the
number as the program writes it; speeds become m/s through ``mudrive.parameters.kmh_to_mps``).

The backend is level-triggered and has no names, no negation, no ``until`` and no edges
(PlanGuard's ``UserIntercation::Update_real``), so the compiler **refuses**, with one located diagnostic per problem:

* ``until`` (the backend cannot latch a rule);
* a command event trigger (``stopping``, ...: a one-tick user command has no sensed key);
* a negation with no exact complement: ``!is_jam(true)`` compiles to ``is_jam(0)``, but
  ``!front_vehicle_closer_than(10)`` would need ``v_f_dis > 10`` and the backend's ``H`` is
  ``>=``; ``!is_traffic_light(red)`` has no single-atom complement;
* names with no backend key (``obstacle_distance_leq``, ``all_change_lane``, ...);
* values <= 0 written from a parameter: the backend reads 0 as "unset" and keeps its
  baseline (``UserIntercation::Get_value``: ``real > 0 ? real : ...``), so ``cruise_speed(0)`` would silently do nothing (use ``stop``);
* two keyed rules whose headers end in the same atom: the backend keys rules by their last
  atom and the later one would silently replace the earlier (``UserIntercation::Read_real``'s
  ``std::map``).

An edge trigger (``entering_junction``) compiles to its level atom (``is_intercation(1)``):
without ``until`` a μDrive rule is active while the trigger's state holds (docs/interpreter.md §3),
which is what the backend does. The compiler warns when rules conflict, because the backend
resolves conflicts in its own order (always-rules first, then keyed rules by key), not by
program order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from . import ast
from .catalogue import BackendAtom, Catalogue, default_catalogue
from .checker import bind, diagnose, operand_value
from .errors import Diagnostic, MudriveCheckError, MudriveCompileError
from .parameters import kmh_to_mps

__all__ = ["compile_apollo", "ApolloProgram"]


@dataclass(frozen=True)
class ApolloProgram:
    """The ``once.txt`` text (no trailing newline, like the AgentSpec plans) and any warnings."""

    text: str
    warnings: tuple[Diagnostic, ...] = ()


def _number_text(value: Any, fmt: str) -> str:
    if fmt == "as_written":
        return repr(value)
    if fmt == "float":
        return repr(float(value))
    if fmt == "kmh_to_mps":
        return repr(kmh_to_mps(value))
    if fmt == "kmh_to_mps_2dp":
        return f"{kmh_to_mps(value):.2f}"
    if fmt == "bool01":
        return "1" if value else "0"
    if fmt == "bool_float":
        return "1.0" if value else "0.0"
    raise ValueError(f"unknown backend format {fmt!r}")  # pragma: no cover - the catalogue model forbids it


_SUFFIX = {"<=": "L", ">=": "H", "==": ""}


def _atom_text(cat: Catalogue, atom: BackendAtom, values: dict[str, Any], flip_bool: bool = False) -> str:
    value = operand_value(atom.operand, values)
    if atom.format == "code":
        sensed = next((s for s in cat.sensed if s.backend_key == atom.key), None)
        codes = sensed.backend_codes if sensed is not None else {}
        text = str(codes[value])
    else:
        if flip_bool:
            value = not value
        text = _number_text(value, atom.format)
    return f"{atom.key}{_SUFFIX[atom.comparison]}({text})"


def compile_apollo(program: ast.Program, *, catalogue: Catalogue | None = None) -> ApolloProgram:
    """Compile ``program`` to ``once.txt`` text; raise ``MudriveCompileError`` listing what cannot be expressed.

    The program must pass ``mudrive.check`` first (``MudriveCheckError`` otherwise).
    """
    cat = catalogue or default_catalogue()
    diagnostics = diagnose(program, catalogue=cat)
    if any(d.severity == "error" for d in diagnostics):
        raise MudriveCheckError(diagnostics)
    problems: list[Diagnostic] = []
    blocks: list[str] = []
    last_atoms: dict[str, int] = {}

    def refuse(message: str, span: Any, hint: str | None = None) -> None:
        problems.append(Diagnostic(message, span, "backend", hint=hint))

    for index, rule in enumerate(program.rules):
        label = f"rule {index + 1} ({rule.name!r})"
        atoms: list[str] = []
        if rule.until is not None:
            refuse(
                f"{label}: 'until' cannot be compiled: the Apollo backend re-evaluates every rule each cycle and cannot latch",
                rule.until.span,
                hint="drop 'until' to get a rule that is active while its trigger and conditions hold",
            )
        if isinstance(rule.trigger, ast.Event):
            espec = cat.event(rule.trigger.name)
            assert espec is not None  # checked
            if espec.backend is None or (espec.backend.atom is None and espec.backend.header is None):
                refuse(
                    f"{label}: trigger {rule.trigger.name!r} is a {espec.cls} event with no backend form",
                    rule.trigger.span,
                    hint="the backend only senses state; use 'always' with conditions",
                )
            elif espec.backend.atom is not None:
                atoms.append(_atom_text(cat, espec.backend.atom, bind(espec, rule.trigger)))
        for cond in rule.conditions:
            cspec = cat.condition(cond.name)
            assert cspec is not None
            if cspec.backend is None:
                refuse(f"{label}: condition {cond.name!r} has no backend key", cond.span)
                continue
            atom = cspec.backend
            if cond.negated:
                exact = atom.comparison == "==" and atom.format == "bool01"
                if not exact:
                    why = (
                        "the backend's H atom is >=, so the complement of <= is not exact"
                        if atom.comparison in ("<=", ">=")
                        else "an enum value has no single-atom complement"
                    )
                    refuse(f"{label}: !{cond.name} has no exact complement in the backend: {why}", cond.span)
                    continue
            atoms.append(_atom_text(cat, atom, bind(cspec, cond), flip_bool=cond.negated))
        lines: list[str] = []
        for action in rule.actions:
            aspec = cat.action(action.name)
            assert aspec is not None
            if aspec.backend is None:
                refuse(f"{label}: action {action.name!r} has no backend key", action.span)
                continue
            values = bind(aspec, action)
            for line in aspec.backend.lines:
                key = line.key.format(**values)
                if line.value.const is not None:
                    lines.append(f"{key}={line.value.const}")
                    continue
                value = operand_value(line.value, values)
                if line.format == "code":
                    lines.append(f"{key}={aspec.backend.codes[value]}")
                    continue
                if isinstance(value, bool) and not value or not isinstance(value, bool) and value <= 0:
                    refuse(
                        f"{label}: {action.name} writes {key}={_number_text(value, line.format)}, which the backend reads as 'unset'",
                        action.span,
                        hint="the backend ignores values <= 0 and keeps its baseline; use stop to halt",
                    )
                    continue
                lines.append(f"{key}={_number_text(value, line.format)}")
        header = "&".join(atoms) if atoms else "always:"
        if atoms:
            last = atoms[-1]
            if last in last_atoms:
                refuse(
                    f"{label}: its header ends in {last}, like rule {last_atoms[last] + 1}'s; "
                    "the backend keys rules by their last atom and would drop the earlier rule",
                    rule.span,
                    hint="reorder this rule's conditions so that its last condition differs, or merge the two rules",
                )
            last_atoms[last] = index
        blocks.append(f"[{header}]{{\n" + "".join(f"{ln}\n" for ln in lines) + "}")
    if problems:
        raise MudriveCompileError([p.with_source(program.source_name, program.source_text) for p in problems])
    warnings = tuple(
        Diagnostic(
            d.message + " (the backend applies always-rules first, then the others by header, not in program order)",
            d.location,
            d.code,
            "warning",
            d.expected,
            d.hint,
            d.source_name,
            d.source_text,
        )
        if d.code == "conflict"
        else d
        for d in diagnostics
    )
    return ApolloProgram("\n".join(blocks), warnings)
