"""Worlds: load a world file, attach a robot at its start, compile, list the obstacles.

A world is a plain MJCF file with a floor, static obstacles and two sites, ``start`` (position and
yaw of its x axis: the robot's initial pose) and ``goal``. It holds no robot: the robot file is
attached with :class:`mujoco.MjSpec` at the start pose, and the pair is compiled together. The
robot's ``<option>`` (timestep, integrator) governs the compiled pair, since the controller is
tuned to it.

Obstacles are every colliding geom of the world that is not a plane and not a mover's: boxes and
cylinders, in any body nesting and orientation, and any other geom type. Movers are the mocap
bodies (:mod:`apf_mj.model.movers`); a world without one is static.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from apf_mj.errors import MissingPoseError, ModelError, ParameterError, PlacementError
from apf_mj.model.mjcf_files import compile_spec, load_spec
from apf_mj.model.movers import Mover, check_routes, find_movers, place_at_start
from apf_mj.model.robot import MAX_RAYS, Robot, footprint_height, robot_root, world_hint
from apf_mj.model.world_checks import MAX_EXTENT, MAX_TIMESTEP, check_geoms, check_support
from apf_mj.nav.jit import kernel
from apf_mj.nav.params import check_float, fits_float

ROBOT_PREFIX = "robot/"


def wrap_yaw(yaw: float) -> float:
    """``yaw`` [rad] beyond a full turn either way as the same heading in [-pi, pi] [rad].

    The heading is the one the sine and cosine of ``yaw`` give (as the start's quaternion
    does): their reduction is exact, where subtracting multiples of a rounded 2 pi is not
    for a huge ``yaw`` (1e300). A ``yaw`` within a turn, NaN and the infinities are returned
    as they are, so a start written as 3.141593 stays the heading it was.
    """
    if not math.isfinite(yaw) or abs(yaw) <= math.tau:
        return yaw
    return math.atan2(math.sin(yaw), math.cos(yaw))


@dataclass(frozen=True)
class Pose2D:
    """A planar pose in the world frame.

    Attributes:
        x: Position along the world x axis [m].
        y: Position along the world y axis [m].
        yaw: Heading, counter-clockwise from the world x axis [rad].
    """

    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        """Take a heading beyond a full turn into [-pi, pi] (:func:`wrap_yaw`).

        Raises:
            ParameterError: ``x``, ``y`` or ``yaw`` is not a number (a str, a bool, None),
                or one no float holds (10**400).
        """
        for name in ("x", "y", "yaw"):
            check_float(getattr(self, name), f"pose {name}", name)
        object.__setattr__(self, "yaw", wrap_yaw(self.yaw))

    @property
    def xy(self) -> np.ndarray:
        """Position as an array (2,) [m]."""
        return np.array([self.x, self.y])


@dataclass(frozen=True)
class Obstacle:
    """One obstacle geom, at its pose in the compiled model.

    Attributes:
        geom: Geom id in the compiled model.
        name: Geom name, or ``geom <id>`` for an unnamed one.
        kind: MuJoCo geom type name without prefix: ``box``, ``cylinder``, ``sphere``, ...
        size: MuJoCo geom size (half-extents, radius/half-length, ...) [m].
        pos: Centre in the world (3,) [m].
        rot: Rotation matrix to the world (3, 3).
        aabb: Bounding box in the geom's frame: centre (3,) and half-extents (3,) [m].
    """

    geom: int
    name: str
    kind: str
    size: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    aabb: np.ndarray

    def contains(self, point: np.ndarray) -> bool:
        """Whether a world point (3,) lies inside the geom (its bounding box if not a primitive)."""
        return bool(self.contains_points(np.asarray(point, dtype=float).reshape(1, 3))[0])

    def contains_points(self, points: np.ndarray) -> np.ndarray:
        """Which world points (N, 3) lie inside the geom; other types use ``aabb``."""
        local = (np.asarray(points, dtype=float) - self.pos) @ self.rot
        return _inside(self.kind, local, self.size, self.aabb)

    def footprint_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper (x, y) corners of the world box around the geom [m]."""
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        centre, half = self.aabb[:3], self.aabb[3:]
        world = self.pos + (centre + corners * half) @ self.rot.T
        return world[:, :2].min(axis=0), world[:, :2].max(axis=0)


