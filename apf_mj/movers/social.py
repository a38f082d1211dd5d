"""Pedestrians by the social force (Helbing and Molnar 1995), vectorised over the crowd.

Each pedestrian walks its route (:class:`~apf_mj.movers.spec.MoverSpec` ``points``, looping or
back and forth), at its desired speed, pushed by three kinds of force (accelerations, m/s^2):

- to its next route point: ``(v0 e - v) / tau``;
- away from every other pedestrian and from the robot: ``A exp((r_ij - d_ij) / B) n_ij``,
  weighted ``lam + (1 - lam) (1 + cos phi) / 2`` by how far ahead the other is (phi from the
  walking direction), so what is behind counts less. The offset ``d_ij`` is the one ``horizon``
  ahead at the present relative velocity, where that is nearer (anticipation), and a share of
  the push from what is ahead turns to the right, as people keep right: without the two, two
  people meeting head on walk into each other;
- away from the walls: ``A_w exp(-(d - r) / B_w)`` along the normal from the nearest point of
  every static box and cylinder.

Speeds are capped at :data:`~apf_mj.movers.spec.PERSON_SPEED_UP` times the desired one. The
step is semi-implicit Euler. The forces are one compiled kernel (:func:`social_forces`):
NumPy's cost per call made ten people cost 2 ms an update. No randomness: a world's people
walk the same way every run.
The libraries that implement it were looked at and not taken (``docs/worlds.md`` says why).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from apf_mj.movers.spec import PERSON_SPEED_UP, MoverSpec
from apf_mj.nav.jit import kernel


@dataclass(frozen=True)
class SocialParams:
    """The social force's constants.

    Attributes:
        tau: Relaxation time towards the desired velocity [s].
        a_ped: Strength of another pedestrian's push [m/s^2].
        b_ped: Its range [m].
        a_robot: Strength of the robot's push [m/s^2].
        b_robot: Its range [m].
        a_wall: Strength of a wall's push [m/s^2].
        b_wall: Its range [m].
        anisotropy: Weight of what is right behind (lambda), 0 to 1 [-].
        horizon: How far ahead the others' relative motion is looked at [s].
        keep_right: Share of the push from what is ahead turned to the right [-].
        arrive: Distance at which a route point counts as reached [m].
        patience: How long a pedestrian stands (below a tenth of its speed) before it turns
            back along its route [s].
    """

    tau: float = 0.5
    a_ped: float = 4.0
    b_ped: float = 0.3
    a_robot: float = 6.0
    b_robot: float = 0.4
    a_wall: float = 2.0
    b_wall: float = 0.08
    anisotropy: float = 0.35
    horizon: float = 0.6
    keep_right: float = 0.5
    arrive: float = 0.5
    patience: float = 3.0


class Walls(NamedTuple):
    """The static obstacles as pedestrians avoid them, in the floor's plane.

    Attributes:
        box_centre: Centres of the boxes (K, 2) [m].
        box_half: Their half-extents (K, 2) [m].
        box_axes: Their x axes (cos, sin of the yaw) (K, 2).
        circle_centre: Centres of the round ones (C, 2) [m].
        circle_radius: Their radii (C,) [m].
    """

    box_centre: np.ndarray
    box_half: np.ndarray
    box_axes: np.ndarray
    circle_centre: np.ndarray
    circle_radius: np.ndarray

    @classmethod
    def none(cls) -> Walls:
        """No walls."""
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)),
                   np.zeros(0))


class Robots(NamedTuple):
    """The robots among the pedestrians, each a circle that pushes them away.

    Attributes:
        position: Each robot's centre (K, 2) [m].
        velocity: Each one's velocity (K, 2) [m/s].
        radius: Its footprint's circle (K,) [m].
    """

    position: np.ndarray
    velocity: np.ndarray
    radius: np.ndarray

    @classmethod
    def one(cls, position: np.ndarray, radius: float,
            velocity: np.ndarray | None = None) -> Robots:
        """A single robot at ``position`` (2,) [m], moving at ``velocity`` (2,) [m/s] or still."""
        moving = np.zeros(2) if velocity is None else velocity
        return cls(np.asarray(position, dtype=float).reshape(1, 2),
                   np.asarray(moving, dtype=float).reshape(1, 2),
                   np.array([float(radius)]))


class Bodies(NamedTuple):
    """The pedestrians' state as the kernels take it (P of them).

    Attributes:
        position: Each one's position (P, 2) [m].
        velocity: Each one's velocity (P, 2) [m/s].
        radius: Each one's body radius (P,) [m].
        speed: Each one's desired speed (P,) [m/s].
    """

    position: np.ndarray
    velocity: np.ndarray
    radius: np.ndarray
    speed: np.ndarray


class Routes(NamedTuple):
    """Where each of P pedestrians walks, and how far along it is (:func:`walk` moves on).

    Attributes:
        points: Each one's route points (P, R, 2) [m], padded.
        length: How many points each route has (P,).
        bounce: Whether a route turns back at its ends (P,); else it starts again.
        next: The index of the point each heads for (P,).
        step: +1 or -1, the way along its route each walks (P,).
        stall: How long each has stood, below a tenth of its speed (P,) [s].
    """

    points: np.ndarray
    length: np.ndarray
    bounce: np.ndarray
    next: np.ndarray
    step: np.ndarray
    stall: np.ndarray


class Forces(NamedTuple):
    """:class:`SocialParams` as the kernels take them; the fields are its own."""

    tau: float
    a_ped: float
    b_ped: float
    a_robot: float
    b_robot: float
    a_wall: float
    b_wall: float
    anisotropy: float
    horizon: float
    keep_right: float
    arrive: float
    patience: float
    speed_up: float


class Pedestrians:
    """A crowd's state and its social-force step.

    Attributes:
        position: Each pedestrian's position (P, 2) [m].
        velocity: Each one's velocity (P, 2) [m/s].
    """

    def __init__(self, specs: Sequence[MoverSpec], starts: np.ndarray, radii: np.ndarray,
                 walls: Walls, params: SocialParams | None = None) -> None:
        """Pedestrians of ``specs`` (motion ``person``) at ``starts`` (P, 2) [m], still.

        ``radii`` (P,) [m] are their bodies' radii; each heads first for its route's first
        point.
        """
        count = len(specs)
        self.params = params if params is not None else SocialParams()
        self.walls = walls
        self.position = np.asarray(starts, dtype=float).reshape(count, 2).copy()
        self.velocity = np.zeros((count, 2))
        self._radius = np.asarray(radii, dtype=float).reshape(count)
        self._speed = np.array([spec.speeds[0] for spec in specs]).reshape(count)
        longest = max((len(spec.points) for spec in specs), default=1)
        points = np.zeros((count, longest, 2))
        for i, spec in enumerate(specs):
            points[i, :len(spec.points)] = spec.points
        self._routes = Routes(points, np.array([len(spec.points) for spec in specs], dtype=int),
                              np.array([spec.mode == "bounce" for spec in specs], dtype=bool),
                              np.zeros(count, dtype=int), np.ones(count, dtype=int),
                              np.zeros(count))
        self._rows = np.arange(count)
        p = self.params
        self._forces = Forces(p.tau, p.a_ped, p.b_ped, p.a_robot, p.b_robot, p.a_wall,
                              p.b_wall, p.anisotropy, p.horizon, p.keep_right, p.arrive,
                              p.patience, PERSON_SPEED_UP)

    @property
    def targets(self) -> np.ndarray:
        """The route point each pedestrian heads for (P, 2) [m]."""
        return self._routes.points[self._rows, self._routes.next]

    @property
    def _bodies(self) -> Bodies:
        """The state as the kernels take it: views of :attr:`position` and :attr:`velocity`."""
        return Bodies(self.position, self.velocity, self._radius, self._speed)

    def forces(self, robots: Robots) -> np.ndarray:
        """Every pedestrian's social force now (P, 2) [m/s^2] (:func:`social_forces`)."""
        return social_forces(self._bodies, self.targets, robots, self.walls, self._forces)

    def step(self, dt: float, robots: Robots) -> None:
        """Walk ``dt`` [s] on among ``robots`` (:func:`walk`)."""
        if dt <= 0.0 or len(self.position) == 0:
            return
        walk(self._bodies, self._routes, robots, self.walls, self._forces, float(dt))


