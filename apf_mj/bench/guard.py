"""Whether worker processes may start: a script must keep its calls under the ``__main__`` guard.

The bench's worker processes are spawned: each starts a fresh interpreter that imports the main
script again (as ``__mp_main__``), so that what the runs need can be found. A script that calls
:func:`apf_mj.run_bench` with ``jobs > 1`` at its top level, outside
``if __name__ == "__main__":``, would have every worker run the script (and the bench) once
more; Python refuses that in each worker, and the pool dies with pages of tracebacks.
:func:`check_main_guard` refuses it first, in one line, before any worker starts.
"""

from __future__ import annotations

import ast
import multiprocessing
import sys
from pathlib import Path
from types import FrameType, ModuleType

from apf_mj.errors import InputError

GUARD = 'if __name__ == "__main__":'
"""The guard that keeps a script's work out of the processes that import it again."""


def check_main_guard(what: str) -> None:
    """Refuse to start worker processes that would run the main script's unguarded code.

    Args:
        what: What starts the workers, for the message (``jobs=2``).

    Raises:
        InputError: The call comes from the main script's top level, outside the guard.
        SystemExit: In a worker that is importing the main script: the same call, made again
            there because the guard is missing; the worker ends at once, without a traceback.
    """
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise SystemExit(1)
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or path is None:
        return  # an interactive session or ``python -c``: workers import nothing of it
    name = getattr(getattr(main, "__spec__", None), "name", None) or ""
    if name == "__main__" or name.endswith(".__main__"):
        return  # ``python -m package``: workers do not import a package's __main__ again
    frame = _outermost_frame_of(main)
    if frame is None:
        return
    line = frame.f_lineno
    if not _guarded(Path(path), line):
        raise InputError(f"{what}: the worker processes would each run {Path(path).name} "
                         f"again from the top; put the code that starts them (line {line}) "
                         f"under {GUARD}, or use jobs=1")


def _outermost_frame_of(main: ModuleType) -> FrameType | None:
    """The frame of the main script's top-level code in the current call stack, if any."""
    found = None
    frame: FrameType | None = sys._getframe(1)
    while frame is not None:
        if frame.f_globals is main.__dict__ and frame.f_code.co_name == "<module>":
            found = frame
        frame = frame.f_back
    return found


def _guarded(path: Path, line: int) -> bool:
    """Whether ``line`` of the script lies in a top-level statement that tests ``__name__``.

    A script that cannot be read or parsed counts as guarded: nothing is refused on a guess.
    """
    try:
        tree = ast.parse(path.read_bytes())
    except (OSError, SyntaxError, ValueError):
        return True
    for statement in tree.body:
        end = statement.end_lineno or statement.lineno
        if statement.lineno <= line <= end:
            return any(isinstance(node, ast.Name) and node.id == "__name__"
                       for node in ast.walk(statement))
    return True
