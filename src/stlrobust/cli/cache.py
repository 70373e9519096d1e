"""``stlrobust cache info|clear|warm``: the on-disk cache of compiled kernels and parser tables.

``info`` says where the cache is and what it holds (``--json`` for tools); ``clear`` empties it
(``--stale`` keeps the entries the installed sources still use); ``warm`` compiles every kernel
of this package and of the installed packages that register theirs, so that later processes
only load them (a container image or a CI step). Exit status 0, 1 when ``warm`` fails.
"""

from __future__ import annotations

import json
import time

import typer

from . import app

cache_app = typer.Typer(help="Inspect, empty or fill the on-disk cache of compiled kernels.", no_args_is_help=True)
app.add_typer(cache_app, name="cache")


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e5 else f"{n / 1e3:.1f} kB"


@cache_app.command("info")
def info(json_output: bool = typer.Option(False, "--json", help="print the result as JSON")) -> None:
    """Where the cache is, whether it is on, and each namespace's entries."""
    from .. import kernel_cache as kc

    items = kc.info()
    if json_output:
        typer.echo(json.dumps({
            "directory": str(kc.cache_dir()),
            "enabled": kc.enabled(),
            "namespaces": [
                {"name": i.name, "path": str(i.path), "entries": i.entries, "size_bytes": i.size_bytes, "current": i.current}
                for i in items
            ],
        }, indent=2))
        return
    state = "on" if kc.enabled() else f"off ({kc.ENV_DISABLE} is set)"
    typer.echo(f"kernel cache: {kc.cache_dir()} ({state}; set {kc.ENV_DIR} to move it)")
    if not items:
        typer.echo("  empty")
    for i in items:
        label = {True: "current", False: "stale (other sources or versions)", None: "another package's kernels"}[i.current]
        typer.echo(f"  {i.path.name}: {i.entries} entries, {_size(i.size_bytes)}, {label}")


@cache_app.command("clear")
def clear(stale: bool = typer.Option(False, "--stale", help="remove only what the installed sources no longer use")) -> None:
    """Remove the cached kernels and parser tables."""
    from .. import kernel_cache as kc

    removed = kc.clear(stale_only=stale)
    typer.echo(f"removed {len(removed)} director{'y' if len(removed) == 1 else 'ies'} from {kc.cache_dir()}")


@cache_app.command("warm")
def warm() -> None:
    """Compile every kernel now (or load it when it is cached already)."""
    from .. import kernel_cache as kc
    from ..warmup import warm as warm_all

    if not kc.enabled():
        typer.echo(f"the kernel cache is off ({kc.ENV_DISABLE} is set): nothing would be kept", err=True)
        raise typer.Exit(1)
    t0 = time.perf_counter()
    try:
        done = warm_all(progress=lambda name: typer.echo(f"warming {name} ..."))
    except Exception as exc:  # a kernel that fails to compile is a bug: say which, plainly
        typer.echo(f"error: warming the kernels failed: {type(exc).__name__}: {exc}", err=True)
        raise typer.Exit(1) from None
    typer.echo(f"warmed {', '.join(done)} in {time.perf_counter() - t0:.1f} s; cache: {kc.cache_dir()}")