OTHERS_RANGE = 5.0
"""Others farther than this from a pedestrian push it not at all [m]: at the fastest closing
speed the anticipated offset is still over 2 m, where the push is below 1e-3 m/s^2."""
WALL_RANGE = 1.5
"""Walls farther than this from a pedestrian push it not at all [m] (below 0.01 m/s^2)."""


@kernel
def walk(bodies: Bodies, routes: Routes, robots: Robots, walls: Walls, forces: Forces,
         dt: float) -> None:
    """One step of ``dt`` [s] of every pedestrian, in place.

    First each one whose route point (``routes``) is within ``arrive`` [m] moves on to the
    next, turning back at an end where its route bounces, else starting again; one that has
    stood (under a tenth of its speed) for ``patience`` [s] turns back along its route, as
    people stuck in a jam do. Then the social force (:func:`social_forces`) changes each
    one's velocity, capped at ``speed_up`` times its desired speed, and its position moves
    by it.
    """
    pos, vel, speed = bodies.position, bodies.velocity, bodies.speed
    route, length, bounce = routes.points, routes.length, routes.bounce
    nxt, stp, stall = routes.next, routes.step, routes.stall
    count = pos.shape[0]
    targets = np.empty((count, 2))
    for i in range(count):
        k = nxt[i]
        gx, gy = route[i, k, 0] - pos[i, 0], route[i, k, 1] - pos[i, 1]
        slow = vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] < 0.01 * speed[i] * speed[i]
        stall[i] = stall[i] + dt if slow else 0.0
        if length[i] > 1 and stall[i] > forces.patience:  # stuck: back the other way
            stall[i] = 0.0
            stp[i] = -stp[i]
            nxt[i] = min(max(k + stp[i], 0), length[i] - 1)
        elif length[i] > 1 and gx * gx + gy * gy < forces.arrive * forces.arrive:
            ahead = k + stp[i]
            if ahead >= length[i] or ahead < 0:
                if bounce[i]:
                    stp[i] = -stp[i]
                    ahead = k + stp[i]
                else:  # round again, whichever way it goes
                    ahead = 0 if stp[i] > 0 else length[i] - 1
            nxt[i] = ahead
        targets[i, 0], targets[i, 1] = route[i, nxt[i], 0], route[i, nxt[i], 1]
    force = social_forces(bodies, targets, robots, walls, forces)
    for i in range(count):
        vx, vy = vel[i, 0] + force[i, 0] * dt, vel[i, 1] + force[i, 1] * dt
        fastest = forces.speed_up * speed[i]
        norm = math.sqrt(vx * vx + vy * vy)
        if norm > fastest:
            vx, vy = vx * fastest / norm, vy * fastest / norm
        vel[i, 0], vel[i, 1] = vx, vy
        pos[i, 0] += vx * dt
        pos[i, 1] += vy * dt


