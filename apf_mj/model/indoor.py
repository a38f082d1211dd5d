"""Indoor worlds by seed: rooms, offices, mazes and halls, with a guaranteed free path.

``apf-mj world random --layout NAME --seed S --size M -o FILE`` writes one. The layout (see
:mod:`apf_mj.model.layouts`) gives walls as boxes, 0.5 m tall, merged along each straight line,
with gaps for the doors. The goal and the start are then picked among the layout's candidate
points (room centres, maze cells, a lattice in a hall) that are clear of every wall by
``keep_clear``, so that the shortest free path for a disc of radius ``clearance`` is between
``min_path`` and ``max_path`` long; the start faces down that path. The same seed, layout and
parameters give the same file.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import skfmm

from apf_mj.errors import InputError, ParameterError, check_kind
from apf_mj.model.floorplan import floor_plan, shortest_path_length
from apf_mj.model.generators import check_seed
from apf_mj.model.layouts import LAYOUTS, LayoutSpec, Plan
from apf_mj.model.mjcf import (
    check_world_target,
    goal_site,
    start_site,
    world_document,
    write_whole,
)
from apf_mj.model.world import Obstacle
from apf_mj.nav.params import check_count, check_float

RESOLUTION = 0.05
"""Cell size of the floor plan that checks the free path [m]."""

MIN_SIZE, MAX_SIZE = 8.0, 40.0
"""Smallest and largest side of an indoor world [m]."""

RAY_HEIGHT = 0.2
"""Height at which the floor plan is cut [m]: the diffbot's rays, below every wall top."""


@dataclass(frozen=True)
class IndoorParams:
    """What an indoor world looks like.

    Attributes:
        layout: ``rooms``, ``office``, ``maze`` or ``hall``.
        size: Side of the square world, outer walls included [m].
        clearance: The free path is guaranteed for a disc of this radius [m]: by default the
            circle round the jackal's footprint (0.31 m), and so the diffbot's (0.2 m). Doors
            are at least 0.8 m wide, so it is below 0.4 m.
        keep_clear: The start and the goal are at least this far from any wall [m].
        min_path: Shortest free path from start to goal at least this long [m]; default
            ``min(15, 0.6 * size)``.
        max_path: ... and at most this long [m].
        wall_height: Height of the walls and furniture [m].
        attempts: How many layouts to draw before giving up.
    """

    layout: str = "rooms"
    size: float = 20.0
    clearance: float = 0.32
    keep_clear: float = 0.45
    min_path: float | None = None
    max_path: float = 80.0
    wall_height: float = 0.5
    attempts: int = 20

    def __post_init__(self) -> None:
        for name in ("size", "clearance", "keep_clear", "max_path", "wall_height"):
            check_float(getattr(self, name), f"indoor world {name}", name)
        if self.min_path is not None:
            check_float(self.min_path, "indoor world min_path", "min_path")
        check_count(self.attempts, "indoor world attempts")
        if not isinstance(self.layout, str) or self.layout not in LAYOUTS:
            raise ParameterError(f"layout {self.layout!r} is not known (layouts: "
                                 f"{', '.join(LAYOUTS)})", "layout")
        if not (math.isfinite(self.size) and MIN_SIZE <= self.size <= MAX_SIZE):
            raise ParameterError(f"indoor world size must be from {MIN_SIZE:g} to "
                                 f"{MAX_SIZE:g} m, got {self.size:g}", "size")
        if not (math.isfinite(self.clearance) and 0.0 < self.clearance < 0.4):
            raise ParameterError("indoor clearance must be above 0 and below 0.4 m (doors are "
                                 f"0.8 m wide), got {self.clearance:g}", "clearance")
        if not (math.isfinite(self.keep_clear) and self.clearance <= self.keep_clear <= 0.5):
            raise ParameterError(f"keep_clear must be from the clearance "
                                 f"({self.clearance:g} m) to 0.5 m, got {self.keep_clear:g}",
                                 "keep_clear")
        if self.min_path is not None and not (math.isfinite(self.min_path)
                                              and self.min_path >= 0.0):
            raise ParameterError(f"min_path must be at least 0 m, got {self.min_path:g}",
                                 "min_path")
        if not (math.isfinite(self.max_path) and self.max_path > self.shortest):
            raise ParameterError(f"max_path must be above min_path ({self.shortest:g} m), "
                                 f"got {self.max_path:g}", "max_path")
        if not (math.isfinite(self.wall_height) and 0.25 <= self.wall_height <= 5.0):
            raise ParameterError(f"wall_height must be from 0.25 to 5 m (above the rays), "
                                 f"got {self.wall_height:g}", "wall_height")
        if self.attempts < 1:
            raise ParameterError(f"attempts must be at least 1, got {self.attempts}",
                                 "attempts")

    @property
    def shortest(self) -> float:
        """The least free-path length from start to goal [m]."""
        return min(15.0, 0.6 * self.size) if self.min_path is None else self.min_path

    @property
    def spec(self) -> LayoutSpec:
        """The frame the layout is drawn in: the outer walls' faces on the world's edge."""
        outer = LayoutSpec((0.0, 0.0, 0.0, 0.0)).outer_thickness
        half = 0.5 * (self.size - outer)
        return LayoutSpec((-half, -half, half, half))


