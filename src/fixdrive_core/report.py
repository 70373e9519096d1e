"""``RepairReport``: what ``Pipeline.run`` returns, written as JSON, an offline HTML page and Markdown.

The page shows what a reader needs to trust a repair: the two pictures (near-miss and
violation moments), the chosen program and why it was chosen, the law's robustness before
and after (as numbers and over time: ``timeline``), the paper's Fix and Pass rates, every
candidate with its verdict (``VERDICTS``), what the repair costs in normal driving (the
regression suite's metrics before and after, with the change in percent), and the time
(and tokens) each step cost.
The HTML page is self-contained: the pictures are embedded as ``data:`` URLs, there is no
script and no external resource, so it opens offline from any folder.

Fix and Pass (the FixDrive paper's evaluation, arXiv 2502.08260): *Fix* is the share of the proposed
candidates that make the violating replay pass (the record's own seed); *Pass* is the pass
rate over every seed of the chosen (most frequently successful, regression-free) repair.
"""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mudrive
from stlrobust.jsonnum import json_number

from .localise import NEAR_MISS_RULES
from .scene_facts import signed_text
from .timeline import timeline_svg

__all__ = ["Step", "CandidateResult", "RepairReport", "REPORT_FILES", "VERDICTS", "metric_label"]

REPORT_FILES = ("report.json", "report.html", "report.md")

NOT_CHECKED = "not regression-checked"
#: The one verdict vocabulary of the report: a candidate is "passes" only when it passed
#: every seed *and* the regression suite; one never run on the suite says so.
VERDICTS: dict[str, str] = {
    "passes": "passes every seeded replay of the scenario, and the regression suite",
    f"passes the scenario — {NOT_CHECKED}": "passes every seeded replay of the scenario; never run on the regression suite",
    "sometimes": "passes some seeded replays, and the regression suite",
    f"sometimes — {NOT_CHECKED}": "passes some seeded replays; never run on the regression suite",
    "regresses": "passes replays of the scenario but breaks a normal scenario of the regression suite",
    "fails": "passes no seeded replay of the scenario",
}


def _jf(v: Any) -> Any:
    if isinstance(v, float):
        return None if math.isnan(v) else json_number(v, 6)
    return v


@dataclass(frozen=True)
class Step:
    """One step of the loop: its wall time, simulator runs, and LLM tokens and cost if any."""

    name: str
    seconds: float
    runs: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    cost_usd: float | None = None
    subject: str | None = None  # what the step worked on, when a step repeats ("candidate 3")

    @property
    def label(self) -> str:
        return self.name if self.subject is None else f"{self.name}: {self.subject}"

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.name,
            "subject": self.subject,
            "seconds": round(self.seconds, 3),
            "runs": self.runs,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "cost_usd": self.cost_usd,
        }


@dataclass
class CandidateResult:
    """A proposed candidate with its verification over every seed (and its regression check)."""

    candidate: Any  # RepairCandidate
    summary: Any  # verify.Summary
    fixes: bool = False
    regression: Any = None  # pipeline.RegressionResult
    scope: str | None = None  # "local" (footprint and travel-time change within the limits) or "global"; None: not measured

    @property
    def footprint(self) -> float | None:
        """Share of the normal suite's ticks at which this candidate's decision differs from the defaults (None: not measured)."""
        return None if self.regression is None else self.regression.footprint

    @property
    def travel_time_change(self) -> float | None:
        """The normal suite's travel time with this candidate, as a signed share of the defaults' (None: not measured)."""
        return None if self.regression is None else self.regression.travel_time_change

    @property
    def regression_checked(self) -> bool:
        return self.regression is not None

    @property
    def verdict(self) -> str:
        """One of ``VERDICTS``."""
        s = self.summary
        if s.passes == 0:
            return "fails"
        if self.regression is not None and not self.regression.ok:
            return "regresses"
        head = "passes" if s.passes == s.runs else "sometimes"
        if self.regression is None:
            return f"passes the scenario — {NOT_CHECKED}" if head == "passes" else f"sometimes — {NOT_CHECKED}"
        return head

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.candidate.to_dict(),
            "verdict": self.verdict,
            "fixes": self.fixes,
            "scope": self.scope,
            "footprint": _jf(self.footprint),
            "travel_time_change": _jf(self.travel_time_change),
            "avg_speed_change": None if self.regression is None else _jf(self.regression.avg_speed_change),
            "verification": self.summary.to_dict(),
            "runs": [v.to_dict() for v in self.summary.verdicts],
            "regression": None if self.regression is None else self.regression.to_dict(),
        }


