"""``fixdrive localise | render | prompt | propose``: FixDrive's front half on the command line.

RECORD is a LawBreaker JSON record or a record in the project's format; the records
package picks the reader from the file.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path
from typing import Any, Optional

import typer

from . import app

_EXIT_ERROR = 1
# the command ran to its end but produced nothing usable (no candidate accepted, no repair
# found): distinct from a bad input (1) and a bad option (2), so scripts can tell them apart
EXIT_NOTHING_FOUND = 3


# ------------------------------------------------------------------ shared helpers


# a rendered diagnostic already says "error:" after its place (file:line:col: error: ...)
_RENDERED = re.compile(r"^[^\n]*?\berror: ")


def _fail(exc: Exception) -> None:
    text = str(exc)
    typer.echo(text if _RENDERED.match(text) else f"error: {text}", err=True)
    raise typer.Exit(_EXIT_ERROR)


def check_output_file(path: Path, option: str = "-o", suffixes: tuple[str, ...] = (), *, makes_parents: bool = False) -> None:
    """Refuse, before any work, an output file that cannot be written where asked
    (``makes_parents``: the command makes missing folders on the way)."""
    from ..errors import FixdriveInputError

    if suffixes and path.suffix.lower() not in suffixes:
        raise FixdriveInputError(
            f"{option} {path}: the command writes {' or '.join(x.lstrip('.').upper() for x in suffixes)}",
            hint=f"give a file name ending in {' or '.join(suffixes)}",
        )
    if path.is_dir():
        raise FixdriveInputError(f"{option} {path}: is a folder, expected a file name")
    if makes_parents:
        check_output_dir(path.parent, option)
    elif not path.parent.is_dir():
        what = "is not a folder" if path.parent.exists() else "does not exist"
        raise FixdriveInputError(f"{option} {path}: the folder {path.parent} {what}")


def check_output_dir(path: Path, option: str = "-o") -> None:
    """Refuse, before any work, an output folder that is a file or cannot be made."""
    from ..errors import FixdriveInputError

    if path.exists() and not path.is_dir():
        raise FixdriveInputError(f"{option} {path}: is a file, expected a folder", hint="give the name of a new or existing folder")
    ancestor = path
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if ancestor.exists() and not ancestor.is_dir():
        raise FixdriveInputError(f"{option} {path}: {ancestor} is a file, so the folder cannot be made")


def _guard(fn):
    """Turn every error of ours (and of the lower packages) into a message and exit 1."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from mudrive.errors import MudriveError
        from stlrobust.errors import StlError

        from ..errors import FixdriveError

        try:
            return fn(*args, **kwargs)
        except (FixdriveError, StlError, MudriveError) as exc:
            _fail(exc)
        except OSError as exc:
            _fail(OSError(f"{getattr(exc, 'filename', '') or ''}: {exc.strerror or exc}".lstrip(": ")))
        except RecursionError:
            _fail(RuntimeError("the input is nested too deeply to read"))

    return wrapper


def load_any_record(path: Path, road_map: Path | None = None):
    """The one dispatch for RECORD arguments: the records package's reader chooses by content."""
    from ..records import read_record

    return read_record(path, road_map=road_map)


def _spec(path: Path):
    import stlrobust

    from ..errors import FixdriveInputError

    if not path.is_file():
        raise FixdriveInputError(f"--spec {path}: no such file" if not path.exists() else f"--spec {path}: not a file")
    return stlrobust.compile(path)


def _check_profile(profile: str | None) -> None:
    from ..errors import FixdriveInputError
    from ..records.signals import PROFILES

    if profile is not None and profile not in PROFILES:
        raise FixdriveInputError(f"unknown --profile {profile!r}", hint="use one of: " + ", ".join(PROFILES))


