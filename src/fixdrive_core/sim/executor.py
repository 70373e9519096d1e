"""Executors: run many simulations, in this process, a local process pool, or Ray.

All three return results in item order and give the same results for the same items (runs
are deterministic functions of scenario and seed; nothing depends on which worker ran
what). A call that raises is reported for that item through ``on_error(item, exc)``
(default: the exception object itself); a worker process that dies (``BrokenProcessPool``)
fails only the items it had not finished, which are retried once in this process.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from typing import Any

from ..errors import FixdriveInputError

__all__ = ["SerialExecutor", "LocalExecutor", "RayExecutor", "default_workers"]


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
        import pickle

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


class LocalExecutor:
    """A local process pool of ``workers`` processes (``concurrent.futures``); 1 worker runs in-process."""

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and workers < 1:
            raise FixdriveInputError(f"workers must be at least 1, got {workers}")
        self.workers = workers or default_workers()

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any], *, on_error=None, progress=None) -> list[Any]:
        items = list(items)
        if self.workers <= 1 or len(items) <= 1:
            return SerialExecutor().map(fn, items, on_error=on_error, progress=progress)
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed
        from concurrent.futures.process import BrokenProcessPool

        if multiprocessing.get_start_method(allow_none=False) == "fork":
            # forked workers inherit compiled code: compile the simulator's kernels once, here
            from .kernels import warm_up

            warm_up()

        results: list[Any] = [None] * len(items)
        done = [False] * len(items)
        count = 0
        try:
            with ProcessPoolExecutor(max_workers=min(self.workers, len(items))) as pool:
                futures = {pool.submit(_call_raw, fn, item): k for k, item in enumerate(items)}
                for fut in as_completed(futures):
                    k = futures[fut]
                    try:
                        results[k] = _settle(fut.result(), items[k], on_error)
                        done[k] = True
                    except BrokenProcessPool:
                        continue
                    except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
                        results[k] = on_error(items[k], exc) if on_error is not None else exc
                        done[k] = True
                    count += 1
                    if progress is not None:
                        progress(count, len(items))
        except BrokenProcessPool:
            pass
        for k, item in enumerate(items):
            if not done[k]:  # the pool died under it: run it here, so its own error (if any) is reported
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

    def __init__(self, address: str | None = None, *, num_cpus: int | None = None) -> None:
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
        remote = ray.remote(_call_raw)
        refs = [remote.remote(fn, item) for item in items]
        out: list[Any] = []
        for k, ref in enumerate(refs):
            try:
                out.append(_settle(ray.get(ref), items[k], on_error))
            except Exception as exc:  # noqa: BLE001 - a lost worker
                out.append(on_error(items[k], exc) if on_error is not None else exc)
            if progress is not None:
                progress(k + 1, len(items))
        return out
