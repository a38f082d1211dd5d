"""The movers of a compiled world: its mocap bodies, their shapes and their stored motion.

Every mocap body of a world (``<body mocap="true">``, a child of the world body) is a mover. Its
first geom is its shape (a box, a cylinder or a capsule: a person is a capsule of about 0.25 m
radius, 1.7 m tall) and every geom of it collides and is seen by the rangefinders. Its motion
is the custom text ``apf_mj:mover:<body name>`` (:mod:`apf_mj.movers.spec`); without one it
stays where it is. The loop moves it (:mod:`apf_mj.sim.moving`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np

from apf_mj.errors import ModelError
from apf_mj.movers.paths import Scripted, polyline
from apf_mj.movers.social import Walls
from apf_mj.movers.spec import TEXT_PREFIX, MoverSpec, parse

SHAPES = ("box", "cylinder", "capsule", "sphere", "ellipsoid")
"""The geom types a mover may have; its footprint is taken upright."""
ROUTE_STEP = 0.05
"""Spacing of the points at which a ``path`` mover's route is checked for obstacles [m]."""


@dataclass(frozen=True)
class Mover:
    """One mover of a compiled model.

    Attributes:
        name: The mocap body's name.
        body: Its body id.
        mocap: Its index into ``MjData.mocap_pos`` and ``mocap_quat``.
        geoms: Its geoms' ids.
        kind: Its first geom's type: ``box``, ``cylinder``, ``capsule``, ...
        half: Half-extents of its footprint in its own frame (x, y) [m]; a round one's
            radius twice.
        start: Where it starts: x, y [m] and yaw [rad].
        spec: Its motion.
    """

    name: str
    body: int
    mocap: int
    geoms: tuple[int, ...]
    kind: str
    half: tuple[float, float]
    start: tuple[float, float, float]
    spec: MoverSpec

    @property
    def round(self) -> bool:
        """Whether its footprint is a circle (cylinder, capsule, sphere)."""
        return self.kind != "box"

    @property
    def radius(self) -> float:
        """Radius of the circle round its footprint [m]."""
        return float(math.hypot(*self.half)) if not self.round else float(self.half[0])

    @property
    def person(self) -> bool:
        """Whether it is a pedestrian (motion ``person``)."""
        return self.spec.motion == "person"


def _kind(model: mujoco.MjModel, geom: int) -> str:
    return mujoco.mjtGeom(int(model.geom_type[geom])).name.removeprefix("mjGEOM_").lower()


def find_movers(model: mujoco.MjModel, where: str) -> tuple[Mover, ...]:
    """Every mover of ``model``, in the order of its mocap bodies.

    Args:
        model: A compiled world, with or without the robot.
        where: What names the world in messages (``world file PATH``).

    Raises:
        ModelError: A mover has no geom or one of another shape, a motion text names no
            mocap body, or a text is bad.
    """
    texts = {}
    raw = bytes(model.text_data)
    for t in range(model.ntext):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, t) or ""
        if name.startswith(TEXT_PREFIX):
            adr, size = int(model.text_adr[t]), int(model.text_size[t])
            texts[name.removeprefix(TEXT_PREFIX)] = raw[adr:adr + size].rstrip(b"\0").decode()
    bodies = [b for b in range(model.nbody) if model.body_mocapid[b] >= 0]
    names = {model.body(b).name for b in bodies}
    for name in texts:
        if name not in names:
            # A body of that name that is no mocap body moves by physics, or not at all.
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) if name else -1
            what = ("a body that is not mocap: a mover is a body of the worldbody with "
                    'mocap="true"' if body >= 0 else "no mocap body")
            raise ModelError(f"{where}: custom text {TEXT_PREFIX}{name} names {what} (mocap "
                             f"bodies: {', '.join(sorted(names)) or 'none'})")
    found = []
    for b in bodies:
        name = model.body(b).name
        if not name:
            raise ModelError(f"{where}: mocap body {b} has no name; a mover needs one")
        count, first = int(model.body_geomnum[b]), int(model.body_geomadr[b])
        if count == 0:
            raise ModelError(f"{where}: mover {name!r} has no geom")
        kind = _kind(model, first)
        if kind not in SHAPES:
            raise ModelError(f"{where}: mover {name!r} is a {kind}; movers are "
                             f"{', '.join(SHAPES)}")
        size = model.geom_size[first]
        half = (float(size[0]), float(size[1])) if kind in ("box", "ellipsoid") else (
            float(size[0]), float(size[0]))
        quat = model.body_quat[b]
        yaw = math.atan2(2.0 * (quat[0] * quat[3] + quat[1] * quat[2]),
                         1.0 - 2.0 * (quat[2] ** 2 + quat[3] ** 2))
        pos = model.body_pos[b]
        try:
            spec = parse(name, texts.get(name, ""))
        except ModelError as exc:
            raise ModelError(f"{where}: {exc}") from None
        found.append(Mover(name, b, int(model.body_mocapid[b]),
                           tuple(range(first, first + count)), kind, half,
                           (float(pos[0]), float(pos[1]), yaw), spec))
    return tuple(found)


