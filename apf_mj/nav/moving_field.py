"""The repulsion of moving obstacles, in relative position and relative velocity.

Ge and Cui (2002, "Dynamic motion planning for mobile robots using potential field method",
Autonomous Robots 13) let an obstacle repel only while the robot closes on it, and the harder
the faster it does. With ``n`` the unit vector from the robot to the obstacle, ``rho_s`` the
clearance between them, ``v_ro = (v - v_obs) . n`` the speed at which the robot closes on the
obstacle and ``rho_m = v_ro^2 / (2 a_max)`` the distance it needs to cancel that speed at its
largest deceleration ``a_max``, the potential is

    U = eta (1 / (rho_s - rho_m) - 1 / rho0)   where v_ro > 0 and rho_s - rho_m < rho0,

and 0 elsewhere. Its force ``-grad_p U - grad_v U`` (over the robot's position and velocity)
has two parts: ``F1 = -eta (1 + v_ro / a_max) / (rho_s - rho_m)^2 n``, away from the
obstacle, and ``F2 = eta v_ro v_perp / (d a_max (rho_s - rho_m)^2) n_perp``, along the part
of the relative velocity across ``n`` (``v_perp n_perp``), which sends the robot round the
side the obstacle is already passing it by. Ge and Cui's robot and obstacles are points, so
their ``F2`` divides by ``rho_s``; for bodies with radii the gradient divides by the distance
between the centres, ``d``, which is what the kernel does. Where ``rho_s``
falls to ``rho_m`` a collision can no longer be avoided by braking alone; the kernel then
evaluates the force at :data:`MIN_GAP`, its largest.

Here it acts on the tracker's movers only (:mod:`apf_mj.nav.tracking`), on top of the static
field that every hit, a mover's too, still feeds: a world with no movers gets no force from it.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.nav.jit import kernel

MIN_GAP = 0.05
"""Smallest ``rho_s - rho_m`` the force is evaluated at [m]."""


@kernel
def moving_repulsion(x: float, y: float, vx: float, vy: float, body: float,
                     centres: np.ndarray, velocities: np.ndarray, radii: np.ndarray,
                     eta: float, rho0: float, accel: float, slowest: float
                     ) -> tuple[float, float]:
    """Ge and Cui's repulsion on a robot at ``(x, y)`` [m] moving at ``(vx, vy)`` [m/s].

    Args:
        x: The robot's centre, x [m].
        y: Its centre, y [m].
        vx: Its velocity, x [m/s].
        vy: Its velocity, y [m/s].
        body: The radius of the circle that stands for the robot [m].
        centres: The movers' centres, (M, 2) [m].
        velocities: Their velocities, (M, 2) [m/s].
        radii: Their radii, (M,) [m].
        eta: The gain [N m].
        rho0: The reach beyond the stopping distance [m].
        accel: The robot's largest deceleration ``a_max`` [m/s^2].
        slowest: Movers slower than this [m/s] are left to the static field.

    Returns:
        The force, x and y [N, nominal].
    """
    fx, fy = 0.0, 0.0
    for i in range(len(radii)):
        ox, oy = velocities[i, 0], velocities[i, 1]
        if math.hypot(ox, oy) < slowest:
            continue
        dx, dy = centres[i, 0] - x, centres[i, 1] - y
        distance = math.hypot(dx, dy)
        if distance <= 0.0:
            continue
        nx, ny = dx / distance, dy / distance
        rx, ry = vx - ox, vy - oy
        closing = rx * nx + ry * ny
        if closing <= 0.0:
            continue
        rho_s = distance - radii[i] - body
        gap = max(rho_s - closing * closing / (2.0 * accel), MIN_GAP)
        if gap >= rho0:
            continue
        push = eta * (1.0 + closing / accel) / (gap * gap)
        fx -= push * nx
        fy -= push * ny
        px, py = rx - closing * nx, ry - closing * ny  # v_perp n_perp
        side = eta * closing / (distance * accel * gap * gap)
        fx += side * px
        fy += side * py
    return fx, fy


def moving_potential(x: float, y: float, vx: float, vy: float, body: float,
                     centres: np.ndarray, velocities: np.ndarray, radii: np.ndarray,
                     eta: float, rho0: float, accel: float) -> float:
    """The potential ``U`` of :func:`moving_repulsion`, in NumPy [J, nominal].

    Its force is ``-grad U`` over the robot's position and velocity together, where the gap
    exceeds :data:`MIN_GAP`; arguments as there, every mover counted.
    """
    d = np.asarray(centres, dtype=float) - np.array([x, y])
    distance = np.hypot(d[:, 0], d[:, 1])
    n = d / distance[:, None]
    closing = ((np.array([vx, vy]) - np.asarray(velocities, dtype=float)) * n).sum(axis=1)
    gap = distance - np.asarray(radii, dtype=float) - body - closing**2 / (2.0 * accel)
    acting = (closing > 0) & (gap < rho0)
    return float(np.where(acting, eta * (1.0 / np.where(acting, gap, 1.0) - 1.0 / rho0),
                          0.0).sum())