def _inside(kind: str, local: np.ndarray, size: np.ndarray, aabb: np.ndarray) -> np.ndarray:
    """Which points (..., 3), in geom frames, lie inside geoms of ``kind``.

    ``size`` (..., 3) and ``aabb`` (..., 6) broadcast against the points: one geom or many.
    """
    s = size
    radial = np.hypot(local[..., 0], local[..., 1])
    if kind == "box":
        return np.all(np.abs(local) <= s, axis=-1)
    if kind == "cylinder":
        return (radial <= s[..., 0]) & (np.abs(local[..., 2]) <= s[..., 1])
    if kind == "sphere":
        return np.linalg.norm(local, axis=-1) <= s[..., 0]
    if kind == "capsule":
        axial = np.maximum(0.0, np.abs(local[..., 2]) - s[..., 1])
        return np.hypot(radial, axial) <= s[..., 0]
    if kind == "ellipsoid":
        return np.sum((local / s) ** 2, axis=-1) <= 1.0
    centre, half = aabb[..., :3], aabb[..., 3:]
    return np.all(np.abs(local - centre) <= half, axis=-1)


def first_containing(obstacles: Sequence[Obstacle], points: np.ndarray) -> Obstacle | None:
    """The first obstacle that holds any of the world ``points`` (M, 3), or None.

    Vectorised over the obstacles of each kind, for worlds of many thousands.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    first = len(obstacles)
    kinds: dict[str, list[int]] = {}
    for i, obstacle in enumerate(obstacles):
        kinds.setdefault(obstacle.kind, []).append(i)
    for kind, index in kinds.items():
        group = [obstacles[i] for i in index]
        pos = np.array([o.pos for o in group])[:, None, :]
        rot = np.array([o.rot for o in group])
        local = np.einsum("nmi,nij->nmj", points[None, :, :] - pos, rot)
        size = np.array([o.size for o in group])[:, None, :]
        aabb = np.array([o.aabb for o in group])[:, None, :]
        hits = np.flatnonzero(_inside(kind, local, size, aabb).any(axis=1))
        if hits.size:
            first = min(first, index[int(hits[0])])
    return obstacles[first] if first < len(obstacles) else None


class ObstacleContacts:
    """Finds contacts between the robot and an obstacle.

    Attributes:
        robot: Which geoms are the robot's, shape (ngeom,).
        obstacle: Which geoms are obstacles, shape (ngeom,).
    """

    def __init__(self, model: mujoco.MjModel, robot: Robot,
                 obstacles: tuple[Obstacle, ...], movers: tuple[Mover, ...] = ()) -> None:
        """Mark the robot's geoms and the obstacles' (the ``movers``' too) once."""
        self.robot = np.zeros(model.ngeom, dtype=bool)
        self.robot[robot.geoms] = True
        self.obstacle = np.zeros(model.ngeom, dtype=bool)
        self.obstacle[[o.geom for o in obstacles]] = True
        self._names = {o.geom: o.name for o in obstacles}
        for mover in movers:
            self.obstacle[list(mover.geoms)] = True
            self._names.update({g: mover.name for g in mover.geoms})
        self.moving = frozenset(g for mover in movers for g in mover.geoms)
        """The movers' geoms."""

    def add(self, geoms: Sequence[int], name: str) -> None:
        """Count ``geoms`` (another robot's) as an obstacle named ``name`` from now on."""
        self.obstacle[list(geoms)] = True
        self._names.update({int(g): name for g in geoms})

    def hit(self, data: mujoco.MjData) -> str | None:
        """Name of an obstacle the robot touches, else None."""
        if data.ncon == 0:
            return None
        pairs = data.contact.geom
        first = first_touch(pairs, self.robot, self.obstacle)
        return None if first < 0 else self.name(pairs[first])

    def name(self, pair: np.ndarray) -> str:
        """Name of the obstacle of a contact's geom ``pair`` (2,) that touches the robot."""
        a, b = int(pair[0]), int(pair[1])
        return self._names[b if self.obstacle[b] else a]

    def hit_geom(self, data: mujoco.MjData) -> int:
        """The obstacle or mover geom the robot touches, else -1."""
        if data.ncon == 0:
            return -1
        pairs = data.contact.geom
        first = first_touch(pairs, self.robot, self.obstacle)
        if first < 0:
            return -1
        a, b = int(pairs[first, 0]), int(pairs[first, 1])
        return b if self.obstacle[b] else a

    def name_of(self, geom: int) -> str:
        """Name of the obstacle or mover of ``geom``."""
        return self._names[geom]


@kernel
def first_touch(pairs: np.ndarray, robot: np.ndarray, obstacle: np.ndarray) -> int:
    """The first contact (ncon, 2) between a ``robot`` geom and an ``obstacle`` geom, or -1.

    ``robot`` and ``obstacle`` mark the geoms (ngeom,):
    :attr:`ObstacleContacts.robot` and :attr:`ObstacleContacts.obstacle`.
    """
    for i in range(pairs.shape[0]):
        a, b = pairs[i, 0], pairs[i, 1]
        if (robot[a] and obstacle[b]) or (robot[b] and obstacle[a]):
            return i
    return -1



@dataclass(frozen=True)
class Scenario:
    """A world with the robot attached, compiled, and the task in it.

    Attributes:
        world_path: The world file.
        robot_path: The robot file.
        model: The compiled world with the robot.
        robot: The robot's parts inside ``model``.
        start: The robot's initial pose.
        goal: The goal position (2,) [m].
        obstacles: Every obstacle geom.
        movers: Every mover (mocap body); none in a static world.
    """

    world_path: Path
    robot_path: Path
    model: mujoco.MjModel
    robot: Robot
    start: Pose2D
    goal: np.ndarray
    obstacles: tuple[Obstacle, ...]
    movers: tuple[Mover, ...] = ()

    @property
    def obstacle_geoms(self) -> np.ndarray:
        """Geom ids of the obstacles."""
        return np.array([o.geom for o in self.obstacles], dtype=int)

    @property
    def name(self) -> str:
        """Short name of the world: its file stem."""
        return self.world_path.stem

    def make_data(self) -> mujoco.MjData:
        """Fresh simulation data with the robot at its start and derived quantities computed."""
        data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, data)
        return data


