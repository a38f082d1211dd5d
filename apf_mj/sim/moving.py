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
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from apf_mj.model.movers import walls_of
from apf_mj.model.world import Scenario
from apf_mj.movers.crowd import Crowd
from apf_mj.movers.social import Robots, Walls
from apf_mj.nav.jit import kernel

PERSONAL_SPACE = 0.5
"""Distance from a person within which the robot's time is counted [m]."""


class Shapes(NamedTuple):
    """The movers' bodies as :func:`place_movers` and :func:`mover_gaps` take them (M movers).

    Attributes:
        ids: Each mover's index in ``MjData.mocap_pos`` (M,).
        height: Each one's height above the floor [m] (M,).
        round: Whether each is round (M,): its footprint a circle, else a rectangle.
        half: Each one's footprint: radius, or half-extents (M, 2) [m].
        person: Which are pedestrians (M,).
    """

    ids: np.ndarray
    height: np.ndarray
    round: np.ndarray
    half: np.ndarray
    person: np.ndarray


class MovingWorld:
    """The movers of one run, from their start, and what the run's scoring needs of them.

    The run may have several robots (K), sharing the one state: the movers move once a period
    among all of them, and each robot's measures are its own.

    Attributes:
        crowd: The movers' motion.
        min_mover: Least distance from each robot's footprint circle to any mover so far (K,)
            [m].
        min_person: ... to any person (K,) [m]; ``inf`` without people.
        near_person: Time each robot spent within :data:`PERSONAL_SPACE` of a person (K,) [s].
        gaps: Each mover's distance from each robot's footprint circle at the last period's
            start (K, M) [m].
    """

    def __init__(self, scenario: Scenario, data: mujoco.MjData,
                 robots: Sequence[tuple[np.ndarray, float]] | None = None) -> None:
        """Movers of ``scenario`` at their start, placed in ``data`` (its kinematics done).

        ``robots`` are the robots' starts (2,) [m] and footprint circles' radii [m]:
        ``scenario``'s own robot if not given.
        """
        movers = scenario.movers
        people = any(m.person for m in movers)
        self.crowd = Crowd([m.spec for m in movers], np.array([m.start[:2] for m in movers]),
                           np.array([m.start[2] for m in movers]),
                           np.array([m.radius for m in movers]),
                           walls_of(scenario.obstacles) if people else Walls.none())
        self._shapes = Shapes(
            np.ascontiguousarray([m.mocap for m in movers], dtype=np.int64),
            scenario.model.body_pos[[m.body for m in movers], 2].copy(),
            np.array([m.round for m in movers], dtype=bool),
            np.array([m.half for m in movers], dtype=float).reshape(-1, 2),
            self.crowd.people)
        self._any_person = bool(self.crowd.people.any())
        if robots is None:
            robots = [(np.asarray(scenario.start.xy, dtype=float), float(scenario.robot.radius))]
        count = len(robots)
        self._last = np.array([start for start, _ in robots], dtype=float).reshape(count, 2)
        self._radius = np.array([radius for _, radius in robots], dtype=float)
        self._span = 0.0
        self._pos, self._quat = data.mocap_pos, data.mocap_quat
        self.min_mover = np.full(count, math.inf)
        self.min_person = np.full(count, math.inf)
        self.near_person = np.zeros(count)
        self.gaps = np.empty((count, len(movers)))
        self._least, self._person = np.empty(count), np.empty(count)
        self.place()
        mujoco.mj_forward(scenario.model, data)

    def place(self) -> None:
        """Write the movers' poses into the data's mocap arrays."""
        crowd = self.crowd
        place_movers(self._pos, self._quat, self._shapes, crowd.position, crowd.yaw)

    def period(self, here: np.ndarray, time: float, span: float,
               going: np.ndarray | None = None) -> np.ndarray:
        """Move the movers to ``time`` [s], the robots at ``here`` (K, 2) [m]; their least gaps.

        The period lasts ``span`` [s]: while a person is within :data:`PERSONAL_SPACE` of a
        robot at its start, it counts towards the robot's :attr:`near_person`. The measures
        count for the robots ``going`` (K,) only, every robot if None. ``here`` is kept, for
        the robots' velocities at the next period: pass a new array each time. Returns each
        robot's least distance [m] from its footprint's circle to a mover, for the guard (K,).
        """
        here = np.asarray(here, dtype=float).reshape(-1, 2)
        if self._span > 0.0:
            velocity = (here - self._last) / self._span
        else:
            velocity = np.zeros_like(here)
        self._last, self._span = here, span
        crowd = self.crowd
        crowd.advance(time, Robots(here, velocity, self._radius))
        self.place()
        least, person = self._least, self._person
        mover_gaps(self._shapes, crowd.position, crowd.yaw, here, self._radius, self.gaps,
                   least, person)
        if going is not None:  # the others' measures stand
            least, person = np.where(going, least, math.inf), np.where(going, person, math.inf)
        np.minimum(self.min_mover, least, out=self.min_mover)
        np.minimum(self.min_person, person, out=self.min_person)
        near = person < PERSONAL_SPACE
        self.near_person[near] += span
        return self._least

    def measures(self, robot: int = 0) -> dict[str, float | None]:
        """Robot ``robot``'s social measures for its outcome: None where they do not apply."""
        finite = lambda v: None if math.isinf(v) else float(v)  # noqa: E731
        return {"min_mover_distance": finite(self.min_mover[robot]),
                "min_person_distance": finite(self.min_person[robot]),
                "time_near_person": float(self.near_person[robot]) if self._any_person
                else None}


