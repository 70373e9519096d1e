"""``RepairReport``: what ``Pipeline.run`` returns, written as JSON, an offline HTML page and Markdown.

The page shows what a reader needs to trust a repair: the two pictures (near-miss and
violation moments), the chosen program and why it was chosen, the law's robustness before
and after, the paper's Fix and Pass rates, every candidate with its verdict, the
regression suite's metrics before and after, and the time (and tokens) each step cost.
The HTML page is self-contained: the pictures are embedded as ``data:`` URLs, there is no
script and no external resource, so it opens offline from any folder.

Fix and Pass (``notes/fixdrive-method.md``, evaluation): *Fix* is the share of the proposed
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

__all__ = ["Step", "CandidateResult", "RepairReport", "REPORT_FILES"]

REPORT_FILES = ("report.json", "report.html", "report.md")


def _jf(v: Any) -> Any:
    if isinstance(v, float):
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return round(v, 6)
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

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.name,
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

    @property
    def footprint(self) -> float | None:
        """Share of the normal suite's ticks at which this candidate's decision differs from the defaults (None: not measured)."""
        return None if self.regression is None else self.regression.footprint

    @property
    def travel_time_change(self) -> float | None:
        """The normal suite's travel time with this candidate, as a signed share of the defaults' (None: not measured)."""
        return None if self.regression is None else self.regression.travel_time_change

    @property
    def verdict(self) -> str:
        s = self.summary
        if s.passes == 0:
            return "fails"
        if self.regression is not None and not self.regression.ok:
            return "regresses"
        return "passes" if s.passes == s.runs else "sometimes"

    def to_dict(self) -> dict[str, Any]:
        return {
            **self.candidate.to_dict(),
            "verdict": self.verdict,
            "fixes": self.fixes,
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
        """A repair was chosen, it passes at least ``repaired_pass_rate`` of the seeds and does not regress."""
        c = self.chosen_result
        return c is not None and c.summary.pass_rate >= self.repaired_pass_rate and not self.regressions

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
            "robustness_before": _jf(self.robustness_before),
            "robustness_after": _jf(self.robustness_after),
            "regressions": list(self.regressions),
            "candidates_tried": self.tried,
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
        return f"{verdict}: {self.law} passes {self.pass_rate:.0%} of {self.chosen_result.summary.runs} seeded replays (at the defaults {self.baseline_pass_rate:.0%})"

    def _regression_rows(self) -> list[tuple[str, Any, Any]]:
        c = self.chosen_result
        if c is None or c.regression is None:
            return []
        b, a = c.regression.before_metrics, c.regression.after_metrics
        return [(k, b.get(k), a.get(k)) for k in b]

    def markdown(self, *, images: dict[str, str] | None = None) -> str:
        """The report as Markdown; ``images`` maps a moment to the file name to link."""
        d = self.to_dict()
        lines = [f"# FixDrive repair: {self.scenario}", "", f"**{self._headline()}**", ""]
        if self.title:
            lines += [self.title, ""]
        lm = self.moments
        if lm is not None and lm.violation is not None:
            near = lm.near_miss
            lines += [
                "## The violation",
                "",
                f"Law `{self.law}` (sub-rule `{lm.violation.sub_rule or self.law}`) on seed {self.record_seed}: "
                f"violation at t = {lm.violation.time:.1f} s (scene {lm.violation.index}), "
                + (f"near miss (ρ ≤ {near.threshold:g}) at t = {near.time:.1f} s (scene {near.index})." if near else "no near miss."),
                "",
            ]
            for kind in ("near_miss", "violation"):
                if images and kind in images:
                    lines.append(f"![{kind.replace('_', ' ')} moment]({images[kind]})")
            lines.append("")
        lines += ["## Result", "", "| | value |", "|---|---|"]
        lines += [
            f"| baseline pass rate | {self.baseline_pass_rate:.0%} ({self.baseline.passes}/{self.baseline.runs}) |",
            f"| Fix (candidates that repair the violating replay) | {self.fix_rate:.0%} of {len(self.candidates)} |",
            f"| Pass (chosen repair over every seed) | {self.pass_rate:.0%} |",
            f"| robustness before → after (mean over seeds) | {_show(self.robustness_before)} → {_show(self.robustness_after)} |",
            f"| candidates tried | {self.tried} |",
            f"| simulator runs | {self.runs} |",
            f"| seconds | {self.seconds:.1f} |",
            "",
        ]
        c = self.chosen_result
        if c is not None:
            lines += ["## The chosen repair", "", "```", c.candidate.text.rstrip(), "```", ""]
            if c.candidate.rationale:
                lines += [f"Why: {c.candidate.rationale}", ""]
        rows = self._regression_rows()
        if rows:
            reg = c.regression  # type: ignore[union-attr]
            lines += [
                "## Regression suite",
                "",
                f"{len(reg.scenarios)} normal scenarios × {len(reg.after) // max(1, len(reg.scenarios))} seed(s): "
                + ("no regression." if reg.ok else "regressions: " + "; ".join(reg.regressions)),
                "",
                "| metric | defaults | with the repair |",
                "|---|---|---|",
            ]
            lines += [f"| {k} | {_show(b)} | {_show(a)} |" for k, b, a in rows]
            lines.append("")
        lines += ["## Every candidate", "", "| # | verdict | passes | mean ρ | fixes | program |", "|---|---|---|---|---|---|"]
        for i, r in enumerate(self.candidates):
            prog = " ".join(r.candidate.text.split()).replace("|", "\\|")
            lines.append(f"| {i}{' (chosen)' if i == self.chosen else ''} | {r.verdict} | {r.summary.passes}/{r.summary.runs} | {_show(r.summary.mean_robustness)} | {'yes' if r.fixes else 'no'} | `{prog}` |")
        lines += ["", "## Cost of each step", "", "| step | seconds | simulator runs | prompt tokens | completion tokens | cost (USD) |", "|---|---|---|---|---|---|"]
        for s in self.steps:
            cost = "—" if s.cost_usd is None else f"{s.cost_usd:.4f}"
            lines.append(f"| {s.name} | {s.seconds:.2f} | {s.runs} | {s.prompt_tokens} | {s.completion_tokens} | {cost} |")
        lines += ["", f"Report format `{d['format']}`; the JSON holds every run."]
        return "\n".join(lines) + "\n"

    def html(self) -> str:
        """A self-contained page (pictures as data URLs, no script, no external resource)."""
        e = html.escape
        c = self.chosen_result
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            f"<title>FixDrive repair: {e(self.scenario)}</title>",
            "<style>body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
            "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:left;vertical-align:top}"
            "pre{background:#f4f4f4;padding:1em;overflow:auto}.ok{color:#176f2c}.bad{color:#a11}"
            "figure{display:inline-block;margin:0 1em 1em 0}img{max-width:520px;border:1px solid #ccc}</style>",
            "</head><body>",
            f"<h1>FixDrive repair: {e(self.scenario)}</h1>",
            f'<p class="{"ok" if self.repaired else "bad"}"><strong>{e(self._headline())}</strong></p>',
        ]
        if self.title:
            parts.append(f"<p>{e(self.title)}</p>")
        lm = self.moments
        if lm is not None and lm.violation is not None:
            parts.append("<h2>The violation</h2>")
            near = lm.near_miss
            parts.append(
                f"<p>Law <code>{e(self.law or '')}</code> (sub-rule <code>{e(lm.violation.sub_rule or self.law or '')}</code>) on seed {self.record_seed}: "
                f"violation at t = {lm.violation.time:.1f} s (scene {lm.violation.index})"
                + (f", near miss (ρ ≤ {near.threshold:g}) at t = {near.time:.1f} s (scene {near.index})." if near else ".")
                + "</p>"
            )
            for kind in ("near_miss", "violation"):
                png = self.images.get(kind)
                if png:
                    url = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
                    parts.append(f'<figure><img src="{url}" alt="{kind.replace("_", " ")} moment"><figcaption>{kind.replace("_", " ")} moment</figcaption></figure>')
        parts.append("<h2>Result</h2><table>")
        for k, v in (
            ("baseline pass rate", f"{self.baseline_pass_rate:.0%} ({self.baseline.passes}/{self.baseline.runs})"),
            ("Fix (candidates that repair the violating replay)", f"{self.fix_rate:.0%} of {len(self.candidates)}"),
            ("Pass (chosen repair over every seed)", f"{self.pass_rate:.0%}"),
            ("robustness before → after (mean over seeds)", f"{_show(self.robustness_before)} → {_show(self.robustness_after)}"),
            ("candidates tried", str(self.tried)),
            ("simulator runs", str(self.runs)),
            ("seconds", f"{self.seconds:.1f}"),
        ):
            parts.append(f"<tr><th>{e(k)}</th><td>{e(v)}</td></tr>")
        parts.append("</table>")
        if c is not None:
            parts.append("<h2>The chosen repair</h2>")
            parts.append(f"<pre>{e(c.candidate.text)}</pre>")
            if c.candidate.rationale:
                parts.append(f"<p><strong>Why:</strong> {e(c.candidate.rationale)}</p>")
        rows = self._regression_rows()
        if rows:
            reg = c.regression  # type: ignore[union-attr]
            parts.append("<h2>Regression suite</h2>")
            parts.append(
                f"<p>{len(reg.scenarios)} normal scenarios: "
                + (e("no regression.") if reg.ok else e("regressions: " + "; ".join(reg.regressions)))
                + "</p><table><tr><th>metric</th><th>defaults</th><th>with the repair</th></tr>"
            )
            for k, b, a in rows:
                parts.append(f"<tr><td>{e(k)}</td><td>{e(_show(b))}</td><td>{e(_show(a))}</td></tr>")
            parts.append("</table>")
        parts.append("<h2>Every candidate</h2><table><tr><th>#</th><th>verdict</th><th>passes</th><th>mean ρ</th><th>fixes</th><th>program</th><th>rationale</th></tr>")
        for i, r in enumerate(self.candidates):
            parts.append(
                f"<tr><td>{i}{' (chosen)' if i == self.chosen else ''}</td><td>{e(r.verdict)}</td><td>{r.summary.passes}/{r.summary.runs}</td>"
                f"<td>{e(_show(r.summary.mean_robustness))}</td><td>{'yes' if r.fixes else 'no'}</td><td><pre>{e(r.candidate.text)}</pre></td>"
                f"<td>{e(r.candidate.rationale or '')}</td></tr>"
            )
        parts.append("</table><h2>Cost of each step</h2><table><tr><th>step</th><th>seconds</th><th>simulator runs</th><th>prompt tokens</th><th>completion tokens</th><th>cost (USD)</th></tr>")
        for s in self.steps:
            cost = "—" if s.cost_usd is None else f"{s.cost_usd:.4f}"
            parts.append(f"<tr><td>{e(s.name)}</td><td>{s.seconds:.2f}</td><td>{s.runs}</td><td>{s.prompt_tokens}</td><td>{s.completion_tokens}</td><td>{cost}</td></tr>")
        parts.append("</table>")
        if self.proposal_errors:
            parts.append("<h2>Proposer errors</h2><pre>" + e(json.dumps(list(self.proposal_errors), indent=2)) + "</pre>")
        parts.append(f"<details><summary>spec</summary><pre>{e(self.spec)}</pre></details>")
        parts.append("</body></html>")
        return "\n".join(parts) + "\n"

    def save(self, directory: str | Path) -> Path:
        """Write report.json, report.html, report.md, the pictures and the chosen program; returns the HTML path."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        names: dict[str, str] = {}
        for kind, png in self.images.items():
            name = f"{kind}.png"
            (out / name).write_bytes(png)
            names[kind] = name
        c = self.chosen_result
        if c is not None:
            (out / "repair.mud").write_text(c.candidate.text, encoding="utf-8")
        (out / "report.json").write_text(self.to_json() + "\n", encoding="utf-8")
        (out / "report.md").write_text(self.markdown(images=names), encoding="utf-8")
        page = out / "report.html"
        page.write_text(self.html(), encoding="utf-8")
        return page


def _mean_rho(verdicts: Any) -> float:
    vals = [v.robustness for v in verdicts if v.error is None]
    if not vals:
        return -math.inf
    finite = [v for v in vals if math.isfinite(v)]
    if len(finite) != len(vals):
        return min(vals) if min(vals) < 0 else max(vals)
    return float(sum(vals) / len(vals))


def _show(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int,)):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)
