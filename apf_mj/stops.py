"""The signals that stop a command: which ones, their exit codes and words.

Ctrl-C (SIGINT) interrupts a command, SIGTERM terminates it, and SIGHUP (the terminal was
closed) is taken as SIGTERM is: a run finishes its recording and prints its outcome. Each has
its exit code, 128 plus the signal's number, as a process ended by it would have. A SIGHUP
that is ignored when the command starts (``nohup apf-mj ...``) stays ignored.

A signal whose handler raises inside a callback from C into Python (LLVM calls back into
numba as it loads the kernels) would be lost: the exception cannot leave the callback, and
Python only prints it as ignored, with a traceback. :func:`keep_swallowed` delivers it again.

This module imports nothing heavy: the command's start-up uses it before MuJoCo is loaded.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Iterable
from typing import Any

EXIT_CODES = {"SIGINT": 130, "SIGTERM": 143, "SIGHUP": 129}
"""Exit code by signal name."""

WORDS = {"SIGINT": "interrupted", "SIGTERM": "terminated", "SIGHUP": "hung up (SIGHUP)"}
"""What ``apf-mj: ...`` says of a command the signal stopped."""

Handler = Callable[[int, Any], Any] | int | None

REDELIVERY = 0.01
"""How long after a C callback swallowed a signal's exception it is delivered again [s]."""


def exit_code(name: str | None) -> int:
    """The exit code of a command the signal ``name`` stopped (130 if it is not known)."""
    return EXIT_CODES.get(name or "", EXIT_CODES["SIGINT"])


def words(name: str | None) -> str:
    """How a command stopped by the signal ``name`` ends its one line (``interrupted``)."""
    return WORDS.get(name or "", WORDS["SIGINT"])


def terminating() -> list[signal.Signals]:
    """SIGTERM, and SIGHUP where there is one and it is not ignored (``nohup``)."""
    found = [signal.SIGTERM]
    hangup = getattr(signal, "SIGHUP", None)
    if hangup is not None and signal.getsignal(hangup) != signal.SIG_IGN:
        found.append(hangup)
    return found


def stopping() -> list[signal.Signals]:
    """SIGINT, unless it is ignored (a shell's background job), and :func:`terminating`.

    A Ctrl-C ignored from the start stays ignored, as it would under Python's own handler.
    """
    ignored = signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    return ([] if ignored else [signal.SIGINT]) + terminating()


def install(handler: Handler, signals: Iterable[signal.Signals] | None = None
            ) -> dict[signal.Signals, Handler]:
    """Set ``handler`` for ``signals`` (default: :func:`terminating`); the handlers it replaced.

    Only the main thread may set handlers; elsewhere nothing is set.
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        return {}
    return {s: signal.signal(s, handler) for s in (terminating() if signals is None
                                                   else signals)}


def restore(previous: dict[signal.Signals, Handler]) -> None:
    """Set back the handlers :func:`install` replaced."""
    for s, handler in previous.items():
        signal.signal(s, handler)


def keep_swallowed() -> Callable[[Any], object]:
    """Deliver again, not print, a signal's ``KeyboardInterrupt`` that a C callback swallowed.

    It goes to the signal's handler anew, from another thread a moment later, so that the
    handler raises it once the callback has returned (in a callback again, it is delivered
    again from there). Every other exception Python cannot raise goes on to the hook there
    was.

    Returns:
        The hook it replaced, for :func:`restore_swallowed`.
    """
    import _thread
    import threading

    previous = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        if unraisable.exc_type is not KeyboardInterrupt:
            previous(unraisable)
            return
        name = str(unraisable.exc_value or "")
        signum = getattr(signal, name if name in EXIT_CODES else "SIGINT")
        # Not from here: the handler would raise inside this hook, and be lost again.
        again = threading.Timer(REDELIVERY, _thread.interrupt_main, (signum,))
        again.daemon = True
        again.start()

    sys.unraisablehook = hook
    return previous


def restore_swallowed(previous: Callable[[Any], object]) -> None:
    """Set back the hook :func:`keep_swallowed` replaced."""
    sys.unraisablehook = previous
