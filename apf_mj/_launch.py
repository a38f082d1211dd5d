"""The ``apf-mj`` entry point: signals are handled from the first moment, imports included.

Importing MuJoCo, NumPy and the package takes a few tenths of a second. A Ctrl-C or SIGTERM
then would otherwise end in a traceback; here it ends as it does later, with one line and
exit 130 or 143.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence

EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


def _terminate(signum: int, frame: object) -> None:
    raise KeyboardInterrupt("SIGTERM")


def main(argv: Sequence[str] | None = None) -> int:
    """Import the command line under the signal handlers, then run it."""
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        from apf_mj.cli.main import main as command_line
    except KeyboardInterrupt as exc:
        terminated = str(exc) == "SIGTERM"
        print(f"apf-mj: {'terminated' if terminated else 'interrupted'} while starting",
              file=sys.stderr)
        return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
    finally:
        signal.signal(signal.SIGTERM, previous)
    return command_line(argv)
