"""Problem localisation: the violation and near-miss moments of a trace (FixDrive step 1).

For a property φ and a trace π = ⟨π0 … πn⟩, with π^k the prefix ⟨π0 … πk⟩
(the FixDrive paper's definition; docs/fixdrive.md §1):

* the **violation moment** is the smallest k with ρ(φ, π^k) ≤ 0, when the violation is
  inevitable there: in ``interval`` mode that is what the upper bound says; in
  ``truncated`` mode the whole run must violate the law too (ρ(φ, π) ≤ 0), since a prefix
  that cuts an ``F[a,b]`` window short scores ≤ 0 although the run goes on to satisfy it;
* the **near-miss moment** is the smallest k with ρ(φ, π^k) ≤ δ (the paper's best δ is 15).

When ρ ≤ δ already holds at the first sample (a δ larger than the law's robustness ever
gets, as with LawBreaker's laws and δ = 15), that first sample says nothing about the
violation. The moment *shown* as the near miss (``LawMoments.shown_near_miss``, used by the
prompt, the report and ``fixdrive localise``) then follows one documented rule
(``NEAR_MISS_RULES``, docs/fixdrive.md "The near miss shown"):

1. ``last_crossing``: if ρ rose above δ after the start and before the violation, the last
   downward crossing of δ before the violation (the first k ≤ violation with ρ ≤ δ after
   the last sample with ρ > δ);
2. ``descent``: otherwise the start of the final descent into the violation: going back
   from the violation while ρ does not decrease towards it (the longest run of samples,
   ending at the violation, over which ρ never rises), the first sample of that run whose
   ρ is below the run's first value. A law whose ρ gives no warning (a flag that drops from
   1 to 0 in one step) gets the violation itself, and the prompt says the two coincide.

Otherwise the shown near miss is the near-miss moment itself (rule ``first``).

The paper finds them by recomputing robustness for every prefix (134–205 s per trace);
here every prefix value comes from one pass of stlrobust's prefix engine
(``Spec.prefix_robustness``), so the search is a scan of one array.

Modes (``stlrobust``'s prefix semantics): ``truncated`` evaluates each prefix as if the
trace ended there (FixDrive, REDriver); ``interval`` gives the robust satisfaction interval
[lo, hi] over every continuation, and a moment is the first k whose *upper* bound is ≤ the
threshold: from there on the violation (or the near miss) is certain whatever happens next.

A multi-law file is localised law by law (each broken law is reported), and the sub-rule
responsible at a moment is named: a law is split into its conjuncts (``G`` distributes over
``&``: G(a & b) = G a & G b in both modes), each conjunct is named after the LawBreaker
definition it came from (``law38_sub2_2``), and the one with the smallest robustness at the
moment is the culprit (ρ of a conjunction is the min of its conjuncts, eq. ∧ = min).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from PIL import Image, ImageDraw

import stlrobust
from stlrobust.jsonnum import json_number
from stlrobust.results import split_subrules

from . import fonts
from .errors import FixdriveInputError
from .records import signals

if TYPE_CHECKING:  # pragma: no cover
    from stlrobust import Spec, Trace

    from .scene import Record

__all__ = [
    "MODES",
    "SEMANTICS",
    "DEFAULT_DELTA",
    "NEAR_MISS_RULES",
    "shown_near_miss_index",
    "Moment",
    "LawMoments",
    "Localisation",
    "localise",
    "localise_record",
    "split_sub_rules",
    "check_options",
    "check_laws",
    "plot_robustness",
    "nice_ticks",
    "tick_label",
]

MODES = ("truncated", "interval")
#: The paper's threshold study found δ = 15 the only value that works for all eight scenarios.
DEFAULT_DELTA = 15.0

#: How the near-miss moment shown to a reader was chosen (see the module docstring).
NEAR_MISS_RULES: dict[str, str] = {
    "first": "the first prefix with ρ ≤ δ",
    "last_crossing": "ρ ≤ δ already held at the first sample; shown instead: the last downward crossing of δ before the violation",
    "descent": "ρ ≤ δ already held at the first sample and never rose above δ before the violation; shown instead: "
    "the start of the final descent of ρ into the violation",
}


@dataclass(frozen=True, slots=True)
class Moment:
    """One critical moment of one law.

    ``index`` is the prefix end (a sample index of the trace, and the scene index of the
    record it came from); ``time`` is that sample's time stamp in the trace's time unit;
    ``robustness`` is ρ of the prefix (its upper bound in ``interval`` mode, with
    ``robustness_interval`` holding [lo, hi]); ``sub_rule`` names the conjunct of the law
    with the smallest robustness at this prefix, and ``sub_rule_robustness`` its value.
    """

    kind: str  # "violation" | "near_miss"
    law: str
    index: int
    time: float
    robustness: float
    threshold: float
    sub_rule: str | None = None
    sub_rule_robustness: float | None = None
    robustness_interval: tuple[float, float] | None = None
    rule: str = "first"  # a key of NEAR_MISS_RULES: how a shown near miss was chosen

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "law": self.law,
            "index": self.index,
            "time": self.time,
            "robustness": _json_float(self.robustness),
            "threshold": self.threshold,
            "sub_rule": self.sub_rule,
            "sub_rule_robustness": _json_float(self.sub_rule_robustness),
            "robustness_interval": None
            if self.robustness_interval is None
            else [_json_float(v) for v in self.robustness_interval],
            "rule": self.rule,
        }


@dataclass(frozen=True, eq=False)
class LawMoments:
    """The moments of one law, and its robustness for every prefix (read-only array)."""

    law: str
    robustness: float  # ρ of the whole trace (its upper bound in interval mode)
    violation: Moment | None
    near_miss: Moment | None
    prefix: np.ndarray = field(repr=False)  # (n,) truncated, (n, 2) interval
    sub_rules: tuple[str, ...] = ()
    # the near miss a reader is shown (NEAR_MISS_RULES); None: the near miss itself
    near_miss_shown: Moment | None = None

    @property
    def violated(self) -> bool:
        return self.violation is not None

    @property
    def shown_near_miss(self) -> Moment | None:
        """The near-miss moment the prompt, the report and ``fixdrive localise`` show: the
        near miss itself, unless ρ ≤ δ held from the first sample (``NEAR_MISS_RULES``)."""
        return self.near_miss if self.near_miss_shown is None else self.near_miss_shown

    @property
    def starts_within_delta(self) -> bool:
        """ρ ≤ δ already at the first sample: the near-miss moment is scene 0."""
        return self.near_miss is not None and self.near_miss.index == 0

    def to_dict(self, *, include_prefix: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {
            "law": self.law,
            "robustness": _json_float(self.robustness),
            "violated": self.violated,
            "violation": None if self.violation is None else self.violation.to_dict(),
            "near_miss": None if self.near_miss is None else self.near_miss.to_dict(),
            "near_miss_shown": None if self.shown_near_miss is None else self.shown_near_miss.to_dict(),
            "sub_rules": list(self.sub_rules),
        }
        if include_prefix:
            out["prefix"] = [_json_float(v) if np.ndim(v) == 0 else [_json_float(x) for x in v] for v in self.prefix.tolist()]
        return out


@dataclass(frozen=True, eq=False)
class Localisation:
    """Every law's moments for one trace."""

    laws: tuple[LawMoments, ...]
    delta: float
    mode: str
    time: np.ndarray = field(repr=False)
    time_unit: str = "s"

    @property
    def broken(self) -> tuple[LawMoments, ...]:
        """The laws with a violation moment, earliest violation first."""
        hits = [lm for lm in self.laws if lm.violation is not None]
        return tuple(sorted(hits, key=lambda lm: lm.violation.index))  # type: ignore[union-attr]

    def law(self, name: str) -> LawMoments:
        for lm in self.laws:
            if lm.law == name:
                return lm
        raise FixdriveInputError(
            f"no law named {name!r} was localised", hint="localised laws: " + ", ".join(lm.law for lm in self.laws)
        )

    def to_dict(self, *, include_prefix: bool = False) -> dict[str, Any]:
        return {
            "delta": self.delta,
            "mode": self.mode,
            "samples": int(self.time.shape[0]),
            "time_unit": self.time_unit,
            "broken": [lm.law for lm in self.broken],
            "laws": [lm.to_dict(include_prefix=include_prefix) for lm in self.laws],
        }


