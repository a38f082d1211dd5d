"""One field controller's run, its update straight from the rangefinders in one kernel call.

:class:`~apf_mj.sim.loop.ControllerDrivers` senses (:meth:`RangefinderPerception.sense
<apf_mj.sim.sensing.RangefinderPerception.sense>`) and then asks the controller
(:meth:`Controller.update <apf_mj.nav.controller.Controller.update>`), each a few kernel calls
and the Python between them. For a plain field controller sensing through its robot's own
rangefinders, :class:`FieldDrivers` makes the same calls inside one kernel,
:func:`scan_update`: the same numbers, bit for bit, without the Python between them. It is one
:class:`~apf_mj.sim.loop.Drivers` of the one loop, chosen by :meth:`FieldDrivers.fits`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from apf_mj.model.robot import Robot
from apf_mj.nav.controller import Command, Controller, SteerSettings, field_update
from apf_mj.nav.drive import Twist, WheelSpeeds
from apf_mj.nav.fields import Field
from apf_mj.nav.jit import bound, kernel
from apf_mj.nav.perception import Percept, label_scans
from apf_mj.sim.episode import Episode, observation
from apf_mj.sim.sensing import Perception, RangefinderPerception, read_scan


class Rays(NamedTuple):
    """The rangefinders' readings as :func:`~apf_mj.sim.sensing.read_scan` takes them.

    Attributes:
        sensordata: ``MjData.sensordata``, a view of the live data.
        adr: The rangefinders' addresses in it, by bearing.
        cutoff: Their cutoffs [m].
        site_xpos: ``MjData.site_xpos`` [m], a view.
        site_xmat: ``MjData.site_xmat``, a view.
        sites: The rays' sites, by bearing.
    """

    sensordata: np.ndarray
    adr: np.ndarray
    cutoff: np.ndarray
    site_xpos: np.ndarray
    site_xmat: np.ndarray
    sites: np.ndarray


class Grouping(NamedTuple):
    """How :func:`~apf_mj.nav.perception.label_scans` groups the rays into obstacles.

    Attributes:
        spacing: Angle between neighbouring rays [rad].
        circular: Whether the last ray neighbours the first.
        gap_factor: Allowed gap as a multiple of the arc between neighbouring rays [-].
        min_gap: Allowed gap however close the hits are [m].
    """

    spacing: float
    circular: bool
    gap_factor: float
    min_gap: float


class Buffers(NamedTuple):
    """What :func:`scan_update` writes, in arrays made once per run (N rays).

    Attributes:
        ranges: The ranges by bearing (N,) [m], ``inf`` for no hit.
        hits: The hit points (N, 2) [m], NaN for none.
        labels: Each ray's obstacle (N,), -1 where free.
        points: The first ``count`` rows: the obstacles' nearest points (N, 2) [m].
        grown: The same rows grown by the outline (N, 2) [m].
        command: The attractive and repulsive forces (x, y each), the twist ``v`` [m/s] and
            ``omega`` [rad/s], the wheel speeds (left, right) [rad/s], and ``count``: (9,).
    """

    ranges: np.ndarray
    hits: np.ndarray
    labels: np.ndarray
    points: np.ndarray
    grown: np.ndarray
    command: np.ndarray


COMMAND = ("ax", "ay", "rx", "ry", "v", "omega", "left", "right", "count")
"""The names of :attr:`Buffers.command`'s entries, in order."""


@kernel
def scan_update(pose: tuple, judging: tuple, rays: Rays, grouping: Grouping,
                previous: np.ndarray, dt: float, code: int, apf: np.ndarray,
                settings: SteerSettings, out: Buffers, time: float, field: bool, nstep: int
                ) -> tuple[float, float, float, float, float, int, int]:
    """The observation, the scan, its obstacles and a field controller's update, in one call.

    What :meth:`Episode.observe <apf_mj.sim.episode.Episode.observe>`'s kernel
    (:func:`~apf_mj.sim.episode.observation`, on ``pose`` and ``judging``: the episode's
    :attr:`~apf_mj.sim.episode.Episode.pose_arguments` and
    :attr:`~apf_mj.sim.episode.Episode.judge_arguments`, at ``time`` [s], ``field`` and
    ``nstep`` as the episode has them), then
    :meth:`RangefinderPerception.sense <apf_mj.sim.sensing.RangefinderPerception.sense>` and
    :func:`~apf_mj.nav.controller.field_update` compute, on the same values in the same order.
    ``previous`` is the last wheel speeds (1, 2) [rad/s], replaced by the new ones; ``code``,
    ``apf`` and ``settings`` the controller's
    :attr:`~apf_mj.nav.controller.Controller.field_settings`. The update goes into ``out``;
    returned are ``observation``'s answers, for
    :meth:`Episode.observed <apf_mj.sim.episode.Episode.observed>`.
    """
    x, y, heading, distance, bound, found, steps = observation(pose, judging, time, field,
                                                               nstep)
    goal = pose[2]
    position, yaw = np.empty((1, 2)), np.empty(1)
    position[0, 0], position[0, 1], yaw[0] = x, y, heading
    ranges, hits = read_scan(rays.sensordata, rays.adr, rays.cutoff, rays.site_xpos,
                             rays.site_xmat, rays.sites)
    labels, _, nearest = label_scans(ranges.reshape(1, -1), hits.reshape(1, -1, 2),
                                     grouping.spacing, grouping.circular, grouping.gap_factor,
                                     grouping.min_gap)
    k = len(nearest)
    points = np.empty((k, 2))
    for i in range(k):
        points[i, 0], points[i, 1] = hits[nearest[i], 0], hits[nearest[i], 1]
    attractive, repulsive, v, omega, wheels, grown = field_update(
        points, hits, position, yaw, goal.reshape(1, 2), previous, dt, code, apf, settings)
    out.ranges[:] = ranges
    out.hits[:, :] = hits
    out.labels[:] = labels[0]
    out.points[:k] = points
    out.grown[:k] = grown
    command = out.command
    command[0], command[1] = attractive[0, 0], attractive[0, 1]
    command[2], command[3] = repulsive[0, 0], repulsive[0, 1]
    command[4], command[5] = v[0], omega[0]
    command[6], command[7] = wheels[0, 0], wheels[0, 1]
    command[8] = k
    previous[0, 0], previous[0, 1] = wheels[0, 0], wheels[0, 1]
    return x, y, heading, distance, bound, found, steps


