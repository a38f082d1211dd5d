"""The ``apf-mj`` entry point: signals are handled from the first moment, imports included.

Importing MuJoCo, NumPy and the package takes a few tenths of a second. A signal then is
noted, not raised: a ``KeyboardInterrupt`` inside MuJoCo's initialisation comes out as
``ImportError: initialization failed``, with a traceback. Once the imports are done, a noted
Ctrl-C, SIGTERM or SIGHUP ends the command with one line and exit 130, 143 or 129.
(Python's own start, before this module runs, takes a few hundredths of a second more.)
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence

from apf_mj import stops
from apf_mj.errors import one_line


def main(argv: Sequence[str] | None = None) -> int:
    """Import the command line under the signal handlers, then run it."""
    received: list[str] = []

    def note(signum: int, frame: object) -> None:
        received.append(signal.Signals(signum).name)

    previous = stops.install(note, stops.stopping())
    refused = None
    try:
        from apf_mj.cli.main import main as command_line
    except KeyboardInterrupt as exc:  # raised by a handler a library set meanwhile
        received.append(str(exc) or "SIGINT")
    except ImportError:
        if not received:  # a module broken by the signal, not missing
            raise
    except RuntimeError as exc:  # MuJoCo's import refuses a MUJOCO_GL it does not know
        if "MUJOCO_GL" not in str(exc):
            raise
        refused = str(exc)
    finally:
        stops.restore(previous)
    if refused is not None:
        print(f"apf-mj: error: {one_line(refused)} (egl or osmesa headless, glfw with a "
              "display; or leave MUJOCO_GL unset)", file=sys.stderr)
        return 2
    if received:
        print(f"apf-mj: {stops.words(received[0])} while starting", file=sys.stderr)
        return stops.exit_code(received[0])
    return command_line(argv)
