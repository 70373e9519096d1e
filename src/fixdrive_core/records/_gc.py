"""``gc_paused``: build many small objects without the cyclic collector rescanning them."""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while millions of acyclic objects are made.

    Each collection would rescan every live container; a 30,000-state LawBreaker record
    parses about twice as fast without (docs/records.md §8). The previous state is restored
    on exit, also on error.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
