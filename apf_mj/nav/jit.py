"""The kernels: plain Python loops that numba compiles to machine code and keeps on disk.

Each concept module marks its kernels with :func:`kernel`. They are compiled together at the
first call of any of them, not at import, so a process that runs none (``apf-mj --help``, a
recording's ``info``) does not import numba. numba keeps what it compiled in a cache folder
named for the sources of the kernels' packages (:func:`cache_folder`): a run after the first
loads its kernels from there, and a change to any kernel, or to one it calls in another
module, gives a new folder, never a stale kernel.

The run loop loads the kernels a run of a method will call before the run's clock starts
(:func:`warm`), from a record the first run of that method left in the cache folder
(:func:`remember`); where there is none, the method's kernels are compiled at their first
calls, and that is announced on stderr once, with how long it takes.

``error_model="numpy"``: a division by zero gives ``inf`` or NaN, as in NumPy, not an
exception. To debug a kernel as Python (a debugger, coverage, prints), set
``NUMBA_DISABLE_JIT=1`` in the environment: every kernel then runs its own source as Python,
slowly but with the same results.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
import sys
import threading
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

from apf_mj.errors import InputError

F = TypeVar("F", bound=Callable[..., Any])

_PACKAGE = Path(__file__).resolve().parent.parent
SOURCES = ("model", "nav", "sim")
"""The package's folders whose modules hold kernels, or code a kernel calls: their sources
name the cache folder."""

_pending: list[tuple[str, str, Callable[..., Any]]] = []
_made: dict[tuple[str, str], Any] = {}
_making = threading.RLock()
_announced: set[str] = set()
_uncached: list[str] = []


def kernel(function: F) -> F:
    """Mark ``function`` as a kernel, compiled with the others at the first call of any.

    Until then the module holds a stand-in that compiles every marked kernel and calls the
    compiled one; after, the module holds the compiled kernel itself, and so do the other
    kernel modules that imported it by name.
    """
    origin = (function.__module__, function.__name__)
    _pending.append((*origin, function))

    @functools.wraps(function)
    def first_call(*args: Any) -> Any:
        compile_all()
        return _made[origin](*args)

    first_call._kernel_origin = origin  # type: ignore[attr-defined]
    return cast(F, first_call)


def bound(function: F, *args: Any) -> F:
    """``function``, a kernel, for arguments of the types of ``args``, without numba's dispatch.

    numba's dispatcher works out the types of a call's arguments anew at every call: about a
    microsecond for each named tuple of arrays, several for a kernel that takes a few. The
    callable returned skips that and calls the code compiled (or loaded from the cache) for
    ``args``' types straight away, for a loop that calls one kernel every update with the same
    buffers. It must only ever be given arguments of those very types (the same dtypes, numbers
    of dimensions and layouts, the same kinds of scalars): numba does not check them again.
    With ``NUMBA_DISABLE_JIT=1`` it is the kernel's own Python function.

    Working out the types takes about 0.3 ms for a kernel of a few named tuples, which a run
    that binds its kernels would pay at its start. So the callable is kept per process for the
    arguments' fingerprints (:func:`_fingerprints`), and a later binding to arguments of the
    same types is a look-up.
    """
    compile_all()
    origin = getattr(function, "_kernel_origin", None)
    dispatcher: Any = _made[origin] if origin is not None else function
    if _disabled() or not hasattr(dispatcher, "overloads"):
        return cast(F, dispatcher)
    key = _fingerprints(args)
    if key is not None:
        known = _bound.get((id(dispatcher), key))
        if known is not None and known[0] is dispatcher:
            return cast(F, known[1])
    signature = tuple(dispatcher.typeof_pyval(argument) for argument in args)
    compiled = dispatcher.compile(signature)
    if key is not None:
        if len(_bound) >= _BOUND_MOST:
            _bound.clear()
        # The dtypes are kept: a record's fingerprint holds its dtype's address.
        _bound[(id(dispatcher), key)] = (dispatcher, compiled, _dtypes(args))
    return cast(F, compiled)


_bound: dict[tuple[int, tuple[bytes, ...]], tuple[Any, Any, list[Any]]] = {}
""":func:`bound`'s callables, by the dispatcher and the fingerprints of its arguments."""

