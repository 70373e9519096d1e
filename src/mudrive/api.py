"""Public verbs whose natural names would shadow a builtin inside their own module.

``mudrive.format(program)`` is the canonical formatter (``mudrive.printer``); it shadows the
builtin ``format`` only as ``mudrive.format``, the way ``re.compile`` does.
"""

from __future__ import annotations

from .ast import Program
from .printer import format_program

__all__ = ["format"]


def format(program: Program) -> str:  # noqa: A001 - the public verb is mudrive.format
    """The canonical μDrive text of ``program`` (``parse(format(p)) == p``)."""
    return format_program(program)
