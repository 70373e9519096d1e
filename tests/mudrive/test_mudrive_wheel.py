"""The wheel carries the grammar and the catalogue, and mudrive works from it alone."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory, repo_root: Path) -> Path:
    # only a missing tool skips; a build of our own project that fails is a failure
    if importlib.util.find_spec("build") is None:
        pytest.skip("the 'build' package (extra 'dev') is not installed")
    out = tmp_path_factory.mktemp("dist")
    cmd = [sys.executable, "-m", "build", "--wheel", "--outdir", str(out), str(repo_root)]
    if importlib.util.find_spec("hatchling") is not None:
        cmd.insert(3, "--no-isolation")  # the backend is here already: no download
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, f"the wheel does not build: {proc.stderr[-2000:]}"
    return next(out.glob("*.whl"))


def test_wheel_ships_grammar_and_catalogue(wheel: Path, repo_root: Path) -> None:
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        assert "mudrive/_grammars/mudrive.lark" in names
        assert "mudrive/catalogue.json" in names
        packaged = zf.read("mudrive/_grammars/mudrive.lark").decode()
    assert packaged == (repo_root / "grammars" / "mudrive.lark").read_text(encoding="utf-8")


def test_installed_wheel_parses_checks_and_compiles(wheel: Path, tmp_path: Path) -> None:
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    code = textwrap.dedent(
        f"""
        import mudrive, mudrive.parser
        from pathlib import Path
        assert Path(mudrive.__file__).resolve().is_relative_to(Path({str(site)!r}).resolve()), mudrive.__file__
        p = mudrive.parse('rule "x" trigger always condition is_traffic_light(red) then traffic_light_stop_dist(5) end')
        assert mudrive.check(p) == ()
        from mudrive.backend_apollo import compile_apollo
        print(compile_apollo(p).text.splitlines()[0])
        """
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[trafficlight_color(3)]{"