def _site_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> Pose2D | None:
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    if site < 0:
        return None
    x_axis = data.site_xmat[site].reshape(3, 3)[:, 0]
    pos = data.site_xpos[site]
    return Pose2D(float(pos[0]), float(pos[1]), math.atan2(x_axis[1], x_axis[0]))


def load_scenario(
    world_path: Path | str,
    robot_path: Path | str,
    start: Pose2D | None = None,
    goal: tuple[float, float] | None = None,
) -> Scenario:
    """Load a world, attach the robot at the start pose and compile the pair.

    Args:
        world_path: World MJCF file.
        robot_path: Robot MJCF file.
        start: Initial pose; overrides the world's ``start`` site.
        goal: Goal position [m]; overrides the world's ``goal`` site.

    Raises:
        ParameterError: A path that is no str or path, a start that is no Pose2D, or a goal
            that is not two numbers.
        ModelError: A file does not load, the robot lacks a part, the start or goal is missing,
            inside an obstacle, or the robot collides at its start.
    """
    for path, label in ((world_path, "world_path"), (robot_path, "robot_path")):
        if not isinstance(path, (str, Path)) or not str(path).strip() or "\0" in str(path):
            raise ParameterError(f"{label} must be a file path, got {path!r}", label)
    if start is not None and not isinstance(start, Pose2D):
        raise ParameterError(f"start must be a Pose2D or None, not {type(start).__name__}",
                             "start")
    if goal is not None:
        pair = tuple(goal) if isinstance(goal, Iterable) else ()
        if len(pair) != 2 or not all(fits_float(v) for v in pair):
            raise ParameterError(f"goal must be two numbers (x, y) or None, got {goal!r}",
                                 "goal")
    world_path, robot_path = Path(world_path), Path(robot_path)
    world = load_spec(world_path, "world")
    robot_spec = load_spec(robot_path, "robot", MAX_RAYS)

    sites_model = compile_spec(world, "world", world_path)
    sites_data = mujoco.MjData(sites_model)
    mujoco.mj_kinematics(sites_model, sites_data)
    check_geoms(sites_model, sites_data, world_path)
    from apf_mj.model.fleet_spec import fleet_names  # it imports this module

    several = fleet_names(sites_model)
    if several:
        raise ModelError(f"world file {world_path}: holds {len(several)} robots "
                         f"({', '.join(several)}), each with its own start and goal; it runs "
                         "with 'apf-mj run' or 'apf-mj bench', which drive every robot, not "
                         "as a one-robot world")
    start_from = None if start is not None else f"world file {world_path}: start site"
    goal_from = None if goal is not None else f"world file {world_path}: goal site"
    if start is None:
        start = _site_pose(sites_model, sites_data, "start")
        if start is None:
            raise MissingPoseError(f"world file {world_path}: no 'start' site and no start "
                                   "given", "start")
    if goal is None:
        goal_site = _site_pose(sites_model, sites_data, "goal")
        if goal_site is None:
            raise MissingPoseError(f"world file {world_path}: no 'goal' site and no goal given",
                                   "goal")
        goal = (goal_site.x, goal_site.y)

    for label, where, values in (("start", start_from, (start.x, start.y, start.yaw)),
                                 ("goal", goal_from, tuple(goal))):
        if not (all(math.isfinite(v) for v in values)
                and max(abs(values[0]), abs(values[1])) <= MAX_EXTENT):
            text = (f"{label} ({', '.join(f'{v:g}' for v in values)}) must be finite and within "
                    f"{MAX_EXTENT:g} m of the origin")
            raise PlacementError(text if where is None else f"{where}: {text}", label,
                                 where is None)
    check_support(sites_model, sites_data, start.xy, start_from or f"world file {world_path}",
                  "start", start_from is None)
    check_support(sites_model, sites_data, goal, goal_from or f"world file {world_path}",
                  "goal", goal_from is None)
    del sites_model, sites_data  # a big world's first model goes before the second is made

    try:
        root = robot_root(robot_spec)
    except ModelError as exc:
        raise ModelError(f"robot file {robot_path}: {exc}{_hint(robot_path)}") from None
    timestep = float(robot_spec.option.timestep)
    if not (math.isfinite(timestep) and 0.0 < timestep <= MAX_TIMESTEP):
        # 0 divided by zero at the run's start; a negative or endless one ran as nonsense.
        raise ModelError(f"robot file {robot_path}: <option timestep=\"{timestep:g}\">: the "
                         f"physics step must be a number > 0 and at most {MAX_TIMESTEP:g} s")
    world.option.timestep = timestep
    world.option.integrator = robot_spec.option.integrator
    half = 0.5 * start.yaw
    frame = world.worldbody.add_frame(
        pos=[start.x, start.y, 0.0], quat=[math.cos(half), 0.0, 0.0, math.sin(half)]
    )
    frame.attach_body(root, ROBOT_PREFIX, "")
    try:
        model = compile_spec(world, "world", world_path)
    except ModelError:
        # A fault of the robot's own (a negative cutoff, a massless body) names its file.
        compile_spec(load_spec(robot_path, "robot", MAX_RAYS), "robot", robot_path)
        raise
    try:
        robot = Robot.from_model(model, ROBOT_PREFIX)
    except ModelError as exc:
        raise ModelError(f"robot file {robot_path}: {exc}{_hint(robot_path)}"
                         ) from None

    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    movers = find_movers(model, f"world file {world_path}")  # also: texts naming no mover
    place_at_start(model, data, movers)
    obstacles = _obstacles(model, data, robot, movers)
    check_routes(model, data, movers, obstacles, f"world file {world_path}")
    goal_xy = np.array(goal, dtype=float)
    check_free(model, data, robot, obstacles, start, goal_xy, start_from, goal_from, movers)
    return Scenario(world_path, robot_path, model, robot, start, goal_xy, obstacles, movers)


