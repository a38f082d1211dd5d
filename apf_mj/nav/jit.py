"""The kernels: plain Python loops that numba compiles to machine code and keeps on disk.

Each concept module marks its kernels with :func:`kernel`. They are compiled together at the
first call of any of them, not at import, so a process that runs none (``apf-mj --help``, a
recording's ``info``) does not import numba. numba keeps what it compiled in a cache folder
named for the sources of the kernels' packages (:func:`cache_folder`): a run after the first
loads its kernels from there, and a change to any kernel, or to one it calls in another
module, gives a new folder, never a stale kernel.

The run loop loads the kernels a run will call before its clock starts (:func:`load`); a
kernel not yet compiled for this installation is announced on stderr, with how long its
compile takes, and compiled at its first call.

``error_model="numpy"``: a division by zero gives ``inf`` or NaN, as in NumPy, not an
exception. To debug a kernel as Python (a debugger, coverage, prints), set
``NUMBA_DISABLE_JIT=1`` in the environment: every kernel then runs its own source as Python,
slowly but with the same results.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import sys
import threading
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar, cast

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


def compile_all() -> None:
    """Replace every kernel marked so far by numba's dispatcher of it (compiled lazily)."""
    with _making:
        if not _pending:
            return
        from numba import njit
        from numba.core import config as numba_config

        config: Any = numba_config  # its settings are set at import, unknown to a type checker
        folder, before = cache_folder(), config.CACHE_DIR
        config.CACHE_DIR = str(folder) if folder is not None else before
        try:
            made = {(module, name): _jit(function, njit, folder is not None)
                    for module, name, function in _pending}
        finally:
            config.CACHE_DIR = before
        _pending.clear()
        _made.update(made)
        for module in {module for module, _ in made}:
            namespace = vars(sys.modules[module])
            for key, value in list(namespace.items()):
                origin = getattr(value, "_kernel_origin", None)
                if origin in _made:
                    namespace[key] = _made[origin]


def _jit(function: Callable[..., Any], njit: Callable[..., Any], cached: bool) -> Any:
    """``njit(cache=True, error_model="numpy")``, uncached where no folder is writable."""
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
    home = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "apf_mj"
    parents = [Path(user)] if user else [_PACKAGE / "__pycache__", home]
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


COMPILE_SECONDS = 60
"""About how long the first compile of one method's kernels takes on 2 cores [s]."""


def load(kernels: Iterable[Any], label: str) -> None:
    """Load ``kernels`` (marked functions) from the cache now, not at their first call.

    What is in the cache for them is loaded; a kernel with nothing cached is compiled at its
    first call, and the first such set of a process is announced on stderr, naming ``label``
    (what the kernels are for) and how long the compile takes.
    """
    compile_all()
    missing = False
    for marked in kernels:
        dispatcher = _dispatcher(marked)
        if dispatcher is None:
            continue
        signatures = _cached_signatures(dispatcher)
        if signatures is None:
            continue
        if not signatures:
            missing = True
        for signature in signatures:
            try:
                dispatcher.compile(signature)
            except Exception:  # noqa: BLE001 - a signature numba no longer takes: compiled later
                missing = True
    if missing and label not in _announced and not _uncached:
        _announced.add(label)
        print(f"apf-mj: compiling the kernels of {label} for this installation, once (about "
              f"{COMPILE_SECONDS} s on 2 cores); later runs load them", file=sys.stderr,
              flush=True)


def _dispatcher(marked: Any) -> Any:
    """The dispatcher of a kernel given as its stand-in or as the dispatcher; else None."""
    origin = getattr(marked, "_kernel_origin", None)
    if origin is not None:
        return _made.get(origin)
    return marked if hasattr(marked, "py_func") else None


def _cached_signatures(dispatcher: Any) -> list[Any] | None:
    """The argument types numba's cache holds ``dispatcher`` compiled for; None if unknown.

    Read from numba's own cache index (not a public interface: where it is not there, None,
    and the kernel loads at its first call as it would without this).
    """
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        return None
    try:
        index = dispatcher._cache._cache_file._load_index()
        magic = dispatcher.targetctx.codegen().magic_tuple()
    except AttributeError:
        return None
    return [key[0] for key in index if key[1] == magic]
