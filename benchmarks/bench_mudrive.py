"""μDrive front end: parse, check, format, from_json and compile throughput.

Run: ``python benchmarks/bench_mudrive.py [--programs N] [--repeat R]``. Programs are drawn
with a seeded generator over the catalogue (valid programs of 1-4 rules, like
``mudrive.strategies.programs``). The peer for ``from_json`` is the ``jsonschema`` library
validating the same answers against ``mudrive.json_schema(ranges=True)`` with a pre-built
validator (it checks the structure and ranges but builds no program and gives no located
diagnostics). The figures go to stdout and to the ``mudrive`` section of
``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import json
import platform
import random
import re
import time
from pathlib import Path

import jsonschema

import mudrive
from mudrive import ast
from mudrive.backend_apollo import compile_apollo
from mudrive.catalogue import ParamSpec, default_catalogue
from mudrive.errors import MudriveCompileError

DOC = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"


def _arg(rng: random.Random, p: ParamSpec) -> ast.Number | ast.Bool | ast.Word:
    if p.type == "bool":
        return ast.Bool(value=rng.random() < 0.5)
    if p.type == "enum":
        return ast.Word(value=rng.choice(p.enum or ()))
    assert p.min is not None and p.max is not None
    if p.type == "integer":
        return ast.Number(value=rng.randint(int(p.min), int(p.max)))
    return ast.Number(value=round(rng.uniform(p.min, p.max), 2))


def random_program(rng: random.Random) -> ast.Program:
    cat = default_catalogue()
    events = [e for e in cat.events if e.name != "always"]
    rules = []
    for i in range(rng.randint(1, 4)):
        trigger = ast.Always() if rng.random() < 0.5 else ast.Event(name=rng.choice(events).name)
        conditions = []
        for _ in range(rng.randint(0, 3)):
            spec = rng.choice(cat.conditions)
            conditions.append(ast.Condition(name=spec.name, args=tuple(_arg(rng, p) for p in spec.params), negated=rng.random() < 0.2))
        actions = []
        for _ in range(rng.randint(1, 4)):
            spec = rng.choice(cat.actions)
            actions.append(ast.Action(name=spec.name, args=tuple(_arg(rng, p) for p in spec.params)))
        rules.append(ast.Rule(name=f"rule {i}", trigger=trigger, conditions=tuple(conditions), actions=tuple(actions)))
    return ast.Program(rules=tuple(rules))


def _time(fn, items, repeat: int) -> float:
    """Best-of-``repeat`` seconds for one pass of ``fn`` over ``items``."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for item in items:
            fn(item)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--programs", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-doc", action="store_true", help="do not update docs/benchmarks.md")
    args = parser.parse_args()

    rng = random.Random(20260213)
    programs = [random_program(rng) for _ in range(args.programs)]
    texts = [mudrive.format(p) for p in programs]
    answers = [json.dumps(mudrive.to_json(p)) for p in programs]
    dicts = [json.loads(a) for a in answers]
    rules = sum(len(p.rules) for p in programs)
    mudrive.parse(texts[0])  # build the parser once, outside the timings
    validator = jsonschema.Draft202012Validator(mudrive.json_schema(ranges=True))

    def compile_or_refuse(p: ast.Program) -> None:
        try:
            compile_apollo(p)
        except MudriveCompileError:
            pass

    start = time.perf_counter()
    mudrive.schema._build(default_catalogue(), False)
    schema_ms = (time.perf_counter() - start) * 1e3

    rows = [
        ("parse (text -> AST)", _time(mudrive.parse, texts, args.repeat)),
        ("format (AST -> text)", _time(mudrive.format, programs, args.repeat)),
        ("check", _time(mudrive.diagnose, programs, args.repeat)),
        ("from_json (JSON text -> AST, all checks)", _time(mudrive.from_json, answers, args.repeat)),
        ("from_json (dict -> AST)", _time(mudrive.from_json, dicts, args.repeat)),
        ("peer: jsonschema validate (dict, ranges schema)", _time(validator.validate, dicts, args.repeat)),
        ("to_json", _time(mudrive.to_json, programs, args.repeat)),
        ("compile --target apollo (or refuse)", _time(compile_or_refuse, programs, args.repeat)),
    ]
    by_name = dict(rows)
    ratio = by_name["peer: jsonschema validate (dict, ranges schema)"] / by_name["from_json (dict -> AST)"]
    lines = [
        f"{args.programs} generated programs ({rules} rules, {sum(map(len, texts)) / 1024:.0f} KiB of text), "
        f"best of {args.repeat}, Python {platform.python_version()}, {platform.machine()}.",
        "",
        "| step | µs / program | programs / s |",
        "|---|---|---|",
    ]
    for name, seconds in rows:
        per = seconds / args.programs
        lines.append(f"| {name} | {per * 1e6:.0f} | {1 / per:,.0f} |")
    lines += [
        "",
        f"from_json on dicts vs jsonschema validation of the same dicts: jsonschema / from_json = {ratio:.2f} "
        "(above 1: from_json is faster, while also building the program and locating every problem).",
        f"json_schema() generation from the catalogue: {schema_ms:.1f} ms (cached after the first call).",
    ]
    report = "\n".join(lines)
    print(report)
    if not args.no_doc:
        _write_section(report)


def _write_section(report: str) -> None:
    begin, end = "<!-- BEGIN mudrive -->", "<!-- END mudrive -->"
    section = f"{begin}\n## mudrive: parse, check, from_json, compile\n\n`python benchmarks/bench_mudrive.py`\n\n{report}\n{end}"
    doc = DOC.read_text(encoding="utf-8") if DOC.exists() else "# Benchmarks\n"
    if begin in doc and end in doc:
        doc = re.sub(re.escape(begin) + r".*?" + re.escape(end), lambda _: section, doc, flags=re.S)
    else:
        doc = doc.rstrip("\n") + "\n\n" + section + "\n"
    DOC.write_text(doc, encoding="utf-8")


if __name__ == "__main__":
    main()
