"""Scoring a run: path ratio against the shortest path, oscillation, and a diagnosis.

Pure NumPy. The shortest path itself comes from :mod:`apf_mj.model.floorplan`.
"""

from __future__ import annotations

import math

import numpy as np


def heading_change_per_metre(yaws: np.ndarray, path_length: float) -> float:
    """Total absolute change of heading divided by the path length [rad/m]."""
    if path_length <= 0 or len(yaws) < 2:
        return 0.0
    turns = np.angle(np.exp(1j * np.diff(np.asarray(yaws, dtype=float))))
    return float(np.sum(np.abs(turns)) / path_length)


def yaw_rate_reversals(yaw_rates: np.ndarray, threshold: float = 0.2) -> int:
    """How often the yaw rate changes sign, ignoring rates below ``threshold`` [rad/s]."""
    rates = np.asarray(yaw_rates, dtype=float)
    signs = np.sign(rates[np.abs(rates) >= threshold])
    return int(np.count_nonzero(np.diff(signs)))


def diagnose(times: np.ndarray, positions: np.ndarray, yaw_rates: np.ndarray,
             window: float = 10.0) -> str:
    """Why a run that did not reach its goal ended where it did, from its last ``window`` s.

    Returns:
        ``oscillation`` when the yaw rate kept reversing (more than once a second, or more
        than once in two seconds while the robot swung over half a metre or more),
        ``local minimum`` when the robot otherwise stayed within 0.5 m,
        otherwise ``wandering``.
    """
    times = np.asarray(times)
    if len(times) == 0:
        return "no data"
    recent = times >= times[-1] - window
    span = max(float(times[-1] - times[recent][0]), 1e-9)
    reversals = yaw_rate_reversals(np.asarray(yaw_rates)[recent])
    pts = np.asarray(positions)[recent]
    spread = float(np.max(np.linalg.norm(pts - pts[0], axis=1))) if len(pts) else 0.0
    rate = reversals / span
    if rate >= 1.0 or (rate >= 0.5 and spread >= 0.5):
        return "oscillation"
    if spread < 0.5:
        return "local minimum"
    return "wandering"


def score_ratio(path_length: float, shortest: float, tolerance: float = 0.0) -> float | None:
    """Path length over the shortest path that ends within ``tolerance`` of the goal [m].

    Returns:
        The ratio, or None when the shortest path is unusable.
    """
    target = shortest - tolerance
    if not (math.isfinite(target) and target > 0):
        return None
    return path_length / target
