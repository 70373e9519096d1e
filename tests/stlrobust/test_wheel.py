"""The grammars ship inside the wheel: build it, install it into a fresh virtual environment
and parse a formula there, from outside the repository."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import textwrap
import venv
import zipfile
from pathlib import Path

import pytest

import stlrobust


def _run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env, check=False, timeout=300)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}"
    return proc


def test_wheel_carries_the_grammars_and_parses_in_a_fresh_venv(tmp_path: Path, repo_root: Path) -> None:
    if importlib.util.find_spec("build") is None:
        pytest.skip("the 'build' package (extra 'dev') is not installed")
    dist = tmp_path / "dist"
    cmd = [sys.executable, "-m", "build", "--wheel", "--outdir", str(dist), str(repo_root)]
    if importlib.util.find_spec("hatchling") is not None:
        cmd.insert(3, "--no-isolation")  # the backend is here already: no download
    _run(cmd, cwd=tmp_path)
    (wheel,) = dist.glob("*.whl")
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        assert {"stlrobust/_grammars/lawbreaker_stl.lark", "stlrobust/_grammars/plain_stl.lark"} <= names
        assert "stlrobust/examples/traffic_laws.txt" in names
        # the shipped grammars are the reference files at the top of the repository
        for name in ("lawbreaker_stl.lark", "plain_stl.lark"):
            shipped = zf.read(f"stlrobust/_grammars/{name}").decode("utf-8")
            assert shipped == (repo_root / "grammars" / name).read_text(encoding="utf-8")

    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / ("Scripts" if os.name == "nt" else "bin") / "python"
    _run([str(python), "-m", "pip", "install", "--no-deps", "--no-index", "--quiet", str(wheel)], cwd=tmp_path)
    # lark (the only dependency the front end needs) from this environment, through a .pth file
    import lark

    deps = tmp_path / "deps"
    deps.mkdir()
    (deps / "lark").symlink_to(Path(lark.__file__).parent, target_is_directory=True)
    site = Path(
        _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path).stdout.strip()
    )
    (site / "deps.pth").write_text(str(deps) + "\n", encoding="utf-8")

    script = textwrap.dedent(
        """
        import pathlib, sys
        import stlrobust as stl
        from stlrobust import parser
        where = pathlib.Path(stl.__file__).resolve()
        assert str(where).startswith(sys.prefix), where
        assert parser.grammar_text("lawbreaker").startswith("// The LawBreaker specification dialect")
        print(stl.parse("G[0,2](~NearestNPC(0.1) & speed .+ 1 > 2)"))
        print(stl.parse("historically[0, 1] (x > 1e-3)", dialect="plain"))
        spec = stl.compile(where.parent / "examples" / "traffic_laws.txt")
        print(",".join(spec.laws))
        """
    )
    clean_env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    out = _run([str(python), "-c", script], cwd=tmp_path, env=clean_env).stdout.splitlines()
    assert out == [
        "always[0, 2] (not (NearestNPC <= 0.1) and speed + 1 > 2)",
        "historically[0, 1] (x > 0.001)",
        "law38,law44,law46,law53,no_collision",
    ]
    assert stlrobust.__file__  # the editable install is untouched
