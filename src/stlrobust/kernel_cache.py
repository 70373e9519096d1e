"""The on-disk cache of compiled kernels: a fresh process loads them instead of compiling.

numba compiles every kernel again in each new process (10-25 s for this package's
engine). numba's own ``cache=True`` is not safe enough to use as it is: an entry is keyed
on the source file of the decorated function only, so a change to a constant or a jitted
helper imported from another module (``program.py``'s opcodes, say) leaves a stale entry in
use, and two processes filling the same function's index at once can pair an index entry
with another signature's data file. So the kernels of a *namespace* (a package) are cached
under a directory whose name is a digest of

* the bytes of every ``.py`` file of the namespace's source tree (any change anywhere in
  the package gives a new directory: a stale entry can never be found),
* the numba, llvmlite, numpy and Python versions,

and each entry is one file named by a digest of numba's own key for it (the argument
types, the target triple / CPU name / CPU features, the function's bytecode), which also
stands inside the file and is compared on load. Writes go through a temporary file and an
atomic rename, so concurrent writers of the same entry leave one whole file, and writers
of different entries never share a file.

Where it lives: ``$STLROBUST_CACHE_DIR`` if set, else the per-user cache directory of the
platform (``$XDG_CACHE_HOME/stlrobust`` or ``~/.cache/stlrobust`` on Linux,
``~/Library/Caches/stlrobust`` on macOS, ``%LOCALAPPDATA%\\stlrobust\\Cache`` on Windows),
never inside the installed package. ``STLROBUST_DISABLE_CACHE=1`` turns it off. A cache
directory that cannot be created or written, a full disk or a corrupt entry never stops a
computation: the kernel is compiled as without a cache, and one ``KernelCacheWarning`` says
why. ``stlrobust cache info|clear|warm`` inspects, empties and fills it (docs/engine.md §8).

This module imports numba only when a kernel module asks for a cached kernel (``jit``);
``cache_dir``, ``info`` and ``clear`` do not.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import inspect
import os
import pickle
import shutil
import sys
import threading
import uuid
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "KernelCacheWarning",
    "Namespace",
    "NamespaceInfo",
    "cache_dir",
    "enabled",
    "info",
    "clear",
    "jit",
    "cfunc",
    "lark_parser",
    "ENV_DIR",
    "ENV_DISABLE",
]

ENV_DIR = "STLROBUST_CACHE_DIR"
ENV_DISABLE = "STLROBUST_DISABLE_CACHE"
_ENTRY_SUFFIX = ".nbk"
_STAMP_NAME = "namespace.txt"


class KernelCacheWarning(UserWarning):
    """The kernel cache could not be used for a reason the user can fix (a read-only or full
    directory, a corrupt entry); the kernels are compiled instead."""


def enabled() -> bool:
    """False when ``STLROBUST_DISABLE_CACHE`` is set to anything but ``""``, ``0`` or ``false``."""
    return os.environ.get(ENV_DISABLE, "").strip().lower() in ("", "0", "false", "no")


def cache_dir() -> Path:
    """The root of the kernel cache (the directory is not created here)."""
    override = os.environ.get(ENV_DIR)
    if override:
        return Path(override).expanduser()
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
        return Path(base) / "stlrobust" / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "stlrobust"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "stlrobust"


_warned: set[str] = set()
_warn_lock = threading.Lock()


def _warn_once(topic: str, message: str) -> None:
    with _warn_lock:
        if topic in _warned:
            return
        _warned.add(topic)
    warnings.warn(f"stlrobust kernel cache: {message}; compiling without the cache", KernelCacheWarning, stacklevel=3)


def _versions() -> str:
    import llvmlite
    import numba
    import numpy

    v = sys.version_info
    return f"python {v.major}.{v.minor}.{v.micro} {sys.implementation.name}; numba {numba.__version__}; llvmlite {llvmlite.__version__}; numpy {numpy.__version__}"


def _source_files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)


@dataclass(frozen=True)
class Namespace:
    """The kernels of one package, cached together: ``name`` labels the directory, ``root``
    is the source tree whose every ``.py`` file is part of the key."""

    name: str
    root: Path

    def key(self) -> str:
        """The digest that names this namespace's directory (sources + versions)."""
        return _namespace_key(self.name, str(self.root))

    def directory(self) -> Path:
        return cache_dir() / f"{self.name}-{self.key()}"


