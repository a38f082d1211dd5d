"""Each ray's hit averaged over its last scans: known points as exact as the scans allow.

A noisy range is off by a Gaussian error of standard deviation ``sigma``
(:mod:`apf_mj.nav.roughness` measures it), and the safety layer takes each raw hit as a disc of
the band (``width * sigma``) round it. Near a wall the robot moves slowly or stands, so one
ray's hits over its last scans fall on nearly the same spot of the surface: their mean is off
by ``sigma / sqrt(n)`` only, and a disc of ``band / sqrt(n)`` round it covers the surface as the
raw hit's disc does.

The mean of points on a convex corner lies inside it, nearer the robot's side than the corner
by at most about the points' spread across the ray: ``SPREAD`` times their largest distance
from the ray's line (at most ``2 sqrt(2)`` times it for a right-angled corner) is added to the
mean's disc. The hits that lie farther than :data:`GATE` standard deviations from the ray's
hit now (an edge passed through the ray, a dropout before it) are left out. Where the mean's
disc would be no smaller than the band, the raw hit and the band stay.

Those discs are a recovery's. Following its plan, escape's layer takes each hit as a point
under the band's rule (:mod:`apf_mj.nav.safety`), which covers the random part of the error,
and each mean as a disc of the corner's part only (:attr:`RayFilter.bias`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from apf_mj.nav.jit import kernel
from apf_mj.nav.perception import Percept
from apf_mj.nav.roughness import NoiseBand
from apf_mj.nav.wall_fill import wall_discs, wall_points

GATE = 4.0
"""Past hits of a ray farther than this many standard deviations from its hit now are left
out [-]: two readings of one spot differ by more in fewer than one case in 200."""
SPREAD = 3.0
"""The mean's disc grows by this many times the hits' largest distance from the ray's line
[-]."""


@dataclass
class RayFilter:
    """The last scans' hits of every ray, and each ray's hit now averaged over them.

    Attributes:
        depth: Scans averaged, this one included [-]; 10 is 0.2 s at 50 Hz.
        bias: Of the last :meth:`scan`, how far each hit may lie beyond the surface it stands
            for (N,) [m]: for a mean, :data:`SPREAD` times the hits' spread across the ray (a
            mean of hits round a convex corner lies inside it); 0 for a raw hit; empty for
            exact readings. Following its plan, escape's safety layer takes each hit as a
            disc of this, and leaves the random part of the error to the band's rule
            (:mod:`apf_mj.nav.safety`).
    """

    depth: int = 10
    _past: list[np.ndarray] = field(default_factory=list, init=False, repr=False)
    bias: np.ndarray = field(default_factory=lambda: np.zeros(0), init=False, repr=False)

    def take(self, hits: np.ndarray) -> None:
        """Remember this scan's ``hits`` (N, 2) [m], NaN where a ray hit nothing."""
        hits = np.array(hits, dtype=float).reshape(-1, 2)
        past = self._past
        if past and len(past[-1]) != len(hits):
            past.clear()  # another sensor's scan: the rays are not the same
        past.append(hits)
        if len(past) > self.depth:
            del past[0]

    def scan(self, percept: Percept, origin: np.ndarray, noise: NoiseBand
             ) -> tuple[Percept, np.ndarray, np.ndarray]:
        """Remember the scan's hits; the scan with them averaged, their discs, the map's marks.

        ``noise`` is what the scans show of their error; a raw hit is a disc of its band.
        While the scans show none (exact readings), or without rays, the scan as it is, no
        discs (an empty array) and its hits as the marks; else :meth:`steady`'s.
        """
        self.bias = np.zeros(0)
        if len(percept.ranges) != len(percept.hits):
            return percept, np.zeros(0), percept.hits
        self.take(percept.hits)
        if not noise.band:
            return percept, np.zeros(0), percept.hits
        hits, discs, marks = self.steady(origin, noise.sigma, noise.band)
        return percept._replace(hits=hits), discs, marks

    def steady(self, origin: np.ndarray, sigma: float, band: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The last scan's hits averaged over the remembered ones, each one's disc, the marks.

        Args:
            origin: Where the rays start, (2,) [m] (the robot's centre).
            sigma: The range error's standard deviation [m].
            band: The disc of a raw hit [m].

        Returns:
            The hits (N, 2) [m], NaN where a ray hit nothing, and their discs' radii (N,) [m]:
            the band for a raw hit, less for a mean; and the points (N, 2) [m] the map marks:
            every mean. A mean that lies inside a corner marks the corner's cell, where a raw
            hit too near by the noise would mark a free cell in front of the wall (and shut a
            door the robot fits through).
        """
        now = self._past[-1]
        discs = np.full(len(now), float(band))
        if len(self._past) < 2 or not (sigma > 0.0 and band > 0.0):
            return now.copy(), discs, now.copy()
        past = np.stack(self._past[:-1])  # (K, N, 2)
        out, discs, mean, self.bias = averaged(now, past, np.asarray(origin, dtype=float),
                                               float(sigma), float(band))
        return out, discs, mean


@kernel
def averaged(now: np.ndarray, past: np.ndarray, origin: np.ndarray, sigma: float,
             band: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`RayFilter.steady` for the hits ``now`` (N, 2) and ``past`` (K, N, 2) [m].

    Also each hit's :attr:`RayFilter.bias` (N,) [m], last.
    """
    n = len(now)
    out, discs, mean, bias = now.copy(), np.full(n, band), np.empty((n, 2)), np.zeros(n)
    limit = GATE * sigma
    for i in range(n):
        nx, ny = now[i, 0], now[i, 1]
        sx, sy, count, across = 0.0, 0.0, 1, 0.0
        rx, ry = nx - origin[0], ny - origin[1]
        length = math.hypot(rx, ry)
        ux, uy = (rx / length, ry / length) if length > 0.0 else (math.nan, math.nan)
        for k in range(len(past)):
            px, py = past[k, i, 0], past[k, i, 1]
            if math.hypot(px - nx, py - ny) <= limit:  # never for a ray that hit nothing
                sx += px
                sy += py
                count += 1
                across = max(across, abs((px - origin[0]) * uy - (py - origin[1]) * ux))
        mean[i, 0], mean[i, 1] = (nx + sx) / count, (ny + sy) / count
        disc = band / math.sqrt(count) + SPREAD * across
        if math.isfinite(nx) and disc < band:
            out[i, 0], out[i, 1] = mean[i, 0], mean[i, 1]
            discs[i] = disc
            bias[i] = SPREAD * across
    return out, discs, mean, bias


def wall_points_under(hits: np.ndarray, discs: np.ndarray, outline: Any, band: float
                      ) -> tuple[np.ndarray, np.ndarray | None]:
    """The wall points of ``hits`` (N, 2) [m] and, under noise of ``band`` [m], their discs [m].

    The points are :func:`~apf_mj.nav.wall_fill.wall_points`'; the discs come from the hits' own
    ``discs`` (N,) [m], in the same walk (:func:`~apf_mj.nav.wall_fill.wall_discs`): a point
    between two hits takes the larger of theirs. None for the discs with no band, or no
    ``discs`` (an empty array).
    """
    rows = np.ascontiguousarray(hits, dtype=float).reshape(-1, 2)
    if band and len(discs):
        return wall_discs(rows, np.ascontiguousarray(discs, dtype=float), outline)
    return wall_points(rows, outline), None


def noisy_discs(points: np.ndarray, slack: np.ndarray, hits: np.ndarray,
                own: np.ndarray | None, band: float) -> np.ndarray:
    """The discs [m] of the known ``points`` (K + M, 2) [m] under noise of ``band`` [m].

    The first K points are this scan's, the wall points of its ``hits`` (N, 2) [m]; ``own``
    (K,) [m] is their discs (:func:`wall_points_under`). The rest are mapped ones; ``slack``
    (K + M,) [m] is every point's disc for exact readings. With no band, ``slack``. With no
    ``own`` discs, every disc grows by the band. Else the first K take theirs; a mapped point
    that is one of the ``hits`` (the map keeps a cell's last hit) is that hit, and keeps its
    disc for exact readings; every other one grows by the band.
    """
    if not band:
        return slack
    if own is None:
        return slack + band
    k = len(own)
    mapped = np.ascontiguousarray(points[k:], dtype=float).view(complex).ravel()
    marked = np.ascontiguousarray(hits, dtype=float).reshape(-1, 2).view(complex).ravel()
    out = np.array(slack, dtype=float)
    out[:k] = own
    out[k:] += np.where(np.isin(mapped, marked), 0.0, band)
    return out
