"""``Spec``: a checked, immutable STL specification, ready to evaluate.

Built by ``stlrobust.compile``. The evaluation methods are thin wrappers: ``evaluation``
chooses the engine for the semantics, and the work happens in ``offline``, ``prefix``,
``online`` and ``dialects.lawbreaker.semantics`` (one module per engine stage).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from . import ast
from .evaluation import evaluate, online_monitor

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from .online import OnlineMonitor
    from .trace import Trace

__all__ = ["Spec"]


@dataclass(frozen=True, eq=False)
class Spec:
    """A compiled specification.

    Attributes:
        formula: the formula as written (macros inlined), for printing.
        kernel: the same formula normalised to the kernel operator set (what is evaluated).
        laws: for a multi-law file (``trace |= law38 & law44 & ...``), each named conjunct
            as a ``Spec`` of its own, in file order; empty for a single anonymous formula.
        definitions: every named sub-formula of the source file (LawBreaker macros), inlined.
        name: the law's name, or ``None``.
        source_name: the file name or ``"<string>"``.
        signals: every signal name the formula reads.
    """

    formula: ast.Node
    kernel: ast.Node
    laws: Mapping[str, "Spec"] = field(default_factory=lambda: MappingProxyType({}))
    definitions: Mapping[str, ast.Node] = field(default_factory=lambda: MappingProxyType({}))
    name: str | None = None
    source_name: str = "<string>"
    signals: frozenset[str] = frozenset()
    options: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))

    def __str__(self) -> str:
        return str(self.formula)

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"Spec({label}{str(self.formula)!r})"

    # ------------------------------------------------------------ evaluation
    # ``semantics`` (docs/semantics.md): "textbook" (default, eqs. 1-20), "rtamt" (rtamt
    # 0.4.10's discrete until, since, iff and xor, §6) or "lawbreaker" (LawBreaker's own
    # numbers: rtamt 0.2.8 dense time, ``stlrobust.dialects.lawbreaker.semantics``)
    # The engines are imported by the call that runs them (results here, the others in
    # evaluation.py): compiling or checking a spec loads none of them (about 0.3 s of numpy-heavy modules).
    def robustness(self, trace: "Trace", *, semantics: str = "textbook", **kwargs: Any) -> float:
        """ρ(φ, trace) at the first sample (offline)."""
        return evaluate("robustness", self, trace, semantics, kwargs)

    def robustness_signal(self, trace: "Trace", *, semantics: str = "textbook", **kwargs: Any) -> "np.ndarray":
        """ρ(φ, trace, t) at every sample t (offline)."""
        return evaluate("robustness_signal", self, trace, semantics, kwargs)

    def prefix_robustness(
        self, trace: "Trace", mode: str = "truncated", *, semantics: str = "textbook", **kwargs: Any
    ) -> "np.ndarray":
        """ρ(φ, trace[:k+1]) for every k; an (n, 2) array of [lo, hi] in ``interval`` mode."""
        return evaluate("prefix_robustness", self, trace, semantics, dict(kwargs, mode=mode))

    def first_below(
        self, trace: "Trace", delta: Any = 0.0, mode: str = "truncated", *, semantics: str = "textbook", **kwargs: Any
    ) -> Any:
        """The smallest prefix index k with ρ_k ≤ δ, or ``None`` (several deltas at once)."""
        return evaluate("first_below", self, trace, semantics, dict(kwargs, mode=mode), delta)

    def law_results(self, trace: "Trace", deltas: Any = (0.0,), **kwargs: Any) -> Any:
        """Per-law (and per sub-rule) robustness and moments: a ``results.LawReport``."""
        from .results import evaluate_laws

        return evaluate_laws(self, trace, deltas, **kwargs)

    def monitor(self, *, semantics: str = "textbook", **kwargs: Any) -> "OnlineMonitor":
        """A fresh online monitor: ``update(time, sample)`` returns the current prefix
        robustness (``semantics`` "textbook" or "rtamt")."""
        return online_monitor(self, semantics, kwargs)