def _localise(
    record_path: Path,
    spec_path: Path,
    laws: list[str] | None,
    delta: float,
    mode: str,
    profile: str | None,
    road_map: Path | None = None,
    semantics: str = "textbook",
):
    from ..errors import FixdriveInputError
    from ..localise import check_laws, check_options, localise_record

    # everything that can be checked is checked before the record is read
    check_options(delta=delta, mode=mode, semantics=semantics)
    _check_profile(profile)
    spec = _spec(spec_path)
    check_laws(spec, laws or None)
    if not record_path.is_file():
        raise FixdriveInputError(f"{record_path}: no such file" if not record_path.exists() else f"{record_path}: not a file")
    record = load_any_record(record_path, road_map)
    loc, trace = localise_record(record, spec, delta=delta, mode=mode, laws=laws or None, profile=profile, semantics=semantics)
    return record, spec, loc, trace


def _pick_law(loc, law: str | None):
    from ..errors import FixdriveInputError

    if law is not None:
        lm = loc.law(law)
        if lm.violation is None:
            raise FixdriveInputError(f"law {law!r} is not violated on this record (robustness {lm.robustness:g})")
        return lm
    if not loc.broken:
        raise FixdriveInputError("no law of the spec is violated on this record: there is nothing to repair")
    return loc.broken[0]


def _fmt(v: float | None) -> str:
    if v is None:
        return "-"
    return "inf" if math.isinf(v) and v > 0 else "-inf" if math.isinf(v) else f"{v:.3g}"


_LAW = typer.Option(None, "--law", help="Only this law (repeatable); default: every law of the spec.")
_DELTA = typer.Option(15.0, "--delta", help="Near-miss threshold δ (the paper's best is 15).")
_MODE = typer.Option("truncated", "--mode", help="Prefix semantics: truncated or interval.")
_PROFILE = typer.Option(None, "--profile", help="Signal profile of the records package (lawbreaker or corrected).")
_MAP = typer.Option(None, "--map", help="Road map file (the records package's map format) to draw and measure with.")


# ------------------------------------------------------------------ localise


