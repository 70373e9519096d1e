"""``Spec``: a checked, immutable STL specification, ready to evaluate.

Built by ``stlrobust.compile``. The evaluation methods are thin wrappers: the work
happens in ``offline``, ``prefix`` and ``online`` (one module per engine stage).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from . import ast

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
    def robustness(self, trace: "Trace", **kwargs: Any) -> float:
        """ρ(φ, trace) at the first sample (offline); ``profile="lawbreaker"`` gives
        LawBreaker's numbers (rtamt 0.2.8 dense time, ``stlrobust.lawbreaker``)."""
        if kwargs.get("profile") == "lawbreaker":
            from . import lawbreaker

            return lawbreaker.robustness(self, trace, **_without_profile(kwargs))
        from .offline import robustness

        return robustness(self, trace, **kwargs)

    def robustness_signal(self, trace: "Trace", **kwargs: Any) -> "np.ndarray":
        """ρ(φ, trace, t) at every sample t (offline)."""
        if kwargs.get("profile") == "lawbreaker":
            from . import lawbreaker

            return lawbreaker.robustness_signal(self, trace, **_without_profile(kwargs))
        from .offline import robustness_signal

        return robustness_signal(self, trace, **kwargs)

    def prefix_robustness(self, trace: "Trace", mode: str = "truncated", **kwargs: Any) -> "np.ndarray":
        """ρ(φ, trace[:k+1]) for every k; an (n, 2) array of [lo, hi] in ``interval`` mode."""
        if kwargs.get("profile") == "lawbreaker":
            from . import lawbreaker

            return lawbreaker.prefix_robustness(self, trace, mode=mode, **_without_profile(kwargs))
        from .prefix import prefix_robustness

        return prefix_robustness(self, trace, mode=mode, **kwargs)

    def first_below(self, trace: "Trace", delta: Any = 0.0, mode: str = "truncated", **kwargs: Any) -> Any:
        """The smallest prefix index k with ρ_k ≤ δ, or ``None`` (several deltas at once)."""
        if kwargs.get("profile") == "lawbreaker":
            from . import lawbreaker

            return lawbreaker.first_below(self, trace, delta, mode=mode, **_without_profile(kwargs))
        from .prefix import first_below

        return first_below(self, trace, delta, mode=mode, **kwargs)

    def law_results(self, trace: "Trace", deltas: Any = (0.0,), **kwargs: Any) -> Any:
        """Per-law (and per sub-rule) robustness and moments: a ``results.LawReport``."""
        from .results import evaluate_laws

        return evaluate_laws(self, trace, deltas, **kwargs)

    def monitor(self, **kwargs: Any) -> "OnlineMonitor":
        """A fresh online monitor: ``update(time, sample)`` returns the current prefix robustness."""
        from .online import OnlineMonitor

        return OnlineMonitor(self, **kwargs)


def _without_profile(kwargs: dict[str, Any]) -> dict[str, Any]:
    # the "lawbreaker" profile is evaluated by stlrobust.lawbreaker (rtamt 0.2.8 semantics)
    return {k: v for k, v in kwargs.items() if k != "profile"}