_key_memo: dict[tuple[str, str], str] = {}


def _namespace_key(name: str, root: str) -> str:
    memo = (name, root)
    if memo not in _key_memo:
        h = hashlib.sha256()
        h.update(_versions().encode())
        base = Path(root)
        for path in _source_files(base):
            h.update(b"\0" + path.relative_to(base).as_posix().encode() + b"\0")
            h.update(path.read_bytes())
        _key_memo[memo] = h.hexdigest()[:20]
    return _key_memo[memo]


# ------------------------------------------------------------------ the numba side
_numba_classes: dict[str, Any] = {}
_dir_state: dict[Path, bool] = {}  # directory -> usable (created and writable)


def _usable(directory: Path, *, stamp: bool = True) -> bool:
    """Create ``directory`` and check that a file can be written there (once per process);
    a kernel namespace's directory gets a stamp naming the versions it was made with (the
    parser tables' directory does not: writing it would import numba)."""
    if directory not in _dir_state:
        try:
            directory.mkdir(parents=True, exist_ok=True)
            probe = directory / f".probe-{uuid.uuid4().hex[:12]}"
            probe.write_bytes(b"")
            probe.unlink()
            stamp_file = directory / _STAMP_NAME
            if stamp and not stamp_file.exists():
                _atomic_write(stamp_file, (_versions() + "\n").encode())
            _dir_state[directory] = True
        except OSError as exc:
            _warn_once(f"dir:{directory}", f"cannot write to {directory} ({exc.strerror or exc})")
            _dir_state[directory] = False
    return _dir_state[directory]


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f"{path.name}.tmp.{uuid.uuid4().hex[:16]}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _classes() -> Any:
    """numba's cache classes, specialised (built on first use so that numba is imported only
    by a process that runs kernels)."""
    if _numba_classes:
        return _numba_classes["FunctionCache"]
    from numba.core import caching
    from numba.core.serialize import dumps

    class _Locator(caching._CacheLocator):
        """Every kernel of a namespace lives in the namespace's directory."""

        def __init__(self, py_func: Callable, directory: Path) -> None:
            self._py_file = inspect.getfile(py_func)
            self._lineno = py_func.__code__.co_firstlineno
            self._directory = directory

        def ensure_cache_path(self) -> None:
            if not _usable(self._directory):
                raise OSError(f"cannot write to {self._directory}")

        def get_cache_path(self) -> str:
            return str(self._directory)

        def get_source_stamp(self) -> str:
            return self._directory.name  # the namespace key already covers the sources

        def get_disambiguator(self) -> str:
            return str(self._lineno)

    class _EntryFiles:
        """One file per entry, named by a digest of numba's key, holding (key text, data)."""

        def __init__(self, directory: Path, filename_base: str) -> None:
            self._directory = directory
            self._base = filename_base

        def _path(self, key_text: str) -> Path:
            digest = hashlib.sha256(key_text.encode()).hexdigest()[:20]
            return self._directory / f"{self._base}.{digest}{_ENTRY_SUFFIX}"

        def load(self, key: Any) -> Any:
            key_text = repr(key)
            path = self._path(key_text)
            try:
                raw = path.read_bytes()
            except FileNotFoundError:
                return None
            except OSError as exc:
                _warn_once(f"read:{self._directory}", f"cannot read {path.name} ({exc.strerror or exc})")
                return None
            try:
                stored_key, data = pickle.loads(raw)
            except Exception as exc:  # a truncated or foreign file: never fatal
                _warn_once(f"corrupt:{self._directory}", f"ignoring the corrupt entry {path} ({type(exc).__name__})")
                with contextlib.suppress(OSError):
                    path.unlink()
                return None
            if stored_key != key_text:  # a digest collision or a hand-copied file
                return None
            return data

        def save(self, key: Any, data: Any) -> None:
            key_text = repr(key)
            try:
                _atomic_write(self._path(key_text), dumps((key_text, data)))
            except OSError as exc:
                _warn_once(f"write:{self._directory}", f"cannot save to {self._directory} ({exc.strerror or exc})")

        def flush(self) -> None:
            pass

    class _Impl(caching.CompileResultCacheImpl):
        def __init__(self, py_func: Callable) -> None:  # noqa: D401 - numba's signature
            self._lineno = py_func.__code__.co_firstlineno
            qualname = getattr(py_func, "__qualname__", py_func.__name__)
            self._locator = _Locator(py_func, py_func.__stlrobust_cache_dir__)
            modname = os.path.splitext(os.path.basename(inspect.getfile(py_func)))[0]
            self._filename_base = self.get_filename_base(f"{modname}.{qualname}", getattr(sys, "abiflags", ""))

    class FunctionCache(caching.FunctionCache):
        """numba's function cache with this module's locator and entry files; any error while
        loading or saving is a miss (one warning), never a failure."""

        _impl_class = _Impl

        def __init__(self, py_func: Callable) -> None:
            self._name = repr(py_func)
            self._py_func = py_func
            self._impl = self._impl_class(py_func)
            self._cache_path = self._impl.locator.get_cache_path()
            self._cache_file = _EntryFiles(Path(self._cache_path), self._impl.filename_base)
            self.enable()

        def load_overload(self, sig: Any, target_context: Any) -> Any:
            if not _usable(Path(self._cache_path)):
                return None
            try:
                return super().load_overload(sig, target_context)
            except Exception as exc:  # e.g. an entry written by an incompatible build
                _warn_once(f"load:{self._cache_path}", f"cannot load an entry of {self._name} ({type(exc).__name__}: {exc})")
                return None

        def save_overload(self, sig: Any, data: Any) -> None:
            if not _usable(Path(self._cache_path)):
                return
            try:
                super().save_overload(sig, data)
            except Exception as exc:
                _warn_once(f"save:{self._cache_path}", f"cannot save {self._name} ({type(exc).__name__}: {exc})")

    _numba_classes["FunctionCache"] = FunctionCache
    return FunctionCache


