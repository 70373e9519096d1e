"""The project as a newcomer meets it: imports are silent and lazy, the layers depend downwards."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest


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


# Which of the project's packages each package may import (docs/architecture.md).
ALLOWED = {
    "stlrobust": {"stlrobust"},
    "mudrive": {"mudrive", "stlrobust"},
    "fixdrive_core": {"fixdrive_core", "mudrive", "stlrobust"},
}
SRC = Path(__file__).resolve().parents[1] / "src"


def imported_packages(path: Path, root: Path = SRC) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in the file at ``path`` (a module under ``root``),
    at any depth (function-level too), relative imports resolved; ``importlib.import_module``
    / ``__import__`` calls with a literal name and the module names of lazy ``_EXPORTS``
    tables count as imports."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    parts = list(path.relative_to(root).with_suffix("").parts)
    here = parts if parts[-1] == "__init__" else parts[:-1]
    here = [p for p in here if p != "__init__"]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                found.append((node.lineno, ".".join(base + ([node.module] if node.module else []))))
            else:
                found.append((node.lineno, node.module or ""))
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            if name in ("import_module", "__import__") and isinstance(node.args[0].value, str):
                found.append((node.lineno, node.args[0].value))
        elif isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "_EXPORTS" for t in node.targets):
            if isinstance(node.value, ast.Dict):
                found += [(v.lineno, v.value) for v in node.value.values if isinstance(v, ast.Constant)]
    return found


def dependency_violations(package: str, root: Path = SRC) -> list[str]:
    bad = []
    for path in sorted((root / package).rglob("*.py")):
        for line, module in sorted(imported_packages(path, root)):
            top = module.split(".")[0]
            if top in ALLOWED and top not in ALLOWED[package]:
                bad.append(f"{path.relative_to(root).as_posix()}:{line}: imports {module}")
    return bad


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_packages_depend_downwards_only(package: str) -> None:
    # every module of the package, function-level imports included
    assert dependency_violations(package) == []


def test_the_dependency_check_sees_every_kind_of_import(tmp_path: Path) -> None:
    pkg = tmp_path / "mudrive" / "cli"
    pkg.mkdir(parents=True)
    (tmp_path / "mudrive" / "__init__.py").write_text("from . import cli\nimport stlrobust\n", encoding="utf-8")
    (pkg / "__init__.py").write_text(
        "import importlib\n"
        "def f():\n    from fixdrive_core.records import read_record\n"
        "def g():\n    return importlib.import_module('fixdrive_core.sim')\n"
        "from ..ast import Program\n"
        "_EXPORTS = {'x': 'fixdrive_core.report'}\n",
        encoding="utf-8",
    )
    assert dependency_violations("mudrive", tmp_path) == [
        "mudrive/cli/__init__.py:3: imports fixdrive_core.records",
        "mudrive/cli/__init__.py:5: imports fixdrive_core.sim",
        "mudrive/cli/__init__.py:7: imports fixdrive_core.report",
    ]
    assert (6, "mudrive.ast") in imported_packages(pkg / "__init__.py", tmp_path)


@pytest.mark.parametrize("package", ["stlrobust", "mudrive"])
def test_importing_every_module_loads_no_higher_package(package: str) -> None:
    proc = _run(
        f"""
        import sys, importlib, pkgutil
        import {package} as pkg
        for info in pkgutil.walk_packages(pkg.__path__, "{package}."):
            try:
                importlib.import_module(info.name)
            except ImportError as exc:  # optional extras
                if "{package}" in str(exc):
                    raise
        allowed = {sorted(ALLOWED[package])!r}
        bad = [m for m in sys.modules if m.split(".")[0] in ("stlrobust", "mudrive", "fixdrive_core") and m.split(".")[0] not in allowed]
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


def test_commands_that_compute_no_robustness_never_import_numba(tmp_path, monkeypatch) -> None:
    # parsing, checking, formatting, schema export and listing scenarios need no kernels:
    # importing numba alone costs more than the whole of such a command
    # an empty cache (a first run after the install: the parser tables are written) and a full one
    monkeypatch.setenv("STLROBUST_CACHE_DIR", str(tmp_path / "cache"))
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
    for package, args in commands * 2:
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


def test_star_import_works_for_every_package() -> None:
    # `from fixdrive_core.sim import *` resolves every name of __all__ (a name the package
    # does not define, such as a sub-package's missing __version__, raises AttributeError)
    packages = sorted(
        ".".join(init.parent.relative_to(SRC).parts)
        for top in ALLOWED
        for init in (SRC / top).rglob("__init__.py")
        if "_grammars" not in init.parts
    )
    assert {"fixdrive_core.sim", "fixdrive_core.records", "fixdrive_core.scenarios"} <= set(packages)
    proc = _run(
        f"""
        import importlib
        for name in {packages!r}:
            namespace = {{}}
            exec(f"from {{name}} import *", namespace)  # the statement itself, as a user writes it
            module = importlib.import_module(name)
            missing = [n for n in getattr(module, "__all__", ()) if n not in namespace]
            assert not missing, (name, missing)
        """
    )
    assert proc.returncode == 0, proc.stderr