@dataclass(frozen=True)
class IndoorWorld:
    """A generated indoor world.

    Attributes:
        seed: Its seed.
        params: What it was drawn with.
        plan: The walls, furniture and doors.
        start: Start pose [m, m, rad].
        goal: Goal position [m].
        length: Shortest free path from start to goal for the clearance disc [m].
    """

    seed: int
    params: IndoorParams
    plan: Plan
    start: tuple[float, float, float]
    goal: tuple[float, float]
    length: float

    @property
    def name(self) -> str:
        """Model name, e.g. ``maze_0012``."""
        return f"{self.params.layout}_{self.seed:04d}"


def obstacles(plan: Plan, height: float) -> list[Obstacle]:
    """The plan's blocks and columns as obstacles standing on the floor, ``height`` tall [m]."""
    half = 0.5 * height
    found = []
    for block in plan.blocks:
        size = np.array([0.5 * (block.x1 - block.x0), 0.5 * (block.y1 - block.y0), half])
        pos = np.array([0.5 * (block.x0 + block.x1), 0.5 * (block.y0 + block.y1), half])
        found.append(Obstacle(-1, block.kind, "box", size, pos, np.eye(3),
                              np.r_[np.zeros(3), size]))
    for c in plan.columns:
        found.append(Obstacle(-1, "pillar", "cylinder", np.array([c.radius, half, 0.0]),
                              np.array([c.x, c.y, half]), np.eye(3),
                              np.r_[np.zeros(3), c.radius, c.radius, half]))
    return found


def _distance(occupied: np.ndarray) -> np.ndarray:
    """Distance from each cell centre to the edge of the occupied cells [m], within half a cell."""
    return np.ma.filled(skfmm.distance(np.where(occupied, -1.0, 1.0), dx=RESOLUTION), np.inf)


def _geodesic(blocked: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """Shortest distance through unblocked cells from ``source`` to every cell [m] (inf: none)."""
    phi = np.ones(blocked.shape)
    phi[source] = -1.0
    distance = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=RESOLUTION)
    return np.ma.filled(distance, np.inf)


def _pick(rng: np.random.Generator, params: IndoorParams, plan: Plan
          ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, np.ndarray] | None:
    """Goal and start for a drawn plan, the start's yaw, and the floor plan; None if none fit."""
    half = 0.5 * params.size
    occupied, origin = floor_plan(obstacles(plan, params.wall_height), np.array([-half, -half]),
                                  np.array([half, half]), RESOLUTION, [RAY_HEIGHT])
    occupied[[0, -1], :] = True
    occupied[:, [0, -1]] = True
    free = _distance(occupied)
    cells = np.floor((plan.anchors - origin) / RESOLUTION).astype(int)
    # Less half a cell, no wall face is nearer than the distance says.
    room = free[cells[:, 0], cells[:, 1]] - 0.5 * RESOLUTION
    anchors, cells = plan.anchors[room >= params.keep_clear], cells[room >= params.keep_clear]
    if len(anchors) < 2:
        return None
    blocked = free - 0.5 * RESOLUTION <= params.clearance
    for g in rng.permutation(len(anchors))[:6]:
        field = _geodesic(blocked, tuple(cells[g]))
        reach = field[cells[:, 0], cells[:, 1]]
        fits = np.flatnonzero((reach >= params.shortest) & (reach <= params.max_path))
        if fits.size == 0:
            continue
        far = fits[reach[fits] >= np.median(reach[fits])]
        s = int(far[rng.integers(far.size)])
        return anchors[g], anchors[s], _down_the_path(field, origin, anchors[s]), occupied, \
            origin
    return None


