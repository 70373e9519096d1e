"""Start-up: each job as a fresh process, side by side with rtamt 0.4.10's fresh process.

Every job runs as a new ``python`` process (best of ``--repeat`` wall times, with the CPU
time of that run; one run for the set-ups that compile), in four set-ups of this project:

* ``warm``: the default (``STLROBUST_TIER=auto``), the on-disk cache filled by an earlier
  process (the second process of a user's day);
* ``warm, compiled``: the compiled tier forced (``STLROBUST_TIER=compiled``), cache filled:
  what a job pays that needs numba (import + loading the kernels), the floor of a numba
  library next to ``python -c "import numba"``;
* ``first ever``: compiled tier, empty cache (the first process after an install);
* ``before``: no cache and the compiled tier (``STLROBUST_DISABLE_CACHE=1
  STLROBUST_TIER=compiled``): every process compiles, as before the cache existed.

The API job is the one of the start-up issue: import, compile, ``robustness``,
``prefix_robustness`` and two ``monitor().update`` on a 70-sample trace; rtamt's is its
equivalent (parse, offline evaluation, every prefix, a pastified online monitor's two
updates). ``--all`` adds the README's main job and the test suite (minutes each).

    python benchmarks/bench_startup.py [--repeat 3] [--all]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, machine, write_section

PY = sys.executable
SHARED = ROOT.parent / "shared" / "reference"

API_JOB = """
import numpy as np
import stlrobust as stl
spec = stl.compile("always((dist > 5) or eventually[0,20](speed > 0.5))")
t = np.arange(70) * 0.1
trace = stl.Trace(t, {"speed": np.abs(np.sin(t)) * 30, "dist": 10 + np.cos(t) * 8})
spec.robustness(trace)
spec.prefix_robustness(trace)
mon = spec.monitor()
mon.update(0.0, {"speed": 1.0, "dist": 3.0})
mon.update(0.1, {"speed": 1.0, "dist": 3.0})
"""

RTAMT_JOB = """
import numpy as np
import rtamt
t = np.arange(70) * 0.1
speed = (np.abs(np.sin(t)) * 30).tolist()
dist = (10 + np.cos(t) * 8).tolist()
spec = rtamt.StlDiscreteTimeSpecification()
spec.declare_var("speed", "float"); spec.declare_var("dist", "float")
spec.spec = "always((dist > 5) or eventually[0,20](speed > 0.5))"
spec.parse()
spec.evaluate({"time": list(range(70)), "speed": speed, "dist": dist})
for k in range(2, 71):  # every prefix (rtamt refuses a one-sample trace)
    spec.evaluate({"time": list(range(k)), "speed": speed[:k], "dist": dist[:k]})
on = rtamt.StlDiscreteTimeSpecification()
on.declare_var("speed", "float"); on.declare_var("dist", "float")
on.spec = "(dist > 5) or eventually[0,20](speed > 0.5)"
on.parse(); on.pastify()
on.update(0, [("speed", 1.0), ("dist", 3.0)]); on.update(1, [("speed", 1.0), ("dist", 3.0)])
"""

RTAMT_PARSE = """
import rtamt
from pathlib import Path
spec = rtamt.StlDenseTimeSpecification()
for name in ("speed", "dist", "light"):
    spec.declare_var(name, "float")
