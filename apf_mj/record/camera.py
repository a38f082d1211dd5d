"""MuJoCo's own picture of a run: offscreen frames as ``foxglove.CompressedImage`` (JPEG).

:class:`OffscreenRenderer` draws the scene with MuJoCo's renderer in an OpenGL context of its
own (:mod:`apf_mj.record.opengl`: EGL first, OSMesa if EGL fails), so it works headless.
:class:`Cameras` holds the cameras of a run and their renderer; :class:`CameraRecorder` is a run
observer that renders each of them at a fixed rate of simulated time and publishes the JPEG
frames on ``/camera/NAME`` in the run's Foxglove context (the MCAP file, the live view). A camera
is:

- ``chase``: behind and above the robot, looking along its heading;
- ``top``: straight down on the robot, x to the right of the picture;
- ``overview``: straight down on the whole world, x to the right, fixed;
- the name of a camera in the world or the robot file.

``chase``, ``top`` and the robot file's cameras ride with the robot: in a world of several
robots, with the one the run follows (its :class:`~apf_mj.model.world.Scenario` is the one the
cameras are made for), and in its recording under that robot's namespace
(``/r2/camera/chase``). ``overview`` and the world's cameras show the world, whichever robot
is followed.

The JPEG encoder is Pillow's, the ``render`` extra (``pip install apf-mj[render]``).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from apf_mj.errors import InputError, did_you_mean, given_twice
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.outputs import OutputError
from apf_mj.record import opengl
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import StepInfo
from apf_mj.sim.outcome import Outcome

if TYPE_CHECKING:
    import foxglove

    from apf_mj.record.video import VideoFile

ROBOT_CAMERAS = ("chase", "top")
"""Built-in cameras that follow the robot, whatever the world."""
WORLD_CAMERAS = ("overview",)
"""Built-in cameras of the whole world, whatever robot the run follows."""
BUILTIN_CAMERAS = (*ROBOT_CAMERAS, *WORLD_CAMERAS)
"""Every built-in camera."""
OVERVIEW_MARGIN = 1.05
"""How much wider than the world the overview's picture is [-]."""
SHADOW_SIZE = 1024
"""Shadow map size [px]: MuJoCo's 4096 doubles the cost of a frame on a software renderer."""


@dataclass(frozen=True)
class CameraOptions:
    """What to render and how often.

    Attributes:
        names: Cameras, each ``chase``, ``top`` or a camera of the model, each once.
        rate: Frames per second of simulated time, per camera [Hz].
        width: Frame width [px].
        height: Frame height [px].
        quality: JPEG quality, 1 to 95 [-].
    """

    names: tuple[str, ...] = ("chase",)
    rate: float = 10.0
    width: int = 640
    height: int = 480
    quality: int = 85

    def __post_init__(self) -> None:
        if not self.names:
            raise InputError("camera: name at least one camera")
        twice = given_twice(self.names)
        if twice is not None:  # two of one camera would be one topic written twice as often
            raise InputError(f"camera {twice!r} is given twice; name each camera once")
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise InputError(f"camera rate must be > 0 Hz, got {self.rate:g}")
        if not (16 <= self.width <= 4096 and 16 <= self.height <= 4096):
            raise InputError(f"camera size must be 16 to 4096 px a side, got "
                             f"{self.width}x{self.height}")
        if not 1 <= self.quality <= 95:
            raise InputError(f"camera JPEG quality must be 1 to 95, got {self.quality}")


