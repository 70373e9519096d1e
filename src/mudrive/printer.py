"""``mudrive.ast`` -> canonical μDrive text: the round-trip partner of ``mudrive.parser``.

The canonical layout is the one of wkyml/UDriver ``Rule.md``: one clause keyword per line,
its items indented by two spaces, one blank line between rules, calls without arguments
written bare (``stop``), arguments separated by ``", "``. Numbers print as Python's
``repr`` (shortest text that reads back to the same double; ints stay ints), so
``parse(format_program(p)) == p`` for every program (a Hypothesis property in the tests).
Names and enum words are printed as written: aliases are resolved by ``mudrive.check``'s
``normalize``, not by the formatter, so formatting never changes meaning.
"""

from __future__ import annotations

from . import ast

__all__ = ["format_program", "format_rule", "format_call", "format_arg", "quote_string"]

INDENT = "  "


def quote_string(value: str) -> str:
    """Double-quoted string literal that the grammar reads back to ``value``."""
    escaped = (
        value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t").replace("\r", "\\r")
    )
    return f'"{escaped}"'


def format_arg(arg: ast.Number | ast.Bool | ast.Word | ast.String) -> str:
    if isinstance(arg, ast.Bool):
        return "true" if arg.value else "false"
    if isinstance(arg, ast.Number):
        return repr(arg.value)
    if isinstance(arg, ast.Word):
        return arg.value
    return quote_string(arg.value)


def format_call(call: ast.Call) -> str:
    negated = getattr(call, "negated", False)
    prefix = "!" if negated else ""
    if not call.args:
        return f"{prefix}{call.name}"
    return f"{prefix}{call.name}({', '.join(format_arg(a) for a in call.args)})"


def format_rule(rule: ast.Rule) -> str:
    lines = [f"rule {quote_string(rule.name)}", "trigger"]
    lines.append(INDENT + ("always" if isinstance(rule.trigger, ast.Always) else format_call(rule.trigger)))
    if rule.conditions:
        lines.append("condition")
        lines.extend(INDENT + format_call(c) for c in rule.conditions)
    lines.append("then")
    lines.extend(INDENT + format_call(a) for a in rule.actions)
    if rule.until is not None:
        lines.append("until")
        lines.append(INDENT + format_call(rule.until))
    lines.append("end")
    return "\n".join(lines)


def format_program(program: ast.Program) -> str:
    """The canonical text of ``program``, ending with a newline."""
    return "\n\n".join(format_rule(r) for r in program.rules) + "\n"
