"""Scripted motion: every scripted mover's pose as a function of time, all at once.

A scripted mover (``path`` or ``curve``, :mod:`apf_mj.movers.spec`) runs along a timed polyline,
round and round:

- ``path``: its waypoints at each segment's speed; ``loop`` goes back to the first point and
  on, ``bounce`` comes back the way it went.
- ``curve``: a closed centripetal Catmull-Rom curve through its points, sampled
  :data:`SAMPLES` times a segment, each segment at its speed: the smooth random curves of
  DynaBARN, drawn once by the generator and kept in the file.

:class:`Scripted` holds every such mover's polyline in padded arrays and gives every pose at a
time in a few NumPy calls.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from apf_mj.movers.spec import MoverSpec

SAMPLES = 16
"""Points per curve segment of the polyline a ``curve`` is run along."""


def catmull_rom(points: np.ndarray, samples: int = SAMPLES) -> np.ndarray:
    """A closed centripetal Catmull-Rom curve through ``points`` (n, 2) [m], sampled.

    Returns:
        ``n * samples`` points (x, y) [m]; segment ``i`` (point ``i`` to ``i + 1``) is rows
        ``i * samples`` to ``(i + 1) * samples - 1``.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    out = np.empty((n * samples, 2))
    s = np.linspace(0.0, 1.0, samples, endpoint=False)[:, None]
    for i in range(n):
        p0, p1, p2, p3 = p[(i - 1) % n], p[i], p[(i + 1) % n], p[(i + 2) % n]
        # Centripetal knots: alpha 1/2 keeps the curve from looping on itself.
        t0 = 0.0
        t1 = t0 + max(np.linalg.norm(p1 - p0) ** 0.5, 1e-6)
        t2 = t1 + max(np.linalg.norm(p2 - p1) ** 0.5, 1e-6)
        t3 = t2 + max(np.linalg.norm(p3 - p2) ** 0.5, 1e-6)
        t = t1 + s * (t2 - t1)
        a1 = (t1 - t) / (t1 - t0) * p0 + (t - t0) / (t1 - t0) * p1
        a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2
        a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3
        b1 = (t2 - t) / (t2 - t0) * a1 + (t - t0) / (t2 - t0) * a2
        b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3
        out[i * samples:(i + 1) * samples] = (t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2
    return out


def polyline(spec: MoverSpec) -> tuple[np.ndarray, np.ndarray]:
    """The closed timed polyline a scripted mover runs along, round and round.

    Returns:
        Knot times from 0 (K,) [s], the last one the period, and the knots (K, 2) [m], the
        last one the first again.
    """
    points = np.asarray(spec.points, dtype=float).reshape(-1, 2)
    speeds = np.asarray(spec.segment_speeds(), dtype=float)
    if spec.motion == "curve":
        knots = catmull_rom(points)
        speed = np.repeat(speeds, SAMPLES)
    elif spec.mode == "loop":
        knots, speed = points, speeds
    else:  # bounce: there and back, each segment at its speed both ways
        knots = np.vstack([points, points[-2:0:-1]])
        speed = np.r_[speeds, speeds[::-1]]
    knots = np.vstack([knots, knots[:1]])
    lengths = np.linalg.norm(np.diff(knots, axis=0), axis=1)
    times = np.r_[0.0, np.cumsum(lengths / speed)]
    return times, knots


class Scripted:
    """Every scripted mover's pose as a function of time.

    Attributes:
        count: How many movers.
    """

    def __init__(self, specs: Sequence[MoverSpec]) -> None:
        """Lay out the polylines of ``specs`` (``path`` or ``curve``) in padded arrays."""
        lines = [polyline(spec) for spec in specs]
        self.count = len(lines)
        k = max((len(t) for t, _ in lines), default=2)
        self._times = np.full((self.count, k), np.inf)
        self._knots = np.zeros((self.count, k, 2))
        self._last = np.empty(self.count, dtype=int)
        for i, (times, knots) in enumerate(lines):
            self._times[i, :len(times)] = times
            self._knots[i, :len(knots)] = knots
            self._knots[i, len(knots):] = knots[-1]
            self._last[i] = len(times) - 2
        self._period = np.array([t[-1] for t, _ in lines]).reshape(self.count)
        self._rows = np.arange(self.count)

    def at(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """Every mover's position (M, 2) [m] and velocity (M, 2) [m/s] at ``time`` [s]."""
        tau = np.mod(time, self._period)
        index = np.minimum((self._times <= tau[:, None]).sum(axis=1) - 1, self._last)
        rows = self._rows
        t0, t1 = self._times[rows, index], self._times[rows, index + 1]
        p0, p1 = self._knots[rows, index], self._knots[rows, index + 1]
        velocity = (p1 - p0) / np.maximum(t1 - t0, 1e-9)[:, None]
        return p0 + velocity * (tau - t0)[:, None], velocity
