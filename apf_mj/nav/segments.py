"""A scan cut into segments, each standing for a disc the tracker may follow.

Neighbouring hits join one segment while they lie within ``max(track_gap, track_gap_factor *
spacing * range)`` of each other, a tighter rule than the field's grouping, so that a person
beside a wall is a segment of their own where the rays are dense enough. A segment longer
than ``track_extent`` is a wall, and one that does not stand out in front of the rays beside
it is not tracked. Each segment kept stands for a disc: its radius half the segment's length
(at least ``track_radius``), its centre that far behind the segment's middle, seen from the
robot (:func:`scan_segments`). :mod:`apf_mj.nav.tracking` follows the discs.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from apf_mj.nav.jit import kernel
from apf_mj.nav.track_params import TrackParams

__all__ = ["SPLIT_TURN", "Segments", "TrackSettings", "scan_segments", "settings_of"]

SPLIT_TURN = 0.25
"""With ``track_split``, a segment is cut where its chain of hits turns away from the robot
by more than this sine, or twice the sine of the angle between rays if more [-]."""


class Segments(NamedTuple):
    """One scan's trackable segments.

    Attributes:
        centres: Each segment's disc centre, (S, 2) [m].
        radii: Each disc's radius, (S,) [m].
        noise: Standard deviation of each centre as measured, (S,) [m]; times
            :data:`EDGE_MARK` (negative) where the edge of a scan that does not close a
            ring cuts the segment.
        of_ray: Segment of each ray, -1 where free or a wall, (N,).
    """

    centres: np.ndarray
    radii: np.ndarray
    noise: np.ndarray
    of_ray: np.ndarray


class TrackSettings(NamedTuple):
    """:class:`TrackParams`' numbers the kernels take, and the scan's layout.

    Attributes:
        gap: ``track_gap`` [m].
        gap_factor: ``track_gap_factor`` [-].
        extent: ``track_extent`` [m].
        radius: ``track_radius`` [m].
        gate: ``track_gate`` [m].
        memory: ``track_memory`` [s].
        confirm: ``track_confirm`` [-].
        accel: ``track_accel`` [m/s^2].
        noise: ``track_noise`` [m].
        move: ``track_move`` [m].
        speed: ``track_speed`` [m/s].
        evidence: ``track_evidence`` [-].
        split: ``track_split`` [-].
        blind: ``track_blind`` [-].
        follow: ``track_follow`` [-].
        edge: ``track_edge`` [-].
        hold: ``track_hold`` where the rays do not close a ring, else 0 [s].
        spacing: Angle between neighbouring rays [rad].
        circular: Whether the rays close a ring.
    """

    gap: float
    gap_factor: float
    extent: float
    radius: float
    gate: float
    memory: float
    confirm: int
    accel: float
    noise: float
    move: float
    speed: float
    evidence: int
    split: bool
    blind: bool
    follow: bool
    edge: bool
    hold: float
    spacing: float
    circular: bool


def settings_of(params: TrackParams, spacing: float, circular: bool) -> TrackSettings:
    """The kernels' settings for a scan of rays ``spacing`` [rad] apart.

    ``track_hold`` holds only where the rays do not close a ring (``circular``): a ring sees
    all round, and where its rays lose a mover at range they pass too far apart to tell
    whether it is still there.
    """
    return TrackSettings(float(params.track_gap), float(params.track_gap_factor),
                         float(params.track_extent), float(params.track_radius),
                         float(params.track_gate), float(params.track_memory),
                         int(params.track_confirm), float(params.track_accel),
                         float(params.track_noise), float(params.track_move),
                         float(params.track_speed), int(params.track_evidence),
                         bool(params.track_split), bool(params.track_blind),
                         bool(params.track_follow), bool(params.track_edge),
                         float(params.track_hold) if not circular else 0.0,
                         float(spacing),
                         bool(circular))


EDGE_MARK = -1.0
"""A segment cut by the edge of a scan that does not close a ring has its noise times this."""


@kernel
def _farther(ranges: np.ndarray, neighbour: int, end: int, settings: TrackSettings) -> bool:
    """Whether the ray beside a segment's ``end`` reaches ``track_gap`` [m] past the end."""
    return ranges[neighbour] > ranges[end] + settings.gap


@kernel
def _step(hits: np.ndarray, i: int, j: int) -> float:
    """Distance between the hits of rays ``i`` and ``j`` [m]."""
    return math.hypot(hits[i, 0] - hits[j, 0], hits[i, 1] - hits[j, 1])


@kernel
def _turn(hits: np.ndarray, first_break: int, s: int) -> float:
    """Sine of the turn of the chain of hits at ray ``s`` (counted after ``first_break``).

    Positive where the chain, in the order of the rays, turns away from the robot (a
    concave vertex), negative where it bulges toward it, as a round object does [-].
    """
    n = len(hits)
    a, b, c = ((first_break + s) % n, (first_break + 1 + s) % n,
               (first_break + 2 + s) % n)
    ux, uy = hits[b, 0] - hits[a, 0], hits[b, 1] - hits[a, 1]
    vx, vy = hits[c, 0] - hits[b, 0], hits[c, 1] - hits[b, 1]
    size = math.hypot(ux, uy) * math.hypot(vx, vy)
    return (ux * vy - uy * vx) / size if size > 0.0 else 0.0