_BOUND_MOST = 512
"""How many callables :func:`bound` keeps at most; it forgets them all beyond."""


def _dtypes(value: Any) -> list[Any]:
    """The dtypes of the arrays in ``value``, a kernel's arguments (tuples of them, nested)."""
    if isinstance(value, tuple):
        return [dtype for item in value for dtype in _dtypes(item)]
    dtype = getattr(value, "dtype", None)
    return [] if dtype is None else [dtype]


def _fingerprints(args: tuple[Any, ...]) -> tuple[bytes, ...] | None:
    """The type fingerprints numba's dispatcher tells its arguments' types apart by.

    numba's own dispatch keeps the types it worked out by these fingerprints (its C
    ``compute_fingerprint``: an array's dtype, dimensions, layout and flags, a named tuple's
    name, fields and items' fingerprints, a scalar's kind), so arguments of equal fingerprints
    are arguments of the same types to it. None where an argument has none, or numba no longer
    offers them: then the types are worked out in full.
    """
    try:
        from numba._dispatcher import compute_fingerprint

        return tuple(compute_fingerprint(argument) for argument in args)
    except Exception:  # noqa: BLE001 - not a public interface, and not every type has one
        return None


def compile_all() -> None:
    """Replace every kernel marked so far by numba's dispatcher of it (compiled lazily)."""
    with _making:
        if not _pending:
            return
        njit, config = _import_numba()
        folder, before = (_folder[0] if _folder else cache_folder()), config.CACHE_DIR
        if not _folder:
            _folder.append(folder)
        config.CACHE_DIR = str(folder) if folder is not None else before
        try:
            made = {(module, name): _jit(function, njit, folder is not None)
                    for module, name, function in _pending}
        finally:
            config.CACHE_DIR = before
        _pending.clear()
        _made.update(made)
        # The kernels' own modules, and every other of the package's that imported a stand-in
        # by name (a stand-in's call costs a lock and a look-up each time).
        package, kernels = __name__.partition(".")[0], {module for module, _ in made}
        for name, loaded in list(sys.modules.items()):
            if name not in kernels and name != package and not name.startswith(package + "."):
                continue
            namespace = getattr(loaded, "__dict__", {})
            for key, value in list(namespace.items()):
                origin = getattr(value, "_kernel_origin", None)
                if origin in _made:
                    namespace[key] = _made[origin]


def _import_numba() -> tuple[Any, Any]:
    """The ``njit`` of numba and its ``config`` (its settings, set at import, untyped), now.

    numba reads its ``NUMBA_*`` environment variables as it is imported: a value it cannot
    parse it ignores, with a warning that holds a traceback (said here in one line instead),
    and one it cannot use (``NUMBA_NUM_THREADS=0``) stops the import.

    Raises:
        InputError: numba cannot be imported with this environment; the message names the
            ``NUMBA_*`` variables set.
    """
    with warnings.catch_warnings(record=True) as caught:
        try:
            from numba import njit
            from numba.core import config
        except Exception as exc:  # noqa: BLE001 - whatever numba raises, it cannot start
            given = ", ".join(f"{k}={v}" for k, v in sorted(os.environ.items())
                              if k.startswith("NUMBA_")) or "none set"
            raise InputError(f"numba cannot start ({type(exc).__name__}: {exc}); its "
                             f"environment variables: {given}") from None
    for warning in caught:
        text = str(warning.message)
        if text.startswith("Environment variable "):
            print(f"apf-mj: warning: numba: {text.splitlines()[0]} It is ignored.",
                  file=sys.stderr)
        else:  # another warning of numba's import: as it would have been shown
            warnings.warn_explicit(warning.message, warning.category, warning.filename,
                                   warning.lineno)
    return njit, config


