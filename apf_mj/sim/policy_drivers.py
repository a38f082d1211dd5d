"""Learned policies driving runs: observe, ask, drive, for one run or many at once.

:class:`PolicyDrivers` is the :class:`~apf_mj.sim.loop.Drivers` of runs of the
``policy:SPEC`` method (:class:`~apf_mj.nav.policy.PolicyController`). Its update has two
halves, which the Gymnasium environment (:mod:`apf_mj.rl`) calls apart, the policy's answer
between them coming from the learner:

1. :meth:`PolicyDrivers.look`: each live run is observed through its episode
   (:meth:`~apf_mj.sim.episode.Episode.observe`), its rays read, and the observations of all
   of them made in one kernel call (:func:`~apf_mj.nav.policy.observations`);
2. :meth:`PolicyDrivers.drive`: the actions of all of them go through the safety layer and
   the wheel limits in one kernel call (:func:`~apf_mj.nav.policy.drive_actions`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.nav.controller import Command, KnownPoints
from apf_mj.nav.drive import Twist, WheelSpeeds
from apf_mj.nav.fields import Field
from apf_mj.nav.perception import Percept
from apf_mj.nav.policy import PolicyController, drive_actions, observations
from apf_mj.nav.stacking import stack, take
from apf_mj.nav.wall_fill import wall_points
from apf_mj.sim.episode import Episode
from apf_mj.sim.inbox import Inbox
from apf_mj.sim.loop import ControllerDrivers
from apf_mj.sim.sensing import Perception, RangefinderPerception


class PolicyDrivers(ControllerDrivers):
    """Runs driven by policies (one robot file for all), observed and driven together."""

    def __init__(self, episodes: Sequence[Episode], controllers: Sequence[PolicyController],
                 perceptions: Sequence[Perception],
                 inboxes: Sequence[Inbox | None] | None = None) -> None:
        """Drive ``episodes[i]`` with ``controllers[i]`` through ``perceptions[i]``.

        Raises:
            ParameterError: A perception other than the robot's rangefinders (a policy
                observes its rays), or runs of robots with different rays.
        """
        super().__init__(list(episodes), list(controllers), list(perceptions), inboxes)
        self.policies: list[PolicyController] = self.controllers  # type: ignore[assignment]
        if not all(isinstance(p, RangefinderPerception) for p in perceptions):
            raise ParameterError("a policy observes the robot's rays: it runs with the "
                                 "rangefinder perception", "perception")
        robots = {len(e.scenario.robot.ray_adr) for e in episodes}
        if len(robots) > 1:
            raise ParameterError("runs driven together by policies need robots of one ray count")
        self.cutoff = np.array(episodes[0].scenario.robot.ray_cutoff, dtype=float) \
            if episodes else np.zeros(0)
        # The last look: each run's position [m], yaw [rad] and ray hits [m].
        self.position = np.zeros((len(controllers), 2))
        self.yaw = np.zeros(len(controllers))
        self.hits: list[np.ndarray] = [np.zeros((0, 2))] * len(controllers)
        self.restack()

    def replace(self, i: int, episode: Episode, controller: PolicyController,
                perception: RangefinderPerception) -> None:
        """Run ``i`` starts again: a new episode, controller and perception in its place."""
        cast(list, self.episodes)[i] = episode
        self.policies[i] = controller
        cast(list, self.perceptions)[i] = perception
        self.restack()

    def restack(self) -> None:
        """Stack the controllers' settings again (after one was replaced or retuned)."""
        controllers = self.policies
        self.limits = np.array([c.limits for c in controllers], dtype=float).reshape(-1, 2)
        self.drives = stack([c.drive for c in controllers])
        self.safety = stack([c.safety for c in controllers])
        self.top = float(controllers[0].drive.max_wheel_speed) if controllers else 1.0
        self.scale = float(controllers[0].observation.distance_scale) if controllers else 1.0
        outline = controllers[0].outline if controllers else None
        self.outline = outline

    def look(self, live: Sequence[int], told: Sequence[bool]) -> np.ndarray:
        """Observe the runs ``live`` and make their observations, (len(live), N + 5) float32.

        Each run's clearance is exact where ``told``; requests in its inbox (a new goal, new
        settings) are taken first.
        """
        count = len(live)
        rays = len(self.cutoff)
        ranges = np.empty((count, rays))
        measured = np.empty((count, 2))
        goal = np.empty((count, 2))
        for j, i in enumerate(live):
            episode = self.episodes[i]
            position, yaw, _, _ = episode.observe(told[j])
            if self.inboxes[i] is not None:
                self._take_requests(i)
                self.restack()
            perception = self.perceptions[i]
            assert isinstance(perception, RangefinderPerception)  # checked at the start
            ranges[j], self.hits[i] = perception.scan(episode.data)
            self.position[i], self.yaw[i] = position, yaw
            measured[j] = episode.measured()
            goal[j] = episode.goal
        index = np.asarray(live, dtype=np.intp)
        return observations(ranges, self.cutoff, self.position[index], self.yaw[index], goal,
                            measured, self.top, self.scale)

    def drive(self, live: Sequence[int], actions: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The wheel commands of the runs ``live`` for ``actions`` (len(live), 2), as looked at.

        Returns:
            The twists' forward speeds [m/s] and yaw rates [rad/s] after the safety layer,
            (len(live),) each, and the wheel commands (len(live), 2) [rad/s]; each
            controller keeps its own as its last command.
        """
        every = len(live) == len(self.policies) and list(live) == list(range(len(live)))
        index = np.asarray(live, dtype=np.intp)
        assert self.outline is not None  # Controller.__post_init__ sets it
        finite = [wall_points(np.ascontiguousarray(self.hits[i]), self.outline) for i in live]
        known = np.concatenate(finite) if len(finite) > 1 else finite[0] if finite else \
            np.zeros((0, 2))
        owner = np.repeat(np.arange(len(live), dtype=np.intp), [len(f) for f in finite])
        previous = np.array([self.policies[i].wheels for i in live], dtype=float).reshape(-1, 2)
        v, omega, wheels = drive_actions(
            np.ascontiguousarray(actions, dtype=float).reshape(-1, 2),
            self.limits if every else self.limits[index],
            self.position if every else self.position[index],
            self.yaw if every else self.yaw[index],
            KnownPoints(known, owner, np.zeros(len(known))),
            previous, self.episodes[live[0]].dt if live else 0.0,
            self.drives if every else take(self.drives, index),
            self.safety if every else take(self.safety, index), self.outline)
        for j, i in enumerate(live):
            self.policies[i].wheels = WheelSpeeds(float(wheels[j, 0]), float(wheels[j, 1]))
        return v, omega, wheels

    def percept(self, i: int) -> Percept:
        """What run ``i``'s rays found at the last look, grouped into obstacles."""
        return self.perceptions[i].sense(self.episodes[i].data)

    def update(self, live: Sequence[int], told: Sequence[bool]
               ) -> tuple[np.ndarray, list[str], list[tuple[Percept, Command] | None]]:
        """Look, ask each run's policy for its action, and drive them."""
        seen_obs = self.look(live, told)
        actions = np.array([self.policies[i].act(seen_obs[j]) for j, i in enumerate(live)],
                           dtype=float).reshape(-1, 2)
        v, omega, wheels = self.drive(live, actions)
        seen: list[tuple[Percept, Command] | None] = []
        for j, i in enumerate(live):
            if not told[j]:
                seen.append(None)
                continue
            seen.append((self.percept(i), command_of(v[j], omega[j], wheels[j])))
        return wheels, ["policy"] * len(live), seen


def command_of(v: float, omega: float, wheels: np.ndarray) -> Command:
    """A policy's update as a :class:`~apf_mj.nav.controller.Command`: no field, mode ``policy``."""
    zero = np.zeros(2)
    return Command(Field(zero, zero), Twist(float(v), float(omega)),
                   WheelSpeeds(float(wheels[0]), float(wheels[1])), np.zeros((0, 2)), "policy")