@kernel
def _emit(hits: np.ndarray, ranges: np.ndarray, origin: tuple[float, float],
          settings: TrackSettings, first_break: int, k: int, last: int, cuts: tuple[bool, bool],
          count: int, out: Segments) -> int:
    """Add the segment of rays ``k`` to ``last`` (counted after ``first_break``) if trackable.

    ``origin`` is the scan's (x, y) [m]; ``cuts`` says whether the segment was cut from a
    longer one before and after it. Across a cut, the ray must not be nearer by ``track_gap``
    [m] (the segment then stands behind the other); elsewhere the ray beside its end must
    reach ``track_gap`` farther. The segment goes into row ``count`` of ``out``'s buffers;
    returns the segments' new count.
    """
    x, y = origin
    cut_before, cut_after = cuts
    centres, radii, noise, of_ray = out
    n = len(ranges)
    a, b = (first_break + 1 + k) % n, (first_break + 1 + last) % n
    length = _step(hits, a, b)
    before, after = (a - 1) % n, (b + 1) % n
    # With ``track_hold``, a segment the edge of a scan that does not close a ring cuts is
    # kept, its noise negative (:data:`EDGE_MARK`): only its circle may measure a mover.
    first_edge = not settings.circular and a == 0 and not cut_before
    last_edge = not settings.circular and b == n - 1 and not cut_after
    edge = settings.hold > 0.0 and (first_edge or last_edge)
    if cut_before:
        ahead = ranges[a] <= ranges[before] + settings.gap
    else:
        ahead = edge if first_edge else _farther(ranges, before, a, settings)
    if cut_after:
        ahead = ahead and ranges[b] <= ranges[after] + settings.gap
    else:
        ahead = ahead and (edge if last_edge else _farther(ranges, after, b, settings))
    if length > settings.extent or not ahead:
        return count
    mx, my, m = 0.0, 0.0, 0
    for s in range(k, last + 1):
        r = (first_break + 1 + s) % n
        mx += hits[r, 0]
        my += hits[r, 1]
        of_ray[r] = count
        m += 1
    mx, my = mx / m, my / m
    radius = max(0.5 * length, settings.radius)
    distance = max(math.hypot(mx - x, my - y), 1e-9)
    centres[count, 0] = mx + radius * (mx - x) / distance
    centres[count, 1] = my + radius * (my - y) / distance
    radii[count] = radius
    arc = settings.spacing * distance
    noise[count] = max(settings.noise, 0.5 * arc / math.sqrt(m)) * (EDGE_MARK if edge else 1.0)
    return count + 1


@kernel
def scan_segments(hits: np.ndarray, ranges: np.ndarray, x: float, y: float,
                  settings: TrackSettings) -> Segments:
    """The trackable segments of one scan seen from ``(x, y)`` [m].

    Args:
        hits: Hit points by bearing, NaN where free, (N, 2) [m].
        ranges: Ranges by bearing, inf where free, (N,) [m].
        x: The scan's origin, x [m].
        y: The scan's origin, y [m].
        settings: The tracker's settings.
    """
    n = len(ranges)
    of_ray = np.full(n, -1, dtype=np.int64)
    centres, radii, noise = np.empty((n, 2)), np.empty(n), np.empty(n)
    out = Segments(centres, radii, noise, of_ray)
    if n == 0:
        return out
    joined = np.zeros(n, dtype=np.bool_)  # ray i joins ray i + 1
    first_break = -1
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        if (math.isfinite(ranges[i]) and math.isfinite(ranges[j])
                and (settings.circular or j != 0)):
            gap = math.hypot(hits[i, 0] - hits[j, 0], hits[i, 1] - hits[j, 1])
            allowed = max(settings.gap, settings.gap_factor * settings.spacing
                          * max(ranges[i], ranges[j]))
            joined[i] = gap <= allowed
        if not joined[i] and first_break < 0:
            first_break = i
    if first_break < 0:
        return Segments(centres[:0], radii[:0], noise[:0], of_ray)  # one closed ring: walls
    count = 0
    k = 0
    while k < n:
        ray = (first_break + 1 + k) % n
        if not math.isfinite(ranges[ray]):
            k += 1
            continue
        last = k
        while last + 1 < n and joined[(first_break + 1 + last) % n]:
            last += 1
        start = k
        if settings.split:
            # Cut where the chain of hits turns away from the robot: two objects side by
            # side, or one partly behind the other, seen as one.
            bend = max(SPLIT_TURN, 2.0 * math.sin(settings.spacing))
            for s in range(k + 1, last):
                if _turn(hits, first_break, s) <= bend:
                    continue
                before = s - 2 >= start and _turn(hits, first_break, s - 1) < 0.0
                after = s + 2 <= last and _turn(hits, first_break, s + 1) < 0.0
                if before != after:  # the vertex goes with the side it is convex with
                    cut = s + 1 if before else s
                else:  # or with its nearer neighbour
                    r = (first_break + 1 + s) % n
                    cut = s + 1 if _step(hits, r, (r - 1) % n) < _step(hits, r, (r + 1) % n) \
                        else s
                if cut > start:
                    count = _emit(hits, ranges, (x, y), settings, first_break, start,
                                  cut - 1, (start > k, True), count, out)
                    start = cut
        count = _emit(hits, ranges, (x, y), settings, first_break, start, last,
                      (start > k, False), count, out)
        k = last + 1
    return Segments(centres[:count], radii[:count], noise[:count], of_ray)
