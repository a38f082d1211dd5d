"""From range readings to obstacles: hit points, grouping, nearest points.

A ring (or fan) of rays, sorted by bearing, gives one range per ray; ``inf`` means
nothing was hit within the cutoff. Neighbouring rays whose hit points lie close together belong
to one obstacle, and each obstacle acts on the robot through its nearest point, so a wall seen by
ten rays pushes no harder than a post seen by one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from apf_mj.nav.jit import kernel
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
    return label_scans(_floats(ranges), _floats(points), float(spacing), bool(circular),
                       float(params.gap_factor), float(params.min_gap))[0]


def nearest_per_group(ranges: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Index of the nearest ray of each obstacle, in label order, shape (M,)."""
    return nearest_per_scan_group(np.asarray(ranges)[None, :], np.asarray(labels)[None, :])[1]


def nearest_per_scan_group(ranges: np.ndarray, labels: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`nearest_per_group` for ``B`` scans (B, N): the scan and ray of each, by scan, label.

    Ties go to the first ray of the obstacle.
    """
    labels = np.ascontiguousarray(labels, dtype=np.intp)
    counts = labels.max(axis=1, initial=-1) + 1 if labels.size else np.zeros(len(labels),
                                                                            dtype=np.intp)
    return _nearest(_floats(ranges), labels, counts.astype(np.intp))


class View(NamedTuple):
    """Where the robot's rays look from, and how far round: what it cannot see behind.

    Attributes:
        origin_x: The rays' origin in ``base_link``, x [m].
        origin_y: ...and y [m].
        half_angle: The largest bearing of a ray from the robot's x axis [rad]; pi where the
            rays close a ring (nothing is behind them).
    """

    origin_x: float = 0.0
    origin_y: float = 0.0
    half_angle: float = math.pi

    @classmethod
    def of_rays(cls, origin: Any, bearings: Any, circular: bool) -> View:
        """The view of rays from ``origin`` (2+,) [m] at ``bearings`` (N,) [rad].

        A ring's if ``circular``, or if the bearings are not known (None).
        """
        if circular or bearings is None or not len(bearings):
            return cls(float(origin[0]), float(origin[1]), math.pi)
        return cls(float(origin[0]), float(origin[1]), float(np.max(np.abs(bearings))))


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

    def clearance(self, offsets: np.ndarray, yaw: float | np.ndarray,
                  signed: bool = False) -> np.ndarray:
        """Distance from the outline to points at ``offsets`` (K, 2) from its centre [m].

        ``yaw`` is the heading [rad], one for all points or one per point (K,). Negative inside
        a circle; zero inside a rectangle, or with ``signed`` minus the depth to its nearest
        side.
        """
        offsets = np.asarray(offsets, dtype=float).reshape(-1, 2)
        if not self.rectangle:
            return np.hypot(offsets[:, 0], offsets[:, 1]) - self.half_length
        yaw = np.asarray(yaw, dtype=float)
        c, s = (np.cos(yaw), np.sin(yaw)) if yaw.ndim else (
            np.cos(yaw.reshape(1))[0], np.sin(yaw.reshape(1))[0])
        x = np.abs(c * offsets[:, 0] + s * offsets[:, 1]) - self.half_length
        y = np.abs(-s * offsets[:, 0] + c * offsets[:, 1]) - self.half_width
        outside = np.hypot(np.maximum(x, 0.0), np.maximum(y, 0.0))
        return outside + np.minimum(np.maximum(x, y), 0.0) if signed else outside


GROW_FLOOR = 1e-3
"""How far from the centre :func:`grow` leaves a point touching the outline [m]."""


def grow(points: np.ndarray, position: np.ndarray, yaw: float | np.ndarray, outline: Outline,
         floor: float = GROW_FLOOR) -> np.ndarray:
    """Move obstacle points toward the robot until their distance is their clearance.

    The field's ``rho`` is then the distance from the robot's outline, not its centre, in the
    direction of each point: for a circle this grows every obstacle by the radius (its
    configuration-space obstacle); for a rectangle the corners count. A point touching the
    outline stays on its bearing, ``floor`` from the centre. :func:`grow_points` with
    arguments of any shape.

    Args:
        points: Obstacle points, shape (M, 2) [m].
        position: Robot centre, shape (2,), or one per point for many robots, (M, 2) [m].
        yaw: Robot heading, or one per point, shape (M,) [rad].
        outline: The robot's outline.
        floor: Smallest distance left between a point and the centre [m].

    Returns:
        The moved points, shape (M, 2) [m].
    """
    return grow_points(_floats(points).reshape(-1, 2), _floats(position).reshape(-1, 2),
                       _floats(yaw).reshape(-1), outline, float(floor))


def _floats(values: np.ndarray | float) -> np.ndarray:
    """``values`` as a C-contiguous float array, the layout the compiled kernels take."""
    return np.ascontiguousarray(values, dtype=float)


@kernel
def _label_scan(ranges: np.ndarray, points: np.ndarray, allowed_per_m: float, min_gap: float,
                circular: bool, labels: np.ndarray) -> int:
    """Label one scan's rays in place (-1 where free); returns the number of obstacles."""
    n = len(ranges)
    labels[:] = -1
    link = np.zeros(n, dtype=np.bool_)
    first_break = -1
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        if ranges[i] != np.inf and ranges[j] != np.inf and (circular or j != 0):
            dx, dy = points[i, 0] - points[j, 0], points[i, 1] - points[j, 1]
            gap = np.sqrt(dx * dx + dy * dy)
            link[i] = gap <= max(min_gap, allowed_per_m * max(ranges[i], ranges[j]))
        if not link[i] and first_break < 0:
            first_break = i
    # Start just after a break, so no obstacle wraps around the scan's end.
    start = (first_break + 1) % n if first_break >= 0 else 0
    count, current = 0, -1
    for k in range(n):
        ray = (start + k) % n
        before = ray - 1 if ray > 0 else n - 1
        if not link[before] or (first_break < 0 and k == 0):
            current = -1
        if ranges[ray] != np.inf:
            if current < 0:
                current = count
                count += 1
            labels[ray] = current
    return count


@kernel
def label_scans(ranges: np.ndarray, points: np.ndarray, spacing: float, circular: bool,
                gap_factor: float, min_gap: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Labels (B, N) and each obstacle's nearest ray: its scan and ray (K,), by scan, label.

    :func:`group_scans` and :func:`nearest_per_scan_group` in one pass; ties go to the ray of
    lowest index. Two neighbouring hits join within ``max(min_gap, gap_factor * spacing *
    range)`` [m] (:class:`GroupingParams`).
    """
    runs, n = ranges.shape
    labels = np.empty((runs, n), dtype=np.intp)
    counts = np.zeros(runs, dtype=np.intp)
    for b in range(runs):
        counts[b] = _label_scan(ranges[b], points[b], gap_factor * spacing, min_gap, circular,
                                labels[b])
    scan_of, ray_of = _nearest(ranges, labels, counts)
    return labels, scan_of, ray_of


@kernel
def _nearest(ranges: np.ndarray, labels: np.ndarray, counts: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """The scan and nearest ray of every label below ``counts`` that some ray has (K,) each."""
    total = counts.sum()
    scan_of = np.empty(total, dtype=np.intp)
    ray_of = np.full(total, -1, dtype=np.intp)
    offset = 0
    for b in range(len(labels)):
        scan_of[offset:offset + counts[b]] = b
        for i in range(labels.shape[1]):
            m = labels[b, i]
            if m >= 0:
                best = ray_of[offset + m]
                if best < 0 or ranges[b, i] < ranges[b, best]:
                    ray_of[offset + m] = i
        offset += counts[b]
    seen = ray_of >= 0
    return scan_of[seen], ray_of[seen]


@kernel
def grow_points(points: np.ndarray, centre: np.ndarray, yaw: np.ndarray, outline: Outline,
                floor: float) -> np.ndarray:
    """:func:`grow` of points (M, 2) [m]: ``centre`` (1, 2) or (M, 2) [m], ``yaw`` (1,) or (M,)."""
    half_length, half_width, rectangle = outline
    m = len(points)
    out = np.empty((m, 2))
    for i in range(m):
        ci = i if len(centre) > 1 else 0
        cx, cy = centre[ci, 0], centre[ci, 1]
        ox, oy = points[i, 0] - cx, points[i, 1] - cy
        distance = math.hypot(ox, oy)
        if rectangle:
            t = yaw[i] if len(yaw) > 1 else yaw[0]
            c, s = math.cos(t), math.sin(t)
            x = abs(c * ox + s * oy) - half_length
            y = abs(-s * ox + c * oy) - half_width
            clearance = math.hypot(max(x, 0.0), max(y, 0.0))
        else:
            clearance = distance - half_length
        scale = max(clearance, floor) / distance if distance > 0 else 0.0
        out[i, 0] = cx + ox * scale
        out[i, 1] = cy + oy * scale
    return out
