"""An update as one row of numbers: where each number sits, and its capture from a StepInfo.

The row holds all that the publisher builds an update's messages from
(:meth:`~apf_mj.record.publisher.Publisher.publish`), but the mode, which travels beside it as
text. A recording in another process (:mod:`~apf_mj.record.background`) is sent the rows, a
batch at a time; in the run's own process the publisher captures each update into a row of its
own. Either way the messages are built from the same float64 numbers.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING

import numpy as np

from apf_mj.record.estimate_scene import NUMBERS, Sighted, estimate_numbers

if TYPE_CHECKING:
    import mujoco

    from apf_mj.model.robot import Robot
    from apf_mj.sim.loop import StepInfo

TIME, GOAL_DISTANCE, CLEARANCE, OBSTACLES = 0, 1, 2, 3
POSITION, ATTRACTIVE, REPULSIVE = slice(4, 6), slice(6, 8), slice(8, 10)
WHEELS, MEASURED, TWIST, GOAL = slice(10, 12), slice(12, 14), slice(14, 16), slice(16, 18)
BASE_POSITION, BASE_QUAT = slice(18, 21), slice(21, 25)
"""Where the fixed part of a row holds each number, as :class:`UpdateLayout` lists them."""
FIXED = 25
"""Numbers in the fixed part of a row; the bodies' poses and the scan follow."""


@dataclasses.dataclass(frozen=True)
class UpdateLayout:
    """Where each number of an update sits in its record, one float64 row.

    The row holds what :meth:`~apf_mj.record.publisher.Publisher.publish` builds the update's
    messages from: time [s], goal distance and clearance [m], the count of obstacles sensed,
    position (2) [m], the attractive and repulsive forces (2 each) [N, nominal], commanded and
    measured wheel speeds (2 each) [rad/s], the commanded twist (v [m/s], omega [rad/s]), the
    goal (2) [m], the base's position (3) [m] and quaternion (w, x, y, z); then the link
    bodies' positions, rotation matrices and quaternions
    (:attr:`~apf_mj.record.robot_scene.RobotScene.bodies`, in order) and the rangefinders' raw
    readings. The mode travels beside the row, as text.

    Attributes:
        bodies: Bodies whose poses the row holds (the links' and their parents').
        rays: Rangefinders.
        movers: Movers (mocap bodies), whose poses follow: position (3) [m] and
            quaternion (w, x, y, z) each; none in a static world.
        estimates: Movers the controller's tracker reports, whose estimates end the row
            (:mod:`~apf_mj.record.estimate_scene`); 0 for a controller that does not track.
    """

    bodies: int
    rays: int
    movers: int = 0
    estimates: int = 0

    @functools.cached_property
    def xpos(self) -> slice:
        """The bodies' positions, 3 each [m]."""
        return slice(FIXED, FIXED + 3 * self.bodies)

    @functools.cached_property
    def xmat(self) -> slice:
        """The bodies' rotation matrices, 9 each, row-major."""
        return slice(self.xpos.stop, self.xpos.stop + 9 * self.bodies)

    @functools.cached_property
    def xquat(self) -> slice:
        """The bodies' quaternions, 4 each (w, x, y, z)."""
        return slice(self.xmat.stop, self.xmat.stop + 4 * self.bodies)

    @functools.cached_property
    def raw_ranges(self) -> slice:
        """The rangefinders' readings as MuJoCo gives them [m]."""
        return slice(self.xquat.stop, self.xquat.stop + self.rays)

    @functools.cached_property
    def mover_poses(self) -> slice:
        """The movers' poses, 7 each: position (3) [m], quaternion (w, x, y, z)."""
        return slice(self.raw_ranges.stop, self.raw_ranges.stop + 7 * self.movers)

    @functools.cached_property
    def mover_estimates(self) -> slice:
        """The tracked movers' estimates, :data:`NUMBERS` each, NaN where none."""
        return slice(self.mover_poses.stop, self.mover_poses.stop + NUMBERS * self.estimates)

    @functools.cached_property
    def size(self) -> int:
        """Numbers in a row."""
        return self.mover_estimates.stop



