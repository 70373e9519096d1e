"""Golden corpus: each malformed program or JSON answer gives exactly its committed message.

The corpus is ``fixtures/malformed.txt``; run this file with ``--update`` to rewrite the
expected messages after a deliberate change (then review the diff).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

import mudrive
from mudrive.backend_apollo import compile_apollo

CORPUS = Path(__file__).resolve().parent / "fixtures" / "malformed.txt"
_CASE = re.compile(r"^#### case: (?P<id>[\w-]+) \((?P<mode>parse|check|json|compile)\)\n", re.M)


def _cases(text: str) -> list[tuple[str, str, str, str]]:
    out = []
    heads = list(_CASE.finditer(text))
    for i, head in enumerate(heads):
        end = heads[i + 1].start() if i + 1 < len(heads) else len(text)
        body = text[head.end() : end]
        source, _, expected = body.partition("#### expect\n")
        out.append((head["id"], head["mode"], source.rstrip("\n"), expected.rstrip("\n")))
    return out


def render(mode: str, source: str) -> str:
    """The message a user gets for ``source`` in ``mode`` (every diagnostic, rendered)."""
    name = "case.json" if mode == "json" else "case.mud"
    try:
        if mode == "json":
            mudrive.from_json(source, source_name=name)
        else:
            program = mudrive.parse(source, source_name=name)
            if mode == "check":
                mudrive.check(program)
            elif mode == "compile":
                compile_apollo(program)
    except mudrive.MudriveError as exc:
        return str(exc)
    return "<no error>"


CASES = _cases(CORPUS.read_text(encoding="utf-8"))


def test_the_corpus_is_large_enough() -> None:
    assert len(CASES) >= 25
    assert {mode for _, mode, _, _ in CASES} == {"parse", "check", "json", "compile"}


@pytest.mark.parametrize("case_id, mode, source, expected", CASES, ids=[c[0] for c in CASES])
def test_malformed_input_gives_its_golden_message(case_id: str, mode: str, source: str, expected: str) -> None:
    assert render(mode, source) == expected


def _update() -> None:
    text = CORPUS.read_text(encoding="utf-8")
    header = text[: _CASE.search(text).start()]
    parts = [header.rstrip("\n") + "\n"]
    for case_id, mode, source, _ in _cases(text):
        parts.append(f"\n#### case: {case_id} ({mode})\n{source}\n#### expect\n{render(mode, source)}\n")
    CORPUS.write_text("".join(parts), encoding="utf-8")


if __name__ == "__main__":
    if "--update" in sys.argv:
        _update()
