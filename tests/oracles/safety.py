"""The safety layer array at a time: the NumPy form of :mod:`apf_mj.nav.safety`'s kernels."""

import math
from typing import Any

import numpy as np

from apf_mj.nav.perception import Outline
from apf_mj.nav.safety import SAMPLES, SURFACE


def _clearances(outline: Outline, x: np.ndarray, y: np.ndarray, c: np.ndarray,
                s: np.ndarray) -> np.ndarray:
    """Signed clearance of the outline from points at body-frame ``x, y`` [m].

    The outline is turned by an angle of cosine ``c`` and sine ``s``; all broadcast together.
    Inside, minus the depth to the nearest side.
    """
    if not outline.rectangle:
        return np.sqrt(x * x + y * y) - outline.half_length
    u = np.abs(c * x + s * y) - outline.half_length
    w = np.abs(-s * x + c * y) - outline.half_width
    inside = np.minimum(np.maximum(u, w), 0.0)
    u, w = np.maximum(u, 0.0), np.maximum(w, 0.0)
    return np.sqrt(u * u + w * w) + inside


def _free_fraction(outline: Outline, px: np.ndarray, py: np.ndarray, owner: np.ndarray,
                   runs: int, s_need: np.ndarray, th_need: np.ndarray, margin: np.ndarray,
                   floor: np.ndarray, slack: np.ndarray | None = None,
                   band: np.ndarray | None = None) -> np.ndarray:
    """The fraction of each run's stopping motion that is free, shape (B,) in [0, 1].

    Args:
        outline: The robots' outline.
        px: Body-frame x of the known points, shape (K,) [m].
        py: Body-frame y, shape (K,) [m].
        owner: Run of each point, shape (K,).
        runs: Number of runs ``B``.
        s_need: Signed arc length of each run's stopping motion, shape (B,) [m].
        th_need: Signed turn of each run's stopping motion, shape (B,) [rad].
        margin: Room to keep, per run (B,) [m].
        floor: Room always kept, per run (B,) [m].
        slack: Radius of each point, shape (K,) [m]: a point stands for a disc around it.
        band: How far a reading may lie from its surface, per run (B,) [m]; 0 if not given.
    """
    band = np.zeros(runs) if band is None else band
    free = np.ones(runs)
    if len(px) == 0:
        return free
    u = np.arange(1, SAMPLES + 1) / SAMPLES  # (S,)
    s = s_need[owner][:, None] * u[None, :]  # (K, S)
    th = th_need[owner][:, None] * u[None, :]
    small = np.abs(th) < 1e-6
    safe_th = np.where(small, 1.0, th)
    # The pose after an arc of length s turning by th, from the start pose, in its frame.
    sinc = np.where(small, 1.0 - th * th / 6.0, np.sin(safe_th) / safe_th)
    cosc = np.where(small, th / 2.0, (1.0 - np.cos(safe_th)) / safe_th)
    cx, cy = s * sinc, s * cosc
    cos_t, sin_t = np.cos(th), np.sin(th)
    now = _clearances(outline, px, py, np.ones_like(px), np.zeros_like(px))  # (K,)
    if slack is not None:
        now = now - slack
    # The nearest of each point's surface: its run's points whose discs lie within SURFACE
    # and the motion's reach of its own, the others over the outline not counted (with a
    # band, the point itself neither where it is over the outline).
    radius = (math.hypot(outline.half_length, outline.half_width) if outline.rectangle
              else outline.half_length)
    reach = SURFACE + np.abs(s_need) + radius * np.abs(th_need)  # (B,)
    radii = np.zeros(len(px)) if slack is None else slack
    apart = (np.hypot(px[:, None] - px[None, :], py[:, None] - py[None, :])
             - radii[:, None] - radii[None, :])  # (K, K)
    itself = np.eye(len(px), dtype=bool) & (band[owner] <= 0.0)[:, None]
    counted = (now > 0.0)[None, :] | itself  # (K, K)
    same = (owner[:, None] == owner[None, :]) & (apart <= reach[owner][:, None]) & counted
    nearest = np.where(same, now[None, :], np.inf).min(axis=1)  # (K,)
    later = _clearances(outline, px[:, None] - cx, py[:, None] - cy, cos_t, sin_t)  # (K, S)
    if slack is not None:
        later = later - slack[:, None]
    m, f = margin[owner][:, None], floor[owner][:, None]
    # Within the margin, a motion may still go on as long as a point comes no closer than
    # the robot already is to the nearest point of its surface: it slides along a wall,
    # never into it. Under the floor, nothing may come any closer; a motion away is always
    # free. With a band, a point comes no nearer than the nearest and the band, or than
    # itself.
    banded = band[owner] > 0.0
    closest = np.where(banded, np.minimum(now, nearest + band[owner]), nearest)[:, None]
    blocked = ((later < f) & (later < closest)) | ((later < m) & (later < closest - 1e-3))
    first = np.where(blocked.any(axis=1), np.argmax(blocked, axis=1), SAMPLES)  # (K,)
    fraction = first / SAMPLES  # the last free sample, as a fraction of the motion
    np.minimum.at(free, owner, fraction)
    return free


