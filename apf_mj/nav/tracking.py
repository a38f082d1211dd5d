"""Tracking what moves: a scan's hits grouped into objects, each followed from scan to scan.

The robot knows only its rays. Each scan is cut into segments
(:func:`~apf_mj.nav.segments.scan_segments`):
neighbouring hits join while they lie within ``max(track_gap, track_gap_factor * spacing *
range)`` of each other, a tighter rule than the field's grouping, so that a person beside a
wall is a segment of their own where the rays are dense enough. A segment longer than
``track_extent`` is a wall and is not tracked. Each tracked segment stands for a disc: its
radius half the segment's length (at least ``track_radius``), its centre that far behind the
segment's middle, seen from the robot.

:func:`track_step` then follows the discs: each track's centre is predicted at constant
velocity, segments are paired with tracks nearest first within a gate, each pair updates its
track's constant-velocity Kalman filter (one per axis, the measurement's noise growing with
the gap between rays at its range), an unpaired segment starts a track, and a track unseen for
``track_memory`` is dropped.

A track is a *mover* once the scan sees through where it was, or an earlier scan saw through
where it is now: some ray passes within its radius (or half the gap between rays there, if
more) of the other centre and reaches beyond it, and its centre has moved since by more than
its radius. The first catches a mover that walks away or across; the second one that walks
toward the robot, which hides where it was but stands where the rays passed before. A static
post or wall never passes either test, however its estimated centre wanders as the robot's
view of it changes, since the rays toward a point behind a surface end on the surface. Only
movers reach the field's moving repulsion, the safety layer's prediction and the escape's map
mask (:mod:`apf_mj.nav.moving`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from apf_mj.nav.circle_fit import circle_fits
from apf_mj.nav.jit import kernel
from apf_mj.nav.segments import Segments, TrackSettings, scan_segments, settings_of
from apf_mj.nav.track_params import RayLayout, TrackParams

__all__ = ["CAPACITY", "Movers", "RayLayout", "Segments", "TrackParams", "TrackSettings",
           "TrackState", "Tracker", "new_state", "no_movers", "scan_segments", "settings_of",
           "track_step"]

CAPACITY = 64
"""Tracks followed at once at most; a segment finding no free slot is not tracked."""

FOLLOW = math.cos(math.radians(45.0))
"""With ``track_follow``, a track's way since its last piece of evidence must lie within 45
degrees of its velocity to count as the next one (the cosine) [-]."""

EDGE = 3
"""A track born within this many rays of the edge of a scan that does not close a ring came
out of its blind arc (``track_blind``) [-]."""


class TrackState(NamedTuple):
    """The tracks, :data:`CAPACITY` slots of arrays changed in place by :func:`track_step`.

    Attributes:
        alive: Whether each slot holds a track, (T,) bool.
        centre: Filtered centre, (T, 2) [m].
        velocity: Filtered velocity, (T, 2) [m/s].
        cov: The filter's covariance of position and velocity along each axis (the same for
            both): ``[p p, p v, v v]``, (T, 3) [m^2, m^2/s, m^2/s^2].
        radius: Disc radius, (T,) [m].
        ref: An earlier centre, tested for being seen through, (T, 2) [m].
        ref_pose: The robot's pose (x [m], y [m], yaw [rad]) at the scan in which the track
            was at ``ref``, (T, 3).
        ref_ranges: That scan's ranges, (T, N) [m]: tested for having seen through where
            the track is now.
        seen: Scans the track was seen in, (T,).
        unseen: Time since it was last seen, (T,) [s].
        mover: Whether the scan has seen through where it was, (T,) bool.
        evidence: How many times it has, (T,).
        ident: Each track's number, (T,); ``ident[-1]`` of a spare row counts them.
    """

    alive: np.ndarray
    centre: np.ndarray
    velocity: np.ndarray
    cov: np.ndarray
    radius: np.ndarray
    ref: np.ndarray
    ref_pose: np.ndarray
    ref_ranges: np.ndarray
    seen: np.ndarray
    unseen: np.ndarray
    mover: np.ndarray
    evidence: np.ndarray
    ident: np.ndarray


def new_state(rays: int = 0) -> TrackState:
    """No tracks, for scans of ``rays`` rays."""
    t = CAPACITY
    return TrackState(np.zeros(t, dtype=np.bool_), np.zeros((t, 2)), np.zeros((t, 2)),
                      np.zeros((t, 3)), np.zeros(t), np.zeros((t, 2)), np.zeros((t, 3)),
                      np.full((t, rays), np.inf),
                      np.zeros(t, dtype=np.int64), np.zeros(t), np.zeros(t, dtype=np.bool_),
                      np.zeros(t, dtype=np.int64), np.zeros(t + 1, dtype=np.int64))


@kernel
def _filter(state: TrackState, t: int, zx: float, zy: float, noise: float, dt: float,
            accel: float) -> None:
    """Predict track ``t`` over ``dt`` [s], then update it with a centre measured at ``zx, zy``."""
    pp, pv, vv = state.cov[t, 0], state.cov[t, 1], state.cov[t, 2]
    q = accel * accel
    pp, pv, vv = (pp + 2.0 * dt * pv + dt * dt * vv + 0.25 * q * dt ** 4,
                  pv + dt * vv + 0.5 * q * dt ** 3, vv + q * dt * dt)
    px = state.centre[t, 0] + dt * state.velocity[t, 0]
    py = state.centre[t, 1] + dt * state.velocity[t, 1]
    innovation = pp + noise * noise
    kp, kv = pp / innovation, pv / innovation
    rx, ry = zx - px, zy - py
    state.centre[t, 0], state.centre[t, 1] = px + kp * rx, py + kp * ry
    state.velocity[t, 0] += kv * rx
    state.velocity[t, 1] += kv * ry
    state.cov[t, 0] = (1.0 - kp) * pp
    state.cov[t, 1] = (1.0 - kp) * pv
    state.cov[t, 2] = vv - kv * pv


@kernel
def _seen_through(cx: float, cy: float, radius: float, x: float, y: float, yaw: float,
                  ranges: np.ndarray, bearings: np.ndarray) -> bool:
    """Whether a ray from ``(x, y)`` [m] passes within ``radius`` of ``(cx, cy)`` and beyond.

    A ray at ``bearings`` [rad] in the robot's frame (heading ``yaw``) passes the point at a
    lateral distance under ``radius`` [m] and reaches farther than ``radius`` past it.
    """
    dx, dy = cx - x, cy - y
    distance = math.hypot(dx, dy)
    if distance <= radius:
        return False
    toward = math.atan2(dy, dx)
    for i in range(len(bearings)):
        off = (yaw + bearings[i] - toward + math.pi) % (2.0 * math.pi) - math.pi
        if abs(off) < 0.5 * math.pi and distance * abs(math.sin(off)) < radius:
            if ranges[i] > distance * math.cos(off) + radius:
                return True
    return False


@kernel
def _keep_scan(state: TrackState, t: int, x: float, y: float, yaw: float,
               ranges: np.ndarray) -> None:
    """Keep the robot's pose and the scan's ranges as track ``t``'s reference scan."""
    state.ref_pose[t, 0], state.ref_pose[t, 1], state.ref_pose[t, 2] = x, y, yaw
    if len(state.ref_ranges[t]) == len(ranges):
        state.ref_ranges[t, :] = ranges


