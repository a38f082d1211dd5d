"""The navigation methods by name, their settings, and the controller each one builds."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from apf_mj.controller import Controller
from apf_mj.drive import DiffDrive, HeadingParams
from apf_mj.errors import ParameterError
from apf_mj.escape import EscapeController, EscapeParams
from apf_mj.fields import ApfParams
from apf_mj.settings import field_names, override

METHOD_NAMES = ("classic", "modified", "escape")
"""``classic``: Khatib's APF. ``modified``: the paper's. ``escape``: modified plus a stuck
detector and a map-guided escape (beyond the paper)."""


@dataclass(frozen=True)
class BodyParams:
    """How big the controller takes the robot to be.

    Attributes:
        outline: Obstacles are grown by the footprint's half width plus this fraction of the
            difference to its circumscribed radius: 1 (default) grows them by the circle the
            robot fits in, 0 by its half width only, which lets a long robot through gaps as
            narrow as it is wide at the risk of a corner touching while it turns [-].
    """

    outline: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.outline) and 0.0 <= self.outline <= 1.0):
            raise ParameterError(f"parameter outline must be from 0 to 1, got {self.outline}")

    def radius(self, circumscribed: float, half_width: float) -> float:
        """The radius obstacles are grown by [m]."""
        return half_width + self.outline * (circumscribed - half_width)


@dataclass(frozen=True)
class Settings:
    """Every setting a controller takes; ``--set NAME=VALUE`` and profiles set them by name."""

    apf: ApfParams = field(default_factory=ApfParams)
    escape: EscapeParams = field(default_factory=EscapeParams)
    heading: HeadingParams = field(default_factory=HeadingParams)
    body: BodyParams = field(default_factory=BodyParams)

    def with_values(self, values: Mapping[str, str | float]) -> Settings:
        """A copy with the named settings replaced.

        Raises:
            ParameterError: A name is unknown or a value is not a number in range.
        """
        groups = [getattr(self, f.name) for f in dataclasses.fields(self)]
        return Settings(*override(groups, values))

    def values(self) -> dict[str, float]:
        """Every setting by name."""
        return {name: getattr(group, name)
                for group in (getattr(self, f.name) for f in dataclasses.fields(self))
                for name in field_names(group)}


def make_controller(
    method: str,
    drive: DiffDrive,
    radius: float,
    half_width: float | None = None,
    settings: Settings | None = None,
) -> Controller:
    """The controller of ``method`` for a robot.

    Args:
        method: A name in :data:`METHOD_NAMES`.
        drive: The robot's wheels and limits.
        radius: Radius of the circle the robot fits in [m].
        half_width: Half the robot's width [m]; ``radius`` if not given.
        settings: Parameters of the field, the escape, the heading control and the body.

    Raises:
        ParameterError: ``method`` is unknown; the message lists the known ones.
    """
    settings = settings or Settings()
    grown = settings.body.radius(radius, radius if half_width is None else half_width)
    if method == "escape":
        return EscapeController("escape", settings.apf, drive, grown, settings.heading,
                                settings.escape)
    if method in METHOD_NAMES:
        return Controller(method, settings.apf, drive, grown, settings.heading)
    raise ParameterError(f"unknown method {method!r}; known: {', '.join(METHOD_NAMES)}")
