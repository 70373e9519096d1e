"""Fixtures of the mudrive tests: the public μDrive programs, extracted from ../shared."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

FIXTURES = Path(__file__).resolve().parent / "fixtures"


def extract_markdown_programs(text: str) -> list[str]:
    """The fenced code blocks of a Markdown file (wkyml/UDriver Rule.md holds one rule per block)."""
    return re.findall(r"```[a-z]*\n(.*?)```", text, re.S)


@pytest.fixture(scope="session")
def reference_programs(shared_reference: Path) -> dict[str, str]:
    """Every public μDrive program: name -> text (Markdown blocks joined into one program)."""
    folder = shared_reference / "mudrive" / "programs"
    out: dict[str, str] = {}
    for path in sorted(folder.iterdir()):
        if path.suffix == ".mud":
            out[path.name] = path.read_text(encoding="utf-8")
        elif path.suffix == ".md":
            blocks = extract_markdown_programs(path.read_text(encoding="utf-8"))
            assert blocks, f"{path.name} holds no program"
            out[path.name] = "\n".join(blocks)
    return out


@pytest.fixture(scope="session")
def mudrive_fixtures() -> Path:
    """tests/mudrive/fixtures (golden files)."""
    return FIXTURES