@dataclass(frozen=True)
class RepairReport:
    """Everything one repair found. ``chosen`` indexes ``candidates`` (None: no repair)."""

    scenario: str
    title: str
    source: str
    spec: str
    config: dict[str, Any]
    baseline: Any  # verify.Summary of the defaults
    localisation: Any  # localise.Localisation of the violating record
    record_seed: int | None
    law: str | None = None
    candidates: tuple[CandidateResult, ...] = ()
    chosen: int | None = None
    images: dict[str, bytes] = field(default_factory=dict)
    steps: tuple[Step, ...] = ()
    proposals: tuple[dict[str, Any], ...] = ()
    proposal_errors: tuple[dict[str, Any], ...] = ()
    note: str | None = None
    repaired_pass_rate: float = 0.95
    timelines: tuple[Any, ...] = ()  # timeline.LawTimeline of every law of the spec
    holdout: Any = None  # verify.Summary of the chosen repair on the held-out seeds (None: not measured)
    scope: str | None = None  # the chosen repair's scope: "local", "global" (nothing local passed), None (not measured)

    # ------------------------------------------------------------------ figures
    @property
    def chosen_result(self) -> CandidateResult | None:
        return None if self.chosen is None else self.candidates[self.chosen]

    @property
    def fix_rate(self) -> float:
        return sum(c.fixes for c in self.candidates) / len(self.candidates) if self.candidates else 0.0

    @property
    def pass_rate(self) -> float:
        c = self.chosen_result
        return 0.0 if c is None else c.summary.pass_rate

    @property
    def holdout_pass_rate(self) -> float | None:
        """Pass on the held-out seeds (seeds neither the search nor the verification saw)."""
        return None if self.holdout is None else self.holdout.pass_rate

    @property
    def nothing_to_repair(self) -> bool:
        """No law was broken: the runs satisfy the spec (the report says why in ``note``)."""
        return self.law is None and self.note is not None and "nothing to repair" in self.note

    @property
    def baseline_pass_rate(self) -> float:
        return self.baseline.pass_rate

    @property
    def robustness_before(self) -> float:
        return _mean_rho(self.baseline.verdicts)

    @property
    def robustness_after(self) -> float | None:
        c = self.chosen_result
        return None if c is None else _mean_rho(c.summary.verdicts)

    @property
    def regressions(self) -> tuple[str, ...]:
        c = self.chosen_result
        return () if c is None or c.regression is None else c.regression.regressions

    @property
    def repaired(self) -> bool:
        """A repair was chosen, it passes at least ``repaired_pass_rate`` of the seeds (and of
        the held-out seeds, when measured) and does not regress."""
        c = self.chosen_result
        held = self.holdout_pass_rate
        return (
            c is not None and c.summary.pass_rate >= self.repaired_pass_rate and not self.regressions
            and (held is None or held >= self.repaired_pass_rate)
        )

    @property
    def moments(self) -> Any:
        if self.law is None:
            return None
        return self.localisation.law(self.law)

    @property
    def seconds(self) -> float:
        return sum(s.seconds for s in self.steps)

    @property
    def runs(self) -> int:
        return sum(s.runs for s in self.steps)

    @property
    def tried(self) -> int:
        """Candidates evaluated: the proposer's own trail (the search) plus those verified here."""
        own = sum(p.get("tried", 0) for p in self.proposals)
        return own if own else len(self.candidates)

    @property
    def screened_only(self) -> tuple[dict[str, Any], ...]:
        """The candidates the proposer evaluated itself but did not return (the search's
        trail less its proposals): they were never verified on every seed here."""
        verified = {_canonical(c.candidate.text) for c in self.candidates}
        out: list[dict[str, Any]] = []
        seen: set[str] = set()
        for p in self.proposals:
            for t in p.get("trail", ()):
                key = _canonical(str(t.get("program", "")))
                if key in verified or key in seen:
                    continue
                seen.add(key)
                out.append(dict(t))
        return tuple(out)

    @property
    def timeline(self) -> Any:
        """The broken law's timeline (None without one)."""
        for tl in self.timelines:
            if tl.law == self.law:
                return tl
        return None

    def normal_driving_rows(self) -> list[tuple[str, str, Any, Any, str]]:
        """(metric, label, defaults, with the repair, change) of the chosen repair on the
        regression suite: every metric the regression check reports, rendered generically."""
        c = self.chosen_result
        if c is None or c.regression is None:
            return []
        return _metric_rows(c.regression.before_metrics, c.regression.after_metrics)

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        chosen = self.chosen_result
        lm = self.moments
        return {
            "format": "fixdrive-repair-report/1",
            "scenario": self.scenario,
            "title": self.title,
            "source": self.source,
            "law": self.law,
            "sub_rule": None if lm is None or lm.violation is None else lm.violation.sub_rule,
            "repaired": self.repaired,
            "note": self.note,
            "baseline_pass_rate": self.baseline_pass_rate,
            "fix_rate": self.fix_rate,
            "pass_rate": self.pass_rate,
            "holdout_pass_rate": self.holdout_pass_rate,
            "holdout_seeds": None if self.holdout is None else [v.seed for v in self.holdout.verdicts],
            "nothing_to_repair": self.nothing_to_repair,
            "scope": self.scope,
            "footprint": None if self.chosen_result is None else _jf(self.chosen_result.footprint),
            "travel_time_change": None if self.chosen_result is None else _jf(self.chosen_result.travel_time_change),
            "robustness_before": _jf(self.robustness_before),
            "robustness_after": _jf(self.robustness_after),
            "regressions": list(self.regressions),
            "candidates_tried": self.tried,
            "candidates_screened_only": list(self.screened_only),
            "verdicts": VERDICTS,
            "seconds": round(self.seconds, 3),
            "simulator_runs": self.runs,
            "record_seed": self.record_seed,
            "chosen": None
            if chosen is None
            else {"index": self.chosen, "text": chosen.candidate.text, "rationale": chosen.candidate.rationale, "pass_rate": chosen.summary.pass_rate},
            "regression": None if chosen is None or chosen.regression is None else chosen.regression.to_dict(),
            "baseline": {**self.baseline.to_dict(), "runs_detail": [v.to_dict() for v in self.baseline.verdicts]},
            "localisation": self.localisation.to_dict(),
            "candidates": [c.to_dict() for c in self.candidates],
            "proposals": list(self.proposals),
            "proposal_errors": list(self.proposal_errors),
            "steps": [s.to_dict() for s in self.steps],
            "normal_driving": [
                {"metric": k, "label": label, "defaults": _jf(b), "with_repair": _jf(a), "change": ch}
                for k, label, b, a, ch in self.normal_driving_rows()
            ],
            "timelines": [tl.to_dict() for tl in self.timelines],
            "tokens": {
                "prompt": sum(s.prompt_tokens for s in self.steps),
                "completion": sum(s.completion_tokens for s in self.steps),
            },
            "spec": self.spec,
            "config": self.config,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, ensure_ascii=False, allow_nan=False)

    # ------------------------------------------------------------------ pages
    def _headline(self) -> str:
        if self.law is None:
            return self.note or "nothing to repair"
        if self.chosen is None:
            return f"no repair found for {self.law}: {len(self.candidates)} candidate(s), none passed a replay without regressions"
        verdict = "repaired" if self.repaired else "partly repaired"
        if self.scope == "global":
            verdict += " (global: no local repair passed)"
        held = "" if self.holdout is None else f", {self.holdout_pass_rate:.0%} of {self.holdout.runs} held-out ones"
        checked = "" if self.chosen_result.regression_checked else f" ({NOT_CHECKED})"
        return (
            f"{verdict}: {self.law} passes {self.pass_rate:.0%} of {self.chosen_result.summary.runs} seeded replays{held} "
            f"(at the defaults {self.baseline_pass_rate:.0%}){checked}"
        )

    def _violation_text(self) -> str | None:
        """The violation and the near miss shown, in one paragraph (plain text)."""
        lm = self.moments
        if lm is None or lm.violation is None:
            return None
        v = lm.violation
        text = (
            f"Law {self.law} (sub-rule {v.sub_rule or self.law}) on seed {self.record_seed}: violation (ρ ≤ 0) at "
            f"t = {v.time:.1f} s (scene {v.index}, ρ = {signed_text(v.robustness)})"
        )
        shown = lm.shown_near_miss
        if shown is None:
            return text + "; no near miss (ρ never came within δ before)."
        if shown.rule == "first":
            return text + f", near miss (ρ ≤ δ = {shown.threshold:g}) at t = {shown.time:.1f} s (scene {shown.index}, ρ = {signed_text(shown.robustness)})."
        return (
            text + f". ρ ≤ δ = {shown.threshold:g} already held at the first sample (scene 0), so the near miss by "
            f"definition is the start of the drive; the near miss shown is {NEAR_MISS_RULES[shown.rule].split('; shown instead: ')[-1]}: "
            f"t = {shown.time:.1f} s (scene {shown.index}, ρ = {signed_text(shown.robustness)})."
        )

    def _result_rows(self) -> list[tuple[str, str]]:
        c = self.chosen_result
        return [
            ("baseline pass rate", f"{self.baseline_pass_rate:.0%} ({self.baseline.passes}/{self.baseline.runs})"),
            ("Fix (candidates that repair the violating replay)", f"{self.fix_rate:.0%} of {len(self.candidates)}"),
            ("Pass (chosen repair over every seed)", f"{self.pass_rate:.0%}"),
            ("Pass on held-out seeds", _show_share(self.holdout_pass_rate)),
            ("footprint on the normal suite (ticks changed)", _show_share(None if c is None else c.footprint)),
            ("travel-time change on the normal suite", _show_share(None if c is None else c.travel_time_change, signed=True)),
            ("robustness before → after (mean over seeds)", f"{_show(self.robustness_before)} → {_show(self.robustness_after)}"),
            ("candidates tried", f"{self.tried} ({len(self.candidates)} verified on every seed, {len(self.screened_only)} screened by the proposer only)"
             if self.screened_only else str(self.tried)),
            ("simulator runs", str(self.runs)),
            ("seconds", f"{self.seconds:.1f}"),
        ]

    def _regression_text(self) -> str | None:
        c = self.chosen_result
        if c is None or c.regression is None:
            return None
        reg = c.regression
        per = len(reg.after) // max(1, len(reg.scenarios))
        return f"{len(reg.scenarios)} normal scenarios × {per} seed(s) at the defaults and with the chosen repair: " + (
            "no regression." if reg.ok else "regressions: " + "; ".join(reg.regressions)
        )

    def _step_labels(self) -> list[str]:
        # a step that repeats without a subject gets its number, so no two rows read the same
        labels = [s.label for s in self.steps]
        counts: dict[str, int] = {}
        out = []
        for lab in labels:
            counts[lab] = counts.get(lab, 0) + 1
            out.append(lab if labels.count(lab) == 1 else f"{lab} ({counts[lab]})")
        return out

    def _screened_note(self) -> str:
        n = len(self.screened_only)
        return (
            f"The proposer evaluated {n} more candidate(s) itself on its screening replays (a few seeds) and did not "
            "return them: a search returns only what passed its confirmation (or its best-scoring candidates when "
            "nothing passed), so these were never verified on every seed nor regression-checked."
        )

    def markdown(self, *, images: dict[str, str] | None = None) -> str:
        """The report as Markdown; ``images`` maps a picture (a moment, ``timeline:<law>``) to the file name to link."""
        d = self.to_dict()
        images = images or {}
        lines = [f"# FixDrive repair: {self.scenario}", "", f"**{self._headline()}**", ""]
        if self.title:
            lines += [self.title, ""]
        text = self._violation_text()
        if text is not None:
            lines += ["## The violation", "", text, ""]
            for kind in ("near_miss", "violation"):
                if kind in images:
                    lines.append(f"![{kind.replace('_', ' ')} moment]({images[kind]})")
            lines.append("")
        tl = self.timeline
        if tl is not None:
            lines += ["## Robustness over time", "", _timeline_caption(tl), ""]
            if f"timeline:{tl.law}" in images:
                lines += [f"![robustness of {tl.law} over time]({images[f'timeline:{tl.law}']})", ""]
        lines += ["## Result", "", "| | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in self._result_rows()]
        lines.append("")
        c = self.chosen_result
        if c is not None:
            lines += ["## The chosen repair", "", "```", c.candidate.text.rstrip(), "```", ""]
            if c.candidate.rationale:
                lines += [f"Why: {c.candidate.rationale}", ""]
        rows = self.normal_driving_rows()
        if rows:
            lines += [
                "## What the repair costs in normal driving (regression suite)",
                "",
                self._regression_text() or "",
                "",
                "| metric | defaults | with the repair | change |",
                "|---|---|---|---|",
            ]
            lines += [f"| {label} | {_show(_scaled(k, b))} | {_show(_scaled(k, a))} | {ch} |" for k, label, b, a, ch in rows]
            notes = [f"*{metric_label(k)}*: {_METRIC_NOTES[k]}" for k, *_ in rows if k in _METRIC_NOTES]
            if notes:
                lines += [""] + [f"- {n}" for n in notes]
            lines.append("")
        lines += ["## Every candidate", "", "Verdicts: " + "; ".join(f"**{k}**: {v}" for k, v in VERDICTS.items()) + ".", ""]
        lines += ["| # | verdict | passes | mean ρ | fixes | program |", "|---|---|---|---|---|---|"]
        for i, r in enumerate(self.candidates):
            prog = " ".join(r.candidate.text.split()).replace("|", "\\|")
            lines.append(f"| {i}{' (chosen)' if i == self.chosen else ''} | {r.verdict} | {r.summary.passes}/{r.summary.runs} | {_show(r.summary.mean_robustness)} | {'yes' if r.fixes else 'no'} | `{prog}` |")
        screened = self.screened_only
        if screened:
            lines += ["", "### Screened by the proposer only", "", self._screened_note(), ""]
            lines += ["| stage | passes (screening) | mean ρ | program |", "|---|---|---|---|"]
            for t in screened:
                prog = " ".join(str(t.get("program", "")).split()).replace("|", "\\|")
                lines.append(f"| {t.get('stage', '')} | {_screen_passes(t)} | {_show(_num(t.get('mean_robustness')))} | `{prog}` |")
        if len(self.timelines) > 1 or (self.timelines and self.timeline is None):
            lines += ["", "## Every law of the spec over time", ""]
            for t in self.timelines:
                key = f"timeline:{t.law}"
                lines.append(f"- `{t.law}`: " + _timeline_caption(t, short=True) + (f" ![{t.law}]({images[key]})" if key in images else ""))
        lines += ["", "## Cost of each step", "", "| step | seconds | simulator runs | prompt tokens | completion tokens | cost (USD) |", "|---|---|---|---|---|---|"]
        for s, label in zip(self.steps, self._step_labels()):
            cost = "—" if s.cost_usd is None else f"{s.cost_usd:.4f}"
            lines.append(f"| {label} | {s.seconds:.2f} | {s.runs} | {s.prompt_tokens} | {s.completion_tokens} | {cost} |")
        lines += ["", f"Report format `{d['format']}`; the JSON holds every run."]
        return "\n".join(lines) + "\n"

    def html(self) -> str:
        """A self-contained page (pictures as data URLs, plots as inline SVG, no script, no external resource)."""
        e = html.escape
        c = self.chosen_result
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>FixDrive repair: {e(self.scenario)}</title>",
            "<style>body{font-family:system-ui,sans-serif;max-width:1180px;margin:2em auto;padding:0 1em;color:#222;line-height:1.4}"
            "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:left;vertical-align:top}"
            "td.num{text-align:right;font-variant-numeric:tabular-nums}"
            "pre{background:#f4f4f4;padding:.6em 1em;overflow:auto;margin:0}.ok{color:#176f2c}.bad{color:#a11}"
            "figure{display:inline-block;margin:0 1em 1em 0;vertical-align:top}figure img{width:560px;max-width:100%;border:1px solid #ccc}"
            ".plot{margin:1em 0}.multiples{display:grid;grid-template-columns:repeat(auto-fill,minmax(360px,1fr));gap:12px}"
            ".multiples figure{margin:0;display:block}figcaption{font-size:.9em;color:#444}"
            "td.verdict{white-space:nowrap}code{font-size:.92em}details summary{color:#555;cursor:pointer}</style>",
            "</head><body>",
            f"<h1>FixDrive repair: {e(self.scenario)}</h1>",
            f'<p class="{"ok" if self.repaired else "bad"}"><strong>{e(self._headline())}</strong></p>',
        ]
        if self.title:
            parts.append(f"<p>{e(self.title)}</p>")
        text = self._violation_text()
        if text is not None:
            parts.append("<h2>The violation</h2>")
            parts.append(f"<p>{e(text)}</p>")
            for kind in ("near_miss", "violation"):
                png = self.images.get(kind)
                if png:
                    url = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
                    parts.append(f'<figure><img src="{url}" alt="{kind.replace("_", " ")} moment"><figcaption>{kind.replace("_", " ")} moment</figcaption></figure>')
        tl = self.timeline
        if tl is not None:
            parts.append("<h2>Robustness over time</h2>")
            parts.append(f'<figure class="plot" style="display:block">{timeline_svg(tl)}<figcaption>{e(_timeline_caption(tl))}</figcaption></figure>')
        parts.append("<h2>Result</h2><table>")
        for k, v in self._result_rows():
            parts.append(f"<tr><th>{e(k)}</th><td>{e(v)}</td></tr>")
        parts.append("</table>")
        if c is not None:
            parts.append("<h2>The chosen repair</h2>")
            parts.append(f"<pre>{e(c.candidate.text)}</pre>")
            if c.candidate.rationale:
                parts.append(f"<p><strong>Why:</strong> {e(c.candidate.rationale)}</p>")
        rows = self.normal_driving_rows()
        if rows:
            parts.append("<h2>What the repair costs in normal driving (regression suite)</h2>")
            parts.append(f"<p>{e(self._regression_text() or '')}</p>")
            parts.append("<table><tr><th>metric</th><th>defaults</th><th>with the repair</th><th>change</th></tr>")
            for k, label, b, a, ch in rows:
                note = _METRIC_NOTES.get(k)
                head = f'<abbr title="{e(note)}">{e(label)}</abbr>' if note else e(label)
                parts.append(f'<tr><td>{head}</td><td class="num">{e(_show(_scaled(k, b)))}</td><td class="num">{e(_show(_scaled(k, a)))}</td><td class="num">{e(ch)}</td></tr>')
            parts.append("</table>")
            notes = [(metric_label(k), _METRIC_NOTES[k]) for k, *_ in rows if k in _METRIC_NOTES]
            if notes:
                parts.append("<ul>" + "".join(f"<li><em>{e(n)}</em>: {e(t)}</li>" for n, t in notes) + "</ul>")
        parts.append("<h2>Every candidate</h2>")
        parts.append('<table class="verdicts"><tr><th>verdict</th><th>meaning</th></tr>' + "".join(f"<tr><td>{e(k)}</td><td>{e(v)}</td></tr>" for k, v in VERDICTS.items()) + "</table>")
        parts.append("<table><tr><th>#</th><th>verdict</th><th>passes</th><th>mean ρ</th><th>fixes</th><th>program (and why the proposer chose it)</th></tr>")
        for i, r in enumerate(self.candidates):
            why = f"<details><summary>why</summary>{e(r.candidate.rationale)}</details>" if r.candidate.rationale else ""
            parts.append(
                f"<tr><td>{i}{' (chosen)' if i == self.chosen else ''}</td><td class=\"verdict\">{e(r.verdict)}</td><td class=\"num\">{r.summary.passes}/{r.summary.runs}</td>"
                f"<td class=\"num\">{e(_show(r.summary.mean_robustness))}</td><td>{'yes' if r.fixes else 'no'}</td>"
                f"<td><code>{e(_one_line(r.candidate.text))}</code>{why}</td></tr>"
            )
        parts.append("</table>")
        screened = self.screened_only
        if screened:
            parts.append("<h3>Screened by the proposer only</h3>")
            parts.append(f"<p>{e(self._screened_note())}</p>")
            parts.append("<table><tr><th>stage</th><th>passes (screening)</th><th>mean ρ</th><th>program</th></tr>")
            for t in screened:
                parts.append(
                    f"<tr><td>{e(str(t.get('stage', '')))}</td><td>{e(_screen_passes(t))}</td><td>{e(_show(_num(t.get('mean_robustness'))))}</td>"
                    f"<td><code>{e(_one_line(str(t.get('program', ''))))}</code></td></tr>"
                )
            parts.append("</table>")
        if len(self.timelines) > 1 or (self.timelines and self.timeline is None):
            parts.append("<h2>Every law of the spec over time</h2>")
            parts.append('<div class="multiples">')
            for t in self.timelines:
                parts.append(f"<figure>{timeline_svg(t, width_px=520, height_px=260, small=True)}<figcaption>{e(_timeline_caption(t, short=True))}</figcaption></figure>")
            parts.append("</div>")
        parts.append("<h2>Cost of each step</h2><table><tr><th>step</th><th>seconds</th><th>simulator runs</th><th>prompt tokens</th><th>completion tokens</th><th>cost (USD)</th></tr>")
        for s, label in zip(self.steps, self._step_labels()):
            cost = "—" if s.cost_usd is None else f"{s.cost_usd:.4f}"
            parts.append(f'<tr><td>{e(label)}</td><td class="num">{s.seconds:.2f}</td><td class="num">{s.runs}</td><td class="num">{s.prompt_tokens}</td><td class="num">{s.completion_tokens}</td><td class="num">{cost}</td></tr>')
        parts.append("</table>")
        if self.proposal_errors:
            parts.append("<h2>Proposer errors</h2><pre>" + e(json.dumps(list(self.proposal_errors), indent=2)) + "</pre>")
        parts.append(f"<details><summary>spec</summary><pre>{e(self.spec)}</pre></details>")
        parts.append("</body></html>")
        return "\n".join(parts) + "\n"

    def save(self, directory: str | Path) -> Path:
        """Write report.json, report.html, report.md, the pictures, the robustness plots
        (``robustness_<law>.svg``) and the chosen program; returns the HTML path."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        names: dict[str, str] = {}
        for kind, png in self.images.items():
            name = f"{kind}.png"
            (out / name).write_bytes(png)
            names[kind] = name
        for tl in self.timelines:
            name = "robustness_" + "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in tl.law) + ".svg"
            small = tl.law != self.law
            svg = timeline_svg(tl, width_px=520 if small else 1040, height_px=260 if small else 380, small=small, standalone=True)
            (out / name).write_text('<?xml version="1.0" encoding="utf-8"?>\n' + svg + "\n", encoding="utf-8")
            names[f"timeline:{tl.law}"] = name
        c = self.chosen_result
        if c is not None:
            (out / "repair.mud").write_text(c.candidate.text, encoding="utf-8")
        (out / "report.json").write_text(self.to_json() + "\n", encoding="utf-8")
        (out / "report.md").write_text(self.markdown(images=names), encoding="utf-8")
        page = out / "report.html"
        page.write_text(self.html(), encoding="utf-8")
        return page


def _timeline_caption(tl: Any, *, short: bool = False) -> str:
    """What the plot shows, in words (also the Markdown's text for it)."""
    seed = "" if tl.seed is None else f" on seed {tl.seed}"
    v = next((m for m in tl.moments if m.kind == "violation"), None)
    n = next((m for m in tl.moments if m.kind == "near_miss"), None)
    after_v = next((m for m in tl.after_moments if m.kind == "violation"), None)
    final_b = tl.before[-1] if tl.before else math.nan
    final_a = tl.after[-1] if tl.after else None
    if short:
        head = f"before {signed_text(final_b)}" + ("" if final_a is None else f" → after {signed_text(final_a)}") + " (ρ of the whole run)"
        return head + (f"; violated at t = {v.time_s:.1f} s before the repair" if v else "") + (f"; violated at t = {after_v.time_s:.1f} s after it" if after_v else "")
    parts = [f"ρ of every prefix of {tl.law}{seed}, at the defaults (before)"]
    if tl.after:
        parts.append(f" and with the chosen repair (after; the band: min–max over {tl.band_seeds} seeds, a finished run holding its last value)")
    parts.append(f"; the solid line is ρ = 0 (broken at or below it), the dashed line ρ = δ = {tl.delta:g} (the near-miss threshold).")
    if n is not None:
        parts.append(f" Near miss shown at t = {n.time_s:.1f} s" + ("" if n.rule == "first" else f" (rule “{n.rule.replace('_', ' ')}”: ρ ≤ δ from the first sample)") + ";")
    if v is not None:
        parts.append(f" violation at t = {v.time_s:.1f} s.")
    if tl.after:
        parts.append(f" After the repair ρ ends at {signed_text(final_a)}" + (f" and is violated at t = {after_v.time_s:.1f} s." if after_v else " and is never at or below 0."))
    return "".join(parts)


def _one_line(text: str) -> str:
    """A program on one line (the page's tables; the chosen program is shown in full)."""
    return " ".join(text.split())


def _canonical(text: str) -> str:
    """A program's text in canonical form (the search's trail is not formatted), else its words."""
    try:
        return mudrive.format(mudrive.parse(text))
    except Exception:  # an unparsable trail entry is compared by its words
        return " ".join(text.split())


def _screen_passes(t: dict[str, Any]) -> str:
    runs = int(t.get("runs") or 0)
    rate = _num(t.get("pass_rate"))
    if not runs or rate is None:
        return "—"
    return f"{round(rate * runs)}/{runs}"


def _num(v: Any) -> float | None:
    if isinstance(v, bool) or v is None:
        return None
    if isinstance(v, (int, float)):
        return float(v)
    if v in ("inf", "-inf"):
        return math.inf if v == "inf" else -math.inf
    return None


# metric names end in their unit (style: units in names); the label says it in words
_UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_mps2", "m/s²"), ("_mps", "m/s"), ("_kmh", "km/h"), ("_kj", "kJ"), ("_j", "kJ"), ("_m2", "m²"), ("_m", "m"),
    ("_s", "s"), ("_pct", "%"), ("_rate", "%"), ("_kg", "kg"),
)

