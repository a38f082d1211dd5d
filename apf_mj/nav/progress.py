"""Progress toward the goal: when a run has stopped getting anywhere.

Pure Python. A run is stuck when its best distance to the goal has not improved by at least
``min_progress`` for ``window`` seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from apf_mj.errors import ParameterError
from apf_mj.nav.params import check_numbers


@dataclass
class ProgressMonitor:
    """Watches the distance to the goal over time.

    Attributes:
        window: How long the robot may go without progress [s].
        min_progress: Improvement of the best distance that counts as progress [m].
    """

    window: float
    min_progress: float

    def __post_init__(self) -> None:
        """Check the settings and start with no history."""
        check_numbers(self, label="stuck")
        self._reference = math.inf
        self._since = 0.0

    def update(self, time: float, distance: float) -> bool:
        """Record the distance at ``time`` [s]; True once no progress was made for a window."""
        if distance < self._reference - self.min_progress:
            self._reference = distance
            self._since = time
        return time - self._since > self.window


@dataclass
class MotionMonitor:
    """Watches how far the robot gets from where it was.

    Attributes:
        window: How long the robot may stay within ``min_motion`` of one spot [s].
        min_motion: Distance from the last anchor that counts as motion [m].
    """

    window: float
    min_motion: float

    def __post_init__(self) -> None:
        """Check the settings and start with no anchor."""
        check_numbers(self, label="motion")
        self._anchor: tuple[float, float] | None = None
        self._since = 0.0

    def update(self, time: float, x: float, y: float) -> bool:
        """Record the position at ``time`` [s]; True once it stayed near one spot a window."""
        if self._anchor is None or math.hypot(x - self._anchor[0],
                                              y - self._anchor[1]) >= self.min_motion:
            self._anchor = (x, y)
            self._since = time
        return time - self._since > self.window


@dataclass
class StuckDetector:
    """Decides when a potential field has trapped the robot, from what the controller sees.

    It fires on any of three signs, each over the last ``window`` seconds:

    - ``no progress``: the best distance to the goal improved by less than ``min_progress``;
    - ``balanced forces``: the resultant force stayed below ``min_force`` (a local minimum);
    - ``oscillation``: the commanded yaw rate changed sign at least ``max_reversals`` times.

    Attributes:
        window: Length of the observation window [s].
        min_progress: Improvement of the best goal distance that counts as progress [m].
        min_force: Resultant force below which the field counts as balanced [N, nominal].
        max_reversals: Yaw-rate sign changes in a window that count as oscillation [-].
        min_yaw_rate: Yaw rates smaller than this are not counted as turning [rad/s].
    """

    window: float = 5.0
    min_progress: float = 0.3
    min_force: float = 0.02
    max_reversals: int = 8
    min_yaw_rate: float = 0.2

    def __post_init__(self) -> None:
        """Check the settings and start with no history."""
        check_numbers(self, label="stuck",
                      only=("window", "min_progress", "min_force", "min_yaw_rate"))
        if self.max_reversals < 1:
            raise ParameterError(f"stuck max_reversals must be >= 1, got {self.max_reversals}")
        self.reset(0.0)

    def reset(self, time: float) -> None:
        """Forget the history; the next window starts at ``time`` [s]."""
        self._progress = ProgressMonitor(self.window, self.min_progress)
        self._balanced_since: float | None = None
        self._reversals: list[float] = []
        self._last_sign = 0

    def update(self, time: float, distance: float, force: float, yaw_rate: float) -> str | None:
        """Record one update; the reason the robot is stuck, or None.

        Args:
            time: Time of the update [s].
            distance: Distance to the goal [m].
            force: Magnitude of the resultant force [N, nominal].
            yaw_rate: Commanded yaw rate [rad/s].
        """
        if self._progress.update(time, distance):
            return "no progress"
        if force < self.min_force:
            if self._balanced_since is None:
                self._balanced_since = time
            elif time - self._balanced_since >= min(1.0, self.window):
                return "balanced forces"
        else:
            self._balanced_since = None
        sign = 0 if abs(yaw_rate) < self.min_yaw_rate else (1 if yaw_rate > 0 else -1)
        if sign and sign != self._last_sign:
            if self._last_sign:
                self._reversals.append(time)
            self._last_sign = sign
        while self._reversals and time - self._reversals[0] > self.window:
            self._reversals.pop(0)
        if len(self._reversals) >= self.max_reversals:
            return "oscillation"
        return None