@kernel
def _held(state: TrackState, t: int, x: float, y: float, yaw: float, ranges: np.ndarray,
          bearings: np.ndarray, settings: TrackSettings) -> bool:
    """Whether lost mover ``t`` is kept (``track_hold``): no ray sees through where it is now.

    Where its velocity has taken it since it was last seen, within its radius, no ray of this
    scan from the robot at ``(x, y)`` [m], heading ``yaw`` [rad], reaches beyond it: it may
    be in the blind arc, or beside a wall its segment has merged with.
    """
    if not (state.mover[t] and state.unseen[t] <= settings.hold) or len(bearings) == 0:
        return False
    cx = state.centre[t, 0] + state.unseen[t] * state.velocity[t, 0]
    cy = state.centre[t, 1] + state.unseen[t] * state.velocity[t, 1]
    return not _seen_through(cx, cy, state.radius[t], x, y, yaw, ranges, bearings)


@kernel
def _at_edge(of_ray: np.ndarray, s: int) -> bool:
    """Whether segment ``s`` has a ray within :data:`EDGE` rays of either end of the scan."""
    n = len(of_ray)
    for i in range(min(EDGE, n)):
        if of_ray[i] == s or of_ray[n - 1 - i] == s:
            return True
    return False


@kernel
def _measures(noise: float, edge_ok: bool) -> bool:
    """Whether a segment of ``noise`` [m] may measure a track.

    A segment cut by the scan's edge has its noise negative: only its circle (a finite noise)
    measures, and only where ``edge_ok`` (a mover's track, or ``track_edge``).
    """
    return not noise < 0.0 or (edge_ok and math.isfinite(noise))


