"""Bad specs get clear errors: the golden corpus of fixtures/syntax_errors.txt, error fields,
to_dict, and Lark never leaking."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import stlrobust as stl

GOLDEN = Path(__file__).parent / "fixtures" / "syntax_errors.txt"


def _cases() -> tuple[list[str], list[tuple[str, str, str, str]]]:
    header: list[str] = []
    cases: list[tuple[str, str, str, str]] = []
    lines = GOLDEN.read_text(encoding="utf-8").split("\n")
    i = 0
    while i < len(lines) and not lines[i].startswith("=== "):
        header.append(lines[i])
        i += 1
    while i < len(lines):
        dialect, title = (part.strip() for part in lines[i][4:].split("|", 1))
        i += 1
        source: list[str] = []
        while lines[i] != "---":
            source.append(lines[i])
            i += 1
        i += 1
        message: list[str] = []
        while i < len(lines) and not lines[i].startswith("=== "):
            message.append(lines[i])
            i += 1
        cases.append((dialect, title, "\n".join(source) + "\n", "\n".join(message).rstrip("\n")))
    return header, cases


def _render(dialect: str, source: str) -> str:
    try:
        stl.compile(source, dialect=dialect, source_name="spec.txt")  # type: ignore[arg-type]
    except stl.StlError as exc:
        return str(exc)
    return "<no error>"


HEADER, CASES = _cases()


def test_golden_corpus_is_large_enough() -> None:
    assert len(CASES) >= 30
    if os.environ.get("STLROBUST_UPDATE_GOLDEN"):
        out = list(HEADER)
        for dialect, title, source, _ in CASES:
            out += [f"=== {dialect} | {title}", source.rstrip("\n"), "---", _render(dialect, source)]
        GOLDEN.write_text("\n".join(out) + "\n", encoding="utf-8")


@pytest.mark.parametrize(("dialect", "title", "source", "message"), CASES, ids=[c[1] for c in CASES])
def test_rendered_message_matches_the_golden_file(dialect: str, title: str, source: str, message: str) -> None:
    rendered = _render(dialect, source)
    assert rendered != "<no error>", f"{title}: accepted"
    assert rendered == message


def test_syntax_error_fields_and_json() -> None:
    with pytest.raises(stl.StlSyntaxError) as info:
        stl.compile("law1 = G(speed < 60);\ntrace |= G(speed < );\n", source_name="laws.txt")
    err = info.value
    assert (err.source_name, err.line, err.column) == ("laws.txt", 2, 20)
    assert "a number" in err.expected and "a name" in err.expected
    data = json.loads(json.dumps(err.to_dict()))
    assert data["error"] == "StlSyntaxError"
    (d,) = data["diagnostics"]
    assert d["span"]["line"] == 2 and d["source_name"] == "laws.txt" and d["message"] == "unexpected ')'"
    assert isinstance(err, ValueError)


def test_compile_reports_an_unreadable_path(tmp_path: Path) -> None:
    with pytest.raises(stl.StlError, match="cannot read"):
        stl.compile(tmp_path / "missing.txt")
    bad = tmp_path / "latin1.txt"
    bad.write_bytes(b"trace |= G(speed < 60); // \xe9\n")
    with pytest.raises(stl.StlError, match="cannot read"):
        stl.compile(bad)


def test_path_source_names_the_file_in_errors(tmp_path: Path) -> None:
    path = tmp_path / "laws.txt"
    path.write_text("trace |= G(speed < 60)\n", encoding="utf-8")
    with pytest.raises(stl.StlSyntaxError) as info:
        stl.compile(path)
    assert str(info.value).startswith(f"{path}:1:")


def test_deep_nesting_is_an_error_not_a_crash() -> None:
    text = "(" * 5000 + "x > 1" + ")" * 5000
    with pytest.raises(stl.StlError):
        stl.compile(text)


def test_non_string_input_is_a_type_error() -> None:
    with pytest.raises(TypeError):
        stl.compile(42)  # type: ignore[arg-type]


def test_deep_ast_built_in_code_is_an_error_not_a_crash() -> None:
    node = stl.ast.Compare(">", stl.ast.Signal("x"), stl.ast.Const(1.0))
    for _ in range(5000):
        node = stl.ast.Not(node)
    with pytest.raises(stl.StlError, match="nested too deeply"):
        stl.compile(node)


def test_files_with_a_bom_and_crlf_line_ends_read_fine(tmp_path: Path) -> None:
    path = tmp_path / "laws.txt"
    path.write_bytes("\ufefflaw1 = G(speed < 60);\r\ntrace |= law1;\r\n".encode("utf-8"))
    assert list(stl.compile(path).laws) == ["law1"]
    path.write_bytes("\ufefflaw1 = G(sped < 60);\r\ntrace |= law1;\r\n".encode("utf-8"))
    with pytest.raises(stl.StlCheckError) as info:
        stl.compile(path)
    assert (info.value.line, info.value.column) == (1, 10)
    assert "   1 | law1 = G(sped < 60);\n                ^^^^" in str(info.value)
