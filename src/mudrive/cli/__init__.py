"""The ``mudrive`` command line: one module per command in this package."""

from __future__ import annotations

from stlrobust._cli import make_app

app = make_app("mudrive", "Parse, check, format and compile μDrive programs; replay them over traces.", __name__, __path__)


def main() -> None:
    app()
