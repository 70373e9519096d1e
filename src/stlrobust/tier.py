"""Two tiers for the same kernels: plain Python for small jobs, numba for everything else.

The kernel modules (``kernels``, ``past_kernels``) are plain Python modules: their
functions are marked with ``kernel(...)``, which records them and returns them unchanged,
so importing them imports no numba. Until the compiled tier is *activated*, the engine
calls those functions as they are: the same source, run by CPython on the same numpy
arrays. ``activate()`` imports numba, makes a dispatcher (``kernel_cache.jit``: compiled
on first call, or loaded from the on-disk cache) for every recorded function, and rebinds
the module globals that named the Python function to its dispatcher: the kernels' calls
to each other then resolve, at compile time, to dispatchers, and later calls from the
engine run compiled code. It happens once per process and is never undone.

Why: a process that evaluates a few specs on short traces (a CLI call, a unit test, a
testing tool's fitness call) pays 1-3 s for importing numba and loading the compiled
kernels, and 10-25 s when they are not cached yet, while the Python tier answers in
milliseconds. The engine asks ``use_compiled(work)`` before each call into the kernels,
with ``work`` its estimate of the call's cost in node-samples; the Python tier takes calls
until the process has spent ``PYTHON_BUDGET`` node-samples in it (about a second of
Python; ``STLROBUST_PYTHON_BUDGET`` sets it), then the compiled tier is activated.
``STLROBUST_TIER=python`` never activates it, ``STLROBUST_TIER=compiled`` activates it on
the first call.

The results are the same, bit for bit: both tiers run the same operations in the same order
on IEEE doubles (no ``fastmath``, no fused multiply-adds; numba's ``min`` / ``max`` follow
Python's algorithm; a division by zero gives ±inf in both, with numpy's warnings silenced
in the Python tier as ``error_model="numpy"`` does). A test checks this on generated specs
and traces (tests/stlrobust/test_tier.py), the tiers run in separate processes.
"""

from __future__ import annotations

import importlib
import os
import sys
import threading
from collections.abc import Callable
from typing import Any

from .kernel_cache import Namespace

__all__ = ["kernel", "activate", "active", "use_compiled", "call", "python_call", "mode", "ENV_TIER", "PYTHON_BUDGET"]

ENV_TIER = "STLROBUST_TIER"
ENV_BUDGET = "STLROBUST_PYTHON_BUDGET"
# node-samples the Python tier may take in one process before the compiled tier is
# activated: at about 1.6 µs per node-sample of an offline evaluation in CPython, about 0.6 s
PYTHON_BUDGET = int(os.environ.get(ENV_BUDGET) or 400_000)
# what every call into the kernels costs in the Python tier beyond its node-samples, in the
# same unit: an online update of a 3-node program takes about 90 µs there (the step walks
# the whole state), some 56 node-samples' worth, whatever the size of the program; without
# it a monitor stayed in the Python tier for ~130,000 updates (10 s) before moving
CALL_WORK = 64

# (module name, function name, Python function, namespace, numba options)
_REGISTRY: list[tuple[str, str, Callable, Namespace, dict[str, Any]]] = []
_lock = threading.RLock()
_active = False
_spent = 0


def kernel(namespace: Namespace, **options: Any) -> Callable[[Callable], Callable]:
    """Mark a function as a kernel of ``namespace`` compiled with ``numba.njit(**options)``
    once the compiled tier is active; until then (and in the Python tier) it is the function
    itself. ``compiled_by="package.module"``: in the compiled tier the function of the same
    name in that module (a numba intrinsic doing the same) takes its place instead."""

    def mark(fn: Callable) -> Callable:
        _REGISTRY.append((fn.__module__, fn.__name__, fn, namespace, dict(options)))
        return fn

    return mark


def mode() -> str:
    """``auto`` (default), ``python`` or ``compiled``: the value of ``STLROBUST_TIER``."""
    value = os.environ.get(ENV_TIER, "auto").strip().lower() or "auto"
    if value not in ("auto", "python", "compiled"):
        raise ValueError(f"{ENV_TIER}={value!r}: expected one of auto, python, compiled")
    return value


def active() -> bool:
    """Has this process activated the compiled tier?"""
    return _active


def use_compiled(work: int) -> bool:
    """Should a call of about ``work`` node-samples (plus ``CALL_WORK``, the cost of any call)
    run compiled? Activates the compiled
    tier when it should and is not active yet."""
    global _spent
    if _active:
        return True
    m = mode()
    if m == "python":
        return False
    if m == "auto":
        with _lock:
            if _spent + CALL_WORK + work <= PYTHON_BUDGET:
                _spent += CALL_WORK + work
                return False
    activate()
    return True


def python_call(fn: Callable, *args: Any) -> Any:
    """``fn(*args)`` in the Python tier: numpy's warnings for x / 0, inf - inf and the like
    are silenced, as compiled code with ``error_model="numpy"`` gives the IEEE value silently."""
    import numpy as np

    with np.errstate(all="ignore"):
        return fn(*args)


def call(work: int, module: Any, name: str, *args: Any) -> Any:
    """The kernel ``module.name`` called with ``args`` in the tier ``use_compiled(work)``
    chooses (looked up after the choice: the dispatcher once the compiled tier is active)."""
    if use_compiled(work):
        return getattr(module, name)(*args)
    return python_call(getattr(module, name), *args)


def activate() -> None:
    """Compile (or load from the cache) every recorded kernel and rebind the kernel modules'
    globals to the dispatchers; idempotent. ``STLROBUST_TIER=python`` refuses."""
    global _active
    if _active:
        return
    if mode() == "python":
        raise RuntimeError(f"{ENV_TIER}=python: the compiled tier is switched off")
    with _lock:
        if _active:
            return
        from .kernel_cache import jit as cached_jit

        # (an inlined kernel gets no cache entry of its own: kernel_cache.jit leaves it uncached;
        # a kernel marked compiled_by="module" is replaced by that module's function of the
        # same name, a numba intrinsic the Python tier cannot run)
        from .kernel_cache import _jit_disabled

        made = {}
        for _module, name, fn, namespace, options in _REGISTRY:
            if "compiled_by" in options:
                # (with NUMBA_DISABLE_JIT=1 the kernels run as Python: they keep the function)
                made[id(fn)] = fn if _jit_disabled() else getattr(importlib.import_module(options["compiled_by"]), name)
            else:
                made[id(fn)] = cached_jit(namespace, **options)(fn)
        # every module that holds a recorded function under any name (the kernel modules
        # and those importing their helpers) gets the dispatcher in its place
        modules = {module_name for module_name, *_ in _REGISTRY}
        for module_name in modules:
            module = sys.modules.get(module_name)
            if module is None:
                continue
            scope = vars(module)
            for key, value in list(scope.items()):
                dispatcher = made.get(id(value))
                if dispatcher is not None and callable(value):
                    scope[key] = dispatcher
        _active = True
