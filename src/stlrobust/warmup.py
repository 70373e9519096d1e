"""Compile (or load from the on-disk cache) every kernel of the engine, ahead of the jobs that
use them: ``stlrobust cache warm`` runs this for a container image or a CI step.

numba compiles one version of a kernel per argument types, so the warm-up runs the public
calls themselves (offline, every prefix in both modes, online with the sample lengths a spec
usually has, the past-time monitor) on small traces: the versions compiled are the ones those
calls use on traces of any length.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np

from . import tier
from .compiler import compile as compile_spec
from .past import PastMonitor
from .trace import Trace

__all__ = ["warm", "warm_up", "ONLINE_LENGTHS", "WARMERS_GROUP"]

# entry points of this group are called by ``warm()`` (a package that has cached kernels of
# its own registers its warm-up function there, so ``stlrobust cache warm`` needs no import
# of it here)
WARMERS_GROUP = "stlrobust.kernel_cache_warmers"

# the online step is compiled per number of signals a monitor reads; these are warmed ahead
# (a monitor of another count compiles its own in about 0.1 s)
ONLINE_LENGTHS = tuple(range(1, 13))

_FORMULAS = (
    "always((dist > 5) or eventually[0,2](speed > 0.5))",
    "always((light == 1) -> eventually[0,3](speed < 0.5))",
    "always(speed < 60) and eventually(speed > 1)",
    "(speed > 1) until[0,5] (dist < 3)",
    "(speed > 1) until (dist < 3)",
    "always((speed > 2) -> (speed > 1) until[0,5] (dist < 3))",
    "always[0,4](abs(speed - dist) <= 2 * speed + 1)",
    "historically[0,3](speed > 0) and once(dist < 2) and ((speed > 0) since[0,4] (dist > 1))",
    "(speed > 0) since (dist > 1) and previous(speed > 2)",
    "next(speed > 1) or always[1,3](speed / dist > 0.5)",
)


def _trace(names: tuple[str, ...], n: int = 40):
    t = np.arange(n, dtype=np.float64) * 0.5
    cols = {name: np.abs(np.sin(t * (i + 1))) * 10.0 for i, name in enumerate(names)}
    return Trace(t, cols)


def warm_up() -> None:
    """Activate the compiled tier and run every kind of evaluation once."""
    tier.activate()
    specs = [compile_spec(text) for text in _FORMULAS]
    laws = Path(__file__).resolve().parent / "examples" / "traffic_laws.txt"
    if laws.is_file():
        specs.append(compile_spec(laws))
    for spec in specs:
        trace = _trace(tuple(sorted(spec.signals)))
        spec.robustness(trace)
        spec.prefix_robustness(trace)
        spec.prefix_robustness(trace, mode="interval")
        for mode in ("truncated", "interval"):
            mon = spec.monitor(mode=mode)
            for k in range(3):
                mon.update(float(trace.time[k]), {name: 1.0 for name in spec.signals})
            mon.update_many(trace.time[3:6], {name: trace[name][3:6] for name in spec.signals})
    for nsig in ONLINE_LENGTHS:
        names = [f"x{j}" for j in range(nsig)]
        mon = compile_spec(" and ".join(f"({n} > 0)" for n in names)).monitor()
        mon.update(0.0, {n: 1.0 for n in names})
    past = PastMonitor(["historically[0,3](speed > 0)", "once(dist < 2)", "(speed > 0) since[0,4] (dist > 1)",
                        "(speed > 0) since (dist > 1) and previous(speed > 2)"])
    for k in range(3):
        past.update(float(k), {"speed": 1.0, "dist": 2.0})
        past.update_holds(float(k) + 0.5, {"speed": 1.0, "dist": 2.0})
    trace = _trace(("dist", "speed"))
    past.evaluate(trace.time, {"dist": trace["dist"], "speed": trace["speed"]})


def warm(progress: Callable[[str], None] | None = None) -> list[str]:
    """Compile (or load) every kernel this package and the installed packages registered
    under ``stlrobust.kernel_cache_warmers`` use, so that later processes only load them:
    a step for a container image or a CI job. Returns the names of what was warmed."""
    done = []
    tasks: list[tuple[str, Callable[[], object]]] = [("stlrobust", warm_up)]
    for ep in sorted(entry_points(group=WARMERS_GROUP), key=lambda e: e.name):
        tasks.append((ep.name, ep.load()))
    for name, task in tasks:
        if progress is not None:
            progress(name)
        task()
        done.append(name)
    return done