def _json_float(v: float | None) -> float | str | None:
    return None if v is None else json_number(float(v))


# ------------------------------------------------------------------ sub-rules


def split_sub_rules(formula: Any, definitions: Mapping[str, Any], law: str) -> list[tuple[str, Any]]:
    """Split a law's formula into named conjuncts: ``stlrobust.results.split_subrules``,
    so a sub-rule has the same name here, in ``stlrobust eval`` and in the report
    (``law38_sub2_2``); a formula that does not split is one part named after the law."""
    return split_subrules(formula, definitions, law)


# ------------------------------------------------------------------ localise


def check_options(*, delta: float = DEFAULT_DELTA, mode: str = "truncated", semantics: str = "textbook") -> float:
    """Refuse a bad ``delta``, ``mode`` or ``semantics`` (before any record is read); the delta as a float."""
    _check_mode(mode)
    if semantics not in SEMANTICS:
        raise FixdriveInputError(f"unknown semantics {semantics!r}", hint="use one of: " + ", ".join(SEMANTICS))
    if semantics != "textbook" and mode != "truncated":
        raise FixdriveInputError(f"the {semantics} semantics has no interval mode", hint="use --mode truncated")
    try:
        value = float(delta)
    except (TypeError, ValueError):
        raise FixdriveInputError(f"delta must be a number, got {delta!r}") from None
    if not math.isfinite(value) or value < 0:
        raise FixdriveInputError(f"delta must be a finite number >= 0, got {value!r}")
    return value


