"""The ``fixdrive`` command line: one module per command in this package."""

from __future__ import annotations

from stlrobust._cli import make_app

app = make_app("fixdrive", "Localise, draw, explain and repair traffic-law violations of driving records (the FixDrive method).", __name__, __path__)


def main() -> None:
    app()
