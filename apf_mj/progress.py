"""Progress toward the goal: when a run has stopped getting anywhere.

Pure Python. A run is stuck when its best distance to the goal has not improved by at least
``min_progress`` for ``window`` seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from apf_mj.errors import ParameterError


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
        for name in ("window", "min_progress"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"stuck {name} must be finite and > 0, got {value}")
        self._reference = math.inf
        self._since = 0.0

    def update(self, time: float, distance: float) -> bool:
        """Record the distance at ``time`` [s]; True once no progress was made for a window."""
        if distance < self._reference - self.min_progress:
            self._reference = distance
            self._since = time
        return time - self._since > self.window
