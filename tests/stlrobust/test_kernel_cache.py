"""The on-disk kernel cache as users meet it: a second process loads what the first compiled,
a changed constant in another module is never served from a stale entry, and a cache that
cannot be used (unwritable, corrupt, full, switched off, filled by several processes at once)
never changes a result.

Every check runs in fresh processes with a cache directory of its own. Most use a small
package written here (its kernel compiles in well under a second); the stale-constant trap
is also run on a copy of stlrobust itself, with the arithmetic opcodes of ``program.py``
renumbered.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import stlrobust

SRC = Path(stlrobust.__file__).resolve().parents[1]

# A package whose kernel switches on opcodes that another module defines and encodes: the
# shape of stlrobust's kernels and program.py.
MINI_OPS = """
ADD, SUB = 1, 2

def encode(op):
    return {"+": ADD, "-": SUB}[op]
"""
MINI_KERNEL = """
from pathlib import Path

from stlrobust.kernel_cache import Namespace, jit

from .ops import ADD, encode

NS = Namespace("mini", Path(__file__).resolve().parent)


@jit(NS)
def apply(code, x, y):
    if code == ADD:
        return x + y
    return x - y


def run():
    return apply(encode("+"), 1.5, 1.0)
"""
MINI_JOB = """
import json, warnings
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    from mini import kern
    value = kern.run()
