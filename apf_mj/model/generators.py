"""Random worlds of boxes and cylinders with a guaranteed free path from start to goal.

``apf-mj world random --seed S --density X -o FILE`` writes one; ``--count N`` writes N into a
folder (seeds S, S+1, ...), enough for a suite of hundreds. The same seed gives the same world.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from time import monotonic

import numpy as np
from tqdm import tqdm

from apf_mj.errors import InputError, ParameterError, check_kind
from apf_mj.model.floorplan import clearance_map, floor_plan, shortest_path_length
from apf_mj.model.mjcf import (
    check_world_target,
    goal_site,
    start_site,
    world_document,
    write_whole,
)
from apf_mj.model.world import Obstacle
from apf_mj.nav.params import check_float

HEIGHT = 0.5
"""Half-height of every generated obstacle [m]: 1 m tall, well above the rays."""


RESOLUTION = 0.05
"""Cell size of the floor plan that checks for a free path [m]."""
MIN_SIZE = 6.0
"""Smallest world side [m]."""
MAX_SIZE = 100.0
"""Largest world side [m]: a floor plan of 2000 x 2000 cells, seconds per draw."""
MAX_CELLS = round(MAX_SIZE / RESOLUTION) ** 2
"""Most floor-plan cells a world may need."""
MAX_DENSITY = 0.4
"""Highest density: at 0.45 many seeds find no free path in 200 draws."""
EDGE_DISTANCE = 2.0
"""Distance from the start and the goal to the world's edge [m]."""
MAX_DRAWN_CELLS = 200 * round(40.0 / RESOLUTION) ** 2
"""Most floor-plan cells one world's draws check in all: 200 draws of a world up to 40 m.

A larger world gets fewer draws (a 100 m one 32): each is seconds there, and 200 draws that
find no free path (``--density 0.4 --clearance 1.9``) would be some 20 minutes of them."""

HOPELESS_DRAWS = 10
"""Draws after which a request is given up as one that cannot be built, if none of them had a
free path even for a disc of :data:`HOPELESS_SHARE` the clearance (``--size 40 --density 0.4
--clearance 1.9``: the widest is a tenth of it, and 200 draws were minutes). A seed that builds
has a layout that comes near well before: the widest disc of a failed draw at density 0.4 is
0.4 to 1 of the clearance. The draws are the same, so every seed that builds builds as before."""
HOPELESS_SHARE = 0.5
"""Share of the clearance a layout of the first :data:`HOPELESS_DRAWS` must have a free path
for, or the request is given up [-]."""


