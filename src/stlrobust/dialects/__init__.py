"""The specification dialects, one module each: ``plain`` (plain STL, the base) and
``lawbreaker`` (LawBreaker's traffic-law files). ``DIALECTS`` is the table the parser
driver (``stlrobust.parser``) looks a dialect up in."""

from __future__ import annotations

from . import lawbreaker, plain

__all__ = ["DIALECTS"]

DIALECTS = {"lawbreaker": lawbreaker, "plain": plain}