@kernel
def place_movers(mocap_pos: np.ndarray, mocap_quat: np.ndarray, shapes: Shapes,
                 position: np.ndarray, yaw: np.ndarray) -> None:
    """Write M movers' poses into ``mocap_pos`` and ``mocap_quat`` at their ``shapes.ids``.

    A mover stands at ``position`` (M, 2) [m] and its height, turned by ``yaw`` (M,) [rad]
    about the vertical.
    """
    for k in range(shapes.ids.shape[0]):
        i = shapes.ids[k]
        h = 0.5 * yaw[k]
        mocap_pos[i, 0], mocap_pos[i, 1], mocap_pos[i, 2] = (position[k, 0], position[k, 1],
                                                             shapes.height[k])
        mocap_quat[i, 0], mocap_quat[i, 1] = math.cos(h), 0.0
        mocap_quat[i, 2], mocap_quat[i, 3] = 0.0, math.sin(h)


@kernel
def mover_gaps(shapes: Shapes, position: np.ndarray, yaw: np.ndarray, here: np.ndarray,
               radius: np.ndarray, gaps: np.ndarray, least: np.ndarray,
               person: np.ndarray) -> None:
    """Each of M movers' distance from each of K robots' footprint circles, into ``gaps``.

    The movers stand at ``position`` (M, 2) [m], turned by ``yaw`` (M,) [rad]; robot ``r``'s
    circle is ``radius[r]`` [m] round ``here[r]`` [m]. The distance is to a mover's circle of
    ``shapes.half[k, 0]`` where it is round, else to its rectangle of half-extents
    ``shapes.half[k]`` [m]; ``gaps`` is (K, M) [m]. ``least`` (K,) gets each robot's least
    distance to any mover and ``person`` (K,) to a pedestrian [m], ``inf`` where there is
    none.
    """
    for r in range(here.shape[0]):
        x, y = here[r, 0], here[r, 1]
        nearest_mover, nearest_person = math.inf, math.inf
        for k in range(shapes.ids.shape[0]):
            dx, dy = x - position[k, 0], y - position[k, 1]
            if shapes.round[k]:
                gap = max(math.sqrt(dx * dx + dy * dy) - shapes.half[k, 0], 0.0)
            else:
                c, s = math.cos(yaw[k]), math.sin(yaw[k])
                lx = max(abs(dx * c + dy * s) - shapes.half[k, 0], 0.0)
                ly = max(abs(-dx * s + dy * c) - shapes.half[k, 1], 0.0)
                gap = math.sqrt(lx * lx + ly * ly)
            gap -= radius[r]
            gaps[r, k] = gap
            nearest_mover = min(nearest_mover, gap)
            if shapes.person[k]:
                nearest_person = min(nearest_person, gap)
        least[r], person[r] = nearest_mover, nearest_person
