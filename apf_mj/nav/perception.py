"""From range readings to obstacles: hit points, grouping, nearest points.

Pure NumPy. A ring (or fan) of rays, sorted by bearing, gives one range per ray; ``inf`` means
nothing was hit within the cutoff. Neighbouring rays whose hit points lie close together belong
to one obstacle, and each obstacle acts on the robot through its nearest point, so a wall seen by
ten rays pushes no harder than a post seen by one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from apf_mj.nav import compiled
from apf_mj.nav.params import check_numbers


@dataclass(frozen=True)
class GroupingParams:
    """When two neighbouring hits belong to one obstacle.

    Two hits are joined when the distance between them is at most
    ``max(min_gap, gap_factor * spacing * range)``, the arc between neighbouring rays at the
    farther range widened by ``gap_factor``.

    Attributes:
        gap_factor: Allowed gap as a multiple of the arc between neighbouring rays [-].
        min_gap: Allowed gap however close the hits are [m].
    """

    gap_factor: float = 2.5
    min_gap: float = 0.15

    def __post_init__(self) -> None:
        check_numbers(self, label="grouping")


class Percept(NamedTuple):
    """What one perception update found.

    Attributes:
        points: Nearest point of each obstacle sensed, world frame, shape (M, 2) [m].
        ranges: Range of every ray sorted by bearing, inf where free, shape (N,) [m]; empty when
            the obstacles came from somewhere other than rays.
        labels: Obstacle label of every ray, -1 where free, shape (N,); empty likewise.
        hits: Every point where a ray hit something, NaN where it hit nothing, shape (N, 2) [m];
            the obstacle points themselves when there are no rays.
    """

    points: np.ndarray
    ranges: np.ndarray
    labels: np.ndarray
    hits: np.ndarray


def hit_points(origins: np.ndarray, directions: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """World points hit by each ray, NaN where the ray hit nothing.

    Args:
        origins: Ray origins, shape (N, 2) [m].
        directions: Unit ray directions, shape (N, 2).
        ranges: Range of each ray, ``inf`` for no hit, shape (N,) [m].

    Returns:
        Hit points, shape (N, 2) [m].
    """
    ranges = np.asarray(ranges, dtype=float)
    finite = np.isfinite(ranges)
    points = origins + directions * np.where(finite, ranges, 0.0)[:, None]
    points[~finite] = np.nan
    return points


def group_rays(
    ranges: np.ndarray,
    points: np.ndarray,
    spacing: float,
    circular: bool,
    params: GroupingParams = GroupingParams(),
) -> np.ndarray:
    """Label each ray with the obstacle it sees.

    Args:
        ranges: Range of each ray, sorted by bearing, ``inf`` for no hit, shape (N,) [m].
        points: Hit point of each ray, shape (N, 2) [m].
        spacing: Angle between neighbouring rays [rad].
        circular: Whether the last ray neighbours the first (a full ring).
        params: Joining thresholds.

    Returns:
        Labels 0..M-1 numbered along the scan, -1 for rays that hit nothing, shape (N,).
    """
    ranges = np.asarray(ranges, dtype=float)
    return group_scans(ranges[None, :], np.asarray(points, dtype=float)[None], spacing,
                       circular, params)[0]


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
    if compiled.enabled():
        return compiled.group_scans(_floats(ranges), _floats(points), float(spacing),
                                    bool(circular), float(params.gap_factor),
                                    float(params.min_gap))[0]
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


def nearest_per_group(ranges: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Index of the nearest ray of each obstacle, in label order, shape (M,)."""
    return nearest_per_scan_group(np.asarray(ranges)[None, :], np.asarray(labels)[None, :])[1]


def nearest_per_scan_group(ranges: np.ndarray, labels: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nearest_per_group` for ``B`` scans (B, N): the scan and ray of each, by scan, label.

    Ties go to the first ray of the obstacle.
    """
    if compiled.enabled():
        return compiled.nearest_per_scan_group(_floats(ranges),
                                               np.ascontiguousarray(labels, dtype=np.intp))
    n = labels.shape[1]
    flat = labels.ravel()
    seen = np.flatnonzero(flat >= 0)
    key = (seen // n) * n + flat[seen]
    ordered = seen[np.lexsort((ranges.ravel()[seen], key))]
    ordered_key = (ordered // n) * n + flat[ordered]
    first = ordered[np.concatenate(([True], ordered_key[1:] != ordered_key[:-1]))] \
        if len(ordered) else ordered
    return first // n, first % n


class Outline(NamedTuple):
    """The robot's outline in ``base_link``, centred on it: a circle or a rectangle.

    Attributes:
        half_length: Half the length along x; the radius of a circle [m].
        half_width: Half the width along y; the radius of a circle [m].
        rectangle: Whether it is a rectangle (else a circle of radius ``half_length``).
    """

    half_length: float
    half_width: float
    rectangle: bool = False

    @classmethod
    def circle(cls, radius: float) -> Outline:
        """A circle of ``radius`` [m]."""
        return cls(radius, radius, False)

    def clearance(self, offsets: np.ndarray, yaw: float | np.ndarray) -> np.ndarray:
        """Distance from the outline to points at ``offsets`` (K, 2) from its centre [m].

        ``yaw`` is the heading [rad], one for all points or one per point (K,). Negative inside
        a circle; zero inside a rectangle.
        """
        offsets = np.asarray(offsets, dtype=float).reshape(-1, 2)
        if not self.rectangle:
            return np.hypot(offsets[:, 0], offsets[:, 1]) - self.half_length
        yaw = np.asarray(yaw, dtype=float)
        c, s = (np.cos(yaw), np.sin(yaw)) if yaw.ndim else (
            np.cos(yaw.reshape(1))[0], np.sin(yaw.reshape(1))[0])
        x = np.abs(c * offsets[:, 0] + s * offsets[:, 1]) - self.half_length
        y = np.abs(-s * offsets[:, 0] + c * offsets[:, 1]) - self.half_width
        return np.hypot(np.maximum(x, 0.0), np.maximum(y, 0.0))


GROW_FLOOR = 1e-3
"""How far from the centre :func:`grow` leaves a point touching the outline [m]."""


def grow(points: np.ndarray, position: np.ndarray, yaw: float | np.ndarray, outline: Outline,
         floor: float = GROW_FLOOR) -> np.ndarray:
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
    if compiled.enabled():
        return compiled.grow(_floats(points), _floats(centre), _floats(yaw).reshape(-1),
                             float(outline.half_length), float(outline.half_width),
                             bool(outline.rectangle), float(floor))
    offset = points - centre
    distance = np.hypot(offset[:, 0], offset[:, 1])
    kept = np.maximum(outline.clearance(offset, yaw), floor)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(distance > 0, kept / distance, 0.0)
    return centre + offset * scale[:, None]


def _floats(values: np.ndarray | float) -> np.ndarray:
    """``values`` as a C-contiguous float array, the layout the compiled kernels take."""
    return np.ascontiguousarray(values, dtype=float)