class Capture:
    """Copies updates into the rows of a buffer, laid out as an :class:`UpdateLayout` says.

    A row and the mode are all :meth:`~apf_mj.record.publisher.Publisher.publish` needs: a
    recording in another process (:mod:`~apf_mj.record.background`) is sent the rows. The views
    into each row are made once.

    Attributes:
        rows: The buffer, shape (n, layout size).
    """

    def __init__(self, robot: Robot, bodies: np.ndarray, layout: UpdateLayout, rows: int = 1,
                 mocap: np.ndarray | None = None, sight: Sighted | None = None) -> None:
        """A buffer of ``rows`` updates of ``robot``, with the poses of ``bodies``.

        ``mocap`` are the movers' indices into ``MjData.mocap_pos`` (as many as
        ``layout.movers``); their poses follow. ``sight`` is the controller's sight of the
        movers, whose estimates end each row where ``layout.estimates`` makes room.
        """
        self.rows = np.zeros((rows, layout.size))
        self._sight = sight if layout.estimates else None
        self._estimates = [row[layout.mover_estimates].reshape(layout.estimates, NUMBERS)
                           for row in self.rows]
        self._mocap = None if mocap is None or not len(mocap) else np.asarray(mocap, np.intp)
        self._movers = [row[layout.mover_poses].reshape(-1, 7) for row in self.rows]
        self._body = robot.body
        self._bodies = np.ascontiguousarray(bodies, dtype=np.intp)
        self._adr = np.ascontiguousarray(robot.ray_adr, dtype=np.intp)
        self._views = [(row, row[layout.xpos].reshape(-1, 3), row[layout.xmat].reshape(-1, 9),
                        row[layout.xquat].reshape(-1, 4), row[layout.raw_ranges],
                        row[BASE_POSITION], row[BASE_QUAT])
                       for row in self.rows]
        self._data: tuple[mujoco.MjData, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None
        self._data = None

    def _arrays(self, data: mujoco.MjData
                ) -> tuple[mujoco.MjData, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``data``'s poses and sensor readings, as views made once per ``data``."""
        views = self._data
        if views is None or views[0] is not data:
            views = self._data = data, data.xpos, data.xmat, data.xquat, data.sensordata
        return views

    def __call__(self, info: StepInfo, k: int = 0) -> np.ndarray:
        """Copy what update ``info`` publishes into row ``k``; returns the row."""
        command = info.command
        field = command.field
        row = self._views[k][0]
        # One assignment of plain floats for the fixed part: far fewer NumPy calls than a
        # slice each, and the same float64 values.
        row[:BASE_POSITION.start] = (
            info.time, info.goal_distance, info.clearance, len(info.percept.points),
            *info.position.tolist(), *field.attractive.tolist(), *field.repulsive.tolist(),
            *command.wheels, *info.measured, *command.twist, *info.goal.tolist())
        if self._sight is not None:
            estimate_numbers(self._sight.movers, info.position, self._estimates[k])
        return self._poses(k, info.data)

    def _poses(self, k: int, data: mujoco.MjData) -> np.ndarray:
        """The poses and the raw scan of ``data`` into row ``k``; returns the row."""
        row, xpos, xmat, xquat, raw, base_position, base_quat = self._views[k]
        _, all_xpos, all_xmat, all_xquat, sensordata = self._arrays(data)
        body = self._body
        base_position[:], base_quat[:] = all_xpos[body], all_xquat[body]
        bodies = self._bodies
        if len(bodies):
            all_xpos.take(bodies, axis=0, out=xpos)
            all_xmat.take(bodies, axis=0, out=xmat)
            all_xquat.take(bodies, axis=0, out=xquat)
        sensordata.take(self._adr, out=raw)
        if self._mocap is not None:
            movers = self._movers[k]
            movers[:, :3] = data.mocap_pos[self._mocap]
            movers[:, 3:] = data.mocap_quat[self._mocap]
        return row

