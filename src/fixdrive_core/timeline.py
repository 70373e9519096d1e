"""Robustness over time, before and after a repair: the series of the report and their SVG plots.

For every law of the spec the report shows ρ of every prefix (the quantity the violation and
near-miss moments come from, ``localise``) on the violating seed at the defaults (*before*),
on the same seed with the chosen repair (*after*), and the band [min, max] of the after
series over every verified seed. Runs end at different times (an arrival ends a run); a run
that has ended holds its last prefix value, which is the robustness of its whole record,
so the band at a time covers every seed's verdict as it stood then.

The plots are inline SVG written here by hand (no plotting dependency): a line for ρ = 0,
a dashed line for ρ = δ, the near-miss (shown near miss, ``localise.NEAR_MISS_RULES``) and
violation moments of the before series, the after series and its band. Every mark carries a
``class`` (``zero``, ``delta``, ``before``, ``after``, ``band``, ``moment near-miss``,
``moment violation``) and ``data-*`` values, so a test (or a reader's tool) can find them.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from stlrobust.jsonnum import json_number

from .localise import localise_record, nice_ticks, tick_label

__all__ = ["LawTimeline", "MomentMark", "robustness_timelines", "timeline_svg"]


@dataclass(frozen=True)
class MomentMark:
    """A moment drawn on a series: its kind, time, ρ and (for a near miss) the rule that chose it."""

    kind: str  # "near_miss" | "violation"
    time_s: float
    robustness: float
    index: int
    rule: str = "first"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "time_s": self.time_s, "robustness": _jf(self.robustness), "index": self.index, "rule": self.rule}


@dataclass(frozen=True)
class LawTimeline:
    """One law's ρ of every prefix over time: before, after (same seed) and the after band."""

    law: str
    delta: float
    seed: int | None
    before_time_s: tuple[float, ...]
    before: tuple[float, ...]
    after_time_s: tuple[float, ...] = ()
    after: tuple[float, ...] = ()
    band_time_s: tuple[float, ...] = ()
    band_lo: tuple[float, ...] = ()
    band_hi: tuple[float, ...] = ()
    band_seeds: int = 0
    moments: tuple[MomentMark, ...] = ()  # of the before series
    after_moments: tuple[MomentMark, ...] = ()

    @property
    def broken_before(self) -> bool:
        return any(m.kind == "violation" for m in self.moments)

    def to_dict(self) -> dict[str, Any]:
        return {
            "law": self.law,
            "delta": self.delta,
            "seed": self.seed,
            "before": {"time_s": list(self.before_time_s), "rho": [_jf(v) for v in self.before]},
            "after": None if not self.after else {"time_s": list(self.after_time_s), "rho": [_jf(v) for v in self.after]},
            "band": None
            if not self.band_lo
            else {"seeds": self.band_seeds, "time_s": list(self.band_time_s), "lo": [_jf(v) for v in self.band_lo], "hi": [_jf(v) for v in self.band_hi]},
            "moments": [m.to_dict() for m in self.moments],
            "after_moments": [m.to_dict() for m in self.after_moments],
        }


def _jf(v: float) -> float | str:
    return json_number(float(v), 6)


def _series(record: Any, spec: Any, delta: float, mode: str) -> tuple[np.ndarray, dict[str, Any]]:
    loc, trace = localise_record(record, spec, delta=delta, mode=mode, sub_rules=False)
    times = np.asarray([s.time_s for s in record.scenes], dtype=float)
    return times, {lm.law: lm for lm in loc.laws}


def _upper(prefix: np.ndarray) -> np.ndarray:
    return prefix[:, 1] if prefix.ndim == 2 else prefix


def _marks(lm: Any, times: np.ndarray) -> tuple[MomentMark, ...]:
    out = []
    for kind, m in (("near_miss", lm.shown_near_miss), ("violation", lm.violation)):
        if m is not None:
            out.append(MomentMark(kind, float(times[m.index]), float(m.robustness), m.index, m.rule))
    return tuple(out)


