"""The shape every command line of this project shares: a typer app whose commands live one
module per command in the CLI package (mudrive and fixdrive_core build theirs the same way)."""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Iterable

import typer


def make_app(name: str, help_text: str, package: str, path: Iterable[str]) -> typer.Typer:
    """A typer app named ``name`` with every module of the CLI package ``package`` registered.

    Each module of that package defines its commands on the package's ``app``; they are
    imported in name order once the app exists.
    """
    app = typer.Typer(
        name=name,
        help=help_text,
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        # click's own help formatter: it wraps option names, metavars and help to the
        # terminal and never truncates a name the user must type (the rich panels cut
        # `--regression-scenario` to `--regression-scena…` at 80 columns), and a flag
        # shows no value placeholder (the panels print `--json <bool>`)
        rich_markup_mode=None,
    )

    @app.callback()
    def _root() -> None:
        # a callback keeps typer in sub-command mode even while a package has one command
        pass

    _root.__doc__ = help_text
    package_module = importlib.import_module(package)
    package_module.app = app  # the command modules do ``from . import app``
    for info in sorted(pkgutil.iter_modules(list(path)), key=lambda m: m.name):
        importlib.import_module(f"{package}.{info.name}")
    return app
