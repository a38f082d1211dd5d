"""Progress toward the goal: when a run has stopped getting anywhere.

A run is stuck when its best distance to the goal has not improved by at least
``min_progress`` for ``window`` seconds. Each monitor keeps its memory in a small array
(``state``) that its kernel (:func:`progress_step`, :func:`motion_step`) updates, so a kernel
of the loop's can watch a run the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.nav.jit import kernel
from apf_mj.nav.params import check_numbers


@kernel
def progress_step(state: np.ndarray, time: float, distance: float, window: float,
                  min_progress: float) -> bool:
    """Record the goal ``distance`` [m] at ``time`` [s]; True once no progress for ``window``.

    ``state`` (2,) is the best distance so far [m] (``inf`` at first) and when it was
    reached [s]; it is updated in place.
    """
    if distance < state[0] - min_progress:
        state[0], state[1] = distance, time
    return time - state[1] > window


@kernel
def motion_step(state: np.ndarray, time: float, x: float, y: float, window: float,
                min_motion: float) -> bool:
    """Record the position (``x``, ``y``) [m] at ``time`` [s]; True once it stayed put.

    ``state`` (4,) is whether there is an anchor yet (0 or 1), the anchor (x, y) [m] and when
    it was set [s]: the robot stayed put when it kept within ``min_motion`` [m] of the anchor
    for ``window`` [s]. It is updated in place.
    """
    if state[0] == 0.0 or math.hypot(x - state[1], y - state[2]) >= min_motion:
        state[0], state[1], state[2], state[3] = 1.0, x, y, time
    return time - state[3] > window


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
        self.state = np.empty(2)
        """The best distance so far [m] and when it was reached [s] (:func:`progress_step`)."""
        self.reset()

    def reset(self) -> None:
        """Forget the history: no best distance yet. In place, for a kernel that holds it."""
        self.state[0], self.state[1] = math.inf, 0.0

    def update(self, time: float, distance: float) -> bool:
        """Record the distance at ``time`` [s]; True once no progress was made for a window."""
        return bool(progress_step(self.state, time, distance, self.window, self.min_progress))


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
        self.state = np.zeros(4)
        """Whether anchored, the anchor [m] and since when [s] (:func:`motion_step`)."""

    def reset(self) -> None:
        """Forget the anchor. In place, for a kernel that holds the state."""
        self.state[:] = 0.0

    def update(self, time: float, x: float, y: float) -> bool:
        """Record the position at ``time`` [s]; True once it stayed near one spot a window."""
        return bool(motion_step(self.state, time, x, y, self.window, self.min_motion))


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
