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