spec.spec = "always((light == 1) -> eventually[0,3](speed < 0.5)) and always(dist > 1)"
spec.parse()
"""

INTERPRETER_JOB = (
    "import mudrive\n"
    "program = mudrive.parse('rule \"slow\" trigger always condition front_vehicle_closer_than(10) "
    "then follow_dist(10) cruise_speed(30) end')\n"
    "mudrive.Interpreter(program).step(mudrive.SensedState(), 0.0)\n"
)

EXAMPLES = ROOT / "src" / "stlrobust" / "examples"


def _cli(package: str) -> list[str]:
    return [PY, "-c", f"from {package}.cli import main; main()"]


def jobs(everything: bool, out_dir: Path) -> list[tuple[str, list[str] | None]]:
    laws = str(EXAMPLES / "traffic_laws.txt")
    out: list[tuple[str, list[str] | None]] = [
        ("API job (compile, offline, every prefix, 2 online updates; 70 samples)", [PY, "-c", API_JOB]),
        ("`stlrobust eval traffic_laws.txt yellow_light.csv --prefix`",
         [*_cli("stlrobust"), "eval", laws, str(EXAMPLES / "yellow_light.csv"), "--prefix"]),
        ("`stlrobust check traffic_laws.txt`", [*_cli("stlrobust"), "check", laws]),
        ("first `mudrive.Interpreter(...).step`", [PY, "-c", INTERPRETER_JOB]),
        ("`fixdrive localise` on LawBreaker's example record",
         [*_cli("fixdrive_core"), "localise", str(SHARED / "lawbreaker" / "example_trace" / "test.json"), "--spec", laws]
         if (SHARED / "lawbreaker" / "example_trace" / "test.json").is_file() else None),
        ("`fixdrive scenarios`", [*_cli("fixdrive_core"), "scenarios"]),
    ]
    if everything:
        out.append(("README main job (`fixdrive repair S2`)", [*_cli("fixdrive_core"), "repair", "S2", "-o", str(out_dir / "report")]))
        out.append(("`python -m pytest` (the default suite)", [PY, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider"]))
    return out


def run(cmd: list[str], env: dict[str, str], repeat: int) -> tuple[float, float] | str:
    """(best wall s, CPU s of that run), or the error."""
    best: tuple[float, float] | None = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, cwd=ROOT)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
        proc.stderr.close()
        if os.waitstatus_to_exitcode(status) not in (0, 1):
            return "failed: " + (err.strip().splitlines() or ["?"])[-1][:120]
        cpu = usage.ru_utime + usage.ru_stime
        if best is None or wall < best[0]:
            best = (wall, cpu)
    assert best is not None
    return best


def fmt_pair(r: tuple[float, float] | str | None) -> str:
    if r is None:
        return "—"
    if isinstance(r, str):
        return r
    return f"{r[0]:.2f} s ({r[1]:.2f} s CPU)"


def ratio(a: tuple[float, float] | str | None, b: tuple[float, float] | str | None) -> str:
    if not isinstance(a, tuple) or not isinstance(b, tuple):
        return "—"
    return f"{a[0] / b[0]:.1f}× / {a[1] / b[1]:.1f}×"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--all", action="store_true", help="also the README's main job and the test suite")
    args = parser.parse_args()

    base = {k: v for k, v in os.environ.items() if not k.startswith(("STLROBUST_", "NUMBA_"))}
    base["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), base.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        warm_dir = tmp_path / "warm"
        warm_env = {**base, "STLROBUST_CACHE_DIR": str(warm_dir)}
        compiled_env = {**warm_env, "STLROBUST_TIER": "compiled"}
        before_env = {**base, "STLROBUST_DISABLE_CACHE": "1", "STLROBUST_TIER": "compiled"}
        print("filling the cache (stlrobust cache warm) ...", flush=True)
        subprocess.run([*_cli("stlrobust"), "cache", "warm"], env=warm_env, check=True, cwd=ROOT,
                       stdout=subprocess.DEVNULL)
        rows = []
        floor = run([PY, "-c", "import numba"], base, args.repeat)
        rt_api = run([PY, "-c", RTAMT_JOB], base, args.repeat)
        rt_parse = run([PY, "-c", RTAMT_PARSE], base, args.repeat)
        bare = run([PY, "-c", "pass"], base, args.repeat)
        for label, cmd in jobs(args.all, tmp_path):
            if cmd is None:
                rows.append((label, None, None, None, None))
                continue
            print(label, flush=True)
            repeat = 1 if "pytest" in label or "README" in label else args.repeat
            warm = run(cmd, warm_env, repeat)
            compiled = run(cmd, compiled_env, repeat)
            first_dir = tmp_path / f"first-{len(rows)}"
            first = run(cmd, {**compiled_env, "STLROBUST_CACHE_DIR": str(first_dir)}, 1)
            before = run(cmd, before_env, 1)  # compilation dominates: one run says it
            rows.append((label, warm, compiled, first, before))

    out = [
        f"Machine: {machine()}. `python benchmarks/bench_startup.py` (best of {args.repeat} fresh processes; "
        "wall time, with the CPU time of that process: on a loaded machine the CPU time is the steadier figure).",
        "",
        "| job, fresh process | warm (default) | warm, compiled tier | first ever (empty cache) | before (no cache) | warm vs before |",
        "|---|---|---|---|---|---|",
    ]
    for label, warm, compiled, first, before in rows:
        speedup = ratio(before, warm) if isinstance(warm, tuple) else "—"
        out.append(f"| {label} | {fmt_pair(warm)} | {fmt_pair(compiled)} | {fmt_pair(first)} | {fmt_pair(before)} | {speedup} faster |")
    api = rows[0]
    check = next(r for r in rows if r[0].startswith("`stlrobust check"))
    evalrow = next(r for r in rows if r[0].startswith("`stlrobust eval"))
    out += [
        "",
        "Side by side (ratio = this project / rtamt, wall / CPU):",
        "",
        "| | this project, warm | rtamt 0.4.10, fresh process | ratio | target |",
        "|---|---|---|---|---|",
        f"| API job | {fmt_pair(api[1])} | {fmt_pair(rt_api)} | {ratio(api[1], rt_api)} | ≤ 5× |",
        f"| API job, compiled tier | {fmt_pair(api[2])} | {fmt_pair(rt_api)} | {ratio(api[2], rt_api)} | (numba's floor) |",
        f"| `stlrobust eval --prefix` | {fmt_pair(evalrow[1])} | {fmt_pair(rt_api)} (the API job) | {ratio(evalrow[1], rt_api)} | ≤ 5× |",
        f"| `stlrobust check` / rtamt parse | {fmt_pair(check[1])} | {fmt_pair(rt_parse)} | {ratio(check[1], rt_parse)} | ≤ 3× |",
        "",
        f"Floors: `python -c pass` {fmt_pair(bare)}; `python -c \"import numba\"` {fmt_pair(floor)} — a job "
        "that needs the compiled tier cannot start faster than that; the Python tier (small jobs) never imports numba.",
    ]
    body = "\n".join(out)
    print(body)
    write_section("startup", "## Start-up: fresh processes\n\n" + body)


if __name__ == "__main__":
    main()
