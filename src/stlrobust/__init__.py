"""stlrobust: Signal Temporal Logic with quantitative (robustness) semantics.

Reads the LawBreaker traffic-law dialect and a plain STL surface, and computes robustness
offline, for every prefix of a trace, and online, one sample at a time::

    import stlrobust as stl
    spec = stl.compile("always (speed < 60)")
    trace = stl.Trace(time, {"speed": speed_kmh})
    spec.robustness(trace)            # ρ at the first sample
    spec.prefix_robustness(trace)     # ρ of every prefix
    spec.first_below(trace, 0.0)      # the violation moment

Importing the package does no work: the grammar is built (or its tables loaded from the
on-disk cache) on first use; small evaluations run the kernels as plain Python, longer ones
compile them with numba once and keep them in the cache (``stlrobust.kernel_cache``,
``stlrobust.tier``, docs/engine.md §6).
"""

from __future__ import annotations

from ._lazy import lazy_exports

from typing import TYPE_CHECKING

__version__ = "0.1.0"

# public name -> module that defines it (loaded on first access, PEP 562)
_EXPORTS = {
    "parse": "stlrobust.parser",
    "compile": "stlrobust.compiler",
    "Spec": "stlrobust.spec",
    "Trace": "stlrobust.trace",
    "OnlineMonitor": "stlrobust.online",
    "PastMonitor": "stlrobust.past",
    "LawReport": "stlrobust.results",
    "evaluate_laws": "stlrobust.results",
    "SourceSpan": "stlrobust.span",
    "Diagnostic": "stlrobust.errors",
    "StlError": "stlrobust.errors",
    "StlSyntaxError": "stlrobust.errors",
    "StlCheckError": "stlrobust.errors",
    "TraceError": "stlrobust.errors",
    "StlEvaluationError": "stlrobust.errors",
    "SignalInfo": "stlrobust.signals",
    "SignalTable": "stlrobust.signals",
    "LAWBREAKER_SIGNALS": "stlrobust.dialects.lawbreaker.signals",
}
_SUBMODULES = {"ast", "strategies", "signals", "normalize", "errors", "printer", "dialects", "kernel_cache", "tier"}


if TYPE_CHECKING:  # pragma: no cover
    from . import ast, errors, normalize, printer, signals, strategies
    from .compiler import compile
    from .errors import Diagnostic, StlCheckError, StlError, StlEvaluationError, StlSyntaxError, TraceError
    from .online import OnlineMonitor
    from .past import PastMonitor
    from .results import LawReport, evaluate_laws
    from .parser import parse
    from .dialects.lawbreaker.signals import LAWBREAKER_SIGNALS
    from .signals import SignalInfo, SignalTable
    from .span import SourceSpan
    from .spec import Spec
    from .trace import Trace


__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, _SUBMODULES)