def _attach(py_func: Callable, namespace: Namespace) -> Any | None:
    """A cache object for ``py_func``, or None (caching off, or the directory unusable)."""
    if not enabled():
        return None
    directory = namespace.directory()
    if not _usable(directory):
        return None
    py_func.__stlrobust_cache_dir__ = directory  # type: ignore[attr-defined]
    return _classes()(py_func)


def jit(namespace: Namespace, **options: Any) -> Callable[[Callable], Any]:
    """``numba.njit(**options)`` whose compiled versions are kept in ``namespace``'s cache.

    Functions compiled with ``inline="always"`` are inlined into their callers' code and need
    no entry of their own; they are returned as numba makes them."""
    from numba import njit

    def decorate(py_func: Callable) -> Any:
        dispatcher = njit(**options)(py_func)
        if options.get("inline", "never") == "never" and not _jit_disabled():
            cache = _attach(py_func, namespace)
            if cache is not None:
                # what ``cache=True`` does (``Dispatcher.enable_caching``), with this
                # module's cache class in place of numba's
                dispatcher._cache = cache
        return dispatcher

    return decorate


def cfunc(namespace: Namespace, signature: Any, **options: Any) -> Any:
    """``numba.cfunc(signature, **options)`` kept in ``namespace``'s cache; compiled (or
    loaded) on the first call of the returned function, which gives the ``CFunc``."""
    from numba.core import sigutils
    from numba.core.ccallback import CFunc

    def decorate(py_func: Callable) -> Callable[[], Any]:
        @functools.cache
        def get() -> Any:
            callback = CFunc(py_func, sigutils.normalize_signature(signature), locals={}, options=options)
            cache = _attach(py_func, namespace)
            if cache is not None:
                callback._cache = cache  # what ``CFunc.enable_caching`` does
            callback.compile()
            return callback

        return get

    return decorate


