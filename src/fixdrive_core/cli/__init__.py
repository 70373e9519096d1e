"""The ``fixdrive`` command line: one module per command in this package."""

from __future__ import annotations

import importlib
import pkgutil

import typer

app = typer.Typer(
    name="fixdrive",
    help="Localise, draw, explain and repair traffic-law violations of driving records (the FixDrive method).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root() -> None:
    """Localise, draw, explain and repair traffic-law violations of driving records (the FixDrive method)."""


def _register() -> None:
    # every module of this package defines its commands on ``app``
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        importlib.import_module(f"{__name__}.{info.name}")


_register()


def main() -> None:
    app()