def check_laws(spec: "Spec", laws: Sequence[str] | None) -> None:
    """Refuse law names the spec does not have (with the names it has)."""
    _law_specs(spec, laws)


def _check_mode(mode: str) -> None:
    if mode not in MODES:
        raise FixdriveInputError(f"unknown mode {mode!r}", hint="use one of: " + ", ".join(MODES))


def _upper(prefix: np.ndarray) -> np.ndarray:
    return prefix[:, 1] if prefix.ndim == 2 else prefix


def _first_at_most(values: np.ndarray, threshold: float) -> int | None:
    hits = np.flatnonzero(values <= threshold)
    return int(hits[0]) if hits.size else None


def shown_near_miss_index(upper: np.ndarray, delta: float, violation: int | None) -> tuple[int | None, str]:
    """The index of the near miss to show and the rule that chose it (``NEAR_MISS_RULES``).

    ``upper`` is ρ of every prefix (the upper bound in interval mode); ``violation`` the
    violation index. Plain Python over one array, so it is its own reference.
    """
    first = _first_at_most(upper, delta)
    if first != 0 or violation is None or violation == 0:
        return first, "first"
    above = np.flatnonzero(upper[:violation] > delta)
    if above.size:
        return int(above[-1]) + 1, "last_crossing"
    start = violation
    while start > 0 and upper[start - 1] >= upper[start]:
        start -= 1
    below = np.flatnonzero(upper[start : violation + 1] < upper[start])
    return (start + int(below[0]) if below.size else violation), "descent"


def _law_specs(spec: "Spec", laws: Sequence[str] | None) -> list[tuple[str, "Spec"]]:
    available = dict(spec.laws) if spec.laws else {spec.name or "property": spec}
    if laws is None:
        return list(available.items())
    out = []
    for name in laws:
        if name not in available:
            close = difflib.get_close_matches(name, list(available), n=1)
            raise FixdriveInputError(
                f"the spec has no law named {name!r}",
                hint=(f"did you mean {close[0]!r}? " if close else "") + "laws in the spec: " + ", ".join(available),
            )
        out.append((name, available[name]))
    return out


@lru_cache(maxsize=512)
def _compiled(node: Any) -> "Spec":
    # AST nodes are frozen and hashable: a sub-rule is compiled once per process
    return stlrobust.compile(node)


