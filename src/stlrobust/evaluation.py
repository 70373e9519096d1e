"""Which engine evaluates what, under which semantics.

``Spec``'s evaluation methods, ``results.evaluate_laws`` and ``stlrobust eval`` all come
here: the semantics is checked once, then ``offline`` (the robustness of a whole trace),
``prefix`` (every prefix) or ``lawbreaker`` (LawBreaker's own numbers) runs, on the rtamt
view of the formula when ``semantics="rtamt"`` (docs/semantics.md §6).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from .errors import StlEvaluationError
from .normalize import SEMANTICS

if TYPE_CHECKING:  # pragma: no cover
    from .online import OnlineMonitor
    from .trace import Trace

__all__ = ["evaluate", "online_monitor", "check_semantics", "truncated_only"]


def check_semantics(semantics: Any, kwargs: Mapping[str, Any]) -> None:
    """Refuse an unknown ``semantics`` and the old spelling ``profile=``."""
    if "profile" in kwargs:
        old = kwargs["profile"]
        raise StlEvaluationError(
            f"profile={old!r} is not an evaluation option: 'profile' is the signal profile of "
            "fixdrive_core.records.to_trace; the evaluation semantics is chosen with semantics=",
            hint=f"write semantics={old!r}" if old in SEMANTICS else f"use semantics= one of {', '.join(SEMANTICS)}",
        )
    if semantics not in SEMANTICS:
        raise StlEvaluationError(f"unknown semantics {semantics!r}", hint=f"use one of {', '.join(SEMANTICS)}")


def truncated_only(mode: Any, semantics: str) -> None:
    """The peers' semantics have no interval mode: each prefix is a trace that ends there."""
    if mode != "truncated":
        raise StlEvaluationError(
            f"the {semantics} semantics has no {mode!r} prefix mode: {_PEER[semantics]} evaluates each prefix as if "
            "the trace ended there", hint="use mode='truncated'",
        )


_PEER = {"rtamt": "rtamt 0.4.10", "lawbreaker": "LawBreaker (rtamt 0.2.8)"}


def evaluate(what: str, spec: Any, trace: "Trace", semantics: str, kwargs: dict[str, Any], *args: Any) -> Any:
    """Run the evaluation ``what`` (robustness, robustness_signal, prefix_robustness or
    first_below) of ``spec`` (a Spec or a formula) under ``semantics``."""
    check_semantics(semantics, kwargs)
    # the engines are imported on the first evaluation: compiling or checking a spec needs none
    if semantics == "lawbreaker":
        from .dialects.lawbreaker import semantics as engine
    elif what in ("robustness", "robustness_signal"):
        from . import offline as engine
    else:
        from . import prefix as engine
    if semantics == "rtamt":
        from .offline import rtamt_view

        truncated_only(kwargs.get("mode", "truncated"), "rtamt")
        spec = rtamt_view(spec)
    return getattr(engine, what)(spec, trace, *args, **kwargs)


def online_monitor(spec: Any, semantics: str, kwargs: dict[str, Any]) -> "OnlineMonitor":
    """A fresh ``OnlineMonitor`` of ``spec`` under ``semantics`` ("textbook" or "rtamt")."""
    check_semantics(semantics, kwargs)
    if semantics == "lawbreaker":
        raise StlEvaluationError(
            "the lawbreaker semantics has no online monitor: rtamt 0.2.8's dense-time numbers of a prefix "
            "depend on the samples after it",
            hint="use spec.prefix_robustness(trace, semantics='lawbreaker') on the record",
        )
    from .online import OnlineMonitor  # the engine, imported on the first monitor

    if semantics == "rtamt":
        truncated_only(kwargs.get("mode", "truncated"), "rtamt")
        from .offline import rtamt_view

        return OnlineMonitor(rtamt_view(spec), **kwargs)
    return OnlineMonitor(spec, **kwargs)
