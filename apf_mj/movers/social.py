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
    """

    tau: float = 0.5
    a_ped: float = 4.0
    b_ped: float = 0.3
    a_robot: float = 6.0
    b_robot: float = 0.4
    a_wall: float = 6.0
    b_wall: float = 0.2
    anisotropy: float = 0.35
    horizon: float = 0.6
    keep_right: float = 0.5
    arrive: float = 0.5


@dataclass(frozen=True)
class Walls:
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
        self._route = np.zeros((count, longest, 2))
        self._length = np.array([len(spec.points) for spec in specs], dtype=int)
        for i, spec in enumerate(specs):
            self._route[i, :len(spec.points)] = spec.points
        self._bounce = np.array([spec.mode == "bounce" for spec in specs], dtype=bool)
        self._next = np.zeros(count, dtype=int)
        self._step = np.ones(count, dtype=int)
        self._rows = np.arange(count)

    @property
    def targets(self) -> np.ndarray:
        """The route point each pedestrian heads for (P, 2) [m]."""
        return self._route[self._rows, self._next]

    def forces(self, robot: np.ndarray, robot_radius: float,
               robot_velocity: np.ndarray | None = None) -> np.ndarray:
        """Every pedestrian's social force now (P, 2) [m/s^2] (:func:`social_forces`).

        The robot is at ``robot`` (2,) [m], its footprint's circle ``robot_radius`` [m], moving
        at ``robot_velocity`` (2,) [m/s] (still if None).
        """
        w = self.walls
        velocity = np.zeros(2) if robot_velocity is None else robot_velocity
        return social_forces(
            self.position, self.velocity, self._radius, self._speed, self.targets,
            np.asarray(robot, dtype=float), np.asarray(velocity, dtype=float),
            float(robot_radius), w.box_centre, w.box_half, w.box_axes, w.circle_centre,
            w.circle_radius, *self._constants)

    @property
    def _constants(self) -> tuple[float, ...]:
        p = self.params
        return (p.tau, p.a_ped, p.b_ped, p.a_robot, p.b_robot, p.a_wall, p.b_wall,
                p.anisotropy, p.horizon, p.keep_right)

    def step(self, dt: float, robot: np.ndarray, robot_radius: float,
             robot_velocity: np.ndarray | None = None) -> None:
        """Walk ``dt`` [s] on, the robot as :meth:`forces` takes it (:func:`walk`)."""
        if dt <= 0.0 or len(self.position) == 0:
            return
        w = self.walls
        velocity = np.zeros(2) if robot_velocity is None else robot_velocity
        walk(self.position, self.velocity, self._radius, self._speed, self._route,
             self._length, self._bounce, self._next, self._step,
             np.asarray(robot, dtype=float), np.asarray(velocity, dtype=float),
             float(robot_radius), w.box_centre, w.box_half, w.box_axes, w.circle_centre,
             w.circle_radius, self._constants, self.params.arrive, PERSON_SPEED_UP,
             float(dt))


OTHERS_RANGE = 5.0
"""Others farther than this from a pedestrian push it not at all [m]: at the fastest closing
speed the anticipated offset is still over 2 m, where the push is below 1e-3 m/s^2."""
WALL_RANGE = 1.5
"""Walls farther than this from a pedestrian push it not at all [m] (below 0.01 m/s^2)."""


@kernel
def walk(pos: np.ndarray, vel: np.ndarray, radius: np.ndarray, speed: np.ndarray,
         route: np.ndarray, length: np.ndarray, bounce: np.ndarray, nxt: np.ndarray,
         stp: np.ndarray, robot: np.ndarray, robot_vel: np.ndarray, robot_radius: float,
         box_centre: np.ndarray, box_half: np.ndarray, box_axes: np.ndarray,
         circle_centre: np.ndarray, circle_radius: np.ndarray, constants: tuple,
         arrive: float, speed_up: float, dt: float) -> None:
    """One step of ``dt`` [s] of every pedestrian, in place.

    First each one whose route point (``route`` (P, R, 2) [m], ``length`` (P,) points,
    ``nxt`` the current one's index, ``stp`` +1 or -1) is within ``arrive`` [m] moves on to
    the next, turning back at an end where ``bounce`` says so, else starting again. Then the social
    force (:func:`social_forces`, its ``constants`` in :class:`SocialParams`' order) changes
    ``vel``, capped at ``speed_up`` times each one's ``speed``, and ``pos`` moves by it.
    """
    count = pos.shape[0]
    targets = np.empty((count, 2))
    for i in range(count):
        k = nxt[i]
        gx, gy = route[i, k, 0] - pos[i, 0], route[i, k, 1] - pos[i, 1]
        if length[i] > 1 and gx * gx + gy * gy < arrive * arrive:
            ahead = k + stp[i]
            if ahead >= length[i] or ahead < 0:
                if bounce[i]:
                    stp[i] = -stp[i]
                    ahead = k + stp[i]
                else:
                    ahead = 0
            nxt[i] = ahead
        targets[i, 0], targets[i, 1] = route[i, nxt[i], 0], route[i, nxt[i], 1]
    tau, a_ped, b_ped, a_robot, b_robot, a_wall, b_wall, anisotropy, horizon, keep = constants
    force = social_forces(pos, vel, radius, speed, targets, robot, robot_vel, robot_radius,
                          box_centre, box_half, box_axes, circle_centre, circle_radius, tau,
                          a_ped, b_ped, a_robot, b_robot, a_wall, b_wall, anisotropy, horizon,
                          keep)
    for i in range(count):
        vx, vy = vel[i, 0] + force[i, 0] * dt, vel[i, 1] + force[i, 1] * dt
        fastest = speed_up * speed[i]
        norm = math.sqrt(vx * vx + vy * vy)
        if norm > fastest:
            vx, vy = vx * fastest / norm, vy * fastest / norm
        vel[i, 0], vel[i, 1] = vx, vy
        pos[i, 0] += vx * dt
        pos[i, 1] += vy * dt


@kernel
def social_forces(pos: np.ndarray, vel: np.ndarray, radius: np.ndarray, speed: np.ndarray,
                  targets: np.ndarray, robot: np.ndarray, robot_vel: np.ndarray,
                  robot_radius: float, box_centre: np.ndarray, box_half: np.ndarray,
                  box_axes: np.ndarray, circle_centre: np.ndarray, circle_radius: np.ndarray,
                  tau: float, a_ped: float, b_ped: float, a_robot: float, b_robot: float,
                  a_wall: float, b_wall: float, anisotropy: float, horizon: float,
                  keep_right: float) -> np.ndarray:
    """The social force on each of P pedestrians (P, 2) [m/s^2], as the module describes it.

    ``pos``, ``vel`` (P, 2) [m, m/s], ``radius`` and desired ``speed`` (P,) [m, m/s] and
    the route point each heads for, ``targets`` (P, 2) [m]; the robot at ``robot`` (2,) [m]
    moving at ``robot_vel`` (2,) [m/s], its footprint's circle ``robot_radius`` [m]; the walls
    as :class:`Walls` holds them; the constants as :class:`SocialParams` names them.
    """
    count = pos.shape[0]
    force = np.zeros((count, 2))
    for i in range(count):
        px, py, vx, vy, ri = pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1], radius[i]
        gx, gy = targets[i, 0] - px, targets[i, 1] - py
        gap = max(math.sqrt(gx * gx + gy * gy), 1e-9)
        hx, hy = gx / gap, gy / gap
        fx = (speed[i] * hx - vx) / tau
        fy = (speed[i] * hy - vy) / tau
        for j in range(count + 1):  # the others, then the robot
            if j == i:
                continue
            if j < count:
                qx, qy, ux, uy, rj, a, b = (pos[j, 0], pos[j, 1], vel[j, 0], vel[j, 1],
                                            radius[j], a_ped, b_ped)
            else:
                qx, qy, ux, uy, rj, a, b = (robot[0], robot[1], robot_vel[0], robot_vel[1],
                                            robot_radius, a_robot, b_robot)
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
