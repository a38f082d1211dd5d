"""Watching a run in MuJoCo's own viewer (``mujoco.viewer.launch_passive``), paced to real time.

:class:`MujocoViewer` is a run observer. At the first controller update it opens the passive
viewer on the run's own ``MjModel`` and ``MjData``, with the camera tracking the robot; at every
update it draws the goal (a green sphere) and the obstacle points the robot sensed (red spheres)
into the viewer's user scene, syncs the viewer and waits until the wall clock has caught up with
simulated time. Closing the window lets the run finish unwatched and unpaced.
"""

from __future__ import annotations

import os
import re
import sys
import time as wallclock
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Protocol

import mujoco
import numpy as np

from apf_mj.errors import InputError
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import StepInfo
from apf_mj.sim.outcome import Outcome

GOAL_RGBA = np.array([0.1, 0.9, 0.1, 0.6], dtype=np.float32)
POINT_RGBA = np.array([0.95, 0.15, 0.1, 1.0], dtype=np.float32)
POINT_RADIUS = 0.04
"""Radius of the spheres drawn at the sensed points [m]."""
MARK_HEIGHT = 0.15
"""Height above the ground of the goal and the sensed points as drawn [m]."""


class ViewerHandle(Protocol):
    """What the run uses of ``mujoco.viewer.Handle``."""

    @property
    def cam(self) -> mujoco.MjvCamera: ...  # noqa: D102

    @property
    def user_scn(self) -> mujoco.MjvScene: ...  # noqa: D102

    def lock(self) -> AbstractContextManager: ...  # noqa: D102

    def is_running(self) -> bool: ...  # noqa: D102

    def sync(self) -> None: ...  # noqa: D102

    def close(self) -> None: ...  # noqa: D102


def has_display() -> bool:
    """Whether a window can open here: always on macOS and Windows, with X or Wayland on Linux."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _check_window() -> None:
    """Refuse a display that no window can open on, before MuJoCo's viewer tries.

    MuJoCo's viewer, given a display it cannot open (``DISPLAY=:99`` with no X server there),
    prints ``ERROR: could not initialize GLFW`` and ends the whole process, exit code 1.

    Raises:
        InputError: GLFW cannot start on this display.
    """
    import warnings

    import glfw

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        started = glfw.init()
    if not started:
        why = next((str(w.message) for w in caught), "no reason given")
        why = re.sub(r"^\(\d+\) b['\"](.*)['\"]$", r"\1", why)  # "(65550) b'X11: ...'"
        where = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or "the default"
        raise InputError(f"--viewer: no window can open on display {where} (GLFW: {why}); "
                         "record the run and open it in Foxglove, or use --camera")


def _launch_passive(model: mujoco.MjModel, data: mujoco.MjData) -> ViewerHandle:  # needs GL
    import mujoco.viewer

    _check_window()
    return mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)


class MujocoViewer:
    """A run observer that shows the run in MuJoCo's passive viewer.

    Attributes:
        speed: Simulated seconds per wall-clock second; 0 runs as fast as it can [-].
        syncs: Updates shown so far.
    """

    def __init__(self, speed: float = 1.0,
                 launch: Callable[[mujoco.MjModel, mujoco.MjData], ViewerHandle] | None = None
                 ) -> None:
        """Check that a window can open, before the run.

        Args:
            speed: Pace of the run.
            launch: Opens the viewer and returns its handle; MuJoCo's passive viewer by default
                (tests pass a stand-in).

        Raises:
            InputError: No display to open a window on.
        """
        if launch is None and not has_display():
            raise InputError("--viewer needs a display, and none is set (DISPLAY and "
                             "WAYLAND_DISPLAY are empty); record the run and open it in "
                             "Foxglove, or use --camera")
        if speed < 0:
            raise InputError(f"viewer speed must be >= 0, got {speed:g}")
        self.speed = speed
        self._launch = launch or _launch_passive
        self._handle: ViewerHandle | None = None
        self.syncs = 0

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Remember the scene; the window opens with the first update."""
        self._scenario = scenario
        self._handle = None
        self._closed = False
        self._started = wallclock.perf_counter()

    def on_step(self, info: StepInfo) -> None:
        """Draw the goal and the sensed points, show the update, wait for the wall clock."""
        if self._closed:
            return
        handle = self._handle
        if handle is None:
            handle = self._handle = self._launch(self._scenario.model, info.data)
            camera = handle.cam
            camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            camera.trackbodyid = self._scenario.robot.body
            camera.distance, camera.elevation = 4.0, -35.0
        if not handle.is_running():
            self._closed = True
            return
        with handle.lock():
            self._draw(handle.user_scn, info.percept.points)
        handle.sync()
        self.syncs += 1
        if self.speed > 0:
            ahead = info.time / self.speed - (wallclock.perf_counter() - self._started)
            if ahead > 0:
                wallclock.sleep(ahead)

    def _draw(self, scene: mujoco.MjvScene, points: np.ndarray) -> None:
        goal = self._scenario.goal
        marks = [(np.r_[goal, MARK_HEIGHT], 0.15, GOAL_RGBA)]
        room = max(int(scene.maxgeom) - 1, 0)
        marks += [(np.r_[p, MARK_HEIGHT], POINT_RADIUS, POINT_RGBA) for p in points[:room]]
        identity = np.eye(3).reshape(-1)
        for i, (pos, radius, rgba) in enumerate(marks):
            mujoco.mjv_initGeom(scene.geoms[i], mujoco.mjtGeom.mjGEOM_SPHERE,
                                np.array([radius, 0.0, 0.0]), pos, identity, rgba)
        scene.ngeom = len(marks)

    def on_end(self, outcome: Outcome) -> None:
        """Close the window."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None
