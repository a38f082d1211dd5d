"""How noisy the robot's own scan is: a robust estimate of its range error, from its scans alone.

The robot moves smoothly: over three control periods (0.04 s at 50 Hz) a ray's range changes
almost linearly, so the middle of three successive readings of one ray lies close to the mean
of the other two. For exact readings the residual ``r[t] - (r[t-1] + r[t+1]) / 2`` is a
fraction of a millimetre (the acceleration of the range, times the period squared); a Gaussian
range error of standard deviation ``sigma`` makes it ``sqrt(3 / 2) sigma`` on every ray. The
median of its absolute value over the rays whose three readings did not jump (an edge passing
through the ray) is robust to the jumps, dropouts and spurious returns that remain, each a
minority, and :data:`MAD_SCALE` turns it into ``sigma``. Successive readings of one ray are
used, not neighbouring rays of one scan: a sparse fan (the Jackal's 73 rays over 270 degrees)
sees the curvature of a wall between its rays as centimetres of residual. A turn makes a ray
sweep along a wall, its range far from linear in time at a slant, so scans taken while the
heading changed by more than :data:`STILL_TURN` are left out. So are scans taken while the
robot moved farther than :data:`STILL_MOVE`: a ray's range to a small obstacle it passes
curves with the square of the speed, and exact scans at BARN's speeds (about 1.3 m/s among
posts of 0.075 m radius) showed up to 0.034 m of such residual.

The safety layer widens its margin by what this shows (:class:`NoiseBand`): the readings, not
a setting of the simulation, say how far a hit may lie from the surface it stands for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from apf_mj.nav.jit import kernel

MAD_SCALE = 1.4826 / math.sqrt(1.5)
"""From the median absolute residual to the range error's standard deviation for Gaussian
errors [-]."""
EDGE = 0.15
"""Rays whose first and last readings differ by more than this saw an edge pass and are left
out [m]."""
FEWEST = 3
"""Fewer usable rays than this give no estimate [-]."""
STILL_TURN = 0.01
"""Three scans over which the heading changed more than this are left out [rad]."""
STILL_MOVE = 0.02
"""Three scans over which the robot moved farther than this are left out [m]: 0.5 m/s at
50 Hz."""


def scan_roughness(older: np.ndarray, previous: np.ndarray, now: np.ndarray) -> float:
    """The standard deviation of the range error that three successive scans show [m].

    Each scan is the ranges (N,) [m] of the same rays, ``inf`` (or NaN) where a ray read
    nothing, taken one control period apart. Returns NaN where fewer than :data:`FEWEST` rays
    read a surface all three times without a jump, or the scans' ray counts differ.
    """
    a, b, c = (np.asarray(x, dtype=float) for x in (older, previous, now))
    if not len(a) == len(b) == len(c):
        return math.nan
    return float(roughness(a, b, c))


@kernel
def roughness(older: np.ndarray, previous: np.ndarray, now: np.ndarray) -> float:
    """:func:`scan_roughness` of three scans of as many rays, float64 each (N,) [m]."""
    residual = np.empty(len(now))
    k = 0
    for i in range(len(now)):
        a, b, c = older[i], previous[i], now[i]
        if np.isfinite(a) and np.isfinite(b) and np.isfinite(c) and abs(c - a) <= EDGE:
            residual[k] = abs(b - 0.5 * (a + c))
            k += 1
    if k < FEWEST:
        return math.nan
    return MAD_SCALE * np.median(residual[:k])


@dataclass
class NoiseBand:
    """The range error the robot's scans show, followed over time, and the band it asks for.

    Attributes:
        gain: Share of each new scan's estimate taken into the running one [-].
        quiet: A running estimate below this is taken as an exact scan: no band [m]. Exact
            scans show well under a millimetre; a real lidar's error is 0.01 m or more.
        width: The band is this many standard deviations wide [-].
        step: The band is rounded up to a multiple of this, so that it changes seldom [m].
        sigma: The running estimate of the range error's standard deviation; NaN until three
            scans have come in [m].
    """

    gain: float = 0.1
    quiet: float = 0.01
    width: float = 2.5
    step: float = 0.005
    sigma: float = field(default=math.nan, init=False)
    _kept: list[tuple[np.ndarray, float, float, float]] = field(default_factory=list,
                                                                 init=False, repr=False)
    """The last three scans, the oldest first: each one's ranges (N,) [m] and where it was
    taken, x and y [m] and heading [rad]."""

    def update(self, ranges: np.ndarray, position: np.ndarray, yaw: float) -> float:
        """Take a scan in; the band now [m].

        The scan is ``ranges`` (N,) [m], taken at ``position`` (2,) [m] and heading ``yaw``
        [rad]. The band is 0 for an exact scan, and while no estimate has been made.
        """
        kept = self._kept
        if len(kept) == 3:
            del kept[0]
        kept.append((np.array(ranges, dtype=float), float(position[0]), float(position[1]),
                     float(yaw)))
        if len(kept) < 3:
            return self.band
        (older, x0, y0, yaw0), (previous, _, _, yaw1), (now, x2, y2, yaw2) = kept
        turned = max(abs(math.remainder(yaw0 - yaw1, math.tau)),
                     abs(math.remainder(yaw2 - yaw1, math.tau)))
        if not (turned <= STILL_TURN and math.hypot(x2 - x0, y2 - y0) <= STILL_MOVE):
            return self.band
        estimate = scan_roughness(older, previous, now)
        if math.isfinite(estimate):
            if math.isfinite(self.sigma):
                self.sigma += self.gain * (estimate - self.sigma)
            else:
                self.sigma = estimate
        return self.band

    @property
    def band(self) -> float:
        """How far a hit may lie from the surface it stands for, as far as the scans show [m]."""
        if not (math.isfinite(self.sigma) and self.sigma >= self.quiet):
            return 0.0
        return self.step * math.ceil(self.width * self.sigma / self.step)