def _as_python(function: Callable[..., Any]) -> Callable[..., Any]:
    """``function`` run as Python, its stacked parameters readable by name as numba reads them.

    A kernel reads a row of a structured array by attribute (``params[b].k``), which numba
    compiles and NumPy refuses (``numpy.void`` has no attributes): as Python, each structured
    array it is given is viewed as a :class:`numpy.recarray` (the same memory), whose rows are.
    """
    @functools.wraps(function)
    def as_python(*args: Any) -> Any:
        import numpy as np

        return function(*(a.view(np.recarray) if isinstance(a, np.ndarray) and a.dtype.names
                          and not isinstance(a, np.recarray) else a for a in args))

    return as_python


def _jit(function: Callable[..., Any], njit: Callable[..., Any], cached: bool) -> Any:
    """``njit(cache=True, error_model="numpy")``, uncached where no folder is writable."""
    if _disabled():
        return _as_python(function)
    if cached:
        try:
            return njit(cache=True, error_model="numpy")(function)
        except RuntimeError:  # numba found the folder unwritable after all
            pass
    if not _uncached:
        warnings.warn("apf_mj: no writable folder for the compiled kernels, so they compile "
                      "in every process (a minute); set NUMBA_CACHE_DIR to a writable folder",
                      RuntimeWarning, stacklevel=3)
    _uncached.append(function.__name__)
    return njit(error_model="numpy")(function)


