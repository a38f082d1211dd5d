"""Compiled forms of the per-update kernels, with numba.

The NumPy functions of :mod:`~apf_mj.nav.perception`, :mod:`~apf_mj.nav.fields`,
:mod:`~apf_mj.nav.drive` and :mod:`~apf_mj.nav.controller` are the readable reference; each
dispatches its common case to the loop here that computes the same thing in one call, without
the NumPy calls' overhead per small array. :func:`safe_twists` and :func:`safe_wheels` are the
safety layer's (:mod:`~apf_mj.nav.safety`), through :func:`safe_twists_of` and
:func:`safe_wheels_of`. ``tests/test_compiled.py`` ties every kernel to its reference.

The same formulas, in the same order, give the same numbers, with one exception: NumPy may
evaluate ``arctan2`` and ``**`` with SIMD routines (SVML, on CPUs with AVX-512) that differ
from the C library's in the last bit; these loops use the C library's. Elsewhere (``+ - * /``,
``sqrt``, ``hypot``, ``sin``, ``cos``, ``%``) the results are bit for bit NumPy's. Sums over a
run's points run in the points' order, as ``np.bincount`` does.

``error_model="numpy"``: a division by zero gives ``inf`` or NaN, as in NumPy, not an exception.
``cache=True`` keeps the machine code next to this file (or in numba's per-user cache when
that is read-only), so a run pays for loading it once per process, never for compiling. Set
``APF_MJ_COMPILED=0`` in the environment, or use :func:`numpy_only`, to run the NumPy forms.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from apf_mj.nav.grid_cells import GridArrays, cell_of
from apf_mj.nav.grid_scan import scan_into_map
from apf_mj.nav.grid_walks import clear_line, known_points, nearest_occupied, way, way_blocked
from apf_mj.nav.jit import kernel

_enabled = True
_kernel = kernel


def enabled() -> bool:
    """Whether the NumPy functions dispatch to the compiled kernels."""
    return _enabled


@contextmanager
def numpy_only() -> Iterator[None]:
    """Within the block, every function runs its NumPy form (for tests and comparisons)."""
    global _enabled
    before, _enabled = _enabled, False
    try:
        yield
    finally:
        _enabled = before


# --- perception -------------------------------------------------------------------------


@_kernel
def scan(sensordata: np.ndarray, adr: np.ndarray, cutoff: np.ndarray, site_xpos: np.ndarray,
         site_xmat: np.ndarray, sites: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ranges (N,) [m], ``inf`` for no hit, and hit points (N, 2) [m], NaN for none.

    Reads the rangefinders at ``adr`` of ``sensordata`` and the ray sites' frames, as
    :func:`~apf_mj.sim.sensing.read_ranges` and :func:`~apf_mj.nav.perception.hit_points` do.
    """
    n = len(adr)
    ranges = np.empty(n)
    points = np.empty((n, 2))
    for i in range(n):
        raw = sensordata[adr[i]]
        r = np.inf if (raw < 0 or raw >= cutoff[i]) else raw
        ranges[i] = r
        if r == np.inf:
            points[i, 0] = np.nan
            points[i, 1] = np.nan
            continue
        site = sites[i]
        dx, dy = site_xmat[site, 2], site_xmat[site, 5]
        norm = np.sqrt(dx * dx + dy * dy)
        points[i, 0] = site_xpos[site, 0] + dx / norm * r
        points[i, 1] = site_xpos[site, 1] + dy / norm * r
    return ranges, points


@_kernel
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