def _hint(path: Path) -> str:
    """:func:`~apf_mj.model.robot.world_hint` of a robot file, read again; ``""`` if it fails.

    Read again: the robot's body has been attached to the world by then.
    """
    try:
        return world_hint(compile_spec(load_spec(path, "robot", MAX_RAYS), "robot", path))
    except ModelError:
        return ""


def _obstacles(model: mujoco.MjModel, data: mujoco.MjData, robot: Robot,
               movers: tuple[Mover, ...] = ()) -> tuple[Obstacle, ...]:
    return static_obstacles(model, data, set(robot.geoms.tolist())
                            | {g for m in movers for g in m.geoms})


def static_obstacles(model: mujoco.MjModel, data: mujoco.MjData, skip: set[int]
                     ) -> tuple[Obstacle, ...]:
    """Every colliding geom of ``model``, at its pose in ``data``, but planes and ``skip``.

    ``skip`` holds the geoms that are not obstacles: the robots' and the movers'.
    """
    found = []
    for g in range(model.ngeom):
        if g in skip or int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        kind = mujoco.mjtGeom(int(model.geom_type[g])).name.removeprefix("mjGEOM_").lower()
        found.append(Obstacle(
            geom=g,
            name=model.geom(g).name or f"geom {g}",
            kind=kind,
            size=model.geom_size[g].copy(),
            pos=data.geom_xpos[g].copy(),
            rot=data.geom_xmat[g].reshape(3, 3).copy(),
            aabb=model.geom_aabb[g].copy(),
        ))
    return tuple(found)