def robustness_timelines(
    spec: Any,
    before_record: Any,
    after_records: Sequence[Any] = (),
    *,
    seed: int | None = None,
    delta: float = 15.0,
    mode: str = "truncated",
    localisation: Any = None,
) -> tuple[LawTimeline, ...]:
    """Every law's timeline: ``before_record`` (the violating run at the defaults), the
    ``after_records`` of the chosen repair on every seed (the one of ``seed`` is the after
    line; the first when no seed matches) and their band. ``localisation`` (of the before
    record) supplies the moments when given, so they are exactly the report's."""
    before_t, before_laws = _series(before_record, spec, delta, mode)
    if localisation is not None:
        before_laws = {**before_laws, **{lm.law: lm for lm in localisation.laws}}
    after = [_series(r, spec, delta, mode) for r in after_records if r is not None]
    seeds = [record_seed(r) for r in after_records if r is not None]
    pick = seeds.index(seed) if seed in seeds else 0
    out = []
    for law, lm in before_laws.items():
        b = _upper(np.asarray(lm.prefix, dtype=float))
        kw: dict[str, Any] = {}
        if after:
            t_a, laws_a = after[pick]
            a_lm = laws_a[law]
            kw.update(after_time_s=tuple(t_a.tolist()), after=tuple(_upper(np.asarray(a_lm.prefix, dtype=float)).tolist()), after_moments=_marks(a_lm, t_a))
            runs = [(t, _upper(np.asarray(ls[law].prefix, dtype=float))) for t, ls in after]
            longest = max(runs, key=lambda p: len(p[0]))[0]
            n = len(longest)
            # a finished run holds its last value: the robustness of its whole record
            stack = np.vstack([np.concatenate([v, np.full(n - len(v), v[-1])]) if len(v) else np.full(n, np.nan) for _, v in runs])
            kw.update(
                band_time_s=tuple(longest.tolist()),
                band_lo=tuple(np.nanmin(stack, axis=0).tolist()),
                band_hi=tuple(np.nanmax(stack, axis=0).tolist()),
                band_seeds=len(runs),
            )
        out.append(
            LawTimeline(
                law=law, delta=float(delta), seed=seed, before_time_s=tuple(before_t[: len(b)].tolist()), before=tuple(b.tolist()),
                moments=_marks(lm, before_t), **kw,
            )
        )
    return tuple(out)


def record_seed(record: Any) -> int | None:
    """The seed a simulated record was made with (its ``seed`` attribute), or None."""
    for key, value in getattr(record.meta, "attributes", ()):
        if key == "seed":
            try:
                return int(value)
            except (TypeError, ValueError):
                return None
    return None


# ------------------------------------------------------------------ SVG

_XMLNS = ' xmlns="http://www.w3.org/2000/svg"'
_BEFORE = "#c0392b"
_AFTER = "#1f6fb4"
_BAND = "#9ec5ea"
_NEAR = "#e67e22"


def _finite(values: Sequence[float]) -> list[float]:
    return [v for v in values if math.isfinite(v)]


def _moment_label(x: float, y: float, text: str, colour: str, prefer_left: bool, lo: float, hi: float, font: int) -> str:
    """A moment's label beside its line: the near miss left of it and the violation right, so
    that close moments stay legible, unless that side would leave the plot."""
    width = len(text) * font * 0.56
    left = prefer_left and x - 6 - width >= lo or not prefer_left and x + 6 + width > hi
    if left:
        return f'<text x="{x - 6:.1f}" y="{y}" text-anchor="end" fill="{colour}">{html.escape(text)}</text>'
    return f'<text x="{x + 6:.1f}" y="{y}" fill="{colour}">{html.escape(text)}</text>'