@dataclass(frozen=True)
class RandomWorldParams:
    """What a random world looks like.

    Attributes:
        size: Side of the square world [m].
        density: Fraction of the floor that obstacles cover (overlaps counted once) [-].
        clearance: The free path is guaranteed for a disc of this radius [m].
        keep_clear: No obstacle comes closer than this to the start or the goal [m].
        min_size: Smallest box half-side or cylinder radius [m].
        max_size: Largest box half-side or cylinder radius [m].
        attempts: How many layouts to draw before giving up on a free path; fewer if that
            many would check over :data:`MAX_DRAWN_CELLS` floor-plan cells (see :meth:`draws`).
    """

    size: float = 20.0
    density: float = 0.1
    clearance: float = 0.25
    keep_clear: float = 1.0
    min_size: float = 0.15
    max_size: float = 0.6
    attempts: int = 200

    def __post_init__(self) -> None:
        for name in ("size", "density", "clearance", "keep_clear", "min_size", "max_size"):
            check_float(getattr(self, name), f"random world {name}", name)
        if not (math.isfinite(self.size) and MIN_SIZE <= self.size <= MAX_SIZE):
            raise ParameterError(f"world size must be from {MIN_SIZE:g} to {MAX_SIZE:g} m (a "
                                 f"floor plan of at most {MAX_CELLS:,} cells), got {self.size:g}",
                                 "size")
        if not (math.isfinite(self.density) and 0.0 <= self.density <= MAX_DENSITY):
            raise ParameterError(f"obstacle density must be from 0 to {MAX_DENSITY:g}, got "
                                 f"{self.density:g}", "density")
        if not (math.isfinite(self.clearance) and 0.0 < self.clearance < EDGE_DISTANCE):
            raise ParameterError(f"clearance must be above 0 and below {EDGE_DISTANCE:g} m (the "
                                 f"start's distance to the edge of the world), got "
                                 f"{self.clearance:g}", "clearance")
        if not (0 < self.min_size <= self.max_size < 0.5 * self.size):
            raise ParameterError("obstacle sizes must satisfy 0 < min_size <= max_size < half "
                                 f"the world's size, got {self.min_size:g} and {self.max_size:g}")
        if not (math.isfinite(self.keep_clear) and self.keep_clear >= 0):
            raise ParameterError(f"keep_clear must be a finite distance >= 0 m, got "
                                 f"{self.keep_clear:g}", "keep_clear")
        if isinstance(self.attempts, bool) or not isinstance(self.attempts, int) \
                or self.attempts < 1:
            raise ParameterError(f"attempts must be a whole number >= 1, got {self.attempts!r}",
                                 "attempts")

    @property
    def draws(self) -> int:
        """How many layouts are drawn at most: ``attempts``, within :data:`MAX_DRAWN_CELLS`."""
        cells = math.ceil(self.size / RESOLUTION) ** 2
        return max(1, min(self.attempts, MAX_DRAWN_CELLS // cells))

    @property
    def start(self) -> tuple[float, float, float]:
        """Start pose: near one corner, facing the goal [m, m, rad]."""
        half = 0.5 * self.size - EDGE_DISTANCE
        return (-half, -half, math.pi / 4)

    @property
    def goal(self) -> tuple[float, float]:
        """Goal near the opposite corner [m]."""
        half = 0.5 * self.size - EDGE_DISTANCE
        return (half, half)


def _yaw_rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _obstacle(index: int, kind: str, x: float, y: float, a: float, b: float,
              yaw: float) -> Obstacle:
    size = np.array([a, b, HEIGHT]) if kind == "box" else np.array([a, HEIGHT, 0.0])
    half = size if kind == "box" else np.array([a, a, HEIGHT])
    return Obstacle(-1, f"{kind}_{index:03d}", kind, size, np.array([x, y, HEIGHT]),
                    _yaw_rot(yaw), np.r_[np.zeros(3), half])


def _draw(rng: np.random.Generator, params: RandomWorldParams) -> list[Obstacle]:
    start, goal = np.array(params.start[:2]), np.array(params.goal)
    half = 0.5 * params.size
    target = params.density * params.size**2
    obstacles: list[Obstacle]
    covered, obstacles = 0.0, []
    while covered < target:
        kind = "box" if rng.random() < 0.5 else "cylinder"
        a, b = rng.uniform(params.min_size, params.max_size, 2)
        x, y = rng.uniform(-half + 0.5, half - 0.5, 2)
        reach = math.hypot(a, b) if kind == "box" else a
        if min(math.hypot(x - start[0], y - start[1]),
               math.hypot(x - goal[0], y - goal[1])) < params.keep_clear + reach:
            continue
        yaw = float(rng.uniform(-math.pi, math.pi)) if kind == "box" else 0.0
        obstacles.append(_obstacle(len(obstacles), kind, float(x), float(y), float(a),
                                   float(b), yaw))
        covered += 4 * a * b if kind == "box" else math.pi * a * a
    return obstacles


PROGRESS_DELAY = 5.0
"""Time after which drawing layouts shows how far it has got [s]."""
PROGRESS_PERIOD = 30.0
"""How often it says so again, where stderr is no terminal [s]."""


def check_seed(seed: int) -> None:
    """Refuse a seed that is not a whole number >= 0.

    Raises:
        ParameterError: It is not.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ParameterError(f"seed must be a whole number >= 0, got {seed!r}", "seed")


def generate(seed: int, params: RandomWorldParams) -> tuple[list[Obstacle], float]:
    """Draw layouts from ``seed`` until one has a free path for the clearance disc.

    Returns:
        The obstacles and the length of the shortest free path [m].

    Raises:
        InputError: No layout with a free path within ``params.draws`` draws.
    """
    check_seed(seed)
    check_kind(params, RandomWorldParams, "params")
    rng = np.random.default_rng(seed)
    start, goal = np.array(params.start[:2]), np.array(params.goal)
    half = 0.5 * params.size
    near = False  # whether a layout had a free path for a disc of HOPELESS_SHARE the radius
    lines = not sys.stderr.isatty()  # a terminal gets the bar, a log its lines
    say_at = monotonic() + PROGRESS_DELAY
    for drawn in tqdm(range(params.draws), desc=f"layouts of seed {seed}", unit="layout",
                      disable=None, leave=False, delay=PROGRESS_DELAY):
        now = monotonic()
        if lines and drawn and now >= say_at:
            # A large world is seconds a layout: 200 of them are no silence.
            print(f"apf-mj: {drawn} of up to {params.draws} layouts of seed {seed} had no "
                  f"free path for a disc of radius {params.clearance:g} m; drawing on",
                  file=sys.stderr, flush=True)
            say_at = now + PROGRESS_PERIOD
        obstacles = _draw(rng, params)
        occupied, origin = floor_plan(obstacles, np.array([-half, -half]),
                                      np.array([half, half]), RESOLUTION, [HEIGHT])
        # The world's edge is a wall for the guarantee, though the floor goes on.
        occupied[[0, -1], :] = True
        occupied[:, [0, -1]] = True
        clearance = clearance_map(occupied, RESOLUTION)
        length = shortest_path_length(occupied, origin, RESOLUTION, start, goal,
                                      params.clearance, clearance)
        if math.isfinite(length):
            return obstacles, length
        if not near and drawn < HOPELESS_DRAWS:
            near = math.isfinite(shortest_path_length(occupied, origin, RESOLUTION, start, goal,
                                                      HOPELESS_SHARE * params.clearance,
                                                      clearance))
            if not near and drawn + 1 == HOPELESS_DRAWS < params.draws:
                raise InputError(
                    f"gave up on a free path for a disc of radius {params.clearance:g} m at "
                    f"obstacle density {params.density:g}: none of the first {HOPELESS_DRAWS} "
                    f"layouts from seed {seed} had one even for a disc of radius "
                    f"{HOPELESS_SHARE * params.clearance:g} m; lower the density or the "
                    "clearance")
    raise InputError(f"no layout at obstacle density {params.density:g} has a free path for a "
                     f"disc of radius {params.clearance:g} m in {params.draws} draws from "
                     f"seed {seed}; lower the density or the clearance, or try another seed")


def world_xml(seed: int, params: RandomWorldParams, obstacles: list[Obstacle],
              length: float, movers: Sequence[tuple[str, str]] = (), about: str = "") -> str:
    """The MJCF text of a generated world; ``movers`` as :func:`world_document` takes them.

    ``about`` says what the movers are, at the end of the opening comment.
    """
    geoms = []
    for o in obstacles:
        x, y = o.pos[:2]
        if o.kind == "box":
            yaw = math.atan2(o.rot[1, 0], o.rot[0, 0])
            geoms.append(f'<geom name="{o.name}" class="crate" pos="{x:.3f} {y:.3f} {HEIGHT}" '
                         f'size="{o.size[0]:.3f} {o.size[1]:.3f} {HEIGHT}" '
                         f'euler="0 0 {yaw:.4f}"/>')
        else:
            geoms.append(f'<geom name="{o.name}" class="post" pos="{x:.3f} {y:.3f} {HEIGHT}" '
                         f'size="{o.size[0]:.3f} {HEIGHT}"/>')
    comment = (f"random_{seed}: generated by apf-mj world random, seed {seed}, density "
               f"{params.density:g},\nsize {params.size:g} m. {len(obstacles)} boxes and "
               f"cylinders; a free path of {length:.2f} m exists\nfrom the start to the goal "
               f"for a disc of radius {params.clearance:g} m.{about}")
    sites = [start_site(*params.start), goal_site(*params.goal)]
    return world_document(f"random_{seed}", comment, 0.5 * params.size + 2, sites, geoms,
                          movers)


def write_world(path: Path, seed: int, params: RandomWorldParams,
                overwrite: bool = False) -> float:
    """Generate the world of ``seed`` and write it to ``path``; return its free-path length [m].

    The file is written whole or not at all; an existing one is replaced only with
    ``overwrite``, and only if it is a regular file.

    Raises:
        InputError: No layout found, or ``path`` must not or cannot be written.
    """
    check_world_target(path, overwrite)
    obstacles, length = generate(seed, params)
    write_whole(path, world_xml(seed, params, obstacles, length), overwrite)
    return length