@_kernel
def group_scans(ranges: np.ndarray, points: np.ndarray, spacing: float, circular: bool,
                gap_factor: float, min_gap: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Labels (B, N) and each obstacle's nearest ray: its scan and ray (K,), by scan, label.

    :func:`~apf_mj.nav.perception.group_scans` and
    :func:`~apf_mj.nav.perception.nearest_per_scan_group` in one pass; ties go to the ray of
    lowest index.
    """
    runs, n = ranges.shape
    labels = np.empty((runs, n), dtype=np.intp)
    counts = np.zeros(runs, dtype=np.intp)
    for b in range(runs):
        counts[b] = _label_scan(ranges[b], points[b], gap_factor * spacing, min_gap, circular,
                                labels[b])
    scan_of, ray_of = _nearest(ranges, labels, counts)
    return labels, scan_of, ray_of


@_kernel
def nearest_per_scan_group(ranges: np.ndarray, labels: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~apf_mj.nav.perception.nearest_per_scan_group`: scan and ray of each obstacle."""
    counts = np.zeros(len(labels), dtype=np.intp)
    for b in range(len(labels)):
        for i in range(labels.shape[1]):
            counts[b] = max(counts[b], labels[b, i] + 1)
    return _nearest(ranges, labels, counts)


@_kernel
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


@_kernel
def grow(points: np.ndarray, centre: np.ndarray, yaw: np.ndarray, half_length: float,
         half_width: float, rectangle: bool, floor: float) -> np.ndarray:
    """:func:`~apf_mj.nav.perception.grow`: ``centre`` (1, 2) or (M, 2), ``yaw`` (1,) or (M,)."""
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


# --- fields -----------------------------------------------------------------------------


@_kernel
def _excess(rho: float, rho0: float) -> float:
    return 1.0 / rho - 1.0 / rho0 if rho <= rho0 else 0.0


@_kernel
def classic_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                   k: np.ndarray, eta: np.ndarray, rho0: np.ndarray, min_rho: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~apf_mj.nav.fields.classic_forces`: attractive and repulsive forces (B, 2)."""
    runs = len(q)
    attractive = np.empty((runs, 2))
    repulsive = np.zeros((runs, 2))
    for b in range(runs):
        attractive[b, 0] = -k[b] * (q[b, 0] - goal[b, 0])
        attractive[b, 1] = -k[b] * (q[b, 1] - goal[b, 1])
    for i in range(len(points)):
        b = owner[i]
        dx, dy = q[b, 0] - points[i, 0], q[b, 1] - points[i, 1]
        rho = max(math.hypot(dx, dy), min_rho)
        magnitude = eta[b] * _excess(rho, rho0[b]) / (rho * rho)
        repulsive[b, 0] += magnitude * (dx / rho)
        repulsive[b, 1] += magnitude * (dy / rho)
    return attractive, repulsive


@_kernel
def modified_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                    k: np.ndarray, d: np.ndarray, eta: np.ndarray, rho0: np.ndarray,
                    n: np.ndarray, d_obstacle: np.ndarray, d_goal: np.ndarray, min_rho: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~apf_mj.nav.fields.modified_forces`: attractive and repulsive forces (B, 2)."""
    runs = len(q)
    attractive = np.empty((runs, 2))
    away = np.zeros((runs, 2))
    toward = np.zeros(runs)
    rho_g = np.empty(runs)
    for b in range(runs):
        gx, gy = goal[b, 0] - q[b, 0], goal[b, 1] - q[b, 1]
        rho_g[b] = math.hypot(gx, gy)
        pull = k[b] if rho_g[b] <= d[b] else d[b] * k[b] / rho_g[b]
        attractive[b, 0] = pull * gx
        attractive[b, 1] = pull * gy
    for i in range(len(points)):
        b = owner[i]
        gx, gy = points[i, 0] - goal[b, 0], points[i, 1] - goal[b, 1]
        if rho_g[b] <= d_goal[b] and math.hypot(gx, gy) <= d_obstacle[b]:
            continue  # the repulsion has disappeared (eq. 24-25)
        dx, dy = q[b, 0] - points[i, 0], q[b, 1] - points[i, 1]
        rho = max(math.hypot(dx, dy), min_rho)
        excess = _excess(rho, rho0[b])
        push = eta[b] * excess * rho_g[b] ** n[b] / (rho * rho)
        away[b, 0] += push * (dx / rho)
        away[b, 1] += push * (dy / rho)
        if rho <= rho0[b]:
            toward[b] += 0.5 * n[b] * eta[b] * (excess * excess) * rho_g[b] ** (n[b] - 1)
    repulsive = np.empty((runs, 2))
    for b in range(runs):
        ux = (goal[b, 0] - q[b, 0]) / rho_g[b] if rho_g[b] > 0 else 0.0
        uy = (goal[b, 1] - q[b, 1]) / rho_g[b] if rho_g[b] > 0 else 0.0
        repulsive[b, 0] = away[b, 0] + toward[b] * ux
        repulsive[b, 1] = away[b, 1] + toward[b] * uy
    return attractive, repulsive


# --- drive ------------------------------------------------------------------------------


@_kernel
def _stopping_speed(clearance: float, deceleration: float, margin: float) -> float:
    return math.sqrt(2.0 * deceleration * max(clearance - margin, 0.0))


@_kernel
def twists(force: np.ndarray, position: np.ndarray, yaw: np.ndarray, goal: np.ndarray,
           grown: np.ndarray, owner: np.ndarray, cruise_speed: np.ndarray,
           heading_gain: np.ndarray, max_yaw_rate: np.ndarray, align_exponent: np.ndarray,
           approach_gain: np.ndarray, brake_fraction: np.ndarray, stop_margin: np.ndarray,
           ahead_angle: np.ndarray, min_turn: np.ndarray, max_wheel_accel: np.ndarray,
           wheel_radius: np.ndarray, rectangle: bool, corner: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """The twists of :func:`~apf_mj.nav.controller.steer` before the safety layer (B,) each.

    :func:`~apf_mj.nav.drive.forces_to_twists`, then the stopping limits of the obstacles ahead
    and, for a rectangle of half-diagonal ``corner`` [m], of its swinging corners.
    """
    runs = len(position)
    v, omega = np.empty(runs), np.empty(runs)
    nearest_ahead = np.full(runs, np.inf)
    nearest = np.full(runs, np.inf)
    for i in range(len(grown)):
        b = owner[i]
        ox, oy = grown[i, 0] - position[b, 0], grown[i, 1] - position[b, 1]
        clearance = math.hypot(ox, oy)
        bearing = math.atan2(oy, ox) - yaw[b]
        if abs((bearing + math.pi) % (2.0 * math.pi) - math.pi) <= ahead_angle[b]:
            nearest_ahead[b] = min(nearest_ahead[b], clearance)
        nearest[b] = min(nearest[b], clearance)
    for b in range(runs):
        fx, fy = force[b, 0], force[b, 1]
        if fx == 0.0 and fy == 0.0:
            v[b], omega[b] = 0.0, 0.0
        else:
            error = (math.atan2(fy, fx) - yaw[b] + math.pi) % (2.0 * math.pi) - math.pi
            omega[b] = min(max(heading_gain[b] * error, -max_yaw_rate[b]), max_yaw_rate[b])
            alignment = max(0.0, math.cos(error)) ** align_exponent[b]
            distance = math.hypot(goal[b, 0] - position[b, 0], goal[b, 1] - position[b, 1])
            v[b] = min(cruise_speed[b], approach_gain[b] * distance) * alignment
        if len(grown) == 0:
            continue
        deceleration = brake_fraction[b] * max_wheel_accel[b] * wheel_radius[b]
        if v[b] > 0:
            v[b] = min(v[b], _stopping_speed(nearest_ahead[b], deceleration, stop_margin[b]))
        if rectangle and omega[b] != 0.0:
            swing = _stopping_speed(nearest[b], deceleration, stop_margin[b]) / corner
            omega[b] = math.copysign(min(abs(omega[b]), max(swing, min_turn[b])), omega[b])
    return v, omega


@_kernel
def wheels(v: np.ndarray, omega: np.ndarray, previous: np.ndarray, dt: float,
           track_width: np.ndarray, wheel_radius: np.ndarray, max_wheel_speed: np.ndarray,
           max_wheel_accel: np.ndarray) -> np.ndarray:
    """Twists to wheel speeds (B, 2) [rad/s], held as :func:`~apf_mj.nav.drive.limit_wheels`."""
    runs = len(v)
    out = np.empty((runs, 2))
    for b in range(runs):
        half = 0.5 * track_width[b] * omega[b]
        left = (v[b] - half) / wheel_radius[b]
        right = (v[b] + half) / wheel_radius[b]
        _limit(left, right, previous, b, dt, max_wheel_speed[b], max_wheel_accel[b], out)
    return out


@_kernel
def limit_wheels(wanted: np.ndarray, previous: np.ndarray, dt: float,
                 max_wheel_speed: np.ndarray, max_wheel_accel: np.ndarray) -> np.ndarray:
    """:func:`~apf_mj.nav.drive.limit_wheels`: wheel speeds (B, 2) [rad/s]."""
    out = np.empty((len(wanted), 2))
    for b in range(len(wanted)):
        _limit(wanted[b, 0], wanted[b, 1], previous, b, dt, max_wheel_speed[b],
               max_wheel_accel[b], out)
    return out


@_kernel
def _limit(left: float, right: float, previous: np.ndarray, b: int, dt: float, top: float,
           accel: float, out: np.ndarray) -> None:
    peak = max(abs(left), abs(right))
    scale = top / peak if peak > top else 1.0
    step = accel * dt
    out[b, 0] = min(max(left * scale, previous[b, 0] - step), previous[b, 0] + step)
    out[b, 1] = min(max(right * scale, previous[b, 1] - step), previous[b, 1] + step)


# --- safety -----------------------------------------------------------------------------


@_kernel
def _outline_clearance(x: float, y: float, c: float, s: float, half_length: float,
                       half_width: float, rectangle: bool) -> float:
    if not rectangle:
        return np.sqrt(x * x + y * y) - half_length
    u = max(abs(c * x + s * y) - half_length, 0.0)
    w = max(abs(-s * x + c * y) - half_width, 0.0)
    return np.sqrt(u * u + w * w)


@_kernel
def _free_fraction(px: np.ndarray, py: np.ndarray, owner: np.ndarray, runs: int,
                   s_need: np.ndarray, th_need: np.ndarray, margin: np.ndarray,
                   floor: np.ndarray, samples: int, half_length: float, half_width: float,
                   rectangle: bool, slack: np.ndarray) -> np.ndarray:
    """The free fraction of each run's stopping motion, as ``safety._free_fraction``."""
    free = np.ones(runs)
    nearest = np.full(runs, np.inf)
    for i in range(len(px)):
        b = owner[i]
        now = _outline_clearance(px[i], py[i], 1.0, 0.0, half_length, half_width,
                                 rectangle) - slack[i]
        nearest[b] = min(nearest[b], now)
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
        first = samples
        for k in range(samples):
            later = _outline_clearance(px[i] - cx[b, k], py[i] - cy[b, k], ct[b, k], st[b, k],
                                       half_length, half_width, rectangle) - slack[i]
            if ((later < floor[b] and later < nearest[b])
                    or (later < margin[b] and later < nearest[b] - 1e-3)):
                first = k
                break
        free[b] = min(free[b], first / samples)
    return free


@_kernel
def _scale_for(fraction: float, dt: float, stop_time: float) -> float:
    if stop_time > 0:
        full = dt + 0.5 * stop_time
        f = (-dt + np.sqrt(dt * dt + 2.0 * stop_time * fraction * full)) / stop_time
    else:
        f = fraction
    return min(max(f, 0.0), 1.0)


@_kernel
def _body_points(points: np.ndarray, owner: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                 reach: np.ndarray, safety: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The points within ``reach`` (B,) of their run: body frame (x, y), runs, indices."""
    near = np.zeros(len(points), dtype=np.bool_)
    for i in range(len(points)):
        b = owner[i]
        near[i] = (abs(points[i, 0] - position[b, 0]) <= reach[b]
                   and abs(points[i, 1] - position[b, 1]) <= reach[b] and safety[b] > 0)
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


@_kernel
def safe_twists(v: np.ndarray, omega: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                points: np.ndarray, owner: np.ndarray, half_length: float, half_width: float,
                rectangle: bool, circumscribed: float, samples: int, dt: float,
                safety: np.ndarray, safety_brake: np.ndarray, safety_margin: np.ndarray,
                safety_floor: np.ndarray, safety_crawl: np.ndarray, safety_creep: np.ndarray,
                max_wheel_accel: np.ndarray, wheel_radius: np.ndarray,
                track_width: np.ndarray, slack: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~apf_mj.nav.safety.safe_twists`: the safe twists (B,) each.

    ``circumscribed`` is the radius of the circle around the outline [m]; ``samples`` the
    poses checked along each stopping motion; ``slack`` the radius of each point [m].
    """
    runs = len(v)
    decel, spin_decel = np.empty(runs), np.empty(runs)
    stop_time, s_need, th_need = np.empty(runs), np.empty(runs), np.empty(runs)
    for b in range(runs):
        decel[b] = safety_brake[b] * max_wheel_accel[b] * wheel_radius[b]
        spin_decel[b] = decel[b] / (0.5 * track_width[b])
        stop_time[b] = max(abs(v[b]) / decel[b], abs(omega[b]) / spin_decel[b])
        lasting = dt + 0.5 * stop_time[b]
        s_need[b], th_need[b] = v[b] * lasting, omega[b] * lasting
    widest = slack.max() if len(slack) else 0.0
    reach = np.empty(runs)
    for b in range(runs):
        reach[b] = abs(s_need[b]) + circumscribed + safety_margin[b] + widest + 0.05
    px, py, close, index = _body_points(points, owner, position, yaw, reach, safety)
    if len(px) == 0:
        return v.copy(), omega.copy()
    near_slack = slack[index]
    free = _free_fraction(px, py, close, runs, s_need, th_need, safety_margin, safety_floor,
                          samples, half_length, half_width, rectangle, near_slack)
    out_v, out_omega = np.empty(runs), np.empty(runs)
    scale = np.empty(runs)
    crawl = False
    for b in range(runs):
        scale[b] = 1.0 if free[b] >= 1.0 else _scale_for(free[b], dt, stop_time[b])
        out_v[b], out_omega[b] = v[b] * scale[b], omega[b] * scale[b]
        crawl = crawl or (scale[b] < safety_crawl[b] and omega[b] != 0.0)
    if crawl:
        # A turn in place at the commanded rate, as far as turning is free.
        spin_time = np.abs(omega) / spin_decel
        spin_free = _free_fraction(px, py, close, runs, np.zeros(runs),
                                   omega * (dt + 0.5 * spin_time), safety_margin,
                                   safety_floor, samples, half_length, half_width, rectangle,
                                   near_slack)
        wedged = np.zeros(runs, dtype=np.bool_)
        for b in range(runs):
            if not (scale[b] < safety_crawl[b] and omega[b] != 0.0):
                continue
            spin = 1.0 if spin_free[b] >= 1.0 else _scale_for(spin_free[b], dt, spin_time[b])
            if spin > scale[b]:
                out_v[b], out_omega[b] = 0.0, omega[b] * spin
                scale[b] = spin
            wedged[b] = scale[b] < safety_crawl[b] and safety_creep[b] > 0
        if rectangle and wedged.any():
            # A wedged rectangle creeps straight on, as far as that is free.
            creep = np.where(v < 0.0, -1.0, 1.0) * safety_creep
            creep_time = np.abs(creep) / decel
            creep_free = _free_fraction(px, py, close, runs, creep * (dt + 0.5 * creep_time),
                                        np.zeros(runs), safety_margin, safety_floor, samples,
                                        half_length, half_width, rectangle, near_slack)
            for b in range(runs):
                if not wedged[b]:
                    continue
                straight = 1.0 if creep_free[b] >= 1.0 else _scale_for(creep_free[b], dt,
                                                                        creep_time[b])
                if straight * abs(creep[b]) > abs(out_v[b]) + 1e-9:
                    out_v[b], out_omega[b] = creep[b] * straight, 0.0
    return out_v, out_omega


def safe_twists_of(v: np.ndarray, omega: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                   points: np.ndarray, owner: np.ndarray, outline: Any, drive: Any, params: Any,
                   dt: float, samples: int, slack: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`safe_twists` with the arguments of :func:`~apf_mj.nav.safety.safe_twists`.

    ``outline`` is an :class:`~apf_mj.nav.perception.Outline`; ``drive`` and ``params`` the
    stacked :class:`~apf_mj.nav.drive.DiffDrive` and
    :class:`~apf_mj.nav.safety.SafetyParams`; ``samples`` the poses checked along each
    stopping motion (:data:`~apf_mj.nav.safety.SAMPLES`); ``slack`` the radius of each point
    (all 0 if not given).
    """
    circumscribed = math.hypot(outline.half_length, outline.half_width) \
        if outline.rectangle else outline.half_length
    return safe_twists(
        np.ascontiguousarray(v, dtype=float), np.ascontiguousarray(omega, dtype=float),
        np.ascontiguousarray(position, dtype=float), np.ascontiguousarray(yaw, dtype=float),
        np.ascontiguousarray(points, dtype=float).reshape(-1, 2),
        np.ascontiguousarray(owner, dtype=np.intp), float(outline.half_length),
        float(outline.half_width), bool(outline.rectangle), float(circumscribed), int(samples),
        float(dt), params.safety, params.safety_brake, params.safety_margin,
        params.safety_floor, params.safety_crawl, params.safety_creep, drive.max_wheel_accel,
        drive.wheel_radius, drive.track_width, _slack(slack, points))


def _slack(slack: np.ndarray | None, points: np.ndarray) -> np.ndarray:
    """The points' radii as a contiguous array, zeros where none are given [m]."""
    count = len(np.asarray(points).reshape(-1, 2))
    return np.zeros(count) if slack is None else np.ascontiguousarray(slack, dtype=float)


@_kernel
def safe_wheels(wheels: np.ndarray, previous: np.ndarray, position: np.ndarray,
                yaw: np.ndarray, points: np.ndarray, owner: np.ndarray, half_length: float,
                half_width: float, rectangle: bool, circumscribed: float, samples: int,
                dt: float, safety: np.ndarray, safety_brake: np.ndarray,
                safety_margin: np.ndarray, safety_floor: np.ndarray,
                max_wheel_accel: np.ndarray, wheel_radius: np.ndarray,
                track_width: np.ndarray, slack: np.ndarray) -> np.ndarray:
    """:func:`~apf_mj.nav.safety.safe_wheels`: the checked wheel command (B, 2) [rad/s].

    Other arguments as :func:`safe_twists`.
    """
    runs = len(wheels)
    widest = slack.max() if len(slack) else 0.0
    s_need, th_need, reach = np.empty(runs), np.empty(runs), np.empty(runs)
    for b in range(runs):
        r, track = wheel_radius[b], track_width[b]
        v = 0.5 * r * (wheels[b, 0] + wheels[b, 1])
        omega = r * (wheels[b, 1] - wheels[b, 0]) / track
        decel = safety_brake[b] * max_wheel_accel[b] * r
        spin_decel = decel / (0.5 * track)
        lasting = dt + 0.5 * max(abs(v) / decel, abs(omega) / spin_decel)
        s_need[b], th_need[b] = v * lasting, omega * lasting
        reach[b] = abs(v) * lasting + circumscribed + safety_margin[b] + widest + 0.05
    out = wheels.copy()
    px, py, close, index = _body_points(points, owner, position, yaw, reach, safety)
    if len(px) == 0:
        return out
    free = _free_fraction(px, py, close, runs, s_need, th_need, safety_margin, safety_floor,
                          samples, half_length, half_width, rectangle, slack[index])
    for b in range(runs):
        if free[b] < 1.0 and safety[b] > 0:
            # Brake along the arc the robot is on, both wheels at their full deceleration.
            step = max_wheel_accel[b] * dt
            peak = max(abs(previous[b, 0]), abs(previous[b, 1]))
            keep = 1.0 - step / peak if peak > step else 0.0
            out[b, 0], out[b, 1] = previous[b, 0] * keep, previous[b, 1] * keep
    return out


def safe_wheels_of(wheels: np.ndarray, previous: np.ndarray, position: np.ndarray,
                   yaw: np.ndarray, points: np.ndarray, owner: np.ndarray, outline: Any,
                   drive: Any, params: Any, dt: float, samples: int,
                   slack: np.ndarray | None = None) -> np.ndarray:
    """:func:`safe_wheels` with the arguments of :func:`~apf_mj.nav.safety.safe_wheels`.

    Arguments as :func:`safe_twists_of`.
    """
    circumscribed = math.hypot(outline.half_length, outline.half_width) \
        if outline.rectangle else outline.half_length
    return safe_wheels(
        np.ascontiguousarray(wheels, dtype=float), np.ascontiguousarray(previous, dtype=float),
        np.ascontiguousarray(position, dtype=float), np.ascontiguousarray(yaw, dtype=float),
        np.ascontiguousarray(points, dtype=float).reshape(-1, 2),
        np.ascontiguousarray(owner, dtype=np.intp), float(outline.half_length),
        float(outline.half_width), bool(outline.rectangle), float(circumscribed), int(samples),
        float(dt), params.safety, params.safety_brake, params.safety_margin,
        params.safety_floor, drive.max_wheel_accel, drive.wheel_radius, drive.track_width,
        _slack(slack, points))


# --- one field update, fused ------------------------------------------------------------

CLASSIC, MODIFIED = 0, 1
"""The fields :func:`field_update` follows."""


def pack_field_settings(params: Any, heading: Any, drive: Any, safety: Any, outline: Any
                        ) -> np.ndarray:
    """The settings of one field controller as the flat array :func:`field_update` takes.

    ``params``, ``heading``, ``drive`` and ``safety`` are the controller's
    :class:`~apf_mj.nav.fields.ApfParams`, capped :class:`~apf_mj.nav.drive.HeadingParams`,
    :class:`~apf_mj.nav.drive.DiffDrive` and :class:`~apf_mj.nav.safety.SafetyParams`;
    ``outline`` its :class:`~apf_mj.nav.perception.Outline`. The order is :data:`_PACKED`'s.
    """
    corner = math.hypot(outline.half_length, outline.half_width)
    circumscribed = corner if outline.rectangle else outline.half_length
    values = [params.k, params.d, params.eta, params.rho0, params.n, params.d_obstacle,
              params.d_goal,
              heading.cruise_speed, heading.heading_gain, heading.max_yaw_rate,
              heading.align_exponent, heading.approach_gain, heading.brake_fraction,
              heading.stop_margin, heading.ahead_angle, heading.min_turn,
              drive.wheel_radius, drive.track_width, drive.max_wheel_speed,
              drive.max_wheel_accel,
              safety.safety, safety.safety_brake, safety.safety_margin, safety.safety_floor,
              safety.safety_crawl, safety.safety_creep,
              outline.half_length, outline.half_width, float(outline.rectangle), corner,
              circumscribed]
    return np.array(values, dtype=float)


_PACKED = ("k d eta rho0 n d_obstacle d_goal cruise_speed heading_gain max_yaw_rate "
           "align_exponent approach_gain brake_fraction stop_margin ahead_angle min_turn "
           "wheel_radius track_width max_wheel_speed max_wheel_accel safety safety_brake "
           "safety_margin safety_floor safety_crawl safety_creep half_length half_width "
           "rectangle corner circumscribed").split()
"""What each entry of :func:`pack_field_settings`'s array is."""


@_kernel
def _finite_rows(hits: np.ndarray) -> np.ndarray:
    """The rows of ``hits`` (N, 2) whose x is finite, in order: the rays that hit something."""
    count = 0
    for i in range(len(hits)):
        if math.isfinite(hits[i, 0]):
            count += 1
    finite = np.empty((count, 2))
    count = 0
    for i in range(len(hits)):
        if math.isfinite(hits[i, 0]):
            finite[count, 0], finite[count, 1] = hits[i, 0], hits[i, 1]
            count += 1
    return finite


@_kernel
def field_update(kind: int, s: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                 goal: np.ndarray, points: np.ndarray, hits: np.ndarray,
                 previous: np.ndarray, dt: float, min_rho: float, grow_floor: float,
                 samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                        np.ndarray, np.ndarray]:
    """One update of a field controller (:meth:`~apf_mj.nav.controller.Controller.update`).

    The kernels it calls in Python, called here in the same order on the same values:
    :func:`grow`, the field (``kind``: :data:`CLASSIC` or :data:`MODIFIED`), :func:`twists`,
    :func:`safe_twists` of the finite ``hits``, :func:`wheels` and :func:`safe_wheels`.
    ``position`` and ``goal`` are (1, 2), ``yaw`` (1,), ``previous`` (1, 2); ``s`` the settings
    of :func:`pack_field_settings`.

    Returns:
        The attractive and repulsive forces (1, 2), the twist ``v``, ``omega`` (1,) each, the
        wheel speeds (1, 2) [rad/s] and the grown points (M, 2) [m].
    """
    rectangle = s[28] > 0.5
    grown = grow(points, position, yaw, s[26], s[27], rectangle, grow_floor)
    owner = np.zeros(len(grown), dtype=np.intp)
    if kind == CLASSIC:
        attractive, repulsive = classic_forces(position, goal, grown, owner, s[0:1], s[2:3],
                                               s[3:4], min_rho)
    else:
        attractive, repulsive = modified_forces(position, goal, grown, owner, s[0:1], s[1:2],
                                                s[2:3], s[3:4], s[4:5], s[5:6], s[6:7],
                                                min_rho)
    known = _finite_rows(hits)
    v, omega, out = steer_update(s, attractive + repulsive, position, yaw, goal, grown, known,
                                 np.zeros(len(known)), previous, dt, samples)
    return attractive, repulsive, v, omega, out, grown


@_kernel
def steer_update(s: np.ndarray, force: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                 goal: np.ndarray, grown: np.ndarray, known: np.ndarray, slack: np.ndarray,
                 previous: np.ndarray, dt: float, samples: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`~apf_mj.nav.controller.steer` for one robot, in one call.

    :func:`twists`, :func:`safe_twists` of the ``known`` points (K, 2) [m] of radii ``slack``
    (K,) [m], :func:`wheels` and :func:`safe_wheels`, in that order; the safety layer only
    when it is on and knows a point, as ``steer`` calls it. ``force``, ``position``, ``goal``
    and ``previous`` are (1, 2), ``yaw`` (1,); ``s`` the settings of
    :func:`pack_field_settings`.

    Returns:
        The twist ``v`` [m/s], ``omega`` [rad/s], (1,) each, and the wheel speeds (1, 2) [rad/s].
    """
    rectangle = s[28] > 0.5
    owner = np.zeros(len(grown), dtype=np.intp)
    v, omega = twists(force, position, yaw, goal, grown, owner, s[7:8], s[8:9], s[9:10],
                      s[10:11], s[11:12], s[12:13], s[13:14], s[14:15], s[15:16], s[19:20],
                      s[16:17], rectangle, s[29])
    known_owner = np.zeros(len(known), dtype=np.intp)
    on = s[20] > 0 and len(known) > 0
    if on:
        v, omega = safe_twists(v, omega, position, yaw, known, known_owner, s[26], s[27],
                               rectangle, s[30], samples, dt, s[20:21], s[21:22], s[22:23],
                               s[23:24], s[24:25], s[25:26], s[19:20], s[16:17], s[17:18],
                               slack)
    out = wheels(v, omega, previous, dt, s[17:18], s[16:17], s[18:19], s[19:20])
    if on:
        out = safe_wheels(out, previous, position, yaw, known, known_owner, s[26], s[27],
                          rectangle, s[30], samples, dt, s[20:21], s[21:22], s[22:23],
                          s[23:24], s[19:20], s[16:17], s[17:18], slack)
    return v, omega, out


# --- the run loop's checks ----------------------------------------------------------------


@_kernel
def lower_bounds(centre: np.ndarray, pos: np.ndarray, rot: np.ndarray, box_centre: np.ndarray,
                 box_half: np.ndarray, rbound: np.ndarray, cylinder: np.ndarray, reach: float,
                 lower: np.ndarray) -> int:
    """Lower bounds of the obstacles' distances from a geom at ``centre``; the least one's index.

    What :func:`apf_mj.sim.sensing.distance_lower_bounds` computes, into ``lower`` (K,) [m];
    returns the first obstacle of the least bound, -1 when there are none.
    """
    cx, cy, cz = centre[0], centre[1], centre[2]
    least = -1
    for k in range(len(pos)):
        ox, oy, oz = cx - pos[k, 0], cy - pos[k, 1], cz - pos[k, 2]
        lx = ox * rot[k, 0, 0] + oy * rot[k, 1, 0] + oz * rot[k, 2, 0]
        ly = ox * rot[k, 0, 1] + oy * rot[k, 1, 1] + oz * rot[k, 2, 1]
        lz = ox * rot[k, 0, 2] + oy * rot[k, 1, 2] + oz * rot[k, 2, 2]
        bx = max(abs(lx - box_centre[k, 0]) - box_half[k, 0], 0.0)
        by = max(abs(ly - box_centre[k, 1]) - box_half[k, 1], 0.0)
        bz = max(abs(lz - box_centre[k, 2]) - box_half[k, 2], 0.0)
        bound = max(math.sqrt(bx * bx + by * by + bz * bz),
                    math.sqrt(ox * ox + oy * oy + oz * oz) - rbound[k])
        if cylinder[k]:
            radial = max(math.sqrt(lx * lx + ly * ly) - box_half[k, 0], 0.0)
            axial = max(abs(lz) - box_half[k, 2], 0.0)
            bound = max(bound, math.sqrt(radial * radial + axial * axial))
        lower[k] = bound - reach
        if least < 0 or lower[k] < lower[least]:
            least = k
    return least


@_kernel
def first_touch(pairs: np.ndarray, robot: np.ndarray, obstacle: np.ndarray) -> int:
    """The first contact (ncon, 2) between a ``robot`` geom and an ``obstacle`` geom, or -1.

    ``robot`` and ``obstacle`` mark the geoms (ngeom,):
    :meth:`apf_mj.model.world.ObstacleContacts.first`.
    """
    for i in range(pairs.shape[0]):
        a, b = pairs[i, 0], pairs[i, 1]
        if (robot[a] and obstacle[b]) or (robot[b] and obstacle[a]):
            return i
    return -1


@_kernel
def all_finite(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every entry of ``a`` and of ``b`` is finite."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    for i in range(b.shape[0]):
        if not math.isfinite(b[i]):
            return False
    return True


# --- the physics' health -------------------------------------------------------------------

WARNED, NOT_FINITE = -1, -2
""":func:`divergence`'s answers when the last period's physics diverged."""


@_kernel
def divergence(warnings: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> int:
    """How the last physics steps ended: 0 if well.

    :data:`WARNED` if MuJoCo has warned (any of ``warnings``, ``MjData.warning.number``),
    else :data:`NOT_FINITE` if ``qpos`` or ``qvel`` holds a non-finite value.
    """
    for i in range(len(warnings)):
        if warnings[i] != 0:
            return WARNED
    if not all_finite(qpos, qvel):
        return NOT_FINITE
    return 0


# --- escape's update after its plan, fused --------------------------------------------------


@_kernel
def carrot(grid: GridArrays, values: np.ndarray, x: float, y: float, gx: float, gy: float,
           lookahead: float, skip: float) -> tuple[bool, float, float, float]:
    """``EscapeController._carrot`` once the plan is made: the carrot down the way.

    :func:`~apf_mj.nav.grid_walks.way` from ``(x, y)`` [m] for ``lookahead`` [m] down the
    filled navigation function ``values``; the carrot is the way's fourth cell, or its farthest
    cell past the first in plain sight (:func:`~apf_mj.nav.grid_walks.clear_line` from
    ``skip`` [m] out) of the inner comfort band, else of the blocked cells; the goal
    ``(gx, gy)`` within ``lookahead``.

    Returns:
        Whether a way was found (with a finite remaining distance), the carrot [m] and the
        remaining distance to the goal [m].
    """
    cells, remaining = way(grid, values, x, y, lookahead)
    origin_x, origin_y, resolution = grid.origin_x, grid.origin_y, grid.resolution
    k = len(cells)
    if k == 0 or not math.isfinite(remaining):
        return False, math.nan, math.nan, remaining
    points = np.empty((k, 2))
    for e in range(k):
        points[e, 0] = origin_x + (cells[e, 0] + 0.5) * resolution
        points[e, 1] = origin_y + (cells[e, 1] + 0.5) * resolution
    pick = min(k - 1, 3)
    for band in range(2):
        clear = clear_line(grid, 1 if band == 0 else 0, x, y, points, skip)
        last = -1
        for e in range(k):
            if clear[e]:
                last = e
        if last > 0:
            pick = last
            break
    cx, cy = points[pick, 0], points[pick, 1]
    dx, dy = gx - x, gy - y
    if math.sqrt(dx * dx + dy * dy) <= lookahead:
        cx, cy = gx, gy
    return True, cx, cy, remaining


@_kernel
def escape_steer(s: np.ndarray, grid: GridArrays, position: np.ndarray, yaw: np.ndarray,
                 target: np.ndarray, goal: np.ndarray, hits: np.ndarray, walls: float,
                 sectors: int, map_reach: float, map_slack: float, previous: np.ndarray,
                 dt: float, samples: int, grow_floor: float
                 ) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The rest of an escape's update toward ``target`` (2,) [m], in one call.

    What ``EscapeController`` does in Python once it follows its plan, in the same order on
    the same values: the unit pull toward ``target`` (``_toward``), the mapped walls within
    ``walls`` [m] in ``sectors`` directions grown by the outline (``_near_walls``:
    :func:`~apf_mj.nav.grid_walks.nearest_occupied`, :func:`grow`), the finite ``hits`` and the
    mapped points near (:func:`~apf_mj.nav.grid_walks.known_points`), and
    :func:`steer_update`. ``position`` and ``goal`` are (1, 2),
    ``yaw`` (1,), ``previous`` (1, 2); ``s`` the settings of :func:`pack_field_settings`.

    Returns:
        The pull (x, y), the twist ``v``, ``omega`` (1,) each, the wheel speeds (1, 2)
        [rad/s] and the grown walls (M, 2) [m].
    """
    x, y = position[0, 0], position[0, 1]
    px, py = target[0] - x, target[1] - y
    length = math.sqrt(px * px + py * py)
    if length < 1e-9:
        px, py = goal[0, 0] - x, goal[0, 1] - y
        length = max(math.sqrt(px * px + py * py), 1e-9)
    ax, ay = px / length, py / length
    force = np.empty((1, 2))
    force[0, 0], force[0, 1] = ax + 0.0, ay + 0.0  # the field's total: the pull, no push
    remembered = nearest_occupied(grid, x, y, walls, sectors)
    grown = grow(remembered, position, yaw, s[26], s[27], s[28] > 0.5, grow_floor)
    known, slack = known_points(grid, x, y, map_reach, math.cos(yaw[0]), math.sin(yaw[0]),
                                _finite_rows(hits), map_slack)
    v, omega, out = steer_update(s, force, position, yaw, goal, grown, known, slack, previous,
                                 dt, samples)
    return ax, ay, v, omega, out, grown


TICK_MAPPED, TICK_DONE, TICK_GROW = 1, 0, -1
""":func:`escape_tick`'s answers: the scan is in the map and the rest is Python's (a plan is
due, or the plan shows no way); the whole update is done; nothing is done (the scan is
Python's to take, as :func:`~apf_mj.nav.grid_scan.scan_into_map` answers -1: the grid must grow
for it first)."""


@_kernel
def escape_tick(grid: GridArrays, hits: np.ndarray, labels: np.ndarray, guess: bool,
                carve_from: int, carve_every: int, widest: float, values: np.ndarray,
                unplanned: int, since: float, replan_period: float, min_replan: float,
                check_ahead: float, lookahead: float, s: np.ndarray, x: float, y: float,
                yaw: float, gx: float, gy: float, radius: float, sectors: int,
                map_reach: float, map_slack: float, left: float, right: float, dt: float,
                samples: int, grow_floor: float
                ) -> tuple[int, int, float, float, float, float, float, float, float, float,
                           np.ndarray]:
    """An escape's whole update while it follows its plan, in one call.

    What ``EscapeController`` does one call at a time, in the same order on the same values:
    the scan into the map ``grid`` (:func:`~apf_mj.nav.grid_scan.scan_into_map`; the carved
    rays are ``hits[carve_from::carve_every]``, none where ``carve_every`` is 0, and the rays
    stop ``2 * resolution`` short); whether a plan is due (the map changed, ``unplanned`` the
    grid's version less the plan's before this scan, and ``replan_period`` [s] has passed
    ``since`` the plan, or ``min_replan`` [s] has and
    :func:`~apf_mj.nav.grid_walks.way_blocked` within ``check_ahead`` [m]); the carrot
    (:func:`carrot`, ``radius`` [m] the robot's); and :func:`escape_steer` toward it, the walls
    within ``radius + 1`` m in ``sectors`` directions; the robot at ``(x, y)`` [m] heading
    ``yaw`` [rad], the goal at ``(gx, gy)`` [m], the last wheel speeds ``left``, ``right``
    [rad/s]; ``s`` the settings of :func:`pack_field_settings`.

    Returns:
        The answer (:data:`TICK_DONE`, :data:`TICK_MAPPED` or :data:`TICK_GROW`), the map's
        changes, the carrot [m] and the pull (x, y), the twist ``v`` [m/s], ``omega``
        [rad/s], the wheel speeds [rad/s] and the grown walls (M, 2) [m]; past the changes,
        meaningful only with :data:`TICK_DONE`.
    """
    nan = math.nan
    carved = hits[carve_from::carve_every] if carve_every > 0 else hits[:0]
    changes = scan_into_map(grid, x, y, carved, 2.0 * grid.resolution, hits, labels, guess,
                            widest)
    if changes < 0:
        return TICK_GROW, 0, nan, nan, nan, nan, nan, nan, nan, nan, np.zeros((0, 2))
    changed = unplanned + changes != 0
    i, j = cell_of(grid, x, y)
    if changed and (since >= replan_period or (
            since >= min_replan and way_blocked(grid, values, i, j, check_ahead))):
        return TICK_MAPPED, changes, nan, nan, nan, nan, nan, nan, nan, nan, np.zeros((0, 2))
    found, cx, cy, _ = carrot(grid, values, x, y, gx, gy, lookahead, radius)
    if not found:
        return TICK_MAPPED, changes, nan, nan, nan, nan, nan, nan, nan, nan, np.zeros((0, 2))
    target, position, goal = np.empty(2), np.empty((1, 2)), np.empty((1, 2))
    target[0], target[1] = cx, cy
    position[0, 0], position[0, 1] = x, y
    goal[0, 0], goal[0, 1] = gx, gy
    heading, previous = np.empty(1), np.empty((1, 2))
    heading[0], previous[0, 0], previous[0, 1] = yaw, left, right
    ax, ay, v, omega, wheels, walls = escape_steer(
        s, grid, position, heading, target, goal, hits, radius + 1.0, sectors, map_reach,
        map_slack, previous, dt, samples, grow_floor)
    return TICK_DONE, changes, cx, cy, ax, ay, v[0], omega[0], wheels[0, 0], wheels[0, 1], walls
