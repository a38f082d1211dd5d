"""A moving world's side of a run: its movers placed each period, and the social measures.

Once per control period, before the physics steps (:meth:`Episode.advance
<apf_mj.sim.episode.Episode.advance>`), :meth:`MovingWorld.period` moves every mover to its
pose at the period's start (:class:`~apf_mj.movers.crowd.Crowd`) by writing ``mocap_pos`` and
``mocap_quat``; the movers then stand for the period, so the rangefinders see them where they
are and their contacts count. It also tells the episode how near a mover is, so that a period
with one within the guard is stepped a step at a time with a contact check after each.

Distances are from the circle round the robot's footprint (:attr:`Robot.radius
<apf_mj.model.robot.Robot.radius>`) to each mover's footprint in the floor's plane: exact for
round movers, for a box to its rectangle. Pedestrians (motion ``person``) are the people of
the social measures: the least distance to any of them and the time spent within
:data:`PERSONAL_SPACE` of one, counted per control period.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from apf_mj.model.movers import walls_of
from apf_mj.model.world import Scenario
from apf_mj.movers.crowd import Crowd
from apf_mj.movers.social import Walls

PERSONAL_SPACE = 0.5
"""Distance from a person within which the robot's time is counted [m]."""


class MovingWorld:
    """The movers of one run, from their start, and what the run's scoring needs of them.

    Attributes:
        crowd: The movers' motion.
        min_mover: Least distance from the footprint's circle to any mover so far [m].
        min_person: ... to any person [m]; ``inf`` without people.
        near_person: Time spent within :data:`PERSONAL_SPACE` of a person [s].
    """

    def __init__(self, scenario: Scenario, data: mujoco.MjData) -> None:
        """Movers of ``scenario`` at their start, placed in ``data`` (its kinematics done)."""
        movers = scenario.movers
        self._ids = np.array([m.mocap for m in movers], dtype=int)
        people = any(m.person for m in movers)
        self.crowd = Crowd([m.spec for m in movers], np.array([m.start[:2] for m in movers]),
                           np.array([m.start[2] for m in movers]),
                           np.array([m.radius for m in movers]),
                           walls_of(scenario.obstacles) if people else Walls.none())
        self._height = scenario.model.body_pos[[m.body for m in movers], 2].copy()
        self._round = np.array([m.round for m in movers], dtype=bool)
        self._half = np.array([m.half for m in movers], dtype=float).reshape(-1, 2)
        self._person = self.crowd.people
        self._any_person = bool(self._person.any())
        self._radius = float(scenario.robot.radius)
        self._pos, self._quat = data.mocap_pos, data.mocap_quat
        self.min_mover = self.min_person = math.inf
        self.near_person = 0.0
        self._last, self._span = np.array(scenario.start.xy, dtype=float), 0.0
        self.place()
        mujoco.mj_forward(scenario.model, data)

    def place(self) -> None:
        """Write the movers' poses into the data's mocap arrays."""
        crowd, ids = self.crowd, self._ids
        self._pos[ids, 0] = crowd.position[:, 0]
        self._pos[ids, 1] = crowd.position[:, 1]
        self._pos[ids, 2] = self._height
        half = 0.5 * crowd.yaw
        self._quat[ids, 0] = np.cos(half)
        self._quat[ids, 1:3] = 0.0
        self._quat[ids, 3] = np.sin(half)

    def distances(self, x: float, y: float) -> np.ndarray:
        """From the footprint's circle at (``x``, ``y``) [m] to each mover's footprint [m]."""
        crowd = self.crowd
        dx, dy = x - crowd.position[:, 0], y - crowd.position[:, 1]
        c, s = np.cos(crowd.yaw), np.sin(crowd.yaw)
        lx, ly = dx * c + dy * s, -dx * s + dy * c
        hx, hy = self._half[:, 0], self._half[:, 1]
        box = np.hypot(np.maximum(np.abs(lx) - hx, 0.0), np.maximum(np.abs(ly) - hy, 0.0))
        circle = np.maximum(np.hypot(dx, dy) - hx, 0.0)
        return np.where(self._round, circle, box) - self._radius

    def period(self, x: float, y: float, time: float, span: float) -> float:
        """Move the movers to ``time`` [s], the robot at (``x``, ``y``) [m]; the least distance.

        The period lasts ``span`` [s]: while a person is within :data:`PERSONAL_SPACE` at its
        start, it counts towards :attr:`near_person`. Returns the least distance [m] from the
        footprint's circle to a mover, for the guard.
        """
        here = np.array([x, y])
        velocity = (here - self._last) / self._span if self._span > 0.0 else np.zeros(2)
        self._last, self._span = here, span
        self.crowd.advance(time, here, self._radius, velocity)
        self.place()
        gap = self.distances(x, y)
        least = float(gap.min())
        if least < self.min_mover:
            self.min_mover = least
        if self._any_person:
            person = float(gap[self._person].min())
            if person < self.min_person:
                self.min_person = person
            if person < PERSONAL_SPACE:
                self.near_person += span
        return least

    def measures(self) -> dict[str, float | None]:
        """The social measures for the outcome: None where they do not apply."""
        finite = lambda v: None if math.isinf(v) else v  # noqa: E731
        return {"min_mover_distance": finite(self.min_mover),
                "min_person_distance": finite(self.min_person),
                "time_near_person": self.near_person if self._any_person else None}
