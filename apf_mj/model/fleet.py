"""A multi-robot world: several robots attached to one world, compiled once, one task each.

Each robot of the world's entries (:mod:`apf_mj.model.fleet_spec`) is attached at its start
with its name as the prefix of its elements (``r1/left_wheel``), so each robot's rangefinders,
joints and actuators are found by name once (:meth:`Robot.from_model
<apf_mj.model.robot.Robot.from_model>`). The robots share one physics state: they collide
with each other, and each sees the others through its own rangefinders only.

A rangefinder ignores the geoms of its own site's body and nothing else, but the shipped
robots' rays pass above each other's colliding parts (the diffbot's ring is at 0.20 m, its
mast's top at 0.18 m). So each robot gets a *shell* on its root body: its footprint's outline
(cylinder or box) from the floor to 5 cm above its highest ray, colliding with nothing and
massless, in the hidden group 4. The other robots' rays see it; the robot's own rays, on the
same body, do not, and the physics does not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from apf_mj.errors import ModelError
from apf_mj.model.fleet_spec import TEXT_PREFIX, RobotEntry, read_entries
from apf_mj.model.mjcf_files import compile_spec, load_spec
from apf_mj.model.movers import check_routes, find_movers, place_at_start
from apf_mj.model.resources import shipped_robots
from apf_mj.model.robot import MAX_RAYS, Robot, robot_root, world_hint
from apf_mj.model.world import ObstacleContacts, Pose2D, Scenario, check_free, static_obstacles
from apf_mj.model.world_checks import MAX_TIMESTEP, check_geoms, check_support

SHELL = "shell"
"""The name of the geom each robot's rangefinder shell has (after its prefix)."""
SHELL_ABOVE = 0.05
"""How far the shell reaches above the robot's highest ray [m]."""
MAX_ROBOTS = 32
"""Most robots a world may hold."""


@dataclass(frozen=True)
class Member:
    """One robot of a multi-robot world, with its task.

    Attributes:
        entry: What the world file says of it.
        scenario: Its view of the world: its robot, start and goal, and the static obstacles
            (the other robots are not among them); its ``model`` is the fleet's.
    """

    entry: RobotEntry
    scenario: Scenario

    @property
    def name(self) -> str:
        """The robot's name."""
        return self.entry.name


@dataclass(frozen=True)
class Fleet:
    """A compiled multi-robot world.

    Attributes:
        world_path: The world file.
        model: The world with every robot attached.
        members: The robots, in the order of the world's texts.
    """

    world_path: Path
    model: mujoco.MjModel
    members: tuple[Member, ...]

    @property
    def name(self) -> str:
        """Short name of the world: its file stem."""
        return self.world_path.stem

    @property
    def names(self) -> tuple[str, ...]:
        """The robots' names."""
        return tuple(m.name for m in self.members)

    @property
    def robots(self) -> tuple[Robot, ...]:
        """The robots' parts inside :attr:`model`."""
        return tuple(m.scenario.robot for m in self.members)

    def make_data(self) -> mujoco.MjData:
        """Fresh simulation data with every robot at its start, derived quantities computed."""
        data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, data)
        return data


def is_fleet_world(path: Path | str) -> bool:
    """Whether the world file holds robot entries (a quick look at its text, no parsing)."""
    try:
        with open(path, "rb") as file:
            return TEXT_PREFIX.encode() in file.read()
    except OSError:
        return False


def robot_file(entry: RobotEntry, default: Path, world_path: Path) -> Path:
    """The robot file of ``entry``: the run's ``default``, a shipped robot, or a file."""
    if not entry.model:
        return default
    shipped = shipped_robots()
    if entry.model in shipped:
        return shipped[entry.model]
    path = (world_path.parent / entry.model).resolve()
    if not path.is_file():
        raise ModelError(f"world file {world_path}: robot {entry.name!r}: model "
                         f"{entry.model!r} is neither a shipped robot "
                         f"({', '.join(shipped)}) nor a file")
    return path


def _step_words(timestep: float, integrator: int) -> str:
    """A physics step as a message says it: ``0.002 s (implicitfast)``."""
    name = mujoco.mjtIntegrator(integrator).name.removeprefix("mjINT_").lower()
    return f"{timestep:g} s ({name})"


def _add_shell(spec: mujoco.MjSpec, path: Path) -> None:
    """Give the robot of ``spec`` its rangefinder shell (see the module's text)."""
    alone = compile_spec(spec, "robot", path)
    try:
        root = robot_root(spec)
        robot = Robot.from_model(alone)
    except ModelError as exc:
        raise ModelError(f"robot file {path}: {exc}{world_hint(alone)}") from None
    data = mujoco.MjData(alone)
    mujoco.mj_kinematics(alone, data)
    body = robot.body
    rot = data.xmat[body].reshape(3, 3)
    origin = data.xpos[body]
    top = float(data.site_xpos[robot.ray_sites, 2].max()) + SHELL_ABOVE
    centre = rot.T @ (np.array([*data.geom_xpos[robot.footprint][:2], 0.5 * top]) - origin)
    size = alone.geom_size[robot.footprint]
    box = int(alone.geom_type[robot.footprint]) == mujoco.mjtGeom.mjGEOM_BOX
    root.add_geom(name=SHELL, type=mujoco.mjtGeom.mjGEOM_BOX if box
                  else mujoco.mjtGeom.mjGEOM_CYLINDER,
                  size=[size[0], size[1] if box else 0.5 * top, 0.5 * top],
                  pos=centre.tolist(), contype=0, conaffinity=0, group=4, density=0.0,
                  rgba=[0.2, 0.6, 1.0, 0.1])


