"""The ``stlrobust`` command line: one module per command in this package."""

from __future__ import annotations

from .._cli import make_app

app = make_app("stlrobust", "Check STL / LawBreaker specs and compute their robustness on traces.", __name__, __path__)


def main() -> None:
    app()