@kernel
def track_step(state: TrackState, segments: Segments, dt: float, x: float, y: float,
               yaw: float, ranges: np.ndarray, bearings: np.ndarray,
               settings: TrackSettings) -> np.ndarray:
    """One scan's update of the tracks, in place; the track of each segment, -1 if none (S,).

    Args:
        state: The tracks.
        segments: This scan's (:func:`scan_segments`).
        dt: Time since the previous scan [s].
        x: The robot's centre, x [m].
        y: The robot's centre, y [m].
        yaw: Its heading [rad].
        ranges: This scan's ranges by bearing, (N,) [m].
        bearings: The rays' bearings in the robot's frame, (N,) [rad]; empty: no movers are
            told by seeing through (every confirmed track then counts).
        settings: The tracker's settings.
    """
    slots = len(state.alive)
    count = len(segments.radii)
    owner = np.full(count, -1, dtype=np.int64)
    taken = np.zeros(slots, dtype=np.bool_)
    # Pairs nearest first, each predicted centre within the gate of its segment.
    gaps = np.empty(slots * count)
    pair_t, pair_s = np.empty(slots * count, dtype=np.int64), np.empty(slots * count,
                                                                      dtype=np.int64)
    m = 0
    for t in range(slots):
        if not state.alive[t]:
            continue
        ahead = dt + state.unseen[t] if settings.hold > 0.0 else dt
        px = state.centre[t, 0] + ahead * state.velocity[t, 0]
        py = state.centre[t, 1] + ahead * state.velocity[t, 1]
        for s in range(count):
            if not _measures(segments.noise[s], state.mover[t] or settings.edge):
                continue  # cut by the scan's edge: only its circle measures a mover
            d = math.hypot(segments.centres[s, 0] - px, segments.centres[s, 1] - py)
            if d <= settings.gate:
                gaps[m], pair_t[m], pair_s[m] = d, t, s
                m += 1
    for p in np.argsort(gaps[:m], kind="mergesort"):
        t, s = pair_t[p], pair_s[p]
        if taken[t] or owner[s] >= 0:
            continue
        taken[t], owner[s] = True, t
        _filter(state, t, segments.centres[s, 0], segments.centres[s, 1],
                abs(segments.noise[s]), dt + state.unseen[t], settings.accel)
        if segments.noise[s] > 0.0:  # a segment cut by the scan's edge is no measure of it
            state.radius[t] = 0.7 * state.radius[t] + 0.3 * segments.radii[s]
        state.seen[t] += 1
        state.unseen[t] = 0.0
    for t in range(slots):
        if state.alive[t] and not taken[t]:
            state.unseen[t] += dt
            if state.unseen[t] > settings.memory and not _held(state, t, x, y, yaw, ranges,
                                                               bearings, settings):
                state.alive[t] = False
    for s in range(count):
        if owner[s] >= 0 or not _measures(segments.noise[s], settings.edge):
            continue
        for t in range(slots):
            if not state.alive[t]:
                state.alive[t], state.mover[t], state.evidence[t] = True, False, 0
                if settings.blind and not settings.circular and _at_edge(segments.of_ray, s):
                    state.evidence[t] = 1  # come out of the blind arc
                cx, cy = segments.centres[s, 0], segments.centres[s, 1]
                state.centre[t, 0], state.centre[t, 1] = cx, cy
                state.ref[t, 0], state.ref[t, 1] = cx, cy
                _keep_scan(state, t, x, y, yaw, ranges)
                state.velocity[t, 0], state.velocity[t, 1] = 0.0, 0.0
                noise = abs(segments.noise[s])
                state.cov[t, 0], state.cov[t, 1], state.cov[t, 2] = noise * noise, 0.0, 4.0
                state.radius[t] = segments.radii[s]
                state.seen[t], state.unseen[t] = 1, 0.0
                state.ident[t] = state.ident[slots]
                state.ident[slots] += 1
                owner[s] = t
                break
    for t in range(slots):
        if not (state.alive[t] and taken[t] and state.seen[t] >= settings.confirm):
            continue
        if len(bearings) == 0:
            state.mover[t] = True
            continue
        rx, ry, r = state.ref[t, 0], state.ref[t, 1], state.radius[t]
        moved = math.hypot(state.centre[t, 0] - rx, state.centre[t, 1] - ry)
        window = max(r, 0.5 * settings.spacing * math.hypot(rx - x, ry - y))
        speed = math.hypot(state.velocity[t, 0], state.velocity[t, 1])
        cx, cy = state.centre[t, 0], state.centre[t, 1]
        if (settings.follow and state.evidence[t] >= 1 and moved > settings.move
                and speed > settings.speed and (cx - rx) * state.velocity[t, 0]
                + (cy - ry) * state.velocity[t, 1] > FOLLOW * moved * speed):
            # Seen through once, it has gone on the way its velocity says.
            state.evidence[t] += 1
            state.mover[t] = state.evidence[t] >= settings.evidence
            state.ref[t, 0], state.ref[t, 1] = cx, cy
            _keep_scan(state, t, x, y, yaw, ranges)
            continue
        if not (moved > max(r, settings.move) and speed > settings.speed):
            continue
        ox, oy, oyaw = state.ref_pose[t, 0], state.ref_pose[t, 1], state.ref_pose[t, 2]
        entered = (len(state.ref_ranges[t]) == len(bearings) and _seen_through(
            cx, cy, max(r, 0.5 * settings.spacing * math.hypot(cx - ox, cy - oy)), ox, oy,
            oyaw, state.ref_ranges[t], bearings))
        if entered or _seen_through(rx, ry, window, x, y, yaw, ranges, bearings):
            state.evidence[t] += 1
            state.mover[t] = state.evidence[t] >= settings.evidence
            state.ref[t, 0], state.ref[t, 1] = cx, cy
            _keep_scan(state, t, x, y, yaw, ranges)
    return owner



