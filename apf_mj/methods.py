"""The navigation methods by name, and the controller each one builds."""

from __future__ import annotations

from apf_mj.controller import Controller
from apf_mj.drive import DiffDrive, HeadingParams
from apf_mj.errors import ParameterError
from apf_mj.escape import EscapeController, EscapeParams
from apf_mj.fields import ApfParams

METHOD_NAMES = ("classic", "modified", "escape")
"""``classic``: Khatib's APF. ``modified``: the paper's. ``escape``: modified plus a stuck
detector and a map-guided escape (beyond the paper)."""


def make_controller(
    method: str,
    params: ApfParams,
    drive: DiffDrive,
    radius: float,
    escape: EscapeParams | None = None,
    heading: HeadingParams | None = None,
) -> Controller:
    """The controller of ``method`` for a robot.

    Raises:
        ParameterError: ``method`` is unknown; the message lists the known ones.
    """
    heading = heading or HeadingParams()
    if method == "escape":
        return EscapeController("escape", params, drive, radius, heading,
                                escape or EscapeParams())
    if method in METHOD_NAMES:
        return Controller(method, params, drive, radius, heading)
    raise ParameterError(f"unknown method {method!r}; known: {', '.join(METHOD_NAMES)}")