def check_outside(obstacles: Sequence[Obstacle], xy: Sequence[float] | np.ndarray, top: float,
                  label: str, where: str | None = None) -> None:
    """Refuse a start or goal ``xy`` [m] inside an obstacle at a height up to ``top`` [m].

    ``label`` is ``start`` or ``goal``; ``where`` says where it came from (None: the caller).

    Raises:
        PlacementError: ``label (x, y) is inside obstacle 'NAME'``, the first that holds it.
    """
    heights = np.linspace(0.01, top, 4)
    obstacle = first_containing(obstacles, np.c_[np.tile(xy, (len(heights), 1)), heights])
    if obstacle is not None:
        text = f"{label} ({xy[0]:g}, {xy[1]:g}) is inside obstacle {obstacle.name!r}"
        raise PlacementError(text if where is None else f"{where}: {text}", label, where is None)


def check_goal(scenario: Scenario, goal: Sequence[float] | np.ndarray) -> np.ndarray:
    """A new goal (x, y) [m] for ``scenario``'s run, checked as a world's goal is.

    Raises:
        PlacementError: It is not finite, lies beyond
            :data:`~apf_mj.model.world_checks.MAX_EXTENT` of the origin, off the floor, or
            inside an obstacle.
    """
    xy = np.asarray(goal, dtype=float).reshape(2)
    if not (np.isfinite(xy).all() and np.abs(xy).max() <= MAX_EXTENT):
        raise PlacementError(f"goal ({xy[0]:g}, {xy[1]:g}) lies beyond {MAX_EXTENT:g} m of "
                             "the world's origin", "goal", True)
    not_floor = {*scenario.robot.geoms.tolist(), *(g for m in scenario.movers for g in m.geoms)}
    check_support(scenario.model, scenario.make_data(), xy, f"world {scenario.name}", "goal",
                  True, not_floor)
    check_outside(scenario.obstacles, xy, footprint_height(scenario.model, scenario.robot),
                  "goal")
    return xy


def check_free(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    robot: Robot,
    obstacles: tuple[Obstacle, ...],
    start: Pose2D,
    goal: np.ndarray,
    start_from: str | None,
    goal_from: str | None,
    movers: tuple[Mover, ...] = (),
) -> None:
    """Refuse a start or goal inside an obstacle and a robot that collides at its start.

    ``start_from``/``goal_from`` say where a pose came from; None when the caller gave it.
    """
    for label, where, xy in (("start", start_from, start.xy), ("goal", goal_from, goal)):
        check_outside(obstacles, xy, footprint_height(model, robot), label, where)
    hit = ObstacleContacts(model, robot, obstacles, movers).hit(data)
    if hit is not None:
        text = (f"the robot at ({start.x:g}, {start.y:g}) collides with obstacle {hit!r} "
                "at t=0")
        raise PlacementError(text if start_from is None else f"{start_from}: {text}", "start",
                             start_from is None)