@app.command()
@_guard
def localise(
    record: Path = typer.Argument(..., help="LawBreaker JSON record or project-format record."),
    spec: Path = typer.Option(..., "--spec", help="LawBreaker or plain STL spec file."),
    law: Optional[list[str]] = _LAW,
    delta: float = _DELTA,
    mode: str = _MODE,
    profile: Optional[str] = _PROFILE,
    road_map: Optional[Path] = _MAP,
    semantics: str = typer.Option(
        "textbook", "--semantics", help="textbook, rtamt (rtamt 0.4.10's discrete numbers) or lawbreaker (LawBreaker's own)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
    plot: Optional[Path] = typer.Option(None, "--plot", help="Write a robustness-over-time plot (PNG)."),
) -> None:
    """The violation (ρ ≤ 0) and near-miss (ρ ≤ δ) moments of every law."""
    if plot is not None:
        check_output_file(plot, "--plot", (".png",))
    rec, _spec_obj, loc, _trace = _localise(record, spec, law, delta, mode, profile, road_map, semantics)
    if plot is not None:
        from ..localise import plot_robustness

        plot_robustness(loc, plot)
    if as_json:
        out = loc.to_dict()
        for entry in out["laws"]:
            for key in ("violation", "near_miss"):
                m = entry[key]
                if m is not None:
                    m["time_s"] = rec.scenes[m["index"]].time_s
            if entry.get("near_miss_shown") is not None:
                entry["near_miss_shown"]["time_s"] = rec.scenes[entry["near_miss_shown"]["index"]].time_s
        typer.echo(json.dumps(out, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"{record.name}: {len(rec)} scenes, δ = {delta:g}, mode {mode}, {semantics} semantics")
    for col in ("law", "ρ(trace)", "violation k", "t (s)", "sub-rule", "near-miss k", "t (s)", "ρ", "sub-rule"):
        # law and sub-rule names are typed next (--law): never wrapped or cut
        table.add_column(col, no_wrap=col in ("law", "sub-rule"))
    for lm in loc.laws:
        v, n = lm.violation, lm.shown_near_miss
        table.add_row(
            lm.law,
            _fmt(lm.robustness),
            "-" if v is None else str(v.index),
            "-" if v is None else f"{rec.scenes[v.index].time_s:.2f}",
            "-" if v is None else (v.sub_rule or "-"),
            # * : ρ ≤ δ held from the first sample; the note below says which moment is shown
            "-" if n is None else str(n.index) + ("*" if n.rule != "first" else ""),
            "-" if n is None else f"{rec.scenes[n.index].time_s:.2f}",
            "-" if n is None else _fmt(n.robustness),
            "-" if n is None else (n.sub_rule or "-"),
            style="bold red" if v is not None else None,
        )
    Console(file=sys.stdout, width=160).print(table)
    broken = [lm.law for lm in loc.broken]
    typer.echo("broken: " + (", ".join(broken) if broken else "none"))
    for lm in loc.broken:
        shown = lm.shown_near_miss
        if lm.starts_within_delta and shown is not None and shown.rule != "first":
            from ..localise import NEAR_MISS_RULES

            start = float(lm.prefix[0][1] if lm.prefix.ndim == 2 else lm.prefix[0])
            typer.echo(
                f"note: {lm.law}: ρ ≤ δ already holds at the first sample (ρ = {_fmt(start)} ≤ {delta:g}), so the near miss "
                f"of the definition is scene 0; shown instead (prompt, report, plot): scene {shown.index}, "
                f"t = {rec.scenes[shown.index].time_s:.2f} s, ρ = {_fmt(shown.robustness)}: {NEAR_MISS_RULES[shown.rule].split('; shown instead: ')[-1]}"
            )
    if plot is not None:
        typer.echo(f"plot written to {plot}")


# ------------------------------------------------------------------ render


def _index_of(rec, at: str, loc=None, law: str | None = None) -> tuple[int, str | None]:
    from ..errors import FixdriveInputError
    from ..render import scene_index_at

    key = at.strip().lower().replace("_", "-")
    if key in ("violation", "near-miss"):
        if loc is None:
            raise FixdriveInputError(f"--at {at} needs --spec (and --law) to localise the moment")
        lm = _pick_law(loc, law)
        m = lm.violation if key == "violation" else (lm.shown_near_miss or lm.violation)
        return m.index, f"{key.replace('-', ' ')} moment"
    try:
        if key.endswith("s") or "." in key:
            return scene_index_at(rec, float(key.rstrip("s"))), None
        index = int(key)
    except ValueError:
        raise FixdriveInputError(
            f"--at {at!r} is neither a scene index, a time in seconds (e.g. 15.1s) nor violation / near-miss"
        ) from None
    if index < 0:
        index += len(rec)
    return index, None


@app.command()
@_guard
def render(
    record: Path = typer.Argument(..., help="LawBreaker JSON record or project-format record."),
    at: str = typer.Option(..., "--at", help="Scene index (44), time in seconds (15.1s), or violation / near-miss (needs --spec)."),
    output: Path = typer.Option(..., "-o", "--output", help="PNG file to write."),
    spec: Optional[Path] = typer.Option(None, "--spec", help="Spec file: shows the law and its robustness on the dashboard."),
    law: Optional[str] = typer.Option(None, "--law", help="The law to show (default: the first broken one)."),
    delta: float = _DELTA,
    mode: str = _MODE,
    profile: Optional[str] = _PROFILE,
    road_map: Optional[Path] = _MAP,
) -> None:
    """Draw one scene of a record: bird's-eye view and dashboard."""
    from ..render import render_moment

    check_output_file(output, "-o", (".png",))
    if spec is None:
        rec = load_any_record(record, road_map)
        index, label = _index_of(rec, at)
        image = render_moment(rec, index, moment=label)
    else:
        rec, _s, loc, _t = _localise(record, spec, [law] if law else None, delta, mode, profile, road_map)
        index, label = _index_of(rec, at, loc, law)
        lm = loc.law(law) if law else (loc.broken[0] if loc.broken else loc.laws[0])
        value = lm.prefix[index]
        rho = float(value[1] if getattr(value, "ndim", 0) else value)
        if label is None and lm.violation is not None and index == lm.violation.index:
            label = "violation moment"
        image = render_moment(rec, index, moment=label, law=lm.law, robustness=rho)
    image.save(output, format="PNG")
    typer.echo(f"scene {index} (t = {rec.scenes[index].time_s:.2f} s) drawn to {output}")


# ------------------------------------------------------------------ prompt


@app.command()
@_guard
def prompt(
    record: Path = typer.Argument(..., help="LawBreaker JSON record or project-format record."),
    spec: Path = typer.Option(..., "--spec", help="Spec file."),
    output: Path = typer.Option(..., "-o", "--output", help="prompt.json to write (messages, tools, token estimate)."),
    law: Optional[str] = typer.Option(None, "--law", help="The broken law to repair (default: the first broken one)."),
    delta: float = _DELTA,
    mode: str = _MODE,
    profile: Optional[str] = _PROFILE,
    road_map: Optional[Path] = _MAP,
    text_only: bool = typer.Option(False, "--text-only", help="Describe the two moments in words instead of images."),
    images: Optional[Path] = typer.Option(None, "--images", help="Also write the two pictures into this folder."),
    image_detail: str = typer.Option("high", "--image-detail", help="high, low or auto (OpenAI's image detail; low costs 85 tokens)."),
) -> None:
    """Build the six-part multimodal prompt for one broken law."""
    from ..prompt import build_prompt

    check_output_file(output, "-o", (".json",))
    if images is not None:
        check_output_dir(images, "--images")
    rec, _s, loc, _t = _localise(record, spec, [law] if law else None, delta, mode, profile, road_map)
    lm = _pick_law(loc, law)
    tools = _tools()
    p = build_prompt(rec, lm, text_only=text_only, tools=tools, image_detail=image_detail)
    p.write_json(output, tools=tools)
    if images is not None and p.images:
        images.mkdir(parents=True, exist_ok=True)
        for im in p.images:
            (images / (im.label.replace(" ", "-") + ".png")).write_bytes(im.png)
    est = p.token_estimate
    typer.echo(
        f"{lm.law}: prompt written to {output} ({len(p.images)} images; about {est.total} input tokens: "
        f"{est.text} text, {est.images} images, {est.tools} tools)"
    )


def _tools() -> list[dict[str, Any]]:
    import mudrive

    return [mudrive.tool_definition()]


# ------------------------------------------------------------------ propose


@app.command()
@_guard
def propose(
    record: Path = typer.Argument(..., help="LawBreaker JSON record or project-format record."),
    spec: Path = typer.Option(..., "--spec", help="Spec file."),
    output: Path = typer.Option(..., "-o", "--output", help="Folder for the candidates."),
    llm: str = typer.Option("openai", "--llm", help="LLM back-end: openai (any OpenAI-compatible server)."),
    model: Optional[str] = typer.Option(None, "--model", help="Model name (default: $FIXDRIVE_MODEL)."),
    base_url: Optional[str] = typer.Option(None, "--base-url", help="Server URL (default: $OPENAI_BASE_URL or api.openai.com)."),
    api_key_env: str = typer.Option("OPENAI_API_KEY", "--api-key-env", help="Environment variable that holds the API key."),
    n: int = typer.Option(20, "-n", help="Number of candidates."),
    max_corrections: int = typer.Option(3, "--max-corrections", help="Corrections per candidate after a rejected answer."),
    structured: str = typer.Option("tools", "--structured", help="tools (forced function call) or response_format."),
    law: Optional[str] = typer.Option(None, "--law", help="The broken law to repair (default: the first broken one)."),
    delta: float = _DELTA,
    mode: str = _MODE,
    profile: Optional[str] = _PROFILE,
    road_map: Optional[Path] = _MAP,
    text_only: bool = typer.Option(False, "--text-only", help="Describe the moments in words instead of images."),
    image_detail: str = typer.Option("high", "--image-detail", help="high, low or auto."),
    temperature: float = typer.Option(1.0, "--temperature"),
    timeout_s: float = typer.Option(120.0, "--timeout", help="Seconds per HTTP request."),
    price_in: Optional[float] = typer.Option(None, "--price-in", help="USD per million input tokens (for the cost)."),
    price_out: Optional[float] = typer.Option(None, "--price-out", help="USD per million output tokens."),
) -> None:
    """Ask an LLM for μDrive repairs; keep the ones that pass the schema and the checker.

    Exit status: 0 when at least one candidate was accepted, 3 when none was (the rejected answers are still written to proposals.json), 1 on bad input or a failing server, 2 on a bad option.
    """
    import os

    from ..errors import FixdriveInputError
    from ..llm import LlmProposer
    from ..protocols import RepairRequest

    if llm != "openai":
        raise FixdriveInputError(f"unknown --llm {llm!r}", hint="use openai (it covers vLLM, Ollama, llama.cpp, LM Studio)")
    if n < 1:
        raise FixdriveInputError(f"-n must be at least 1, got {n}")
    check_output_dir(output)
    # the proposer checks the model, the key and --structured: before the record is localised
    proposer = LlmProposer(
        model=model,
        base_url=base_url,
        api_key=os.environ.get(api_key_env),
        mode=structured,
        max_corrections=max_corrections,
        temperature=temperature,
        text_only=text_only,
        image_detail=image_detail,
        timeout_s=timeout_s,
        price_in_per_mtok=price_in,
        price_out_per_mtok=price_out,
    )
    rec, _s, loc, _t = _localise(record, spec, [law] if law else None, delta, mode, profile, road_map)
    lm = _pick_law(loc, law)
    result = proposer.propose(RepairRequest(record=rec, moments=lm), n)
    paths = write_proposals(result, output, law=lm.law, record=str(record))
    typer.echo(
        f"{lm.law}: {len(result.candidates)} of {n} candidates accepted, {len(result.rejected)} answers rejected; "
        f"{result.prompt_tokens} input + {result.completion_tokens} output tokens"
        + (f", ${result.cost_usd:.4f}" if result.cost_usd is not None else "")
        + f"; written to {paths['summary']}"
    )
    if not result.candidates:
        raise typer.Exit(EXIT_NOTHING_FOUND)


def write_proposals(result, folder: Path, *, law: str, record: str) -> dict[str, Path]:
    """Write each candidate as ``candidate-NN.mud`` (μDrive text with a provenance header)
    and ``candidate-NN.json`` (program JSON + provenance), and ``proposals.json``."""
    from ..llm import printable_line as line

    folder.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    for i, cand in enumerate(result.candidates):
        prov = cand.provenance
        # each header field is one escaped printable line: the model name comes from the
        # server, the record's name from the file system, and a line break in either would
        # start program text after the comment
        header = [
            f"# law: {line(law)}",
            f"# record: {line(Path(record).name)}",
            f"# proposer: {line(prov.proposer)}, model: {line(prov.model)}, server: {line(prov.server)}",
            f"# candidate {prov.candidate}, attempts {prov.attempts}, created {line(prov.created_utc)}",
        ]
        mud = folder / f"candidate-{i:02d}.mud"
        mud.write_text("\n".join(header) + "\n" + cand.text.rstrip("\n") + "\n", encoding="utf-8")
        (folder / f"candidate-{i:02d}.json").write_text(
            json.dumps({"law": law, **cand.to_dict()}, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
        )
        written[f"candidate-{i:02d}"] = mud
    summary = folder / "proposals.json"
    summary.write_text(json.dumps({"law": law, "record": Path(record).name, **result.to_dict()}, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    written["summary"] = summary
    return written
