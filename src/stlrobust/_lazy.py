"""Lazy public exports for a package façade (PEP 562), so imports do no work.

Shared by the three packages of this project (mudrive and fixdrive_core build on stlrobust).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from typing import Any


def lazy_exports(
    package: str, exports: Mapping[str, str], submodules: Iterable[str] = ()
) -> tuple[Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """Return ``(__getattr__, __dir__, __all__)`` for ``package``.

    ``exports`` maps a public name to the module that defines it; ``submodules`` are
    sub-modules exposed as attributes. Each is imported on first access and cached in the
    package's namespace. ``__all__`` lists exactly those names, so ``from package import *``
    resolves every one of them; ``dir()`` adds ``__version__`` where the package defines it
    (the top-level packages do, their sub-packages do not).
    """
    submodules = frozenset(submodules)
    names = sorted([*exports, *submodules])

    def __getattr__(name: str) -> Any:
        module = importlib.import_module(package)
        if name in exports:
            value = getattr(importlib.import_module(exports[name]), name)
        elif name in submodules:
            value = importlib.import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        setattr(module, name, value)
        return value

    def __dir__() -> list[str]:
        defined = vars(importlib.import_module(package))
        return sorted([*names, "__version__"]) if "__version__" in defined else list(names)

    return __getattr__, __dir__, names
