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
step is semi-implicit Euler. No randomness: a world's people walk the same way every run.
The libraries that implement it were looked at and not taken (``docs/worlds.md`` says why).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from apf_mj.movers.spec import PERSON_SPEED_UP, MoverSpec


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

    def away(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """From each point (P, 2) [m] to every wall: distances (P, K + C) [m], unit normals.

        A point inside a box is given a distance 0 and the normal out of its nearest face.
        """
        offset = points[:, None, :] - self.box_centre[None]
        c, s = self.box_axes[None, :, 0], self.box_axes[None, :, 1]
        lx = offset[..., 0] * c + offset[..., 1] * s
        ly = -offset[..., 0] * s + offset[..., 1] * c
        hx, hy = self.box_half[None, :, 0], self.box_half[None, :, 1]
        qx, qy = np.clip(lx, -hx, hx), np.clip(ly, -hy, hy)
        dx, dy = lx - qx, ly - qy
        box_d = np.hypot(dx, dy)
        inside = box_d == 0.0
        # Inside: out of the nearest face.
        to_x, to_y = hx - np.abs(lx), hy - np.abs(ly)
        by_x = to_x < to_y
        dx = np.where(inside & by_x, np.sign(lx) + (lx == 0), dx)
        dy = np.where(inside & ~by_x, np.sign(ly) + (ly == 0), dy)
        dx, dy = np.where(inside & ~by_x, 0.0, dx), np.where(inside & by_x, 0.0, dy)
        norm = np.maximum(np.hypot(dx, dy), 1e-12)
        nx, ny = dx / norm, dy / norm
        box_n = np.stack([nx * c - ny * s, nx * s + ny * c], axis=-1)
        round_off = points[:, None, :] - self.circle_centre[None]
        centre_d = np.maximum(np.linalg.norm(round_off, axis=-1), 1e-12)
        round_d = np.maximum(centre_d - self.circle_radius[None], 0.0)
        round_n = round_off / centre_d[..., None]
        return (np.concatenate([box_d, round_d], axis=1),
                np.concatenate([box_n, round_n], axis=1))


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
        self._pairs = count > 1
        self._near_walls = len(walls.box_centre) + len(walls.circle_centre) > 0

    @property
    def targets(self) -> np.ndarray:
        """The route point each pedestrian heads for (P, 2) [m]."""
        return self._route[self._rows, self._next]

    def _turn(self) -> None:
        """Move on to the next route point where the current one is reached."""
        gap = np.linalg.norm(self.targets - self.position, axis=1)
        done = (gap < self.params.arrive) & (self._length > 1)
        if not done.any():
            return
        ahead = self._next + self._step
        end = (ahead >= self._length) | (ahead < 0)
        turn = done & end & self._bounce
        self._step = np.where(turn, -self._step, self._step)
        ahead = np.where(done & end & ~self._bounce, 0, np.where(turn, self._next + self._step,
                                                                  ahead))
        self._next = np.where(done, ahead, self._next)

    def forces(self, robot: np.ndarray, robot_radius: float,
               robot_velocity: np.ndarray | None = None) -> np.ndarray:
        """Every pedestrian's social force now (P, 2) [m/s^2].

        The robot is at ``robot`` (2,) [m], its footprint's circle ``robot_radius`` [m], moving
        at ``robot_velocity`` (2,) [m/s] (still if None).
        """
        if robot_velocity is None:
            robot_velocity = np.zeros(2)
        p, pos, vel = self.params, self.position, self.velocity
        to_goal = self.targets - pos
        gap = np.maximum(np.linalg.norm(to_goal, axis=1, keepdims=True), 1e-9)
        heading = to_goal / gap
        force = (self._speed[:, None] * heading - vel) / p.tau
        # Others: pedestrians, then the robot, each pushing along n (from it to me).
        others = np.vstack([pos, np.asarray(robot, dtype=float).reshape(1, 2)])
        others_vel = np.vstack([vel, np.asarray(robot_velocity, dtype=float).reshape(1, 2)])
        reach = np.r_[self._radius, robot_radius]
        strength = np.r_[np.full(len(pos), p.a_ped), p.a_robot]
        scale = np.r_[np.full(len(pos), p.b_ped), p.b_robot]
        offset = pos[:, None, :] - others[None]
        # Anticipation: the offset as it will be in ``horizon`` where that is nearer.
        ahead = offset + (vel[:, None, :] - others_vel[None]) * p.horizon
        offset = np.where((np.einsum("pok,pok->po", ahead, ahead)
                           < np.einsum("pok,pok->po", offset, offset))[..., None], ahead, offset)
        dist = np.maximum(np.linalg.norm(offset, axis=-1), 1e-9)
        normal = offset / dist[..., None]
        cos_phi = -np.einsum("pk,pok->po", heading, normal)
        weight = p.anisotropy + (1.0 - p.anisotropy) * 0.5 * (1.0 + cos_phi)
        push = strength * np.exp((self._radius[:, None] + reach[None] - dist) / scale) * weight
        push[self._rows, self._rows] = 0.0  # not oneself
        # What is ahead also pushes to the right of the walking direction: people keep right.
        side = push * p.keep_right * np.maximum(cos_phi, 0.0)
        right = np.stack([heading[:, 1], -heading[:, 0]], axis=-1)
        force += np.einsum("po,pok->pk", push, normal) + side.sum(axis=1)[:, None] * right
        if self._near_walls:
            wall_d, wall_n = self.walls.away(pos)
            wall = p.a_wall * np.exp(-(wall_d - self._radius[:, None]) / p.b_wall)
            force += np.einsum("pw,pwk->pk", wall, wall_n)
        return force

    def step(self, dt: float, robot: np.ndarray, robot_radius: float,
             robot_velocity: np.ndarray | None = None) -> None:
        """Walk ``dt`` [s] on, the robot as :meth:`forces` takes it."""
        if dt <= 0.0 or len(self.position) == 0:
            return
        self._turn()
        velocity = self.velocity + self.forces(robot, robot_radius, robot_velocity) * dt
        speed = np.linalg.norm(velocity, axis=1)
        cap = PERSON_SPEED_UP * self._speed
        velocity *= np.minimum(1.0, cap / np.maximum(speed, 1e-12))[:, None]
        self.velocity = velocity
        self.position = self.position + velocity * dt