_FIELD = ("field",)
_UNSEEN: tuple[tuple[Percept, Command] | None] = (None,)
"""The one run's mode, and what it shows when nobody watches it."""


class FieldDrivers:
    """One plain field controller's run through its robot's rangefinders (:meth:`fits`)."""

    def __init__(self, episode: Episode, controller: Controller,
                 perception: RangefinderPerception) -> None:
        """Drive ``episode`` with ``controller``, sensing as ``perception`` senses."""
        self.episode, self.controller = episode, controller
        robot, data, grouping = perception.robot, episode.data, perception.grouping
        self._rays = Rays(data.sensordata, robot.ray_adr, robot.ray_cutoff, data.site_xpos,
                          data.site_xmat, robot.ray_sites)
        self._grouping = Grouping(float(robot.ray_spacing), bool(robot.ray_circular),
                                  float(grouping.gap_factor), float(grouping.min_gap))
        n = len(robot.ray_adr)
        self._out = Buffers(np.zeros(n), np.zeros((n, 2)), np.zeros(n, dtype=np.intp),
                            np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(len(COMMAND)))
        # The last wheel speeds (1, 2) [rad/s], which scan_update replaces by the new ones, and
        # the controller's wheels they were last taken from or given as.
        self._previous = np.zeros((1, 2))
        self._previous[0] = self._wheels = controller.wheels
        self._arguments()
        self._update = bound(scan_update, *self._made, 0.0, True, episode.nstep)

    def _follow(self) -> None:
        """Take in what an observer changed since the last update.

        The controller's wheels (set or reset), its settings (retuned), the episode's goal.
        """
        controller = self.controller
        if controller.wheels is not self._wheels:
            self._previous[0] = self._wheels = controller.wheels
        if controller.field_settings is not self._settings or \
                self.episode.pose_arguments is not self._pose:
            self._arguments()

    def _arguments(self) -> None:
        """Make :func:`scan_update`'s arguments (``_made``) anew.

        From the episode's pose arguments and the controller's settings as they are now, kept
        in ``_pose`` and ``_settings`` to tell when they change.
        """
        episode = self.episode
        self._pose, self._settings = episode.pose_arguments, self.controller.field_settings
        self._made = (self._pose, episode.judge_arguments, self._rays, self._grouping,
                      self._previous, episode.dt, *self._settings, self._out)

    @staticmethod
    def fits(controller: Controller, perception: Perception, robot: Robot) -> bool:
        """Whether these drivers can drive a run of ``controller`` through ``perception``.

        A :class:`~apf_mj.nav.controller.Controller` itself (a subclass makes its update its
        own way), sensing through ``robot``'s own rangefinders.
        """
        return (type(controller) is Controller and type(perception) is RangefinderPerception
                and perception.robot is robot)

    def reason(self, i: int) -> str:
        """Nothing: a field controller's run is always in ``field``."""
        return ""

    def update(self, live: Sequence[int], told: Sequence[bool]
               ) -> tuple[tuple[WheelSpeeds], tuple[str], tuple[tuple[Percept, Command] | None]]:
        """Observe the run, sense and update its controller, in one kernel call.

        Between updates only the run's observers can change it (retune the controller, set its
        wheels, move the goal), so a run nobody watches is not looked at for changes.
        """
        if told[0]:
            self._follow()
        episode = self.episode
        episode.observed(*self._update(*self._made, episode.data.time, episode.field,
                                       episode.nstep), told[0])
        _, _, _, _, v, omega, left, right, count = self._out.command.tolist()
        # A named tuple's own constructor is Python; the tuple's makes the same object faster.
        wheels = self.controller.wheels = self._wheels = tuple.__new__(WheelSpeeds, (left, right))
        if not told[0]:
            return (wheels,), _FIELD, _UNSEEN
        # Views of the buffers the next update overwrites: observers read an update during
        # their call (StepInfo), as they read the live MjData, and copy what they keep.
        out, k = self._out, int(count)
        forces = out.command
        percept = tuple.__new__(Percept, (out.points[:k], out.ranges, out.labels, out.hits))
        command = tuple.__new__(Command, (
            tuple.__new__(Field, (forces[0:2], forces[2:4])), tuple.__new__(Twist, (v, omega)),
            wheels, out.grown[:k], "field"))
        return (wheels,), _FIELD, ((percept, command),)