def _part_value(part: "Spec", trace: "Trace", k: int, mode: str, extra: dict[str, Any]) -> float:
    """ρ of one sub-rule on the prefix ending at k (its upper bound in interval mode).

    In truncated mode this is the offline robustness of the prefix itself (the definition
    of the prefix value), which costs one linear pass instead of all n prefixes.
    """
    if mode == "truncated":
        return float(part.robustness(trace.prefix(k + 1), **extra))
    return float(_upper(np.asarray(part.prefix_robustness(trace.prefix(k + 1), mode=mode, **extra)))[k])


#: stlrobust's ``semantics`` keyword (docs/semantics.md): ``textbook``, the quantitative
#: semantics of the paper and of stlrobust's engine; ``rtamt``, rtamt 0.4.10's discrete
#: departures (until, since, iff); ``lawbreaker``, LawBreaker's own numbers (rtamt 0.2.8
#: dense time, ``stlrobust.dialects.lawbreaker.semantics``).
SEMANTICS = ("textbook", "rtamt", "lawbreaker")


def localise(
    spec: "Spec",
    trace: "Trace",
    *,
    delta: float = DEFAULT_DELTA,
    mode: str = "truncated",
    laws: Sequence[str] | None = None,
    sub_rules: bool = True,
    semantics: str = "textbook",
) -> Localisation:
    """The violation (ρ ≤ 0) and near-miss (ρ ≤ δ) moments of every law of ``spec``.

    ``laws`` restricts the search to some laws by name (all laws of a multi-law file by
    default; a single-formula spec counts as one law named after the spec). ``delta`` is in
    the robustness unit of the law (LawBreaker's laws mix km/h, m and 0/1 flags). The
    results hold every prefix value, for plots and reports.

    ``semantics="lawbreaker"`` evaluates every prefix as LawBreaker does (rtamt 0.2.8's
    dense-time monitor; quadratic, for LawBreaker-sized records; truncated mode only).
    """
    delta = check_options(delta=delta, mode=mode, semantics=semantics)
    extra: dict[str, Any] = {"semantics": semantics}
    results: list[LawMoments] = []
    for name, law_spec in _law_specs(spec, laws):
        prefix = np.asarray(law_spec.prefix_robustness(trace, mode=mode, **extra), dtype=np.float64)
        upper = _upper(prefix)
        # a violation is localised only where it is inevitable: in interval mode the upper
        # bound ≤ 0 is (no continuation can satisfy the law); a truncated prefix with ρ ≤ 0
        # may be an eventually whose window the prefix cut off, so its moment counts only when
        # the whole run confirms it (ρ of the whole trace ≤ 0: the last prefix is the whole trace;
        # docs/repair.md, "Nothing to repair")
        whole = float(upper[-1])
        k_violation = _first_at_most(upper, 0.0) if whole <= 0.0 else None
        k_near = _first_at_most(upper, delta)
        parts: list[tuple[str, Any]] = []
        if sub_rules and (k_violation is not None or k_near is not None):
            split = split_sub_rules(law_spec.formula, spec.definitions, name)
            if len(split) > 1:
                parts = [(part_name, _compiled(node)) for part_name, node in split]

        k_shown, rule = shown_near_miss_index(upper, delta, k_violation)

        def moment(kind: str, k: int | None, threshold: float, rule: str = "first") -> Moment | None:
            if k is None:
                return None
            sub, sub_rho = None, None
            if parts:
                values = [(part_name, _part_value(part, trace, k, mode, extra)) for part_name, part in parts]
                sub, sub_rho = min(values, key=lambda p: p[1])
            return Moment(
                kind=kind,
                law=name,
                index=k,
                time=float(trace.time[k]),
                robustness=float(upper[k]),
                threshold=threshold,
                sub_rule=sub,
                sub_rule_robustness=sub_rho,
                robustness_interval=(float(prefix[k, 0]), float(prefix[k, 1])) if prefix.ndim == 2 else None,
                rule=rule,
            )

        prefix = prefix.copy()
        prefix.setflags(write=False)
        results.append(
            LawMoments(
                law=name,
                robustness=float(upper[-1]),
                violation=moment("violation", k_violation, 0.0),
                near_miss=moment("near_miss", k_near, delta),
                prefix=prefix,
                sub_rules=tuple(p for p, _ in parts),
                near_miss_shown=None if rule == "first" else moment("near_miss", k_shown, delta, rule),
            )
        )
    return Localisation(laws=tuple(results), delta=delta, mode=mode, time=trace.time, time_unit=trace.time_unit)


