"""Every mover of a world together: their poses one control period after another.

:class:`Crowd` holds the scripted movers (:class:`~apf_mj.movers.paths.Scripted`), the
pedestrians (:class:`~apf_mj.movers.social.Pedestrians`) and the ones that stay still, and
gives every mover's position, velocity and heading at each period's start, in the order of
its specs. Scripted ones are a function of time; pedestrians are stepped from the last call.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from apf_mj.movers.paths import Scripted
from apf_mj.movers.social import Pedestrians, Robots, SocialParams, Walls
from apf_mj.movers.spec import MoverSpec


class Crowd:
    """The movers of one run, from their start.

    Attributes:
        specs: Each mover's motion.
        position: Each one's position (M, 2) [m] after the last :meth:`advance`.
        velocity: Each one's velocity (M, 2) [m/s].
        yaw: Each one's heading [rad]: along its velocity, kept while it stands.
    """

    def __init__(self, specs: Sequence[MoverSpec], starts: np.ndarray, yaws: np.ndarray,
                 radii: np.ndarray, walls: Walls | None = None,
                 social: SocialParams | None = None) -> None:
        """Movers of ``specs`` from ``starts`` (M, 2) [m] and ``yaws`` (M,) [rad].

        ``radii`` (M,) [m] are their footprints' radii, for the pedestrians' forces; ``walls``
        what they avoid (none by default), ``social`` their forces' constants.
        """
        self.specs = tuple(specs)
        count = len(self.specs)
        self.position = np.asarray(starts, dtype=float).reshape(count, 2).copy()
        self.velocity = np.zeros((count, 2))
        self.yaw = np.asarray(yaws, dtype=float).reshape(count).copy()
        kinds = [spec.motion for spec in self.specs]
        self._scripted = np.array([k in ("path", "curve") for k in kinds], dtype=bool)
        self._people = np.array([k == "person" for k in kinds], dtype=bool)
        self.scripts = Scripted([s for s, m in zip(self.specs, self._scripted, strict=True)
                                 if m])
        self.pedestrians = Pedestrians(
            [s for s, m in zip(self.specs, self._people, strict=True) if m],
            self.position[self._people], np.asarray(radii, dtype=float)[self._people],
            walls if walls is not None else Walls.none(),
            social if social is not None else SocialParams())
        self._time = 0.0
        self._any_scripted, self._any_people = bool(self._scripted.any()), bool(
            self._people.any())
        self._all_people = bool(self._people.all()) and count > 0
        if self._all_people:  # the walkers step the crowd's own arrays
            self.pedestrians.position, self.pedestrians.velocity = self.position, self.velocity
        if self._any_scripted:
            self._place_scripted(0.0)

    @property
    def people(self) -> np.ndarray:
        """Which movers are pedestrians (M,)."""
        return self._people

    def _place_scripted(self, time: float) -> None:
        position, velocity = self.scripts.at(time)
        self.position[self._scripted] = position
        self.velocity[self._scripted] = velocity

    def advance(self, time: float, robots: Robots) -> None:
        """Every mover's pose at ``time`` [s], ``robots`` where they are meanwhile.

        The robots push the pedestrians away
        (:meth:`~apf_mj.movers.social.Pedestrians.forces`). Pedestrians walk from the last
        call's time to ``time``; scripted movers are where their polylines put them at
        ``time``.
        """
        dt, self._time = time - self._time, time
        if self._any_scripted:
            self._place_scripted(time)
        if self._any_people and dt > 0.0:
            walkers = self.pedestrians
            walkers.step(dt, robots)
            if not self._all_people:
                self.position[self._people] = walkers.position
                self.velocity[self._people] = walkers.velocity
        moving = np.hypot(self.velocity[:, 0], self.velocity[:, 1]) > 1e-6
        if moving.any():
            self.yaw = np.where(moving, np.arctan2(self.velocity[:, 1], self.velocity[:, 0]),
                                self.yaw)
