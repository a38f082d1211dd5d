"""Perception array at a time: the NumPy form of :mod:`apf_mj.nav.perception`'s kernels."""

import numpy as np

from apf_mj.nav.perception import GroupingParams, Outline


def group_scans(
    ranges: np.ndarray,
    points: np.ndarray,
    spacing: float,
    circular: bool,
    params: GroupingParams = GroupingParams(),
) -> np.ndarray:
    """:func:`group_rays` for ``B`` scans of the same ray layout at once.

    Args:
        ranges: Ranges, shape (B, N) [m].
        points: Hit points, shape (B, N, 2) [m].
        spacing: Angle between neighbouring rays [rad].
        circular: Whether the last ray neighbours the first.
        params: Joining thresholds.

    Returns:
        Labels per scan, shape (B, N).
    """
    runs, n = ranges.shape
    labels = np.full((runs, n), -1, dtype=np.intp)
    hit = np.isfinite(ranges)
    if n == 0 or not hit.any():
        return labels
    following = np.arange(1, n + 1) % n
    step = points - points[:, following]
    gap = np.sqrt(step[..., 0] * step[..., 0] + step[..., 1] * step[..., 1])
    reach = np.maximum(ranges, ranges[:, following])
    allowed = np.maximum(params.min_gap, params.gap_factor * spacing * reach)
    with np.errstate(invalid="ignore"):
        link = hit & hit[:, following] & (gap <= allowed)
    if not circular:
        link[:, -1] = False
    # Start each scan just after a break, so no obstacle wraps around the scan's end.
    breaks = ~link
    start = (np.argmax(breaks, axis=1) + 1) % n
    order = (np.arange(n)[None, :] + start[:, None]) % n
    rows = np.arange(runs)[:, None]
    chain = np.cumsum(breaks[rows, (order - 1) % n], axis=1) - 1
    chain[~breaks.any(axis=1)] = 0  # one obstacle all round
    labels[rows, order] = chain
    # Number the chains that hold a hit 0..M-1 per scan, in scan order.
    row, ray = np.nonzero(hit)
    kept = np.zeros((runs, n), dtype=bool)
    kept[row, labels[row, ray]] = True
    rank = np.cumsum(kept, axis=1) - 1
    labels[row, ray] = rank[row, labels[row, ray]]
    labels[~hit] = -1
    return labels


def nearest_per_scan_group(ranges: np.ndarray, labels: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nearest_per_group` for ``B`` scans (B, N): the scan and ray of each, by scan, label.

    Ties go to the first ray of the obstacle.
    """
    n = labels.shape[1]
    flat = labels.ravel()
    seen = np.flatnonzero(flat >= 0)
    key = (seen // n) * n + flat[seen]
    ordered = seen[np.lexsort((ranges.ravel()[seen], key))]
    ordered_key = (ordered // n) * n + flat[ordered]
    first = ordered[np.concatenate(([True], ordered_key[1:] != ordered_key[:-1]))] \
        if len(ordered) else ordered
    return first // n, first % n


def grow(points: np.ndarray, position: np.ndarray, yaw: float | np.ndarray, outline: Outline,
         floor: float = 1e-3) -> np.ndarray:
    """Move obstacle points toward the robot until their distance is their clearance.

    The field's ``rho`` is then the distance from the robot's outline, not its centre, in the
    direction of each point: for a circle this grows every obstacle by the radius (its
    configuration-space obstacle); for a rectangle the corners count. A point touching the
    outline stays on its bearing, ``floor`` from the centre.

    Args:
        points: Obstacle points, shape (M, 2) [m].
        position: Robot centre, shape (2,), or one per point for many robots, (M, 2) [m].
        yaw: Robot heading, or one per point, shape (M,) [rad].
        outline: The robot's outline.
        floor: Smallest distance left between a point and the centre [m].

    Returns:
        The moved points, shape (M, 2) [m].
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    position = np.asarray(position, dtype=float)
    centre = position.reshape(1, 2) if position.ndim == 1 else position
    offset = points - centre
    distance = np.hypot(offset[:, 0], offset[:, 1])
    kept = np.maximum(outline.clearance(offset, yaw), floor)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(distance > 0, kept / distance, 0.0)
    return centre + offset * scale[:, None]
