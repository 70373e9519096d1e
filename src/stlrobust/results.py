"""Per-law results for a multi-law spec: which law, which sub-rule, which time.

``evaluate_laws(spec, trace, deltas)`` evaluates the whole spec and every law of
``spec.laws`` (one law: the spec itself), and inside each law its *sub-rules*: the
top-level conjuncts of the law, named after the LawBreaker definition they are
(``law38_sub2``), or ``law44#2`` for an unnamed second conjunct. For each threshold δ it
reports the first prefix k with ρ(π^k) <= δ (eq. 18, truncated mode by default), its time
stamp, and the sub-rule that reaches δ first (the one to blame for the moment).
All results are immutable; ``to_dict()`` gives JSON-ready data.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from . import ast
from .evaluation import check_semantics, evaluate, truncated_only
from .jsonnum import json_number
from .normalize import normalize
from .offline import mode_code
from .prefix import _delta, first_below_array, prefix_robustness
from .trace import Trace

__all__ = ["Moment", "RuleResult", "LawResult", "LawReport", "evaluate_laws", "subrules", "split_subrules"]


def _num(x: float) -> float | str:
    # a NaN robustness (LawBreaker's semantics has no answer there) has always been written "-inf"
    return "-inf" if math.isnan(x) else json_number(x)


@dataclass(frozen=True)
class Moment:
    """The first prefix index ``k`` (and its time stamp) with ρ_k <= ``delta``, or None."""

    delta: float
    k: int | None
    time: float | None
    rule: str | None = None  # the sub-rule reaching δ first (laws and the whole spec)

    def to_dict(self) -> dict[str, Any]:
        return {"delta": self.delta, "k": self.k, "time": self.time, "rule": self.rule}


@dataclass(frozen=True)
class RuleResult:
    """One formula's offline robustness and its moments."""

    name: str
    robustness: float
    moments: tuple[Moment, ...]

    @property
    def violated(self) -> bool:
        return self.robustness <= 0.0

    def moment(self, delta: float) -> Moment:
        for m in self.moments:
            if m.delta == float(delta):
                return m
        raise KeyError(delta)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "robustness": _num(self.robustness),
            "violated": self.violated,
            "moments": [m.to_dict() for m in self.moments],
        }


@dataclass(frozen=True)
class LawResult(RuleResult):
    """A law: its own result plus one ``RuleResult`` per sub-rule."""

    subrules: tuple[RuleResult, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        data = super().to_dict()
        data["subrules"] = [r.to_dict() for r in self.subrules]
        return data


@dataclass(frozen=True)
class LawReport:
    """The whole spec (``overall``) and each of its laws."""

    overall: LawResult
    laws: tuple[LawResult, ...]
    mode: str
    prefix: bool

    def law(self, name: str) -> LawResult:
        for law in self.laws:
            if law.name == name:
                return law
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "overall": self.overall.to_dict(),
            "laws": [law.to_dict() for law in self.laws],
        }


def split_subrules(formula: ast.Node, definitions: Mapping[str, Any], law: str) -> list[tuple[str, ast.Node]]:
    """Split a law's formula into named conjuncts: the one naming of sub-rules that
    ``stlrobust eval``, ``fixdrive localise`` and the repair report share.

    ``And`` splits into its operands; ``Always`` over an ``And`` distributes (same interval);
    a part equal to a definition of the file takes its name (the innermost named conjunct
    wins, so LawBreaker's ``law38_sub2 = G(law38_sub2_1 & law38_sub2_2)`` names both
    halves). Unnamed parts are ``law#1``, ``law#2`` … in formula order. A formula that does
    not split is one part named after the law.
    """
    by_node: dict[Any, str] = {}
    for name, node in definitions.items():
        if isinstance(node, ast.Node) and name != law:
            by_node.setdefault(node, name)

    def name_of(node: ast.Node) -> str | None:
        got = by_node.get(node)
        if got is None and isinstance(node, ast.Always):
            got = by_node.get(node.arg)
        return got

    def parts(node: ast.Node) -> list[ast.Node]:
        if isinstance(node, ast.And):
            return parts(node.left) + parts(node.right)
        if isinstance(node, ast.Always) and isinstance(node.arg, ast.And):
            return [ast.Always(p, node.interval) for p in parts(node.arg)]
        return [node]

    pieces = parts(formula)
    if len(pieces) == 1:
        return [(law, formula)]
    out: list[tuple[str, ast.Node]] = []
    seen: set[str] = set()
    for i, node in enumerate(pieces, start=1):
        name = name_of(node) or f"{law}#{i}"
        if name in seen:
            name = f"{law}#{i}"
        seen.add(name)
        out.append((name, node))
    return out


