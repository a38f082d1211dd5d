"""An offscreen OpenGL context for MuJoCo's renderer: EGL first, OSMesa when EGL fails.

PyOpenGL binds itself to one platform for the life of the process, the first time it is
imported, by ``PYOPENGL_PLATFORM``; importing ``mujoco.egl`` sets that to ``egl`` when nothing
set it. So an EGL that imports but makes no context (no device, a bad
``MUJOCO_EGL_DEVICE_ID``) leaves OSMesa nothing to bind to. Where OSMesa is installed and
nothing bound the platform yet, EGL is therefore tried first in a child process
(:func:`egl_fails`, about a second), and in this one only if it works there; where OSMesa is
not installed there is nothing to fall back to, and EGL is tried here at once.
"""

from __future__ import annotations

import ctypes.util
import importlib
import os
import subprocess
import sys

from apf_mj.errors import InputError

BACKENDS = ("egl", "osmesa")
"""Offscreen OpenGL backends tried, in order."""
PROBE_TIMEOUT = 120.0
"""Longest wait for the child process that tries EGL [s]."""

_PROBE = """
import mujoco.egl
context = mujoco.egl.GLContext(16, 16)
context.make_current()
context.free()
"""


def context(width: int, height: int) -> tuple[str, object]:
    """The first of :data:`BACKENDS` that makes an OpenGL context, and that context.

    Raises:
        InputError: None does; the message says why each did not, and what chose the
            platform where the environment did (``MUJOCO_GL``, ``PYOPENGL_PLATFORM``).
    """
    chosen = _chosen_by()  # before an attempt here sets PYOPENGL_PLATFORM
    reasons = []
    for backend in BACKENDS:
        missing = _missing_library(backend)
        if missing is None and backend == "egl" and _fallback_possible():
            missing = egl_fails()
        if missing is not None:
            reasons.append(f"{backend}: {missing}")
            continue
        try:
            module = importlib.import_module(f"mujoco.{backend}")
            gl = module.GLContext(width, height)
            gl.make_current()
            return backend, gl
        except Exception as exc:  # a missing library raises ImportError, OSError or others
            reasons.append(f"{backend}: {_why(exc)}")
    raise InputError(f"camera: no offscreen OpenGL ({'; '.join(reasons)}){chosen}")


def osmesa_installed() -> bool:
    """Whether the OSMesa library can be found (asked without importing PyOpenGL)."""
    return ctypes.util.find_library("OSMesa") is not None


def _missing_library(backend: str) -> str | None:
    """What ``backend`` lacks to make a context, before anything is imported; None if nothing.

    Asked first: a half-made OSMesa context prints a traceback on stderr when it is collected,
    and of an EGL attempt that failed here, OSMesa would otherwise say only that OpenGL is
    bound to EGL.
    """
    if backend == "osmesa" and not osmesa_installed():
        return "the OSMesa library is not installed"
    if backend == "egl" and ctypes.util.find_library("EGL") is None:
        return "the EGL library is not installed"
    return None


def _fallback_possible() -> bool:
    """Whether an EGL that fails here would leave OSMesa to fall back to.

    Only where OSMesa is installed and nothing has bound OpenGL's platform yet.
    """
    return not os.environ.get("PYOPENGL_PLATFORM", "").strip() and osmesa_installed()


def egl_fails() -> str | None:
    """Why EGL makes no context, tried in a child process; None if it makes one."""
    try:
        done = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                              timeout=PROBE_TIMEOUT, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return f"no context within {PROBE_TIMEOUT:g} s"
    except OSError as exc:
        return f"could not be tried ({exc.strerror})"
    if done.returncode == 0:
        return None
    lines = [line for line in done.stderr.strip().splitlines() if line.strip()]
    last = lines[-1] if lines else f"exit {done.returncode}"
    name, sep, text = last.partition(": ")  # "RuntimeError: ...": the words without the name
    return _why(RuntimeError(text if sep and name.replace(".", "_").isidentifier() else last))


def _why(exc: Exception) -> str:
    """The first line of a backend's error; MuJoCo's own about PYOPENGL_PLATFORM, made whole.

    ``int()``'s complaint of a ``MUJOCO_EGL_DEVICE_ID`` that is no number names the variable.
    """
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    device = os.environ.get("MUJOCO_EGL_DEVICE_ID")
    if device is not None and text.startswith("invalid literal for int()"):  # mujoco.egl's
        return (f"MUJOCO_EGL_DEVICE_ID={device}: not a whole number; unset it, or give the "
                "number of an EGL device (from 0)")
    if "PYOPENGL_PLATFORM" in text:  # MuJoCo's EGL message leaves the value out ("{!r}")
        return f"OpenGL is bound to PYOPENGL_PLATFORM={os.environ.get('PYOPENGL_PLATFORM')}"
    return text


def _chosen_by() -> str:
    """The message's end where the environment chose OpenGL's platform: what to unset."""
    for variable in ("MUJOCO_GL", "PYOPENGL_PLATFORM"):
        value = os.environ.get(variable, "").strip()
        if value and value.lower() not in BACKENDS[:1]:
            return f"; {variable}={value} chose it: unset {variable} to let apf-mj choose"
    return ""
