"""The project as a newcomer meets it: imports are silent and lazy, the layers depend downwards."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, check=False)


def test_import_stlrobust_is_silent_and_does_no_work() -> None:
    proc = _run(
        """
        import sys
        import stlrobust
        heavy = [m for m in ("lark", "numba", "numpy") if m in sys.modules]
        print(",".join(heavy))
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ""  # nothing printed and no heavy module imported
    assert proc.stderr == ""


def test_packages_depend_downwards_only() -> None:
    # stlrobust stands alone; mudrive may build on stlrobust; fixdrive_core on both.
    proc = _run(
        """
        import sys, importlib, pkgutil
        import stlrobust
        for info in pkgutil.walk_packages(stlrobust.__path__, "stlrobust."):
            if info.name.startswith("stlrobust.cli"):
                continue
            try:
                importlib.import_module(info.name)
            except ImportError as exc:  # optional extras
                if "stlrobust" in str(exc):
                    raise
        bad = [m for m in sys.modules if m.split(".")[0] in ("mudrive", "fixdrive_core")]
        print(",".join(bad))
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ""


def test_public_names_resolve() -> None:
    import fixdrive_core
    import mudrive
    import stlrobust

    for pkg in (stlrobust, mudrive, fixdrive_core):
        for name in pkg.__all__:
            assert getattr(pkg, name) is not None, f"{pkg.__name__}.{name}"


def test_commands_that_compute_no_robustness_never_import_numba(tmp_path) -> None:
    # parsing, checking, formatting, schema export and listing scenarios need no kernels:
    # importing numba alone costs more than the whole of such a command
    program = tmp_path / "p.mud"
    program.write_text('rule "slow" trigger always then cruise_speed(30) end\n')
    from pathlib import Path

    laws = str(Path(__file__).resolve().parents[1] / "src" / "stlrobust" / "examples" / "traffic_laws.txt")
    commands = [
        ("stlrobust", ["check", laws]),
        ("mudrive", ["check", str(program)]),
        ("mudrive", ["fmt", str(program)]),
        ("mudrive", ["schema"]),
        ("mudrive", ["compile", str(program), "--target", "apollo"]),
        ("fixdrive_core", ["scenarios"]),
    ]
    for package, args in commands:
        proc = _run(
            f"""
            import atexit, sys
            sys.argv = [{package!r}, *{args!r}]
            atexit.register(lambda: print("NUMBA" if "numba" in sys.modules else "no numba", file=sys.stderr))
            from {package}.cli import main
            main()
            """
        )
        assert proc.stderr.strip().endswith("no numba"), (package, args, proc.stderr[-500:])
