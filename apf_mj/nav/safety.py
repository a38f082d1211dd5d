"""The safety layer: a command never drives the outline into anything sensed or mapped.

Kernels over many runs at once. It sits under every method, after the method's own twist and
before the wheel limits. For each run it takes the commanded twist ``(v, omega)`` and the motion
the robot would make if it kept that twist for one control period and then braked both wheels
proportionally at the deceleration it can count on: an arc (a turn in place when ``v = 0``). The
outline is placed at poses along that arc; the first pose at which it would come closer than
``safety_margin`` to a sensed or mapped point ends the free part of the arc. Within the margin,
a motion may go on as long as each point comes no closer than the robot is to the nearest point
of that point's surface, the points near it (:data:`SURFACE`): it slides along a wall, never
into it, and being near one thing lets nothing else come as near. The twist is then scaled,
curvature kept, so that its whole stopping motion fits in the free part. If it has to slow to
a crawl, a turn in place is offered instead, as far as turning is free.

The points a rectangle is kept from are filled between the hits of one wall
(:mod:`apf_mj.nav.wall_fill`).

After the wheel limits, :func:`safe_wheels` checks the motion of the wheel command the robot
will really get; where it is not free, the robot brakes along the arc it is on, which the
previous update checked. Each update the robot is thus always able to stop short of every point
it knows, and the invariant carries over from update to update (the margin and the reserve
between ``safety_brake`` and the wheels' full deceleration pay for the servo's lag).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.nav.jit import kernel
from apf_mj.nav.params import check_numbers
from apf_mj.nav.stacking import stack_type, take

if TYPE_CHECKING:
    from apf_mj.nav.controller import SteerSettings

SAMPLES = 24
"""Poses checked along each run's stopping motion."""


@dataclass(frozen=True)
class SafetyParams:
    """Settings of the safety layer.

    Attributes:
        safety: 1 applies the layer, 0 switches it off (for measuring what it buys) [-].
        safety_brake: Fraction of the wheels' largest deceleration the layer counts on [-].
        safety_margin: Room kept between the outline and any known point [m].
        safety_floor: Within this of a known point, no motion may bring the outline any closer
            to anything; within ``safety_margin``, a motion may come closer by at most 1 mm per
            check (it slides along a wall) [m].
        safety_crawl: Below this fraction of the command's speed, a turn in place is offered
            instead of the scaled arc [-].
        safety_creep: A rectangle that can neither go its way nor turn in place (a corner
            would swing into something) creeps straight on at this speed, where that is free,
            until it can turn; 0 stops it instead [m/s].
        safety_band: How far a reading may lie from the surface it stands for: 0 for exact
            readings. Above 0, within ``safety_margin`` a point may come no closer than the
            nearest point plus this band (or than itself, if nearer), and the points that
            overlap the outline (noise, or a disc of slack) are left out of the nearest. A
            method that measures its readings' noise raises it to what they show
            (:mod:`apf_mj.nav.roughness`) [m].
    """

    safety: int = 1
    safety_brake: float = 0.6
    safety_margin: float = 0.04
    safety_floor: float = 0.02
    safety_crawl: float = 0.2
    safety_creep: float = 0.15
    safety_band: float = 0.0

    def __post_init__(self) -> None:
        check_numbers(self, non_negative=("safety", "safety_floor", "safety_crawl",
                                          "safety_creep", "safety_band"))
        if self.safety not in (0, 1):
            raise ParameterError(f"parameter safety must be 0 or 1, got {self.safety}")
        if not self.safety_brake <= 1.0:
            raise ParameterError(
                f"parameter safety_brake must be at most 1, got {self.safety_brake}")
        if self.safety_floor > self.safety_margin:
            raise ParameterError("parameter safety_floor must not exceed safety_margin")