def _down_the_path(field: np.ndarray, origin: np.ndarray, start: np.ndarray) -> float:
    """The heading at ``start`` along which the distance to the goal falls fastest [rad]."""
    best, yaw = math.inf, 0.0
    for k in range(16):
        heading = k * math.pi / 8 - math.pi
        probe = start + 0.5 * np.array([math.cos(heading), math.sin(heading)])
        i, j = np.floor((probe - origin) / RESOLUTION).astype(int)
        if 0 <= i < field.shape[0] and 0 <= j < field.shape[1] and field[i, j] < best:
            best, yaw = field[i, j], heading
    return round(yaw, 4)


def generate(seed: int, params: IndoorParams) -> IndoorWorld:
    """Draw layouts from ``seed`` until one has a start and goal joined by a free path.

    Raises:
        ParameterError: ``seed`` is negative.
        InputError: No layout within ``params.attempts`` draws has a start and goal
            ``min_path`` to ``max_path`` apart.
    """
    check_seed(seed)
    check_kind(params, IndoorParams, "params")
    rng = np.random.default_rng([list(LAYOUTS).index(params.layout), seed])
    for _ in range(params.attempts):
        plan = LAYOUTS[params.layout](rng, params.spec)
        picked = _pick(rng, params, plan)
        if picked is None:
            continue
        goal, start, yaw, occupied, origin = picked
        length = shortest_path_length(occupied, origin, RESOLUTION, start, goal,
                                      params.clearance)
        if math.isfinite(length):
            return IndoorWorld(seed, params, plan, (float(start[0]), float(start[1]), yaw),
                               (float(goal[0]), float(goal[1])), length)
    raise InputError(f"{params.layout} world of seed {seed}, size {params.size:g} m: no layout "
                     f"in {params.attempts} draws has a start and goal {params.shortest:g} to "
                     f"{params.max_path:g} m apart on a free path")


def world_xml(world: IndoorWorld, movers: Sequence[tuple[str, str]] = (), about: str = "") -> str:
    """The MJCF text of a generated indoor world; ``movers`` as :func:`world_document` takes them.

    ``about`` says what the movers are, at the end of the opening comment.
    """
    half = 0.5 * world.params.wall_height
    counts: dict[str, int] = {}
    geoms = []
    for block in world.plan.blocks:
        number = counts[block.kind] = counts.get(block.kind, -1) + 1
        geoms.append(
            f'<geom name="{block.kind}_{number:03d}" class="crate" '
            f'pos="{0.5 * (block.x0 + block.x1):.3f} {0.5 * (block.y0 + block.y1):.3f} {half:g}" '
            f'size="{0.5 * (block.x1 - block.x0):.3f} {0.5 * (block.y1 - block.y0):.3f} '
            f'{half:g}"/>')
    for k, c in enumerate(world.plan.columns):
        geoms.append(f'<geom name="column_{k:03d}" class="post" pos="{c.x:.3f} {c.y:.3f} '
                     f'{half:g}" size="{c.radius:.3f} {half:g}"/>')
    p = world.params
    thinnest = min((b.thickness for b in world.plan.blocks), default=0.0)
    comment = (f"{world.name}: generated by apf-mj world random, layout {p.layout}, seed "
               f"{world.seed},\nsize {p.size:g} m. {len(world.plan.blocks)} boxes and "
               f"{len(world.plan.columns)} round pillars, {p.wall_height:g} m tall, "
               f"{len(world.plan.doors)} doors;\nthe thinnest box is {thinnest:.2f} m. A free "
               f"path of {world.length:.2f} m exists from the start to the goal\nfor a disc of "
               f"radius {p.clearance:g} m.{about}")
    sites = [start_site(*world.start), goal_site(*world.goal)]
    return world_document(world.name, comment, 0.5 * p.size + 2, sites, geoms, movers)


def write_world(path: Path, seed: int, params: IndoorParams, overwrite: bool = False) -> float:
    """Generate the indoor world of ``seed`` and write it to ``path``; return its path [m].

    The file is written whole or not at all; an existing one is replaced only with
    ``overwrite``, and only if it is a regular file.

    Raises:
        InputError: No layout found, or ``path`` must not or cannot be written.
    """
    check_world_target(path, overwrite)
    world = generate(seed, params)
    write_whole(path, world_xml(world), overwrite)
    return world.length