def _scale_for(fraction: np.ndarray, dt: float, stop_time: np.ndarray) -> np.ndarray:
    """The factor ``f`` on a twist whose stopping motion is ``fraction`` of the full one's.

    The motion of a twist scaled by ``f`` is ``f dt + f^2 T / 2`` in units of the full twist's
    speed, with ``T`` the full twist's stopping time.
    """
    full = dt + 0.5 * stop_time
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(stop_time > 0,
                     (-dt + np.sqrt(dt * dt + 2.0 * stop_time * fraction * full))
                     / np.where(stop_time > 0, stop_time, 1.0),
                     fraction)
    return np.clip(f, 0.0, 1.0)


def safe_twists(v: np.ndarray, omega: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                points: np.ndarray, owner: np.ndarray, outline: Outline, drive: Any,
                params: Any, dt: float, slack: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """The commanded twists of ``B`` robots, held to what they can stop from in time.

    Args:
        v: Commanded forward speeds, shape (B,) [m/s].
        omega: Commanded yaw rates, shape (B,) [rad/s].
        position: Robot centres, shape (B, 2) [m].
        yaw: Headings, shape (B,) [rad].
        points: Known obstacle points of every robot (hits, mapped cells), shape (K, 2) [m].
        owner: Robot index of each point, shape (K,).
        outline: The robots' outline.
        drive: :class:`~apf_mj.nav.drive.DiffDrive` stacked over the robots.
        params: :class:`SafetyParams` stacked over the robots.
        dt: Control period: how long a command lasts before the next can brake [s].
        slack: Radius of each point, shape (K,) [m]; points (radius 0) if not given.

    Returns:
        Safe forward speeds [m/s] and yaw rates [rad/s], shape (B,).
    """
    runs = len(v)
    on = params["safety"] > 0
    if len(points) == 0 or not on.any():
        return v, omega
    decel = params["safety_brake"] * drive["max_wheel_accel"] * drive["wheel_radius"]  # [m/s^2]
    spin_decel = decel / (0.5 * drive["track_width"])  # [rad/s^2]
    # Both wheels brake in proportion, so the twist stops in the longer of the two times.
    stop_time = np.maximum(np.abs(v) / decel, np.abs(omega) / spin_decel)
    lasting = dt + 0.5 * stop_time
    s_need, th_need = v * lasting, omega * lasting
    circumscribed = math.hypot(outline.half_length, outline.half_width) \
        if outline.rectangle else outline.half_length
    widest = 0.0 if slack is None or len(slack) == 0 else float(slack.max())
    reach = np.abs(s_need) + circumscribed + params["safety_margin"] + widest + 0.05
    px, py, owner, near = _body_points(points, owner, position, yaw, reach, on)
    if len(px) == 0:
        return v, omega
    slack = None if slack is None else slack[near]
    margin, floor = params["safety_margin"], params["safety_floor"]
    free = _free_fraction(outline, px, py, owner, runs, s_need, th_need, margin, floor, slack,
                          params["safety_band"])
    scale = _scale_for(free, dt, stop_time)
    scale = np.where(free >= 1.0, 1.0, scale)
    out_v, out_omega = v * scale, omega * scale
    crawl = (scale < params["safety_crawl"]) & (omega != 0.0)
    if crawl.any():
        # A turn in place at the commanded rate, as far as turning is free.
        spin_time = np.abs(omega) / spin_decel
        spin_free = _free_fraction(outline, px, py, owner, runs, np.zeros(runs),
                                   omega * (dt + 0.5 * spin_time), margin, floor, slack,
                                   params["safety_band"])
        spin = _scale_for(spin_free, dt, spin_time)
        spin = np.where(spin_free >= 1.0, 1.0, spin)
        better = crawl & (spin > scale)
        out_v = np.where(better, 0.0, out_v)
        out_omega = np.where(better, omega * spin, out_omega)
        scale = np.where(better, spin, scale)
    wedged = crawl & (scale < params["safety_crawl"]) & (params["safety_creep"] > 0)
    if outline.rectangle and wedged.any():
        # A rectangle wedged by a corner can neither go its way nor turn: it creeps straight
        # on (back if it was backing), as far as that is free, until it can turn.
        creep = np.where(v < 0.0, -1.0, 1.0) * params["safety_creep"]
        creep_time = np.abs(creep) / decel
        creep_free = _free_fraction(outline, px, py, owner, runs, creep * (dt + 0.5 * creep_time),
                                    np.zeros(runs), margin, floor, slack, params["safety_band"])
        straight = _scale_for(creep_free, dt, creep_time)
        straight = np.where(creep_free >= 1.0, 1.0, straight)
        better = wedged & (straight * np.abs(creep) > np.abs(out_v) + 1e-9)
        out_v = np.where(better, creep * straight, out_v)
        out_omega = np.where(better, 0.0, out_omega)
    return out_v, out_omega


def _body_points(points: np.ndarray, owner: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                 reach: np.ndarray, on: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The points within ``reach`` (per run) of their run: body frame x, y, runs, and a mask."""
    offsets = points - position[owner]
    near = (np.abs(offsets[:, 0]) <= reach[owner]) & (np.abs(offsets[:, 1]) <= reach[owner]) \
        & on[owner]
    offsets, owner = offsets[near], owner[near]
    c, s = np.cos(yaw)[owner], np.sin(yaw)[owner]
    return (c * offsets[:, 0] + s * offsets[:, 1], -s * offsets[:, 0] + c * offsets[:, 1], owner,
            near)


def safe_wheels(wheels: np.ndarray, previous: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                points: np.ndarray, owner: np.ndarray, outline: Outline, drive: Any,
                params: Any, dt: float, slack: np.ndarray | None = None) -> np.ndarray:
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
        outline: The robots' outline.
        drive: :class:`~apf_mj.nav.drive.DiffDrive` stacked over the robots.
        params: :class:`SafetyParams` stacked over the robots.
        dt: Control period [s].
        slack: Radius of each point, shape (K,) [m]; points (radius 0) if not given.
    """
    on = params["safety"] > 0
    if len(points) == 0 or not on.any():
        return wheels
    runs = len(wheels)
    r, track = drive["wheel_radius"], drive["track_width"]
    v = 0.5 * r * (wheels[:, 0] + wheels[:, 1])
    omega = r * (wheels[:, 1] - wheels[:, 0]) / track
    decel = params["safety_brake"] * drive["max_wheel_accel"] * r
    spin_decel = decel / (0.5 * track)
    stop_time = np.maximum(np.abs(v) / decel, np.abs(omega) / spin_decel)
    lasting = dt + 0.5 * stop_time
    circumscribed = math.hypot(outline.half_length, outline.half_width) \
        if outline.rectangle else outline.half_length
    widest = 0.0 if slack is None or len(slack) == 0 else float(slack.max())
    reach = np.abs(v) * lasting + circumscribed + params["safety_margin"] + widest + 0.05
    px, py, near_owner, near = _body_points(points, owner, position, yaw, reach, on)
    free = _free_fraction(outline, px, py, near_owner, runs, v * lasting, omega * lasting,
                          params["safety_margin"], params["safety_floor"],
                          None if slack is None else slack[near], params["safety_band"])
    blocked = (free < 1.0) & on
    if not blocked.any():
        return wheels
    step = drive["max_wheel_accel"] * dt
    peak = np.maximum(np.abs(previous[:, 0]), np.abs(previous[:, 1]))
    with np.errstate(divide="ignore", invalid="ignore"):
        keep = np.where(peak > step, 1.0 - step / peak, 0.0)
    return np.where(blocked[:, None], previous * keep[:, None], wheels)
