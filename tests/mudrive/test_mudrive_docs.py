"""docs/mudrive.md stays in step with the catalogue data file and the schema."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import mudrive
from mudrive.catalogue import default_catalogue
from mudrive.schema import schema_stats, strict_violations

DOC = Path(__file__).resolve().parents[2] / "docs" / "mudrive.md"


def generated_sections() -> dict[str, str]:
    schema = mudrive.json_schema()
    stats = schema_stats(schema)
    text = (
        f"Size of the generated schema: {stats['object_properties']} object properties, "
        f"{stats['enum_values']} enum values, {stats['string_length']} characters of names and enum values, "
        f"{len(json.dumps(schema, separators=(',', ':')))} bytes of compact JSON; "
        f"{len(default_catalogue().conditions)} condition and {len(default_catalogue().actions)} action variants.\n"
    )
    return {"catalogue": default_catalogue().markdown(), "schema-stats": text}


def _section(doc: str, name: str) -> str:
    match = re.search(rf"<!-- BEGIN {name} -->\n(.*?)<!-- END {name} -->", doc, re.S)
    assert match, f"docs/mudrive.md lacks the {name} markers"
    return match.group(1)


def test_catalogue_tables_and_schema_stats_match_the_code() -> None:
    doc = DOC.read_text(encoding="utf-8")
    for name, text in generated_sections().items():
        assert _section(doc, name) == text, f"run: python tests/mudrive/test_mudrive_docs.py --update ({name})"


def test_every_diagnostic_code_is_documented() -> None:
    doc = DOC.read_text(encoding="utf-8")
    for code in ("syntax", "unknown-name", "arity", "type", "range", "enum", "unit", "negation", "never-fires", "conflict", "duplicate-name", "backend"):
        assert f"`{code}`" in doc, code


def test_documented_peer_violation_count(shared_reference: Path) -> None:
    peer = json.loads((shared_reference / "mudrive" / "planguard_function_call_schema.json").read_text())
    count = len(strict_violations(peer["function"]["parameters"]))
    assert f"PlanGuard's ({count} violations)" in DOC.read_text(encoding="utf-8")


def test_documented_corpus_size() -> None:
    corpus = (DOC.parents[1] / "tests" / "mudrive" / "fixtures" / "malformed.txt").read_text(encoding="utf-8")
    count = len(re.findall(r"^#### case:", corpus, re.M))
    assert f"exact message of {count} malformed" in DOC.read_text(encoding="utf-8")


def _update() -> None:
    doc = DOC.read_text(encoding="utf-8")
    for name, text in generated_sections().items():
        doc = re.sub(rf"(<!-- BEGIN {name} -->\n).*?(<!-- END {name} -->)", lambda m: m.group(1) + text + m.group(2), doc, flags=re.S)
    DOC.write_text(doc, encoding="utf-8")


if __name__ == "__main__":
    if "--update" in sys.argv:
        _update()