#: What a metric means where its name alone does not say it (sim/metrics.py).
_METRIC_NOTES: dict[str, str] = {
    "energy_j": "the paper's energy estimate Σ ½·m·(v²ₜ₊₁ − v²ₜ) with m = 1500 kg, summed over the suite; the sum telescopes "
    "to the change in kinetic energy between a run's start and end, so it is negative when runs end slower than they start",
    "traction_energy_j": "the positive terms of the paper's energy sum only: the kinetic energy the drive train supplied",
    "stop_time_s": "time below 0.1 m/s, summed over the suite",
    "finish_rate": "share of the normal runs that reach their destination",
    "accidents": "runs with a collision",
}


def metric_label(key: str) -> str:
    """``avg_speed_mps`` → "avg speed (m/s)": the unit from the name's suffix."""
    for suffix, unit in _UNIT_SUFFIXES:
        if key.endswith(suffix):
            return f"{key[: -len(suffix)].replace('_', ' ')} ({unit})" if suffix != "_rate" else f"{key.replace('_', ' ')} (%)"
    return key.replace("_", " ")


def _scaled(key: str, v: Any) -> Any:
    """Values in the label's unit: joules as kJ, rates as percent."""
    x = _num(v)
    if x is None or not math.isfinite(x) or isinstance(v, bool):
        return _num(v) if _num(v) is not None else v
    if key.endswith("_j"):
        return x / 1000.0
    if key.endswith("_rate"):
        return x * 100.0
    return v