class OffscreenRenderer:
    """Renders a compiled model's cameras to RGB arrays, headless.

    Attributes:
        backend: The OpenGL backend in use, ``egl`` or ``osmesa``.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
        """Make the OpenGL context and MuJoCo's render context for ``model``.

        Sets the model's offscreen buffer to ``width`` x ``height``, its shadow map to at most
        :data:`SHADOW_SIZE` and its multisampling off; reflections are not drawn.

        Raises:
            InputError: No offscreen OpenGL is available.
        """
        self._model = model
        self._width, self._height = width, height
        # The picture's size: a bigger buffer, which a world may ask for, is never drawn in,
        # and one past what OpenGL makes (100000 px a side) was a FatalError, a traceback.
        model.vis.global_.offwidth, model.vis.global_.offheight = width, height
        # Cheaper pictures, for a software renderer: smaller shadows, no multisampling.
        model.vis.quality.shadowsize = min(int(model.vis.quality.shadowsize), SHADOW_SIZE)
        model.vis.quality.offsamples = 0
        self.backend, self._gl = opengl.context(width, height)
        self._render = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._render)
        self._scene = mujoco.MjvScene(model, maxgeom=10_000)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._option = mujoco.MjvOption()
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData, camera: mujoco.MjvCamera) -> np.ndarray:
        """The picture from ``camera`` now, shape (height, width, 3), top row first."""
        self._gl.make_current()  # type: ignore[attr-defined]
        mujoco.mjv_updateScene(self._model, data, self._option, None, camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        mujoco.mjr_render(self._viewport, self._scene, self._render)
        mujoco.mjr_readPixels(self._pixels, None, self._viewport, self._render)
        return self._pixels[::-1].copy()

    def close(self) -> None:
        """Free the render context and the OpenGL context."""
        self._render.free()
        self._gl.free()  # type: ignore[attr-defined]


def make_camera(model: mujoco.MjModel, name: str, body: int, prefix: str,
                points: Sequence[ArrayLike] = (), aspect: float = 4 / 3
                ) -> mujoco.MjvCamera:
    """The MuJoCo camera called ``name``: a built-in one or one of the model.

    Args:
        model: The compiled world with the robot (or robots).
        name: The camera's name.
        body: The robot's root body, which ``chase`` and ``top`` track.
        prefix: The robot's name prefix, tried for a camera of the robot file.
        points: Points (x, y) [m] the ``overview`` shows besides the world's geoms (goals).
        aspect: The picture's width over its height, for the ``overview`` [-].

    Raises:
        InputError: No camera of that name (the message lists the cameras there are), or a
            built-in one whose name a camera of the model has too.
    """
    camera = mujoco.MjvCamera()
    if name in BUILTIN_CAMERAS and any(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, n)
                                       >= 0 for n in (name, prefix + name)):
        # The built-in one was drawn, and the model's of that name, asked for, never.
        raise InputError(f"camera {name!r}: the world or robot file has a camera of that name, "
                         f"which the built-in {name} camera hides; rename it (the built-in "
                         f"cameras are {', '.join(BUILTIN_CAMERAS)})")
    if name in ROBOT_CAMERAS:
        camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        camera.trackbodyid = body
        camera.distance, camera.elevation = (2.5, -25.0) if name == "chase" else (6.0, -90.0)
        camera.azimuth = 90.0
        return camera
    if name in WORLD_CAMERAS:
        return overview_camera(model, points, aspect)
    index, _ = camera_index(model, name, prefix)
    camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
    camera.fixedcamid = index
    return camera


def camera_index(model: mujoco.MjModel, name: str, prefix: str) -> tuple[int, bool]:
    """The model's camera ``name`` (of the world, or of the robot under ``prefix``).

    Returns:
        Its index, and whether it is the robot file's (found under ``prefix``).

    Raises:
        InputError: No camera of that name; the message lists the cameras there are.
    """
    for candidate, of_robot in ((name, False), (prefix + name, True)):
        index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, candidate)
        if index >= 0:
            return index, of_robot and bool(prefix)
    known = [model.camera(i).name.removeprefix(prefix) for i in range(model.ncam)]
    raise InputError(f"camera {name!r}: no such camera; there are "
                     f"{', '.join([*BUILTIN_CAMERAS, *known])}"
                     f"{did_you_mean(name, [*BUILTIN_CAMERAS, *known])}")


def follows_robot(model: mujoco.MjModel, name: str, prefix: str) -> bool:
    """Whether camera ``name`` rides with the robot: ``chase``, ``top`` or the robot file's."""
    if name in BUILTIN_CAMERAS:
        return name in ROBOT_CAMERAS
    return camera_index(model, name, prefix)[1]