@kernel
def social_forces(bodies: Bodies, targets: np.ndarray, robots: Robots, walls: Walls,
                  forces: Forces) -> np.ndarray:
    """The social force on each of P pedestrians (P, 2) [m/s^2], as the module describes it.

    ``bodies`` are the pedestrians, ``targets`` (P, 2) [m] the route point each heads for;
    ``robots`` push them as the others do (the others first, then the robots in order), and
    ``walls`` too; ``forces`` are the constants.
    """
    pos, vel, radius, speed = bodies.position, bodies.velocity, bodies.radius, bodies.speed
    tau, anisotropy, horizon = forces.tau, forces.anisotropy, forces.horizon
    keep_right, a_wall, b_wall = forces.keep_right, forces.a_wall, forces.b_wall
    box_centre, box_half, box_axes = walls.box_centre, walls.box_half, walls.box_axes
    circle_centre, circle_radius = walls.circle_centre, walls.circle_radius
    robot, robot_vel, robot_radius = robots.position, robots.velocity, robots.radius
    count = pos.shape[0]
    force = np.zeros((count, 2))
    for i in range(count):
        px, py, vx, vy, ri = pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1], radius[i]
        gx, gy = targets[i, 0] - px, targets[i, 1] - py
        gap = max(math.sqrt(gx * gx + gy * gy), 1e-9)
        hx, hy = gx / gap, gy / gap
        fx = (speed[i] * hx - vx) / tau
        fy = (speed[i] * hy - vy) / tau
        for j in range(count + robot.shape[0]):  # the others, then the robots
            if j == i:
                continue
            if j < count:
                qx, qy, ux, uy, rj, a, b = (pos[j, 0], pos[j, 1], vel[j, 0], vel[j, 1],
                                            radius[j], forces.a_ped, forces.b_ped)
            else:
                r = j - count
                qx, qy, ux, uy, rj, a, b = (robot[r, 0], robot[r, 1], robot_vel[r, 0],
                                            robot_vel[r, 1], robot_radius[r],
                                            forces.a_robot, forces.b_robot)
            ox, oy = px - qx, py - qy
            if ox * ox + oy * oy > OTHERS_RANGE * OTHERS_RANGE:
                continue
            ax, ay = ox + (vx - ux) * horizon, oy + (vy - uy) * horizon
            if ax * ax + ay * ay < ox * ox + oy * oy:  # nearer ahead: anticipate
                ox, oy = ax, ay
            d = max(math.sqrt(ox * ox + oy * oy), 1e-9)
            nx, ny = ox / d, oy / d
            cos_phi = -(hx * nx + hy * ny)
            weight = anisotropy + (1.0 - anisotropy) * 0.5 * (1.0 + cos_phi)
            push = a * math.exp((ri + rj - d) / b) * weight
            side = push * keep_right * max(cos_phi, 0.0)
            fx += push * nx + side * hy  # to the right of the walking direction: (hy, -hx)
            fy += push * ny - side * hx
        for k in range(box_centre.shape[0]):
            c, s = box_axes[k, 0], box_axes[k, 1]
            dx, dy = px - box_centre[k, 0], py - box_centre[k, 1]
            ex, ey = box_half[k, 0], box_half[k, 1]
            reach = WALL_RANGE + ex + ey
            if dx * dx + dy * dy > reach * reach:
                continue
            lx, ly = dx * c + dy * s, -dx * s + dy * c
            mx = lx - min(max(lx, -ex), ex)
            my = ly - min(max(ly, -ey), ey)
            d = math.sqrt(mx * mx + my * my)
            if d > 0.0:
                mx, my = mx / d, my / d
            elif ex - abs(lx) < ey - abs(ly):  # inside: out of the nearest face
                mx, my = (1.0 if lx >= 0.0 else -1.0), 0.0
            else:
                mx, my = 0.0, (1.0 if ly >= 0.0 else -1.0)
            push = a_wall * math.exp(-(d - ri) / b_wall)
            fx += push * (mx * c - my * s)
            fy += push * (mx * s + my * c)
        for k in range(circle_centre.shape[0]):
            dx, dy = px - circle_centre[k, 0], py - circle_centre[k, 1]
            reach = WALL_RANGE + circle_radius[k]
            if dx * dx + dy * dy > reach * reach:
                continue
            centre = max(math.sqrt(dx * dx + dy * dy), 1e-12)
            d = max(centre - circle_radius[k], 0.0)
            push = a_wall * math.exp(-(d - ri) / b_wall)
            fx += push * dx / centre
            fy += push * dy / centre
        force[i, 0], force[i, 1] = fx, fy
    return force