def _jit_disabled() -> bool:
    from numba.core import config

    return bool(config.DISABLE_JIT)


# ------------------------------------------------------------------ parser tables
PARSERS_DIR = "parsers"


def lark_parser(grammar: str, **options: Any) -> Any:
    """``lark.Lark(grammar, **options)``, with the LALR tables kept in the cache directory.

    Building the tables of this package's grammars takes 0.2-3 s (most of it lark's check
    for colliding terminals, which runs whenever ``interegular`` is installed); loading them
    takes milliseconds. Lark validates the file it loads against a digest of the grammar, the
    options and its own version; this function adds the atomic write (the tables are written
    to a temporary name and renamed), so a concurrent reader never sees half a file."""
    import lark

    if not enabled():
        return lark.Lark(grammar, **options)
    shown = {k: v for k, v in options.items() if k not in ("lexer_callbacks", "transformer", "postlex")}
    digest = hashlib.sha256(
        f"{lark.__version__}\0{sys.version_info[:2]}\0{sorted(shown.items())!r}\0{grammar}".encode()
    ).hexdigest()[:20]
    directory = cache_dir() / PARSERS_DIR
    path = directory / f"lalr-{digest}.lark"
    if path.is_file():
        return lark.Lark(grammar, cache=str(path), **options)
    if not _usable(directory, stamp=False):
        return lark.Lark(grammar, **options)
    tmp = path.with_name(f"{path.name}.tmp.{uuid.uuid4().hex[:16]}")
    parser = lark.Lark(grammar, cache=str(tmp), **options)
    try:
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
    return parser


# ------------------------------------------------------------------ inspection
@dataclass(frozen=True)
class NamespaceInfo:
    """One directory of the cache: its namespace, whether it matches the installed sources
    (``current``: None for another package's namespace, which is not checked here), how many
    entries it holds and their size."""

    name: str
    path: Path
    entries: int
    size_bytes: int
    current: bool | None


def _known_namespaces() -> list[Namespace]:
    return [STLROBUST]


def _dir_size(path: Path) -> tuple[int, int]:
    entries = size = 0
    with contextlib.suppress(OSError):
        for f in path.iterdir():
            if f.is_file():
                size += f.stat().st_size
                entries += f.name.endswith((_ENTRY_SUFFIX, ".lark"))
    return entries, size


def info(namespaces: list[Namespace] | None = None) -> list[NamespaceInfo]:
    """Every namespace directory under ``cache_dir()``; ``current`` is True for the ones whose
    key matches the given (by default, this package's) namespaces as installed now. Keys are
    computed only for namespaces whose name appears in the cache."""
    root = cache_dir()
    if not root.is_dir():
        return []
    known = {ns.name: ns for ns in (namespaces if namespaces is not None else _known_namespaces())}
    out = []
    for path in sorted(p for p in root.iterdir() if p.is_dir()):
        entries, size = _dir_size(path)
        if path.name == PARSERS_DIR:  # lark validates each file itself: always current
            out.append(NamespaceInfo(PARSERS_DIR, path, entries, size, True))
            continue
        name, _, key = path.name.rpartition("-")
        ns = known.get(name)
        out.append(NamespaceInfo(name, path, entries, size, None if ns is None else ns.key() == key))
    return out


def clear(*, stale_only: bool = False, namespaces: list[Namespace] | None = None) -> list[Path]:
    """Remove the cache's namespace directories (only the stale ones with ``stale_only``:
    those of a known namespace whose sources or versions changed); returns what was removed."""
    removed = []
    for item in info(namespaces):
        if stale_only and item.current is not False:
            continue
        shutil.rmtree(item.path, ignore_errors=True)
        removed.append(item.path)
    return removed


STLROBUST = Namespace("stlrobust", Path(__file__).resolve().parent)
