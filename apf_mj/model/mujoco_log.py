"""MuJoCo's warnings as Python warnings: nothing on stdout, no ``MUJOCO_LOG.TXT``.

MuJoCo's own handler prints ``WARNING: ...`` and a blank line on stdout (into the output of
``apf-mj run --json``) and appends the line to ``MUJOCO_LOG.TXT`` in the current folder, a file
no command asked for. :func:`install` hands them to :func:`warnings.warn` instead, which the
command line says in one line (``apf-mj: warning: MuJoCo: ...``). A handler set before, by
the program that uses apf_mj, is kept.
"""

from __future__ import annotations

import sys
import warnings

import mujoco


def install() -> None:
    """Send MuJoCo's warnings to Python's, unless a handler is set already."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_warn)


def _warn(text: str) -> None:
    """One MuJoCo warning as a :class:`RuntimeWarning`; on stderr where a filter makes it an error.

    An exception raised here, inside MuJoCo's C code, would not reach the code that called it.
    """
    message = f"MuJoCo: {' '.join(text.split())}"
    try:
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    except Exception:  # noqa: BLE001 - a filter that turns warnings into errors
        print(f"warning: {message}", file=sys.stderr)