def load_fleet(world_path: Path | str, robot_path: Path | str) -> Fleet:
    """Load a multi-robot world, attach each robot at its start and compile them together.

    Args:
        world_path: World MJCF file with robot entries.
        robot_path: The robot file of entries that name none.

    Raises:
        ModelError: The world has no entries or too many, one is bad, a robot file does not
            load, the robots' physics steps differ, a start or goal is inside an obstacle,
            two robots' footprints overlap at their starts or their goals, or a robot
            touches something (another robot too) at its start.
    """
    world_path, robot_path = Path(world_path), Path(robot_path)
    where = f"world file {world_path}"
    world = load_spec(world_path, "world")
    alone = compile_spec(world, "world", world_path)
    entries = read_entries(alone, where)
    if not entries:
        raise ModelError(f"{where}: no robots ({TEXT_PREFIX}NAME texts)")
    if len(entries) > MAX_ROBOTS:
        raise ModelError(f"{where}: {len(entries)} robots; at most {MAX_ROBOTS}")
    placed = mujoco.MjData(alone)
    mujoco.mj_kinematics(alone, placed)
    check_geoms(alone, placed, world_path)  # as a one-robot world's: no endless geoms
    for entry in entries:
        check_support(alone, placed, entry.start[:2], f"{where}: robot {entry.name!r}")
        check_support(alone, placed, entry.goal, f"{where}: robot {entry.name!r}", "goal")
    del alone, placed
    files = [robot_file(e, robot_path, world_path) for e in entries]
    step: tuple[float, int, str] | None = None
    for entry, path in zip(entries, files, strict=True):
        # The robot's own parts first: a world file named as a model says so, not that
        # its physics step differs from the first robot's.
        label = f"{where}: robot {entry.name!r}" + (
            f" (model {entry.model!r})" if entry.model else "")
        try:
            spec = load_spec(path, "robot", MAX_RAYS)
            _add_shell(spec, path)
        except ModelError as exc:
            raise ModelError(f"{label}: {exc}") from None
        timestep, integrator = float(spec.option.timestep), int(spec.option.integrator)
        if not (math.isfinite(timestep) and 0.0 < timestep <= MAX_TIMESTEP):
            raise ModelError(f"{label}: robot file {path}: physics step {timestep:g} s is out "
                             f"of range (0, {MAX_TIMESTEP:g}]")
        if step is None:
            step = (timestep, integrator, entry.name)
            world.option.timestep, world.option.integrator = timestep, integrator
        elif step[:2] != (timestep, integrator):
            raise ModelError(f"{label}: steps {_step_words(timestep, integrator)}, robot "
                             f"{step[2]!r} {_step_words(*step[:2])}; the robots share one "
                             "physics step, so their files' <option> must agree")
        root = spec.worldbody.first_body()
        assert root is not None
        x, y, yaw = entry.start
        frame = world.worldbody.add_frame(
            pos=[x, y, 0.0], quat=[math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)])
        frame.attach_body(root, entry.prefix, "")
    model = compile_spec(world, "world", world_path)
    robots = [Robot.from_model(model, e.prefix) for e in entries]
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for k, (a, ra) in enumerate(zip(entries, robots, strict=True)):
        for b, rb in zip(entries[k + 1:], robots[k + 1:], strict=True):
            if math.dist(a.start[:2], b.start[:2]) < ra.radius + rb.radius:
                raise ModelError(f"{where}: robots {a.name!r} and {b.name!r} start with "
                                 "their footprints overlapping")
            if math.dist(a.goal, b.goal) < ra.radius + rb.radius:
                raise ModelError(f"{where}: robots {a.name!r} and {b.name!r} have goals "
                                 "nearer than their footprints allow")
    movers = find_movers(model, where)  # also: texts naming no mover
    place_at_start(model, data, movers)
    every = {int(g) for r in robots for g in r.geoms} | {g for m in movers for g in m.geoms}
    obstacles = static_obstacles(model, data, every)
    check_routes(model, data, movers, obstacles, where)
    members = []
    for k, (entry, robot, path) in enumerate(zip(entries, robots, files, strict=True)):
        start, goal = Pose2D(*entry.start), np.array(entry.goal, dtype=float)
        label = f"{where}: robot {entry.name!r}"
        check_free(model, data, robot, obstacles, start, goal, label, label, movers)
        contacts = ObstacleContacts(model, robot, obstacles, movers)
        for j, other in enumerate(robots):
            if j != k:
                contacts.add(other.geoms.tolist(), entries[j].name)
        hit = contacts.hit(data)
        if hit is not None:
            raise ModelError(f"{label}: touches {hit!r} at its start")
        members.append(Member(entry, Scenario(world_path, path, model, robot, start, goal,
                                              obstacles, movers)))
    return Fleet(world_path, model, tuple(members))