def localise_record(
    record: "Record",
    spec: "Spec",
    *,
    delta: float = DEFAULT_DELTA,
    mode: str = "truncated",
    laws: Sequence[str] | None = None,
    profile: str | None = None,
    semantics: str = "textbook",
    sub_rules: bool = True,
) -> tuple[Localisation, "Trace"]:
    """Build the record's LawBreaker-signal trace and localise ``spec`` on it.

    Trace sample k is scene k of the record, so a moment's ``index`` picks the scene to draw.
    """
    kwargs = {} if profile is None else {"profile": profile}
    trace = signals.to_trace(record, **kwargs)
    return localise(spec, trace, delta=delta, mode=mode, laws=laws, semantics=semantics, sub_rules=sub_rules), trace


# ------------------------------------------------------------------ plot


def plot_robustness(
    localisation: Localisation, path: str | Path, *, laws: Iterable[str] | None = None, backend: str = "auto"
) -> Path:
    """Plot ρ of every prefix over time for the chosen laws (default: the broken ones, or all).

    ``backend="auto"`` uses matplotlib when it is installed (the ``plot`` extra) and Pillow
    otherwise; ``"matplotlib"`` or ``"pillow"`` force one. Marks ρ = 0, ρ = δ and each
    law's moments. Returns the path written (PNG).
    """
    path = Path(path)
    if backend not in ("auto", "matplotlib", "pillow"):
        raise FixdriveInputError(f"unknown plot backend {backend!r}", hint="use auto, matplotlib or pillow")
    if laws is None:
        chosen = list(localisation.broken) or list(localisation.laws)
    else:
        chosen = [localisation.law(n) for n in laws]
    if backend == "auto":
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            backend = "pillow"
        else:
            backend = "matplotlib"
    if backend == "matplotlib":
        try:
            _plot_matplotlib(localisation, chosen, path)
        except ImportError:
            raise FixdriveInputError("the matplotlib plot needs matplotlib", hint="pip install 'fixdrive[plot]'") from None
    else:
        _plot_pillow(localisation, chosen, path)
    return path


_PALETTE = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14), (23, 190, 207), (140, 86, 75)]


def _finite_range(series: list[np.ndarray], delta: float) -> tuple[float, float]:
    vals = np.concatenate([s[np.isfinite(s)] for s in series] + [np.array([0.0, delta])])
    lo, hi = float(vals.min()), float(vals.max())
    if hi - lo < 1e-9:
        hi = lo + 1.0
    pad = (hi - lo) * 0.08
    return lo - pad, hi + pad


