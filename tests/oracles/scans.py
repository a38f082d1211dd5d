"""Synthetic scans: rays cast in NumPy at discs and wall segments, no MuJoCo."""

from __future__ import annotations

import numpy as np


def ring(count: int) -> np.ndarray:
    """Bearings of a ring of ``count`` rays, sorted, in (-pi, pi] [rad]."""
    return np.sort(np.angle(np.exp(1j * (2.0 * np.pi * np.arange(count) / count))))


def cast(position, yaw, bearings, discs=(), walls=(), cutoff=10.0):
    """Ranges (N,) [m] and hits (N, 2) [m] of rays from ``position`` at ``yaw + bearings``.

    ``discs`` are ``(cx, cy, r)``; ``walls`` are segments ``(x0, y0, x1, y1)`` [m]. inf and
    NaN where a ray hits nothing within ``cutoff``.
    """
    o = np.asarray(position, dtype=float)
    angles = yaw + np.asarray(bearings, dtype=float)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    best = np.full(len(d), np.inf)
    for cx, cy, r in discs:
        f = o - np.array([cx, cy])
        b = d @ f
        c = f @ f - r * r
        disc = b * b - c
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        ok = (disc >= 0) & (t > 0)
        best = np.where(ok & (t < best), t, best)
    for x0, y0, x1, y1 in walls:
        e = np.array([x1 - x0, y1 - y0])
        w = np.array([x0, y0]) - o
        den = d[:, 0] * (-e[1]) - d[:, 1] * (-e[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[0] * (-e[1]) - w[1] * (-e[0])) / den
            u = (d[:, 0] * w[1] - d[:, 1] * w[0]) / den
        ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
        best = np.where(ok & (t < best), t, best)
    best = np.where(best <= cutoff, best, np.inf)
    hits = o + d * np.where(np.isfinite(best), best, np.nan)[:, None]
    return best, hits