def overview_camera(model: mujoco.MjModel, points: Sequence[ArrayLike] = (),
                    aspect: float = 4 / 3) -> mujoco.MjvCamera:
    """A fixed camera straight down on the whole world, x to the right of the picture.

    It frames the bounding box of every geom MuJoCo draws by default (groups 0 to 2) but the
    planes, as they stand at the start, and of ``points`` (x, y) [m], with a margin
    (:data:`OVERVIEW_MARGIN`), for a picture ``aspect`` times as wide as high [-].
    """
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    shown = (model.geom_type != mujoco.mjtGeom.mjGEOM_PLANE) & (model.geom_group < 3)
    aabb = model.geom_aabb[shown]  # centre and half sizes in each geom's frame
    rotations = data.geom_xmat[shown].reshape(-1, 3, 3)
    centres = data.geom_xpos[shown] + np.einsum("gij,gj->gi", rotations, aabb[:, :3])
    halves = np.einsum("gij,gj->gi", np.abs(rotations), aabb[:, 3:])
    corners = np.vstack([centres - halves, centres + halves,
                         *[np.r_[np.asarray(p, dtype=float)[:2], 0.0][None] for p in points]])
    if len(corners) == 0:
        corners = np.zeros((1, 3))
    low, high = corners.min(axis=0), corners.max(axis=0)
    half = np.maximum((high[:2] - low[:2]) / 2 * OVERVIEW_MARGIN, 0.5)
    slope = math.tan(math.radians(float(model.vis.global_.fovy)) / 2)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = ((low[0] + high[0]) / 2, (low[1] + high[1]) / 2, 0.0)
    # From the tallest thing's top, the box fits both the picture's height and its width.
    camera.distance = max(half[1] / slope, half[0] / (slope * aspect)) + max(high[2], 0.0)
    camera.elevation, camera.azimuth = -90.0, 90.0
    return camera


def overview_points(scenario: Scenario, goals: Sequence[ArrayLike] | None = None
                    ) -> list[ArrayLike]:
    """The points (x, y) [m] the ``overview`` frames besides the world's geoms.

    The ``goals`` (the scenario's goal if not given) and every point of every mover's route,
    so that a mover is not lost from the picture where its route leaves the walls' box.
    """
    points: list[ArrayLike] = [scenario.goal] if goals is None else list(goals)
    points += [point for mover in scenario.movers for point in mover.spec.points]
    return points


def encode_jpeg(pixels: np.ndarray, quality: int) -> bytes:
    """``pixels`` (H, W, 3) as JPEG bytes.

    Raises:
        InputError: Pillow, the ``render`` extra, is not installed.
    """
    try:
        from PIL import Image
    except ImportError:
        raise InputError("camera frames need Pillow: pip install 'apf-mj[render]'") from None
    out = io.BytesIO()
    Image.fromarray(pixels).save(out, format="JPEG", quality=quality)
    return out.getvalue()


