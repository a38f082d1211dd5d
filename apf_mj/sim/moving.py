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
from apf_mj.nav.jit import kernel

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
        self._ids = np.ascontiguousarray(self._ids, dtype=np.int64)
        self._radius = float(scenario.robot.radius)
        self._pos, self._quat = data.mocap_pos, data.mocap_quat
        self.min_mover = self.min_person = math.inf
        self.near_person = 0.0
        self.gaps = np.empty(len(movers))
        """Each mover's distance from the footprint's circle at the last period's start [m]."""
        self._last, self._span = np.array(scenario.start.xy, dtype=float), 0.0
        self.place()
        mujoco.mj_forward(scenario.model, data)

    def place(self) -> None:
        """Write the movers' poses into the data's mocap arrays."""
        self.period_gaps(0.0, 0.0)

    def period_gaps(self, x: float, y: float) -> tuple[float, float]:
        """:meth:`place`, and the least distances from (``x``, ``y``) [m] (:func:`place_movers`).

        Returns the least distance to a mover and to a person [m]; each distance is in
        :attr:`gaps`.
        """
        crowd = self.crowd
        return place_movers(self._pos, self._quat, self._ids, self._height, crowd.position,
                            crowd.yaw, self._round, self._half, self._person, float(x),
                            float(y), self._radius, self.gaps)

    def distances(self, x: float, y: float) -> np.ndarray:
        """From the footprint's circle at (``x``, ``y``) [m] to each mover's footprint [m]."""
        self.period_gaps(x, y)
        return self.gaps.copy()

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
        least, person = self.period_gaps(x, y)
        if least < self.min_mover:
            self.min_mover = least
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


@kernel
def place_movers(mocap_pos: np.ndarray, mocap_quat: np.ndarray, ids: np.ndarray,
                 height: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                 round_: np.ndarray, half: np.ndarray, person: np.ndarray, x: float, y: float,
                 radius: float, gaps: np.ndarray) -> tuple[float, float]:
    """Write M movers' poses into ``mocap_pos`` and ``mocap_quat`` at their ``ids``; distances.

    A mover stands at ``position`` (M, 2) [m], ``height`` (M,) [m], turned by ``yaw`` (M,)
    [rad] about the vertical. Its distance from the circle of ``radius`` [m] round (``x``,
    ``y``) [m] goes into ``gaps`` (M,): to its circle of ``half[k, 0]`` where ``round_``,
    else to its rectangle of half-extents ``half`` (M, 2) [m]. Returns the least distance to
    any and to a ``person`` [m], ``inf`` where there is none.
    """
    least, nearest = math.inf, math.inf
    for k in range(ids.shape[0]):
        i = ids[k]
        px, py, h = position[k, 0], position[k, 1], 0.5 * yaw[k]
        mocap_pos[i, 0], mocap_pos[i, 1], mocap_pos[i, 2] = px, py, height[k]
        mocap_quat[i, 0], mocap_quat[i, 1] = math.cos(h), 0.0
        mocap_quat[i, 2], mocap_quat[i, 3] = 0.0, math.sin(h)
        dx, dy = x - px, y - py
        if round_[k]:
            gap = max(math.sqrt(dx * dx + dy * dy) - half[k, 0], 0.0)
        else:
            c, s = math.cos(yaw[k]), math.sin(yaw[k])
            lx = max(abs(dx * c + dy * s) - half[k, 0], 0.0)
            ly = max(abs(-dx * s + dy * c) - half[k, 1], 0.0)
            gap = math.sqrt(lx * lx + ly * ly)
        gap -= radius
        gaps[k] = gap
        least = min(least, gap)
        if person[k]:
            nearest = min(nearest, gap)
    return least, nearest