def subrules(law: Any, definitions: Mapping[str, ast.Node], name: str) -> list[tuple[str, ast.Node]]:
    """The sub-rules of ``law`` (a Spec) as ``split_subrules`` names them, each as a kernel
    formula; empty when the law does not split."""
    parts = split_subrules(law.formula, definitions, name)
    if len(parts) < 2:
        return []
    return [(part_name, normalize(node)) for part_name, node in parts]


def _rule(name: str, formula: Any, trace: Trace, deltas: tuple[float, ...], mode: str, prefix: bool, semantics: str):
    rho = evaluate("robustness", formula, trace, semantics, {})
    values = evaluate("prefix_robustness", formula, trace, semantics, {"mode": mode}) if prefix else None
    moments = []
    for d in deltas:
        k = first_below_array(values, d) if values is not None else None
        moments.append(Moment(d, k, None if k is None else float(trace.time[k])))
    return rho, tuple(moments), values


def _blame(moments: tuple[Moment, ...], parts: list[tuple[str, tuple[Moment, ...]]]) -> tuple[Moment, ...]:
    out = []
    for j, m in enumerate(moments):
        best = None
        for name, sub in parts:
            k = sub[j].k
            if k is not None and (best is None or k < best[0]):
                best = (k, name)
        out.append(Moment(m.delta, m.k, m.time, None if best is None else best[1]))
    return tuple(out)


def evaluate_laws(
    spec: Any,
    trace: Trace,
    deltas: Iterable[float] = (0.0,),
    *,
    mode: str = "truncated",
    prefix: bool = True,
    semantics: str = "textbook",
) -> LawReport:
    """Evaluate ``spec`` and each of its laws and sub-rules on ``trace``.

    ``deltas``: the thresholds of the moments (0 = violation, FixDrive's near miss is 15).
    ``prefix=False`` skips the every-prefix pass (robustness only, no moments).
    ``semantics``: "textbook", "rtamt" or "lawbreaker" (docs/semantics.md).
    """
    check_semantics(semantics, {})
    if semantics != "textbook":
        truncated_only(mode, semantics)
    # a NaN threshold would answer "none" for every law (nothing is <= NaN), which reads as
    # "never violated": refused with the mode, before the first pass
    ds = tuple(_delta(d) for d in deltas)
    mode_code(mode)
    laws = dict(spec.laws) or {spec.name or "formula": spec}
    results = []
    for name, law in laws.items():
        rho, moments, _ = _rule(name, law, trace, ds, mode, prefix, semantics)
        subs = []
        for sub_name, node in subrules(law, spec.definitions, name):
            s_rho, s_moments, _ = _rule(sub_name, node, trace, ds, mode, prefix, semantics)
            subs.append(RuleResult(sub_name, s_rho, s_moments))
        if subs:
            moments = _blame(moments, [(r.name, r.moments) for r in subs])
        results.append(LawResult(name, rho, moments, tuple(subs)))
    if len(laws) == 1 and next(iter(laws.values())) is spec:
        overall = results[0]
    else:
        rho, moments, _ = _rule("overall", spec, trace, ds, mode, prefix, semantics)
        moments = _blame(moments, [(r.name, r.moments) for r in results])
        # name the sub-rule too: law / sub-rule
        named = []
        for m in moments:
            rule = m.rule
            if rule is not None:
                law = next(r for r in results if r.name == rule)
                sub = law.moment(m.delta).rule
                rule = f"{rule} / {sub}" if sub else rule
            named.append(Moment(m.delta, m.k, m.time, rule))
        overall = LawResult("overall", rho, tuple(named), ())
    return LawReport(overall, tuple(results), mode, prefix)