def sources_digest() -> str:
    """A digest of the sources of the :data:`SOURCES` folders (12 hex digits)."""
    digest = hashlib.blake2b(digest_size=6)
    for folder in SOURCES:
        for path in sorted((_PACKAGE / folder).rglob("*.py")):
            digest.update(path.relative_to(_PACKAGE).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def cache_folder() -> Path | None:
    """The folder numba keeps this installation's kernels in; None if none is writable.

    ``kernels-<digest>`` (:func:`sources_digest`) under ``NUMBA_CACHE_DIR`` if that is set,
    else next to the package (``apf_mj/__pycache__``), else in the user's cache
    (``$XDG_CACHE_HOME/apf_mj``, by default ``~/.cache/apf_mj``). Folders of other digests
    there (kernels of earlier sources) are removed when a new one is made.
    """
    name = f"kernels-{sources_digest()}"
    user = os.environ.get("NUMBA_CACHE_DIR")
    home = _user_cache()
    parents = [Path(user)] if user else [_PACKAGE / "__pycache__",
                                         *([] if home is None else [home])]
    for parent in parents:
        folder = parent / name
        try:
            fresh = not folder.exists()
            folder.mkdir(parents=True, exist_ok=True)
            probe = folder / f".probe-{os.getpid()}"
            probe.touch()
            probe.unlink()
        except OSError:
            continue
        if fresh:
            for old in parent.glob("kernels-*"):
                if old != folder:
                    shutil.rmtree(old, ignore_errors=True)
        return folder
    return None


def _user_cache() -> Path | None:
    """``$XDG_CACHE_HOME/apf_mj``, by default ``~/.cache/apf_mj``; None if there is no home.

    A process with neither ``HOME`` nor an entry in the user database (a container run under
    an arbitrary user id) has no home folder: Python cannot say where ``~`` is.
    """
    given = os.environ.get("XDG_CACHE_HOME")
    if given:
        return Path(given) / "apf_mj"
    try:
        return Path.home() / ".cache" / "apf_mj"
    except (RuntimeError, KeyError, OSError):
        return None


COMPILE_SECONDS = {"classic": 25, "modified": 25, "escape": 60}
"""About how long the first compile of a method's kernels takes on 2 cores [s]."""

_folder: list[Path | None] = []
_usage: dict[str, tuple[set[tuple[str, str]], set[tuple[str, str]]]] = {}
_warm: set[str] = set()
_records: dict[str, set[tuple[str, str]]] = {}
"""The record of each label as this process last read or wrote it."""


def warm(label: str) -> None:
    """Load the kernels a run of ``label`` (a method's name) used before, from the cache, now.

    Once per process and label. The run loop calls it before a run's clock starts, so a run
    does not pay for loading its kernels at their first calls. Where the cache holds no record
    of ``label`` (the first run of that method since this installation or a change to a
    kernel), the first such call of a process says on stderr that the method's kernels compile
    now, and about how long that takes; they then compile at their first calls, and
    :func:`remember` records them.
    """
    compile_all()
    warmed: set[tuple[str, str]] = set()
    _usage[label] = (_loaded(), warmed)
    if label in _warm:
        return  # loaded by this process's first run of it
    _warm.add(label)
    folder = _folder[0] if _folder else None
    names = _read_usage(folder, label)
    if names is None:
        if label not in _announced and not _uncached and not _disabled():
            _announced.add(label)
            seconds = COMPILE_SECONDS.get(label, max(COMPILE_SECONDS.values()))
            print(f"apf-mj: compiling the {label} method's kernels for this installation, once "
                  f"(about {seconds} s on 2 cores); later runs load them", file=sys.stderr,
                  flush=True)
        return
    for module, name in names:
        dispatcher = _made.get((module, name))
        if dispatcher is None:
            continue  # a kernel of a module this process has not imported
        for signature in _cached_signatures(dispatcher) or ():
            try:
                dispatcher.compile(signature)
            except Exception:  # noqa: BLE001 - numba no longer takes it: compiled when called
                pass
        warmed.add((module, name))


def remember(label: str) -> None:
    """Record, in the cache, which kernels a run of ``label`` used (for :func:`warm`).

    Those :func:`warm` loaded for it and those first called since; the record only grows.
    """
    folder = _folder[0] if _folder else None
    if folder is None or _disabled():
        return
    before, warmed = _usage.pop(label, (set(), set()))
    used = (_loaded() - before) | warmed
    known = _records.get(label)
    if known is None:
        known = set(_read_usage(folder, label) or [])
    if used <= known:  # nothing new: no file to read or write again
        _records[label] = known
        return
    names = known | used
    record = folder / f"uses-{label}.json"
    partial = record.with_name(f".{record.name}.{os.getpid()}")
    try:
        partial.write_text(json.dumps(sorted(names)))
        partial.replace(record)
        _records[label] = names
    except OSError:
        partial.unlink(missing_ok=True)


def _loaded() -> set[tuple[str, str]]:
    """The kernels this process has compiled or loaded code of."""
    return {origin for origin in _made if _has_code(origin)}


def _has_code(origin: tuple[str, str]) -> bool:
    # The compiled overloads' count: listing their signatures would hash each of their types.
    return bool(getattr(_made.get(origin), "overloads", None))


def _read_usage(folder: Path | None, label: str) -> list[tuple[str, str]] | None:
    """The kernels recorded for ``label`` in ``folder``; None when there is no record."""
    if folder is None:
        return None
    try:
        return [(str(m), str(n)) for m, n in json.loads((folder / f"uses-{label}.json")
                                                          .read_text())]
    except (OSError, ValueError, TypeError):
        return None


def _disabled() -> bool:
    """Whether numba runs the kernels as Python (``NUMBA_DISABLE_JIT=1``).

    Read as numba reads it: a whole number, not 0; a value that is none (``abc``, empty) numba
    ignores, and compiles.
    """
    try:
        return int(os.environ.get("NUMBA_DISABLE_JIT", "0")) != 0
    except ValueError:
        return False


def _cached_signatures(dispatcher: Any) -> list[Any] | None:
    """The argument types numba's cache holds ``dispatcher`` compiled for; None if unknown.

    Read from numba's own cache index (not a public interface: where it is not there, None,
    and the kernel loads at its first call as it would without this).
    """
    if _disabled():
        return None
    try:
        index = dispatcher._cache._cache_file._load_index()
        magic = dispatcher.targetctx.codegen().magic_tuple()
    except AttributeError:
        return None
    return [key[0] for key in index if key[1] == magic]