stats = kern.apply.stats
print(json.dumps({
    "value": value,
    "hits": sum(stats.cache_hits.values()),
    "misses": sum(stats.cache_misses.values()),
    "warnings": [str(w.message) for w in caught if w.category.__name__ == "KernelCacheWarning"],
}))
"""


def _mini(tmp_path: Path) -> Path:
    pkg = tmp_path / "pkgs" / "mini"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "ops.py").write_text(textwrap.dedent(MINI_OPS))
    (pkg / "kern.py").write_text(textwrap.dedent(MINI_KERNEL))
    return pkg


def _env(cache: Path | str, *paths: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("STLROBUST_", "NUMBA_"))}
    env["STLROBUST_CACHE_DIR"] = str(cache)
    env["PYTHONPATH"] = os.pathsep.join(str(p) for p in (*paths, SRC))
    env.update(extra)
    return env


def _run_mini(tmp_path: Path, cache: Path | str, **extra: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", MINI_JOB], capture_output=True, text=True,
                          env=_env(cache, tmp_path / "pkgs", **extra), timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_a_second_process_loads_the_kernel_instead_of_compiling_it(tmp_path: Path) -> None:
    _mini(tmp_path)
    cache = tmp_path / "cache"
    first = _run_mini(tmp_path, cache)
    second = _run_mini(tmp_path, cache)
    assert first["value"] == second["value"] == 2.5
    assert (first["hits"], first["misses"]) == (0, 1)
    assert (second["hits"], second["misses"]) == (1, 0)  # loaded, not compiled
    assert first["warnings"] == second["warnings"] == []
    assert [p.name.split("-")[0] for p in cache.iterdir()] == ["mini"]


def test_a_constant_changed_in_another_module_is_never_served_from_a_stale_entry(tmp_path: Path) -> None:
    pkg = _mini(tmp_path)
    cache = tmp_path / "cache"
    assert _run_mini(tmp_path, cache)["value"] == 2.5
    # renumber the opcodes: the kernel's own file is unchanged, the code it receives is not
    (pkg / "ops.py").write_text(textwrap.dedent(MINI_OPS).replace("ADD, SUB = 1, 2", "ADD, SUB = 2, 1"))
    after = _run_mini(tmp_path, cache)
    assert after["value"] == 2.5  # a stale kernel (ADD == 1 compiled in) would give 0.5
    assert (after["hits"], after["misses"]) == (0, 1)
    assert len(list(cache.iterdir())) == 2  # a new namespace directory; the old one is stale


def test_the_engine_is_not_served_a_stale_kernel_after_program_opcodes_are_renumbered(tmp_path: Path) -> None:
    # the trap as it was found: renumbering the arithmetic opcodes in program.py alone
    copy = tmp_path / "pkgs"
    shutil.copytree(SRC / "stlrobust", copy / "stlrobust", ignore=shutil.ignore_patterns("__pycache__"))
    grammars = copy / "stlrobust" / "_grammars"  # where an installed wheel has them
    grammars.mkdir(exist_ok=True)
    for name in ("plain_stl.lark", "lawbreaker_stl.lark"):
        if not (grammars / name).exists():
            shutil.copy(SRC.parent / "grammars" / name, grammars / name)
    job = textwrap.dedent("""
        import json
        import numpy as np
        import stlrobust as stl
        from stlrobust import kernels
        spec = stl.compile("always(x + 1 > 2)")
        value = spec.robustness(stl.Trace(np.arange(3.0), {"x": np.full(3, 1.5)}))
        print(json.dumps({"value": value, "hits": sum(kernels.run_packed.stats.cache_hits.values())}))
    """)
    cache = tmp_path / "cache"

    def run() -> dict:
        env = _env(cache, STLROBUST_TIER="compiled")
        env["PYTHONPATH"] = str(copy)
        proc = subprocess.run([sys.executable, "-c", job], capture_output=True, text=True, env=env, timeout=900)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    assert run() == {"value": 0.5, "hits": 0}
    assert run() == {"value": 0.5, "hits": 1}
    program = copy / "stlrobust" / "program.py"
    text = program.read_text()
    old = "T_CONST, T_SIG, T_ADD, T_SUB, T_MUL, T_DIV, T_NEG, T_ABS = range(8)"
    assert old in text
    program.write_text(text.replace(old, "T_CONST, T_SIG, T_SUB, T_ADD, T_MUL, T_DIV, T_NEG, T_ABS = range(8)"))
    assert run() == {"value": 0.5, "hits": 0}  # compiled anew: a stale entry would give 2.5


def test_processes_filling_the_cache_at_once_all_get_the_right_result(tmp_path: Path) -> None:
    _mini(tmp_path)
    cache = tmp_path / "cache"
    env = _env(cache, tmp_path / "pkgs")
    procs = [subprocess.Popen([sys.executable, "-c", MINI_JOB], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=env) for _ in range(4)]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
        results.append(json.loads(out))
    assert all(r["value"] == 2.5 and r["warnings"] == [] for r in results)
    later = _run_mini(tmp_path, cache)
    assert (later["value"], later["hits"], later["warnings"]) == (2.5, 1, [])
    assert not [p for p in cache.rglob("*") if ".tmp." in p.name]  # no half-written files left


def test_an_unwritable_cache_directory_falls_back_to_compiling_with_one_warning(tmp_path: Path) -> None:
    _mini(tmp_path)
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    for where in (blocker / "cache", "/proc/stlrobust-cache"):  # under a file; on a read-only file system
        got = _run_mini(tmp_path, where)
        assert got["value"] == 2.5
        assert len(got["warnings"]) == 1 and "cannot write" in got["warnings"][0], got


def test_a_read_only_cache_directory_falls_back_to_compiling(tmp_path: Path) -> None:
    _mini(tmp_path)
    cache = tmp_path / "cache"
    cache.mkdir()
    cache.chmod(0o555)
    try:
        if os.access(cache, os.W_OK):
            pytest.skip("this user writes to read-only directories (root); covered by the read-only file system case")
        got = _run_mini(tmp_path, cache)
        assert got["value"] == 2.5 and len(got["warnings"]) == 1
    finally:
        cache.chmod(0o755)


def test_a_corrupt_entry_is_replaced_and_warned_about_once(tmp_path: Path) -> None:
    _mini(tmp_path)
    cache = tmp_path / "cache"
    _run_mini(tmp_path, cache)
    entries = list(cache.rglob("*.nbk"))
    assert entries
    for entry in entries:
        entry.write_bytes(b"\x80\x04 not a pickle")
    got = _run_mini(tmp_path, cache)
    assert got["value"] == 2.5 and (got["hits"], got["misses"]) == (0, 1)
    assert len(got["warnings"]) == 1 and "corrupt" in got["warnings"][0]
    again = _run_mini(tmp_path, cache)
    assert (again["hits"], again["warnings"]) == (1, [])  # the entry was written anew


def test_a_full_disk_keeps_the_result_and_warns_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import errno

    from stlrobust import kernel_cache

    def no_space(path: Path, data: bytes) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setenv("STLROBUST_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(kernel_cache, "_atomic_write", no_space)
    monkeypatch.setattr(kernel_cache, "_warned", set())
    ns = kernel_cache.Namespace("full-disk-test", Path(__file__).resolve().parent / "fixtures")

    def twice(x):
        return 2.0 * x

    with pytest.warns(kernel_cache.KernelCacheWarning, match="No space left") as caught:
        kernel = kernel_cache.jit(ns)(twice)
        assert kernel(1.25) == 2.5
        assert kernel(3) == 6.0  # a second signature: no second warning
    assert len([w for w in caught if w.category is kernel_cache.KernelCacheWarning]) == 1


def test_the_opt_out_writes_nothing(tmp_path: Path) -> None:
    _mini(tmp_path)
    cache = tmp_path / "cache"
    got = _run_mini(tmp_path, cache, STLROBUST_DISABLE_CACHE="1")
    assert got["value"] == 2.5 and got["warnings"] == [] and got["hits"] == 0
    assert not cache.exists()


def test_the_cache_lives_in_the_per_user_directory_not_in_the_package(monkeypatch: pytest.MonkeyPatch) -> None:
    from stlrobust import kernel_cache

    monkeypatch.delenv("STLROBUST_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", "/somewhere/cache")
    if sys.platform.startswith("linux"):
        assert kernel_cache.cache_dir() == Path("/somewhere/cache/stlrobust")
    assert SRC not in kernel_cache.cache_dir().parents
    monkeypatch.setenv("STLROBUST_CACHE_DIR", "~/kc")
    assert kernel_cache.cache_dir() == Path.home() / "kc"


def _cli(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    exe = [sys.executable, "-c", "from stlrobust.cli import main; main()"]
    return subprocess.run([*exe, "cache", *args], capture_output=True, text=True, env=env, timeout=1800)


def test_the_cache_command_reports_and_clears(tmp_path: Path) -> None:
    _mini(tmp_path)
    cache = tmp_path / "cache"
    env = _env(cache)
    empty = _cli(env, "info")
    assert empty.returncode == 0 and "empty" in empty.stdout and str(cache) in empty.stdout
    _run_mini(tmp_path, cache)
    listed = json.loads(_cli(env, "info", "--json").stdout)
    assert listed["directory"] == str(cache) and listed["enabled"] is True
    [mini] = listed["namespaces"]
    assert mini["name"] == "mini" and mini["entries"] == 1 and mini["current"] is None  # not stlrobust's own
    kept = _cli(env, "clear", "--stale")
    assert kept.returncode == 0 and "removed 0 directories" in kept.stdout  # nothing known to be stale
    assert "another package's kernels" in _cli(env, "info").stdout
    cleared = _cli(env, "clear")
    assert cleared.returncode == 0 and "removed 1 directory" in cleared.stdout
    assert "empty" in _cli(env, "info").stdout
    off = _cli({**env, "STLROBUST_DISABLE_CACHE": "1"}, "info")
    assert "off (STLROBUST_DISABLE_CACHE is set)" in off.stdout


@pytest.mark.slow
def test_warm_compiles_what_the_next_process_loads(tmp_path: Path) -> None:
    env = _env(tmp_path / "cache")
    warm = _cli(env, "warm")
    assert warm.returncode == 0, warm.stderr
    assert "warmed stlrobust" in warm.stdout
    listed = json.loads(_cli(env, "info", "--json").stdout)
    names = {ns["name"]: ns for ns in listed["namespaces"]}
    assert names["stlrobust"]["current"] and names["stlrobust"]["entries"] > 10
    assert names["parsers"]["entries"] >= 1
    # an online monitor and an offline evaluation in the next process compile nothing
    job = textwrap.dedent("""
        import json
        import numpy as np
        import stlrobust as stl
        from stlrobust import kernels
        spec = stl.compile("always((dist > 5) or eventually[0,2](speed > 0.5))")
        spec.prefix_robustness(stl.Trace(np.arange(50.0), {"speed": np.ones(50), "dist": np.ones(50)}))
        mon = spec.monitor()
        mon.update(0.0, {"speed": 1.0, "dist": 7.0})
        from stlrobust import _native
        misses = sum(sum(d.stats.cache_misses.values()) for d in (kernels.run_packed, _native._fast_step))
        print(json.dumps({"misses": misses}))
    """)
    proc = subprocess.run([sys.executable, "-c", job], capture_output=True, text=True,
                          env={**env, "STLROBUST_TIER": "compiled"}, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == {"misses": 0}
    cleared = _cli(env, "clear")
    assert cleared.returncode == 0 and "removed" in cleared.stdout
    assert "empty" in _cli(env, "info").stdout