class Movers(NamedTuple):
    """What the tracker tells the methods after a scan: its confirmed movers.

    Attributes:
        centres: Each mover's centre, (M, 2) [m].
        velocities: Each mover's velocity, (M, 2) [m/s].
        radii: Each mover's disc radius, (M,) [m]: its track's, and half the gap between
            rays at its range, where its edges may lie unseen.
        idents: Each mover's track number, (M,).
        rays: Whether each ray of the scan hit a mover, (N,) bool.
    """

    centres: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray
    idents: np.ndarray
    rays: np.ndarray


def no_movers(rays: int = 0) -> Movers:
    """Nothing moving, for a scan of ``rays`` rays."""
    return Movers(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=np.int64),
                  np.zeros(rays, dtype=np.bool_))


@dataclass
class Tracker:
    """The tracks of one robot's scans, one :meth:`update` per scan.

    Attributes:
        params: The tracker's settings.
        bearings: The rays' bearings in the robot's frame, sorted as the scan's (N,) [rad];
            None: not known, and every confirmed track counts as a mover.
        spacing: Angle between neighbouring rays [rad]; from ``bearings`` if not given.
        circular: Whether the rays close a ring.
        segments: The last scan's segments (:func:`scan_segments`).
        owner: The track slot of each of them, -1 if none (S,).
    """

    params: TrackParams
    bearings: np.ndarray | None = None
    spacing: float = 0.0
    circular: bool = True

    def __post_init__(self) -> None:
        """Start with no tracks."""
        if self.bearings is not None:
            self.bearings = np.ascontiguousarray(self.bearings, dtype=float)
            if not self.spacing and len(self.bearings) > 1:
                self.spacing = float(np.median(np.diff(np.sort(self.bearings))))
        self._settings = settings_of(self.params, self.spacing or 2.0 * math.pi / 36,
                                     self.circular)
        self.reset()

    def reset(self) -> None:
        """Forget every track."""
        self.state = new_state(0 if self.bearings is None else len(self.bearings))
        self.movers = no_movers()
        self.segments = Segments(np.zeros((0, 2)), np.zeros(0), np.zeros(0),
                                 np.zeros(0, dtype=np.int64))
        self.owner = np.zeros(0, dtype=np.int64)
        self._fit = np.full(CAPACITY, np.nan)
        self._fit_ident = np.full(CAPACITY, -1, dtype=np.int64)

    def _behind_fit(self, segments: Segments, unfitted: np.ndarray, x: float, y: float,
                    dt: float) -> None:
        """Put each segment without a circle its track's fitted radius behind its middle.

        Where the rays give a segment too few hits for a circle, its centre is taken half
        its length behind its middle, nearer than the circle's centre of the scans before:
        mixed, the track's centre would stand between the two. So where the track nearest
        the segment (within ``track_gate`` [m] of its predicted centre) has a fitted radius
        larger than half the segment, the centre is taken that far behind the middle.
        """
        state = self.state
        known = state.alive & (self._fit_ident == state.ident[:-1]) & np.isfinite(self._fit)
        if not known.any() or not unfitted.any():
            return
        tracks = np.flatnonzero(known)
        predicted = state.centre[tracks] + dt * state.velocity[tracks]
        for s in np.flatnonzero(unfitted):
            centre, radius = segments.centres[s], segments.radii[s]
            gaps = np.hypot(*(predicted - centre[None, :]).T)
            nearest = int(np.argmin(gaps))
            fit = self._fit[tracks[nearest]]
            if gaps[nearest] > self._settings.gate or fit <= radius:
                continue
            away = centre - (x, y)
            away /= max(float(np.hypot(*away)), 1e-9)
            segments.centres[s] = centre + (fit - radius) * away

    def _fitted(self, fits: np.ndarray, owner: np.ndarray) -> None:
        """Smooth into each track's fitted radius its segment's circle's (``track_fit``)."""
        if not self.params.track_fit or not len(owner):
            return
        state = self.state
        for s in np.flatnonzero(owner >= 0):
            t = int(owner[s])
            if self._fit_ident[t] != state.ident[t]:
                self._fit_ident[t], self._fit[t] = state.ident[t], np.nan
            if np.isfinite(fits[s, 2]):
                old = self._fit[t]
                self._fit[t] = 0.7 * old + 0.3 * fits[s, 2] if np.isfinite(old) else fits[s, 2]

    def update(self, position: np.ndarray, yaw: float, hits: np.ndarray, ranges: np.ndarray,
               dt: float) -> Movers:
        """Take one scan from the robot at ``position`` (2,) [m], heading ``yaw`` [rad].

        Args:
            position: The robot's centre (2,) [m].
            yaw: Its heading [rad].
            hits: The scan's hit points by bearing, NaN where free, (N, 2) [m].
            ranges: Its ranges, inf where free, (N,) [m].
            dt: Time since the previous scan [s].
        """
        hits = np.ascontiguousarray(hits, dtype=float).reshape(-1, 2)
        ranges = np.ascontiguousarray(ranges, dtype=float).reshape(-1)
        x, y = float(position[0]), float(position[1])
        segments = scan_segments(hits, ranges, x, y, self._settings)
        fits = np.full((0, 3), np.nan)
        if self.params.track_fit or self.params.track_centre:
            fits = circle_fits(hits, segments.of_ray, len(segments.radii), x, y,
                               0.5 * self._settings.extent)
        edge = segments.noise < 0.0
        if edge.any():
            # Cut by the scan's edge (``track_hold``), a segment's middle is no centre, but
            # the circle through its hits is; without one it pairs with no track.
            circle = edge & np.isfinite(fits[:, 2]) if len(fits) else np.zeros_like(edge)
            segments.centres[circle] = fits[circle, :2] if len(fits) else 0.0
            segments.noise[edge & ~circle] = -np.inf
        if self.params.track_centre:
            # A round object's hits lie on its edge: the circle through them finds its
            # centre where half the segment, with the rays falling short of its edges, does
            # not, and from scan to scan it stays where the object is.
            fitted = np.isfinite(fits[:, 2]) & (fits[:, 2] >= segments.radii)
            segments.centres[fitted] = fits[fitted, :2]
            self._behind_fit(segments, ~fitted, x, y, float(dt))
        bearings = self.bearings if self.bearings is not None and \
            len(self.bearings) == len(ranges) else _NO_BEARINGS
        owner = track_step(self.state, segments, float(dt), x, y, float(yaw), ranges,
                           bearings, self._settings)
        self.segments, self.owner = segments, owner
        state = self.state
        keep = state.alive & state.mover
        index = np.flatnonzero(keep)
        moving_segment = np.zeros(len(owner) + 1, dtype=np.bool_)
        moving_segment[:-1] = (owner >= 0) & keep[np.maximum(owner, 0)]
        rays = moving_segment[segments.of_ray]  # -1 picks the last: False
        self._fitted(fits, owner)
        centres = state.centre[index].copy()
        if self.params.track_coast:
            centres += state.velocity[index] * state.unseen[index, None]
        # The outermost rays that hit a mover fall short of its edges by up to the gap between
        # rays at its range: its radius is taken half that gap larger than the segment's half.
        reach = np.hypot(centres[:, 0] - x, centres[:, 1] - y)
        radii = state.radius[index] + 0.5 * self._settings.spacing * reach
        if self.params.track_fit:
            fit = self._fit[index]
            deeper = np.isfinite(fit) & (fit > state.radius[index])
            away = (centres - position[None, :2]) / np.maximum(reach, 1e-9)[:, None]
            if not self.params.track_centre:  # else the centre is the circle's already
                centres[deeper] += ((fit - state.radius[index])[:, None] * away)[deeper]
            radii = np.where(deeper, np.maximum(radii, fit), radii)
        if self._settings.hold:
            # Where it has gone since the rays lost it is a guess that grows less sure.
            radii = radii + self.params.track_hold_spread * state.unseen[index]
        self.movers = Movers(centres, state.velocity[index].copy(), radii,
                             state.ident[index].copy(), rays)
        return self.movers


_NO_BEARINGS = np.zeros(0)