def timeline_svg(tl: LawTimeline, *, width_px: int = 1040, height_px: int = 380, small: bool = False, standalone: bool = False) -> str:
    """One law's timeline as an SVG element (scales to its container's width); ``standalone``
    adds the XML namespace a ``.svg`` file needs (inline in HTML it is implied)."""
    font = 12 if small else 14
    left, right, top, bottom = (54 if small else 78), 16, (28 if small else 34), (40 if small else 50)
    W, H = width_px, height_px
    pw, ph = W - left - right, H - top - bottom
    times = list(tl.before_time_s) + list(tl.after_time_s) + list(tl.band_time_s)
    t0 = min(times) if times else 0.0
    t1 = max(times) if times else 1.0
    if t1 <= t0:
        t1 = t0 + 1.0
    vals = _finite(tl.before) + _finite(tl.after) + _finite(tl.band_lo) + _finite(tl.band_hi) + [0.0, tl.delta]
    lo, hi = min(vals), max(vals)
    if hi - lo < 1e-9:
        hi = lo + 1.0
    pad = (hi - lo) * 0.08
    lo, hi = lo - pad, hi + pad

    def x(t: float) -> float:
        return left + (t - t0) / (t1 - t0) * pw

    def y(v: float) -> float:
        v = hi if v == math.inf else lo if v == -math.inf else min(max(v, lo), hi)  # ±∞ at the edge
        return top + (hi - v) / (hi - lo) * ph

    def step_path(ts: Sequence[float], vs: Sequence[float]) -> str:
        # a prefix value holds until the next sample: a step plot, unless the samples are
        # closer than 4 px, where the steps would only draw a jagged line
        steps = len(ts) < 2 or (x(ts[-1]) - x(ts[0])) / (len(ts) - 1) >= 4
        pts: list[str] = []
        for k, (t, v) in enumerate(zip(ts, vs)):
            if k and steps:
                pts.append(f"L{x(t):.1f},{y(vs[k - 1]):.1f}")
            pts.append(f"{'M' if k == 0 else 'L'}{x(t):.1f},{y(v):.1f}")
        return " ".join(pts)

    e = html.escape
    title = f"{tl.law}: robustness ρ of every prefix over time"
    parts = [
        f'<svg class="timeline" data-law="{e(tl.law)}" viewBox="0 0 {W} {H}" width="100%" role="img" '
        f'aria-label="{e(title)}"{_XMLNS if standalone else ""} font-family="system-ui,sans-serif" font-size="{font}">',
        f"<title>{e(title)}</title>",
        f'<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="#fff" stroke="#444"/>',
    ]
    for v in nice_ticks(lo, hi, 4 if small else 6):
        yy = y(v)
        parts.append(f'<line class="grid" x1="{left}" x2="{left + pw}" y1="{yy:.1f}" y2="{yy:.1f}" stroke="#eee"/>')
        parts.append(f'<text class="ytick" x="{left - 6}" y="{yy + 4:.1f}" text-anchor="end">{tick_label(v)}</text>')
    for t in nice_ticks(t0, t1, 5 if small else 10):
        xx = x(t)
        parts.append(f'<line x1="{xx:.1f}" x2="{xx:.1f}" y1="{top + ph}" y2="{top + ph + 5}" stroke="#444"/>')
        parts.append(f'<text class="xtick" x="{xx:.1f}" y="{top + ph + 18}" text-anchor="middle">{tick_label(t)}</text>')
    parts.append(f'<text class="xlabel" x="{left + pw / 2:.1f}" y="{H - 6}" text-anchor="middle">time (s)</text>')
    parts.append(
        f'<text class="ylabel" transform="translate({14 if small else 18},{top + ph / 2:.1f}) rotate(-90)" text-anchor="middle">'
        f"ρ of the prefix ({'law unit' if small else 'the law’s unit: km/h, m or 0/1 flags'})</text>"
    )
    # the band first (under the lines)
    if tl.band_lo:
        upper = " ".join(f"{x(t):.1f},{y(v):.1f}" for t, v in zip(tl.band_time_s, tl.band_hi))
        lower = " ".join(f"{x(t):.1f},{y(v):.1f}" for t, v in reversed(list(zip(tl.band_time_s, tl.band_lo))))
        parts.append(f'<polygon class="band after" data-seeds="{tl.band_seeds}" points="{upper} {lower}" fill="{_BAND}" fill-opacity="0.55" stroke="none"/>')
    parts.append(f'<line class="threshold zero" data-rho="0" x1="{left}" x2="{left + pw}" y1="{y(0.0):.1f}" y2="{y(0.0):.1f}" stroke="#000" stroke-width="1.5"/>')
    parts.append(
        f'<line class="threshold delta" data-rho="{tl.delta:g}" x1="{left}" x2="{left + pw}" y1="{y(tl.delta):.1f}" y2="{y(tl.delta):.1f}" '
        f'stroke="#777" stroke-width="1.5" stroke-dasharray="7 5"/>'
    )
    parts.append(f'<text x="{left + 6}" y="{y(0.0) - 4:.1f}">ρ = 0</text>')
    parts.append(f'<text x="{left + pw - 6}" y="{y(tl.delta) - 4:.1f}" text-anchor="end" fill="#555">δ = {tl.delta:g}</text>')
    if tl.before:
        parts.append(f'<path class="series before" d="{step_path(tl.before_time_s, tl.before)}" fill="none" stroke="{_BEFORE}" stroke-width="2"/>')
    if tl.after:
        parts.append(f'<path class="series after" d="{step_path(tl.after_time_s, tl.after)}" fill="none" stroke="{_AFTER}" stroke-width="2.5"/>')
    r = 5 if small else 7
    for m in tl.moments:
        mx, my = x(m.time_s), y(m.robustness)
        colour = _NEAR if m.kind == "near_miss" else _BEFORE
        cls = "near-miss" if m.kind == "near_miss" else "violation"
        label = ("near miss" if m.kind == "near_miss" else "violation") + ("" if small else f" t = {m.time_s:.1f} s")
        parts.append(
            f'<g class="moment {cls}" data-time-s="{m.time_s:g}" data-rho="{_jf(m.robustness)}" data-index="{m.index}" data-rule="{m.rule}">'
            f'<line x1="{mx:.1f}" x2="{mx:.1f}" y1="{top}" y2="{top + ph}" stroke="{colour}" stroke-width="1" stroke-dasharray="2 3"/>'
            + (
                f'<circle cx="{mx:.1f}" cy="{my:.1f}" r="{r}" fill="#fff" stroke="{colour}" stroke-width="2.5"/>'
                if m.kind == "near_miss"
                else f'<path d="M{mx - r:.1f},{my - r:.1f} L{mx + r:.1f},{my + r:.1f} M{mx - r:.1f},{my + r:.1f} L{mx + r:.1f},{my - r:.1f}" stroke="{colour}" stroke-width="3"/>'
            )
            + _moment_label(mx, top + 16, label, colour, m.kind == "near_miss", left, left + pw, font)
            + "</g>"
        )
    # the legend above the plot
    items = [("before (defaults" + ("" if tl.seed is None else f", seed {tl.seed}") + ")", _BEFORE, "line")]
    if tl.after:
        items.append(("after (the repair" + ("" if tl.seed is None else f", seed {tl.seed}") + ")", _AFTER, "line"))
    if tl.band_lo:
        items.append((f"after, min–max over {tl.band_seeds} seed{'s' if tl.band_seeds != 1 else ''}", _BAND, "box"))
    lx = left
    ly = top - 12
    if small:  # the large plot above carries the legend; a small multiple names its law
        items = []
    for text, colour, kind in items:
        if kind == "line":
            parts.append(f'<line x1="{lx}" x2="{lx + 18}" y1="{ly - 4}" y2="{ly - 4}" stroke="{colour}" stroke-width="3"/>')
        else:
            parts.append(f'<rect x="{lx}" y="{ly - 10}" width="18" height="11" fill="{colour}"/>')
        parts.append(f'<text x="{lx + 23}" y="{ly}">{e(text)}</text>')
        lx += 23 + int(len(text) * font * 0.56) + 16
    if small:
        parts.append(f'<text x="{left}" y="{ly}" font-weight="bold">{e(tl.law)}</text>')
    parts.append("</svg>")
    return "".join(parts)