def _change(b: Any, a: Any) -> str:
    """The change from ``b`` to ``a`` in percent of |b| ("—" where it has no meaning)."""
    x, y = _num(b), _num(a)
    if x is None or y is None or isinstance(b, bool) or isinstance(a, bool) or not (math.isfinite(x) and math.isfinite(y)):
        return "—" if x != y else "0 %"
    if x == 0.0:
        return "0 %" if y == 0.0 else "—"
    pct = (y - x) / abs(x) * 100.0
    text = f"{pct:+.1f} %"
    return "0 %" if text in ("+0.0 %", "-0.0 %") else text.replace("-", "−")


def _metric_rows(before: dict[str, Any], after: dict[str, Any]) -> list[tuple[str, str, Any, Any, str]]:
    """Every metric of either side (nested dicts one level deep as ``outer.inner``), in the
    order the regression check reports them."""

    def flat(d: dict[str, Any]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, dict):
                for k2, v2 in v.items():
                    if not isinstance(v2, (dict, list)):
                        out[f"{k}.{k2}"] = v2
            elif not isinstance(v, list):
                out[k] = v
        return out

    fb, fa = flat(before or {}), flat(after or {})
    keys = list(fb) + [k for k in fa if k not in fb]
    rows = []
    for k in keys:
        b, a = fb.get(k), fa.get(k)
        label = ".".join(metric_label(p) if i == len(k.split(".")) - 1 else p for i, p in enumerate(k.split(".")))
        rows.append((k.rsplit(".", 1)[-1] if "." not in k else k, label, b, a, _change(b, a)))
    return rows


def _mean_rho(verdicts: Any) -> float:
    vals = [v.robustness for v in verdicts if v.error is None]
    if not vals:
        return -math.inf
    finite = [v for v in vals if math.isfinite(v)]
    if len(finite) != len(vals):
        return min(vals) if min(vals) < 0 else max(vals)
    return float(sum(vals) / len(vals))


def _show_share(v: float | None, *, signed: bool = False) -> str:
    if v is None:
        return "—"
    return f"{v:+.1%}" if signed else f"{v:.1%}"


def _show(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int,)):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "—"
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        text = f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
        return "0" if text in ("-0", "0") else text
    if v in ("inf", "-inf"):
        return "∞" if v == "inf" else "−∞"
    return str(v)