def place_at_start(model: mujoco.MjModel, data: mujoco.MjData,
                   movers: tuple[Mover, ...]) -> None:
    """Put each scripted mover of ``data`` where its route has it at t=0; forward again.

    A ``path`` or ``curve`` starts at its route, wherever its body stands in the file: the run
    puts it there before its first step, so that is where a start must be free of it.
    """
    scripted = [m for m in movers if m.spec.motion in ("path", "curve")]
    if not scripted:
        return
    positions, _ = Scripted([m.spec for m in scripted]).at(0.0)
    for mover, xy in zip(scripted, positions, strict=True):
        data.mocap_pos[mover.mocap, :2] = xy
    mujoco.mj_forward(model, data)


def check_routes(model: mujoco.MjModel, data: mujoco.MjData, movers: tuple[Mover, ...],
                 obstacles: tuple, where: str) -> None:
    """Refuse a ``path`` mover whose route runs through a static obstacle (a wall, a crate).

    Nothing stops a scripted mover: it would pass through the wall. Its centre is checked
    every :data:`ROUTE_STEP` along the route, at the heights its geoms span. A ``curve`` is
    left alone: the generator's DynaBARN-like curves are documented to run through static
    obstacles (``world random --movers``), and a person is turned by the walls.
    ``obstacles`` are the world's (:class:`~apf_mj.model.world.Obstacle`), ``where`` names
    the world in the message.

    Raises:
        ModelError: A route's centre line enters an obstacle; the first place it does is named.
    """
    from apf_mj.model.world import first_containing  # it imports this module

    paths = [m for m in movers if m.spec.motion == "path"]
    if not paths or not obstacles:
        return
    bounds = np.array([np.concatenate(o.footprint_bounds()) for o in obstacles])
    for mover in paths:
        geoms = list(mover.geoms)
        centre = data.geom_xpos[geoms, 2] + model.geom_aabb[geoms, 2]
        half = np.abs(model.geom_aabb[geoms, 5])
        heights = np.linspace(max(float((centre - half).min()), 0.01),
                              max(float((centre + half).max()), 0.01), 4)
        _, knots = polyline(mover.spec)
        for line in _route_pieces(knots):
            # Only the obstacles near this piece: a route of kilometres past thousands of
            # obstacles, all at once, held gigabytes.
            lo, hi = line.min(axis=0), line.max(axis=0)
            near = [obstacles[i] for i in np.flatnonzero(
                np.all(bounds[:, :2] <= hi, axis=1) & np.all(bounds[:, 2:] >= lo, axis=1))]
            obstacle = first_containing(near, np.c_[np.repeat(line, len(heights), axis=0),
                                                    np.tile(heights, len(line))])
            if obstacle is None:
                continue
            for xy in line:  # the first place it enters
                if first_containing([obstacle], np.c_[np.tile(xy, (len(heights), 1)),
                                                       heights]) is not None:
                    raise ModelError(
                        f"{where}: mover {mover.name!r}: its path runs through obstacle "
                        f"{obstacle.name!r} at ({xy[0]:.2f}, {xy[1]:.2f}); nothing stops a "
                        "path mover, so give it points whose segments clear the obstacles")


ROUTE_PIECE = 400
"""Most points of a route checked at once (20 m at :data:`ROUTE_STEP`)."""


def _route_pieces(knots: np.ndarray) -> Iterator[np.ndarray]:
    """A route's points every :data:`ROUTE_STEP` along its segments, (M, 2) at a time [m]."""
    for a, b in zip(knots[:-1], knots[1:], strict=True):
        steps = max(2, math.ceil(math.dist(a, b) / ROUTE_STEP) + 1)
        for first in range(0, steps, ROUTE_PIECE):
            t = np.arange(first, min(first + ROUTE_PIECE, steps)) / (steps - 1)
            yield a + t[:, None] * (b - a)


def walls_of(obstacles: tuple, limit: float = 1e3) -> Walls:
    """The static obstacles (:class:`~apf_mj.model.world.Obstacle`) as pedestrians see them.

    Boxes (by their yaw) and round geoms (cylinders, spheres, capsules, by their radius) as
    themselves; anything else as its footprint's bounding box. Geoms bigger than ``limit`` [m]
    (a ground slab) are left out.
    """
    centres, halves, axes, circles, radii = [], [], [], [], []
    for o in obstacles:
        if o.kind in ("cylinder", "sphere", "capsule"):
            if o.size[0] <= limit:
                circles.append(o.pos[:2])
                radii.append(float(o.size[0]))
            continue
        if o.kind == "box":
            half = o.size[:2]
            axis = o.rot[:2, 0]
            norm = float(np.hypot(*axis))
            axis = axis / norm if norm > 1e-9 else np.array([1.0, 0.0])
            centre = o.pos[:2]
        else:
            lo, hi = o.footprint_bounds()
            centre, half, axis = 0.5 * (lo + hi), 0.5 * (hi - lo), np.array([1.0, 0.0])
        if max(half) <= limit:
            centres.append(centre)
            halves.append(half)
            axes.append(axis)
    return Walls(np.array(centres, dtype=float).reshape(-1, 2),
                 np.array(halves, dtype=float).reshape(-1, 2),
                 np.array(axes, dtype=float).reshape(-1, 2),
                 np.array(circles, dtype=float).reshape(-1, 2), np.array(radii, dtype=float))