def known_points_of(known: np.ndarray, slack: np.ndarray | None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Points (K, 2) [m] and their radii (K,) [m], zeros if not given, as the kernels take them."""
    points = np.ascontiguousarray(known, dtype=float).reshape(-1, 2)
    radii = np.zeros(len(points)) if slack is None else np.ascontiguousarray(slack, dtype=float)
    return points, radii


SURFACE = 0.2
"""Within the margin, a point may come as near as the nearest point of its surface: the points
whose discs lie at most this far from its own [m], and as far again as the motion checked
reaches. Sliding along a wall, the wall's next points come as near as the one the robot slides
by; a mover's predicted disc behind does not let a wall ahead come as near."""


SafetyStack = stack_type(SafetyParams)
""":class:`SafetyParams` stacked over robots: the row type of their stack."""


@kernel
def _outline_clearance(x: float, y: float, c: float, s: float, outline: Any) -> float:
    """Signed clearance [m] of the outline, turned by cosine ``c``, sine ``s``, from x, y.

    Inside, it is minus the depth to the nearest side, so that a motion carrying the outline
    deeper over a point (a noisy reading, a disc of slack) brings that point closer.
    """
    half_length, half_width, rectangle = outline
    if not rectangle:
        return np.sqrt(x * x + y * y) - half_length
    u = abs(c * x + s * y) - half_length
    w = abs(-s * x + c * y) - half_width
    if u <= 0.0 and w <= 0.0:
        return max(u, w)
    u, w = max(u, 0.0), max(w, 0.0)
    return np.sqrt(u * u + w * w)


@kernel
def _surface_nearest(i: int, members: np.ndarray, px: np.ndarray, py: np.ndarray,
                     now: np.ndarray, slack: np.ndarray, band: float, reach: float) -> float:
    """The least clearance ``now`` [m] of point ``i``'s surface, itself included.

    Its surface is the points of ``members`` (indices of its run's points) whose discs lie
    within ``reach`` [m] of its own. The other points that overlap the outline (a disc of
    slack over it, or noise) do not count: a disc that stands for what may lie behind the
    rays must not let the wall beside it come as near. With a ``band`` [m], the point itself
    does not count either where it overlaps (``inf`` if none does).
    """
    near = now[i] if band <= 0.0 or now[i] > 0.0 else np.inf
    for j in members:
        if now[j] >= near or now[j] <= 0.0:
            continue
        if math.hypot(px[j] - px[i], py[j] - py[i]) - slack[i] - slack[j] <= reach:
            near = now[j]
    return near


@kernel
def _free_fraction(px: np.ndarray, py: np.ndarray, owner: np.ndarray, runs: int,
                   s_need: np.ndarray, th_need: np.ndarray, safety: Any, outline: Any,
                   slack: np.ndarray) -> np.ndarray:
    """The fraction of each run's stopping motion that is free, shape (B,) in [0, 1].

    Args:
        px: Body-frame x of the known points, shape (K,) [m].
        py: Body-frame y, shape (K,) [m].
        owner: Run of each point, shape (K,).
        runs: Number of runs ``B``.
        s_need: Signed arc length of each run's stopping motion, shape (B,) [m].
        th_need: Signed turn of each run's stopping motion, shape (B,) [rad].
        safety: The runs' :data:`SafetyStack` (the margin and the floor).
        outline: The robots' :class:`~apf_mj.nav.perception.Outline`.
        slack: Radius of each point, shape (K,) [m]: a point stands for a disc around it.
    """
    samples = SAMPLES
    free = np.ones(runs)
    # No point of the outline moves farther than this over a run's whole motion: the centre
    # by at most the arc, a corner about it by at most the circumscribed radius times the turn.
    moves = np.empty(runs)
    for b in range(runs):
        moves[b] = abs(s_need[b]) + _circumscribed(outline) * abs(th_need[b])
    # Each point's clearance now, and the points each run's motion could bring within the
    # margin (its gap below), grouped by run: only those can be the nearest of a surface
    # whose point the motion could bring in.
    now, gaps = np.empty(len(px)), np.empty(len(px))
    starts = np.zeros(runs + 1, dtype=np.int64)
    for i in range(len(px)):
        b = owner[i]
        now[i] = _outline_clearance(px[i], py[i], 1.0, 0.0, outline) - slack[i]
        gaps[i] = now[i] - max(safety[b].safety_floor, safety[b].safety_margin) - 1e-9
        if gaps[i] <= moves[b]:
            starts[b + 1] += 1
    starts = np.cumsum(starts)
    members, filled = np.empty(starts[-1], dtype=np.int64), starts[:-1].copy()
    for i in range(len(px)):
        b = owner[i]
        if gaps[i] <= moves[b]:
            members[filled[b]] = i
            filled[b] += 1
    # The poses along each run's motion: shift (cx, cy) and turn (ct, st) at each sample.
    cx, cy = np.empty((runs, samples)), np.empty((runs, samples))
    ct, st = np.empty((runs, samples)), np.empty((runs, samples))
    for b in range(runs):
        for k in range(samples):
            u = (k + 1) / samples
            s, th = s_need[b] * u, th_need[b] * u
            if abs(th) < 1e-6:
                sinc, cosc = 1.0 - th * th / 6.0, th / 2.0
            else:
                sinc, cosc = np.sin(th) / th, (1.0 - np.cos(th)) / th
            cx[b, k], cy[b, k] = s * sinc, s * cosc
            ct[b, k], st[b, k] = np.cos(th), np.sin(th)
    for i in range(len(px)):
        b = owner[i]
        # Nothing of the outline moves farther than the share u of ``moves`` by the pose at u
        # along the motion, so the point can break neither bound before u = gap / moves:
        # the samples before are skipped, and all of them if that is past the end.
        gap = gaps[i]
        if gap > moves[b]:
            continue
        start = 0
        if gap > 0.0 and moves[b] > 0.0:
            start = max(int(samples * gap / moves[b]) - 1, 0)
        first = samples
        # Within the margin, a motion may still go on as long as the point comes no closer
        # than the robot already is to the nearest point of the point's own surface: it
        # slides along a wall, never into it. Under the floor, nothing may come any closer.
        # With noisy readings the nearest is itself noisy, a reading too near by chance
        # would let every other point come as near: a point may then come no nearer than
        # the nearest and the band, or than itself if it is nearer still.
        near = _surface_nearest(i, members[starts[b]:starts[b + 1]], px, py, now, slack,
                                safety[b].safety_band, SURFACE + moves[b])
        bar = near
        if safety[b].safety_band > 0.0:
            bar = min(now[i], near + safety[b].safety_band)
        for k in range(start, samples):
            later = _outline_clearance(px[i] - cx[b, k], py[i] - cy[b, k], ct[b, k], st[b, k],
                                       outline) - slack[i]
            if ((later < safety[b].safety_floor and later < bar)
                    or (later < safety[b].safety_margin and later < bar - 1e-3)):
                first = k
                break
        free[b] = min(free[b], first / samples)
    return free


@kernel
def _scale_for(fraction: float, dt: float, stop_time: float) -> float:
    """The factor ``f`` on a twist whose stopping motion is ``fraction`` of the full one's.

    The motion of a twist scaled by ``f`` is ``f dt + f^2 T / 2`` in units of the full twist's
    speed, with ``T`` [s] the full twist's stopping time.
    """
    if stop_time > 0:
        full = dt + 0.5 * stop_time
        f = (-dt + np.sqrt(dt * dt + 2.0 * stop_time * fraction * full)) / stop_time
    else:
        f = fraction
    return min(max(f, 0.0), 1.0)


@kernel
def _body_points(points: np.ndarray, owner: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                 reach: np.ndarray, safety: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The points within ``reach`` (B,) [m] of a run whose layer is on: (x, y) [m], runs, index."""
    near = np.zeros(len(points), dtype=np.bool_)
    for i in range(len(points)):
        b = owner[i]
        near[i] = (abs(points[i, 0] - position[b, 0]) <= reach[b]
                   and abs(points[i, 1] - position[b, 1]) <= reach[b] and safety[b].safety > 0)
    index = np.flatnonzero(near)
    close = owner[index]
    px, py = np.empty(len(index)), np.empty(len(index))
    for j in range(len(index)):
        i, b = index[j], close[j]
        ox, oy = points[i, 0] - position[b, 0], points[i, 1] - position[b, 1]
        c, s = np.cos(yaw[b]), np.sin(yaw[b])
        px[j] = c * ox + s * oy
        py[j] = -s * ox + c * oy
    return px, py, close, index


@kernel
def safe_twists(v: np.ndarray, omega: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                points: np.ndarray, owner: np.ndarray, slack: np.ndarray, outline: Any,
                drive: Any, safety: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The commanded twists of ``B`` robots, held to what they can stop from in time.

    Args:
        v: Commanded forward speeds, shape (B,) [m/s].
        omega: Commanded yaw rates, shape (B,) [rad/s].
        position: Robot centres, shape (B, 2) [m].
        yaw: Headings, shape (B,) [rad].
        points: Known obstacle points of every robot (hits, mapped cells), shape (K, 2) [m].
        owner: Robot index of each point, shape (K,).
        slack: Radius of each point, shape (K,) [m]: a point stands for a disc around it.
        outline: The robots' :class:`~apf_mj.nav.perception.Outline`.
        drive: The robots' :data:`~apf_mj.nav.drive.DriveStack`.
        safety: The robots' :data:`SafetyStack`.
        dt: Control period: how long a command lasts before the next can brake [s].

    Returns:
        Safe forward speeds [m/s] and yaw rates [rad/s], shape (B,).
    """
    runs = len(v)
    decel, spin_decel = np.empty(runs), np.empty(runs)
    stop_time, s_need, th_need = np.empty(runs), np.empty(runs), np.empty(runs)
    for b in range(runs):
        decel[b] = safety[b].safety_brake * drive[b].max_wheel_accel * drive[b].wheel_radius
        spin_decel[b] = decel[b] / (0.5 * drive[b].track_width)
        # Both wheels brake in proportion, so the twist stops in the longer of the two times.
        stop_time[b] = max(abs(v[b]) / decel[b], abs(omega[b]) / spin_decel[b])
        lasting = dt + 0.5 * stop_time[b]
        s_need[b], th_need[b] = v[b] * lasting, omega[b] * lasting
    widest = slack.max() if len(slack) else 0.0
    reach = np.empty(runs)
    for b in range(runs):
        reach[b] = abs(s_need[b]) + _circumscribed(outline) + safety[b].safety_margin + \
            widest + 0.05
    px, py, close, index = _body_points(points, owner, position, yaw, reach, safety)
    if len(px) == 0:
        return v.copy(), omega.copy()
    near_slack = slack[index]
    free = _free_fraction(px, py, close, runs, s_need, th_need, safety, outline, near_slack)
    out_v, out_omega = np.empty(runs), np.empty(runs)
    scale = np.empty(runs)
    crawl = False
    for b in range(runs):
        scale[b] = 1.0 if free[b] >= 1.0 else _scale_for(free[b], dt, stop_time[b])
        out_v[b], out_omega[b] = v[b] * scale[b], omega[b] * scale[b]
        crawl = crawl or (scale[b] < safety[b].safety_crawl and omega[b] != 0.0)
    if crawl:
        # A turn in place at the commanded rate, as far as turning is free.
        spin_time = np.abs(omega) / spin_decel
        spin_free = _free_fraction(px, py, close, runs, np.zeros(runs),
                                   omega * (dt + 0.5 * spin_time), safety, outline, near_slack)
        wedged = np.zeros(runs, dtype=np.bool_)
        for b in range(runs):
            if not (scale[b] < safety[b].safety_crawl and omega[b] != 0.0):
                continue
            spin = 1.0 if spin_free[b] >= 1.0 else _scale_for(spin_free[b], dt, spin_time[b])
            if spin > scale[b]:
                out_v[b], out_omega[b] = 0.0, omega[b] * spin
                scale[b] = spin
            wedged[b] = scale[b] < safety[b].safety_crawl and safety[b].safety_creep > 0
        if outline[2] and wedged.any():
            # A rectangle wedged by a corner can neither go its way nor turn: it creeps
            # straight on (back if it was backing), as far as that is free, until it can turn.
            ahead = np.empty(runs)
            for b in range(runs):
                ahead[b] = (-1.0 if v[b] < 0.0 else 1.0) * safety[b].safety_creep
            creep_time = np.abs(ahead) / decel
            creep_free = _free_fraction(px, py, close, runs, ahead * (dt + 0.5 * creep_time),
                                        np.zeros(runs), safety, outline, near_slack)
            for b in range(runs):
                if not wedged[b]:
                    continue
                straight = 1.0 if creep_free[b] >= 1.0 else _scale_for(creep_free[b], dt,
                                                                        creep_time[b])
                if straight * abs(ahead[b]) > abs(out_v[b]) + 1e-9:
                    out_v[b], out_omega[b] = ahead[b] * straight, 0.0
    return out_v, out_omega


def safe_candidates(v: np.ndarray, omega: np.ndarray, position: np.ndarray, yaws: np.ndarray,
                    points: np.ndarray, radii: np.ndarray, settings: SteerSettings, dt: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`safe_twists` of ``C`` twists one robot might take from ``position`` (2,) [m].

    Candidate ``c`` is ``v[c]`` [m/s] and ``omega[c]`` [rad/s] at heading ``yaws[c]`` [rad],
    each checked against all of the robot's ``points`` (K, 2) [m] of ``radii`` (K,) [m],
    with the robot's steering ``settings``; ``dt`` [s] is the control period.
    """
    n = len(v)
    one = np.zeros(n, dtype=np.intp)
    return safe_twists(np.ascontiguousarray(v, dtype=float),
                       np.ascontiguousarray(omega, dtype=float),
                       np.repeat(np.asarray(position, dtype=float).reshape(1, 2), n, axis=0),
                       np.ascontiguousarray(yaws, dtype=float), np.tile(points, (n, 1)),
                       np.repeat(np.arange(n, dtype=np.intp), len(points)),
                       np.tile(radii, n), settings.outline, take(settings.drive, one),
                       take(settings.safety, one), float(dt))


@kernel
def safe_wheels(wheels: np.ndarray, previous: np.ndarray, position: np.ndarray,
                yaw: np.ndarray, points: np.ndarray, owner: np.ndarray, slack: np.ndarray,
                outline: Any, drive: Any, safety: Any, dt: float) -> np.ndarray:
    """The final check, on the wheel command the robots will really get, shape (B, 2) [rad/s].

    The wheel limits may turn a safe twist into a different motion (a wheel that cannot slow
    down fast enough bends the arc). Where the motion of ``wheels`` is not wholly free, the
    robot brakes instead, both wheels at their full deceleration, along the arc it is already
    on: the stopping motion of the previous command, which was checked an update ago.

    Args:
        wheels: The limited wheel command, shape (B, 2) [rad/s].
        previous: The previous command, shape (B, 2) [rad/s].
        position: Robot centres, shape (B, 2) [m].
        yaw: Headings, shape (B,) [rad].
        points: Known obstacle points of every robot, shape (K, 2) [m].
        owner: Robot index of each point, shape (K,).
        slack: Radius of each point, shape (K,) [m].
        outline: The robots' :class:`~apf_mj.nav.perception.Outline`.
        drive: The robots' :data:`~apf_mj.nav.drive.DriveStack`.
        safety: The robots' :data:`SafetyStack`.
        dt: Control period [s].
    """
    runs = len(wheels)
    widest = slack.max() if len(slack) else 0.0
    s_need, th_need, reach = np.empty(runs), np.empty(runs), np.empty(runs)
    for b in range(runs):
        r, track = drive[b].wheel_radius, drive[b].track_width
        v = 0.5 * r * (wheels[b, 0] + wheels[b, 1])
        omega = r * (wheels[b, 1] - wheels[b, 0]) / track
        decel = safety[b].safety_brake * drive[b].max_wheel_accel * r
        spin_decel = decel / (0.5 * track)
        lasting = dt + 0.5 * max(abs(v) / decel, abs(omega) / spin_decel)
        s_need[b], th_need[b] = v * lasting, omega * lasting
        reach[b] = abs(v) * lasting + _circumscribed(outline) + safety[b].safety_margin + \
            widest + 0.05
    out = wheels.copy()
    px, py, close, index = _body_points(points, owner, position, yaw, reach, safety)
    if len(px) == 0:
        return out
    free = _free_fraction(px, py, close, runs, s_need, th_need, safety, outline, slack[index])
    for b in range(runs):
        if free[b] < 1.0 and safety[b].safety > 0:
            # Brake along the arc the robot is on, both wheels at their full deceleration.
            step = drive[b].max_wheel_accel * dt
            peak = max(abs(previous[b, 0]), abs(previous[b, 1]))
            keep = 1.0 - step / peak if peak > step else 0.0
            out[b, 0], out[b, 1] = previous[b, 0] * keep, previous[b, 1] * keep
    return out


@kernel
def _circumscribed(outline: Any) -> float:
    """The radius of the circle round the outline [m]."""
    half_length, half_width, rectangle = outline
    return math.hypot(half_length, half_width) if rectangle else half_length


@kernel
def predicted_discs(centres: np.ndarray, velocities: np.ndarray, radii: np.ndarray,
                    horizon: float, slowest: float) -> tuple[np.ndarray, np.ndarray]:
    """Where each mover will be over ``horizon`` [s] at constant velocity, as discs.

    The safety layer keeps the robot's stopping motion clear of each disc as of a point it
    knows, so a robot whose stopping motion would cross a mover's way within the horizon
    stops or turns short of it: it yields. The discs lie at most half a radius apart along
    each way, from where the mover is now; a mover slower than ``slowest`` [m/s] is one disc
    where it stands.

    Args:
        centres: The movers' centres, (M, 2) [m].
        velocities: Their velocities, (M, 2) [m/s].
        radii: Their radii, (M,) [m].
        horizon: How far ahead to predict [s].
        slowest: Speed below which a mover is taken to stand [m/s].

    Returns:
        The discs' centres (K, 2) [m] and radii (K,) [m].
    """
    counts = np.ones(len(radii), dtype=np.int64)
    for i in range(len(radii)):
        speed = math.hypot(velocities[i, 0], velocities[i, 1])
        if speed >= slowest and horizon > 0:
            counts[i] = int(math.ceil(speed * horizon / (0.5 * max(radii[i], 1e-3)))) + 1
    points, slack = np.empty((counts.sum(), 2)), np.empty(counts.sum())
    k = 0
    for i in range(len(radii)):
        for j in range(counts[i]):
            t = horizon * j / (counts[i] - 1) if counts[i] > 1 else 0.0
            points[k, 0] = centres[i, 0] + velocities[i, 0] * t
            points[k, 1] = centres[i, 1] + velocities[i, 1] * t
            slack[k] = radii[i]
            k += 1
    return points, slack