class Cameras:
    """The cameras of a run and the renderer they share, made before the run starts.

    Attributes:
        options: What to render and how often.
        frames: Frames rendered so far, over all cameras.
        seconds: Wall time spent rendering and encoding them [s].
    """

    def __init__(self, scenario: Scenario, options: CameraOptions,
                 goals: Sequence[ArrayLike] | None = None) -> None:
        """Find the cameras and make the renderer now, so that a bad name fails before the run.

        Args:
            scenario: The run's world, and the robot the cameras follow (in a world of several
                robots, the followed one's scenario).
            options: What to render and how often.
            goals: The goals (x, y) [m] the ``overview`` shows; the scenario's if not given.

        Raises:
            InputError: A camera is unknown, Pillow is missing, or no offscreen OpenGL works.
        """
        robot = scenario.robot
        self.options = options
        self._robot = robot
        model = scenario.model
        points = overview_points(scenario, goals)
        aspect = options.width / options.height
        self._cameras = {name: make_camera(model, name, robot.body, robot.prefix, points, aspect)
                         for name in options.names}
        self.following = frozenset(name for name in options.names
                                   if follows_robot(model, name, robot.prefix))
        """The cameras that ride with the robot (``chase``, ``top``, the robot file's)."""
        encode_jpeg(np.zeros((2, 2, 3), dtype=np.uint8), options.quality)  # Pillow, now
        self._renderer: OffscreenRenderer | None = OffscreenRenderer(
            model, options.width, options.height)
        self.frames = 0
        self.seconds = 0.0

    def pictures(self, data: mujoco.MjData) -> dict[str, np.ndarray]:
        """Each camera's picture now, (height, width, 3) RGB.

        The chase camera looks along the heading its robot has in ``data``.
        """
        import time

        if self._renderer is None:
            raise InputError("camera: the renderer is closed")
        started = time.perf_counter()
        pictures = {}
        for name, camera in self._cameras.items():
            if name == "chase":
                camera.azimuth = math.degrees(self._robot.pose(data)[1])
            pictures[name] = self._renderer.render(data, camera)
        self.frames += len(pictures)
        self.seconds += time.perf_counter() - started
        return pictures

    def jpeg(self, picture: np.ndarray) -> bytes:
        """A picture as JPEG, at the options' quality; the time counts in :attr:`seconds`."""
        import time

        started = time.perf_counter()
        encoded = encode_jpeg(picture, self.options.quality)
        self.seconds += time.perf_counter() - started
        return encoded

    def jpegs(self, data: mujoco.MjData) -> dict[str, bytes]:
        """Each camera's picture now as JPEG (:meth:`pictures`)."""
        return {name: self.jpeg(p) for name, p in self.pictures(data).items()}

    def close(self) -> None:
        """Free the renderer; safe to call twice."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def camera_topic(name: str, robot: str | None = None) -> str:
    """Camera ``name``'s topic: ``/camera/NAME``, or ``/ROBOT/camera/NAME`` under a robot's."""
    return f"/camera/{name}" if robot is None else f"/{robot}/camera/{name}"


class CameraRecorder:
    """A run observer that renders the cameras at their rate and hands the frames on.

    Each camera's frames go to ``/camera/NAME`` in a Foxglove context (the MCAP file, the live
    view), and one camera's also to a video file, as asked. In the recording of several
    robots, the cameras that ride with the followed robot go under its namespace instead
    (:func:`camera_topic`).
    """

    def __init__(self, cameras: Cameras, context: foxglove.Context | None = None,
                 video: VideoFile | None = None, robot: str | None = None) -> None:
        """Make the channels in ``context``; ``video`` takes the frames of its camera.

        ``robot`` is the followed robot's name in a world of several robots, None for one.
        """
        from foxglove.channels import CompressedImageChannel

        self.cameras = cameras
        self.video = video
        self.failure: str | None = None
        """Why the video could not be written, if it could not; the run went on without it."""
        owners = {name: robot if name in cameras.following else None
                  for name in cameras.options.names}
        self._frames = {name: name if owner is None else f"{owner}/{name}"
                        for name, owner in owners.items()}
        self._channels = {} if context is None else {
            name: CompressedImageChannel(camera_topic(name, owner), context=context)
            for name, owner in owners.items()}
        self._due = 0.0

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """The first frames come with the first update."""
        self._due = 0.0

    def on_step(self, info: StepInfo) -> None:
        """Render each camera when a frame is due; publish it and write it to the video."""
        if info.time + 1e-9 < self._due:
            return
        from foxglove.messages import CompressedImage

        from apf_mj.record.topic_table import stamp

        self._due += 1.0 / self.cameras.options.rate
        ts, ns = stamp(info.time)
        for name, picture in self.cameras.pictures(info.data).items():
            if name in self._channels:
                self._channels[name].log(CompressedImage(
                    timestamp=ts, frame_id=self._frames[name], data=self.cameras.jpeg(picture),
                    format="jpeg"), log_time=ns)
            if self.video is not None and name == self.video.camera:
                try:
                    self.video.write(picture)
                except OutputError as exc:
                    self.failure, self.video = str(exc), None

    def on_end(self, outcome: Outcome) -> None:
        """Finish the video and free the renderer."""
        try:
            if self.video is not None:
                self.video.close()
        except OutputError as exc:
            self.failure = str(exc)
        finally:
            self.cameras.close()
