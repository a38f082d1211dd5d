"""A circle through a scan segment's hits: the radius of a round object the rays see.

Half a segment's length falls short of a round object's radius: the outermost rays that hit
it fall short of its edges, and from near, the rays see less than its diameter. The hits of a
round object lie on its edge, though, so a circle fitted through three or more of them gives
its centre and radius (:func:`circle_fits`). The tracker (:mod:`apf_mj.nav.tracking`)
reports a mover's radius from it with ``track_fit``.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.nav.jit import kernel


@kernel
def circle_fits(hits: np.ndarray, of_ray: np.ndarray, count: int, x: float, y: float,
                largest: float) -> np.ndarray:
    """Each segment's circle through its hits: centre and radius (S, 3) [m], NaN where none.

    An algebraic (Kasa) least-squares fit of the hits of each of ``count`` segments
    (``of_ray``, :class:`Segments`). A segment of fewer than three hits, a fit whose radius
    exceeds ``largest`` [m] (a wall seen flat), or whose centre is not behind the hits as
    seen from ``(x, y)`` [m] (a concave corner) has none.
    """
    out = np.full((count, 3), np.nan)
    for s in range(count):
        m, mx, my = 0, 0.0, 0.0
        for r in range(len(of_ray)):
            if of_ray[r] == s:
                m += 1
                mx += hits[r, 0]
                my += hits[r, 1]
        if m < 3:
            continue
        mx, my = mx / m, my / m
        suu, suv, svv, suuu, suvv, suuv, svvv = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        for r in range(len(of_ray)):
            if of_ray[r] == s:
                u, v = hits[r, 0] - mx, hits[r, 1] - my
                suu += u * u
                suv += u * v
                svv += v * v
                suuu += u * u * u
                suvv += u * v * v
                suuv += u * u * v
                svvv += v * v * v
        det = suu * svv - suv * suv
        if det <= 1e-12:
            continue
        bu, bv = -(suuu + suvv), -(suuv + svvv)
        d = (bu * svv - bv * suv) / det
        e = (suu * bv - suv * bu) / det
        f = -(suu + svv) / m
        radius2 = 0.25 * (d * d + e * e) - f
        if radius2 <= 0.0:
            continue
        radius = math.sqrt(radius2)
        cx, cy = mx - 0.5 * d, my - 0.5 * e
        if radius > largest or math.hypot(cx - x, cy - y) <= math.hypot(mx - x, my - y):
            continue
        out[s, 0], out[s, 1], out[s, 2] = cx, cy, radius
    return out