def _plot_matplotlib(loc: Localisation, chosen: list[LawMoments], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=110)
    t = loc.time
    for i, lm in enumerate(chosen):
        colour = tuple(c / 255 for c in _PALETTE[i % len(_PALETTE)])
        ax.step(t, _upper(lm.prefix), where="post", color=colour, label=lm.law)
        for m, marker in ((lm.shown_near_miss, "o"), (lm.violation, "X")):
            if m is not None:
                ax.plot([m.time], [m.robustness], marker=marker, color=colour, markersize=9)
    ax.axhline(0.0, color="black", linewidth=1)
    ax.axhline(loc.delta, color="grey", linewidth=1, linestyle="--", label=f"δ = {loc.delta:g}")
    lo, hi = _finite_range([_upper(lm.prefix) for lm in chosen], loc.delta)
    ax.set_ylim(lo, hi)
    ax.set_xlabel(f"time ({loc.time_unit})")
    ax.set_ylabel("ρ of the prefix (the law's unit)")
    ax.set_title(f"prefix robustness ({loc.mode}); o near-miss, X violation")
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """About ``count`` round tick values (1, 2 or 5 × 10^k apart) inside [lo, hi]."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo]
    raw = (hi - lo) / max(count, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw)
    first = math.ceil(lo / step) * step
    ticks = []
    v = first
    while v <= hi + step * 1e-9:
        ticks.append(0.0 if abs(v) < step * 1e-9 else round(v, 12))
        v += step
    return ticks


def tick_label(v: float) -> str:
    """A tick value without a spurious "-0" or trailing zeros."""
    text = f"{v:.6g}"
    return "0" if text in ("-0", "0") else text.replace("-", "−")


def _plot_pillow(loc: Localisation, chosen: list[LawMoments], path: Path) -> None:
    W, H, L, R, T, B = 960, 480, 84, 20, 40, 56
    img = Image.new("RGB", (W, H), (255, 255, 255))
    d = ImageDraw.Draw(img)
    t = loc.time
    t0, t1 = float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0
    lo, hi = _finite_range([_upper(lm.prefix) for lm in chosen], loc.delta)
    font = fonts.font(14)

    def xy(tt: float, v: float) -> tuple[float, float]:
        v = min(max(v, lo), hi)
        return (L + (tt - t0) / (t1 - t0) * (W - L - R), T + (hi - v) / (hi - lo) * (H - T - B))

    d.rectangle([L, T, W - R, H - B], outline=(0, 0, 0))
    # the y scale: round ticks with faint grid lines, and the axis label turned upright
    for v in nice_ticks(lo, hi, 6):
        y = xy(t0, v)[1]
        d.line([(L + 1, y), (W - R - 1, y)], fill=(232, 232, 232), width=1)
        d.line([(L - 5, y), (L, y)], fill=(0, 0, 0), width=1)
        label = tick_label(v)
        d.text((L - 8 - d.textlength(label, font=font), y - 8), label, fill=(0, 0, 0), font=font)
    axis = Image.new("RGB", (H - T - B, 20), (255, 255, 255))
    ylabel = "rho of the prefix (the law's unit)"  # the built-in font has no Greek letters
    ImageDraw.Draw(axis).text(((axis.width - d.textlength(ylabel, font=font)) / 2, 2), ylabel, fill=(0, 0, 0), font=font)
    img.paste(axis.rotate(90, expand=True), (6, T))
    for v, colour, label, dash in ((0.0, (0, 0, 0), "rho = 0", False), (loc.delta, (120, 120, 120), f"delta = {loc.delta:g}", True)):
        y = xy(t0, v)[1]
        if dash:
            for x in range(L, W - R, 12):
                d.line([(x, y), (min(x + 6, W - R), y)], fill=colour, width=1)
        else:
            d.line([(L, y), (W - R, y)], fill=colour, width=1)
        d.text((W - R - 8 - d.textlength(label, font=font), y - 18), label, fill=colour, font=font)
    for tt in nice_ticks(t0, t1, 8):
        x = xy(tt, lo)[0]
        d.line([(x, H - B), (x, H - B + 5)], fill=(0, 0, 0), width=1)
        label = tick_label(tt)
        d.text((x - d.textlength(label, font=font) / 2, H - B + 7), label, fill=(0, 0, 0), font=font)
    d.text((W // 2 - 30, H - 24), f"time ({loc.time_unit})", fill=(0, 0, 0), font=font)
    d.text((L, 10), f"robustness rho of every prefix ({loc.mode}); o near miss, X violation", fill=(0, 0, 0), font=font)
    for i, lm in enumerate(chosen):
        colour = _PALETTE[i % len(_PALETTE)]
        vals = _upper(lm.prefix)
        pts: list[tuple[float, float]] = []
        for k in range(len(t)):  # a step plot: hold each value until the next sample
            if k:
                pts.append(xy(float(t[k]), float(vals[k - 1])))
            pts.append(xy(float(t[k]), float(vals[k])))
        if len(pts) > 1:
            d.line(pts, fill=colour, width=2)
        for m, mark in ((lm.shown_near_miss, "o"), (lm.violation, "X")):
            if m is not None:
                x, y = xy(m.time, m.robustness)
                d.ellipse([x - 5, y - 5, x + 5, y + 5], outline=colour, width=2)
                d.text((x + 6, y - 18), mark, fill=colour, font=font)
        d.text((L + 10, T + 6 + 18 * i), lm.law, fill=colour, font=font)
    img.save(path, format="PNG")
