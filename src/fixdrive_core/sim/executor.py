"""Executors: run many simulations, in this process, a local process pool, or Ray.

All three return results in item order and give the same results for the same items (runs
are deterministic functions of scenario and seed; nothing depends on which worker ran
what). A call that raises is reported for that item through ``on_error(item, exc)``
(default: the exception object itself); a worker process that dies (``BrokenProcessPool``)
fails only the items it had not finished, which are retried once in this process.

The local pool and Ray hand items to their workers in chunks (``chunked``) and keep the
workers up across calls: a run is ~20 ms, so a task per run and a pool per call spent more
on start-up and transfer than the second core gave back.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import weakref
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from collections.abc import Callable, Iterable
from typing import Any

from ..errors import FixdriveInputError

__all__ = ["SerialExecutor", "LocalExecutor", "RayExecutor", "default_workers", "chunked"]


def default_workers() -> int:
    return max(1, (os.cpu_count() or 1))


def _call(fn: Callable[[Any], Any], item: Any, on_error: Callable[[Any, BaseException], Any] | None) -> Any:
    try:
        return fn(item)
    except Exception as exc:  # noqa: BLE001 - one failing run must not end the batch
        return on_error(item, exc) if on_error is not None else exc


def _call_raw(fn: Callable[[Any], Any], item: Any) -> tuple[bool, Any]:
    """In a worker: (True, result) or (False, exception); ``on_error`` runs in the parent."""
    try:
        return True, fn(item)
    except Exception as exc:  # noqa: BLE001
        try:
            pickle.dumps(exc)
        except Exception:  # noqa: BLE001 - an exception that cannot travel back is sent as text
            exc = RuntimeError(f"{type(exc).__name__}: {exc}")
        return False, exc


def _settle(ok_value: tuple[bool, Any], item: Any, on_error) -> Any:
    ok, value = ok_value
    if ok:
        return value
    return on_error(item, value) if on_error is not None else value


class SerialExecutor:
    """Everything in this process, one item after the other."""

    workers = 1

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any], *, on_error=None, progress=None) -> list[Any]:
        items = list(items)
        out = []
        for k, item in enumerate(items):
            out.append(_call(fn, item, on_error))
            if progress is not None:
                progress(k + 1, len(items))
        return out


def _run_chunk(fn: Callable[[Any], Any], chunk: list[Any]) -> list[tuple[bool, Any]]:
    """In a worker: one chunk of items, each as ``_call_raw`` reports it."""
    return [_call_raw(fn, item) for item in chunk]


def chunked(items: list[Any], workers: int, *, per_worker: int = 4) -> list[list[Any]]:
    """Items cut into about ``per_worker`` chunks per worker, in order.

    A run takes ~20 ms; one task per run spends as much again on the hand-off (pickling the
    task and its scenario, a queue round trip), so runs travel in chunks: pickle shares one
    scenario across a chunk's tasks, and a few chunks per worker still even out the load
    when runs differ in length.
    """
    size = max(1, -(-len(items) // max(1, workers * per_worker)))
    return [items[k : k + size] for k in range(0, len(items), size)]


class LocalExecutor:
    """A local process pool of ``workers`` processes (``concurrent.futures``); 1 worker runs in-process.

    The pool starts on the first ``map`` and stays up (warm: imports done, kernels compiled,
    parsed programs cached) for every later ``map`` until ``close()`` (or the end of a
    ``with`` block); items go to the workers in chunks (``chunked``).
    """

    def __init__(self, workers: int | None = None, *, per_worker: int = 4) -> None:
        if workers is not None and workers < 1:
            raise FixdriveInputError(f"workers must be at least 1, got {workers}")
        self.workers = workers or default_workers()
        self.per_worker = per_worker
        self._pool: Any = None
        self._finalizer: Any = None

    def _ensure_pool(self) -> Any:
        if self._pool is None:
            if multiprocessing.get_start_method(allow_none=False) == "fork":
                # forked workers inherit compiled code: compile the simulator's kernels once, here
                # (imported here: the kernels load numba, which a serial run through this
                # module never needs)
                from .kernels import warm_up

                warm_up()
            self._pool = ProcessPoolExecutor(max_workers=self.workers)
            self._finalizer = weakref.finalize(self, self._pool.shutdown, wait=False, cancel_futures=True)
        return self._pool

    def close(self) -> None:
        """Stop the worker processes (a later ``map`` starts new ones)."""
        pool, self._pool = self._pool, None
        if self._finalizer is not None:
            self._finalizer.detach()
            self._finalizer = None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "LocalExecutor":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any], *, on_error=None, progress=None) -> list[Any]:
        items = list(items)
        if self.workers <= 1 or len(items) <= 1:
            return SerialExecutor().map(fn, items, on_error=on_error, progress=progress)
        results: list[Any] = [None] * len(items)
        done = [False] * len(items)
        count = 0
        chunks = chunked(list(range(len(items))), self.workers, per_worker=self.per_worker)
        try:
            pool = self._ensure_pool()
            futures = {pool.submit(_run_chunk, fn, [items[k] for k in chunk]): chunk for chunk in chunks}
            for fut in as_completed(futures):
                chunk = futures[fut]
                try:
                    values = fut.result()
                except BrokenProcessPool:
                    continue
                except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
                    values = [(False, exc)] * len(chunk)
                for k, value in zip(chunk, values):
                    results[k] = _settle(value, items[k], on_error)
                    done[k] = True
                count += len(chunk)
                if progress is not None:
                    progress(count, len(items))
        except BrokenProcessPool:
            pass
        if not all(done):
            # the pool died under it: forget it (the next map starts a new one) and run the rest here
            broken, self._pool = self._pool, None
            if broken is not None:
                broken.shutdown(wait=False, cancel_futures=True)
        for k, item in enumerate(items):
            if not done[k]:  # run it here, so its own error (if any) is reported
                results[k] = _call(fn, item, on_error)
                count += 1
                if progress is not None:
                    progress(count, len(items))
        return results


class RayExecutor:
    """Ray tasks (extra ``ray``): a cluster at ``address``, or a local one started here.

    Without ``address`` (and with no Ray session already open in this process) ``ray.init``
    starts a local cluster of ``num_cpus`` worker processes, and ``shutdown()`` (or leaving a
    ``with`` block) stops it again. Ray 2.x's ``local_mode`` (tasks in the calling process)
    was removed from Ray, so a local cluster is how the tests run Ray too.
    """

    def __init__(self, address: str | None = None, *, num_cpus: int | None = None, per_worker: int = 4) -> None:
        self.per_worker = per_worker
        self._remote: Any = None
        try:
            import ray
        except ImportError as exc:
            raise FixdriveInputError("Ray is not installed", hint='pip install "fixdrive[ray]"') from exc
        self._ray = ray
        self._owns_session = not ray.is_initialized()
        if self._owns_session:
            try:
                ray.init(address=address, num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
            except Exception as exc:  # noqa: BLE001 - e.g. no cluster at that address
                raise FixdriveInputError(
                    f"cannot start or reach a Ray cluster{f' at {address!r}' if address else ''}: {exc}",
                    hint="check the address (ray://host:10001 or host:6379), or leave it out for a local cluster",
                ) from exc
        self.workers = int(ray.cluster_resources().get("CPU", 1))

    def shutdown(self) -> None:
        """Stop the Ray session this executor started (a session it found open is left alone)."""
        if self._owns_session and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns_session = False

    def __enter__(self) -> "RayExecutor":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.shutdown()

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any], *, on_error=None, progress=None) -> list[Any]:
        ray = self._ray
        items = list(items)
        if self._remote is None:
            self._remote = ray.remote(_run_chunk)
        # the same chunks as the local pool's (one Ray task per chunk; Ray keeps its workers warm)
        chunks = chunked(items, self.workers, per_worker=self.per_worker)
        refs = [self._remote.remote(fn, chunk) for chunk in chunks]
        out: list[Any] = []
        for chunk, ref in zip(chunks, refs):
            try:
                values = ray.get(ref)
                out.extend(_settle(value, item, on_error) for value, item in zip(values, chunk))
            except Exception as exc:  # noqa: BLE001 - a lost worker
                out.extend(on_error(item, exc) if on_error is not None else exc for item in chunk)
            if progress is not None:
                progress(len(out), len(items))
        return out
