"""Movers for generated worlds: curves through the open floor, people walking between rooms.

- :func:`curve_movers`: cylinders running smooth closed random curves (DynaBARN-like) through a
  box of the floor, each segment at a speed drawn from a range. They are mocap bodies and go
  through static obstacles; in a world of open floor that does not matter.
- :func:`people`: pedestrians (capsules of 0.25 m radius, 1.7 m tall) walking back and forth
  between two of an indoor layout's rooms, on a free path planned once by fast marching and
  kept in the file as their route; the social force keeps them off walls, each other and the
  robot as they go.
- :func:`dynabarn`: a DynaBARN-like world: the BARN challenge's dynamic start and goal, open
  floor, 2-5 cylinders of 0.5 m radius moving at up to 1.5 m/s through a 20 x 20 m box (or,
  compact, an 8 x 7 m one).

Each draws from its own random stream, so adding movers leaves a world's static part as it was.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from apf_mj.errors import ParameterError, check_kind
from apf_mj.model.mjcf import goal_site, start_site, world_document
from apf_mj.movers.paths import Scripted
from apf_mj.movers.spec import MAX_SPEED, MoverSpec
from apf_mj.nav.params import check_float

if TYPE_CHECKING:  # for the types only: the functions import them where they use them
    from apf_mj.model.generators import RandomWorldParams
    from apf_mj.model.indoor import IndoorParams

PERSON_RADIUS = 0.25
"""A person's radius [m]."""
PERSON_HEIGHT = 1.7
"""A person's height [m]."""
LIFT = 0.01
"""Movers float this high above the floor, so that they never touch it [m]."""
KEEP_AWAY = 2.0
"""No mover starts nearer than this to the robot's start [m]."""


@dataclass(frozen=True)
class MoverParams:
    """How many movers a generated world gets, and how fast they go.

    Attributes:
        count: How many movers.
        speed: Slowest and fastest speed drawn [m/s].
    """

    count: int = 0
    speed: tuple[float, float] = (0.5, 1.5)

    def __post_init__(self) -> None:
        if isinstance(self.count, bool) or not isinstance(self.count, int) \
                or not 0 <= self.count <= 200:
            raise ParameterError(f"movers must be a whole number from 0 to 200, got "
                                 f"{self.count!r}", "count")
        if not (isinstance(self.speed, (tuple, list)) and len(self.speed) == 2):
            raise ParameterError(f"mover speeds must be two numbers (LO, HI) [m/s], got "
                                 f"{self.speed!r}", "speed")
        for value in self.speed:
            check_float(value, "a mover speed", "speed")
        lo, hi = self.speed
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi <= MAX_SPEED):
            raise ParameterError(f"mover speeds must satisfy 0 < LO <= HI <= {MAX_SPEED:g} m/s, "
                                 f"got {lo:g}-{hi:g}", "speed")
        if lo < SPEED_STEP:  # written rounded: 1e-300 became 0, which the world refused
            raise ParameterError(f"mover speeds are written to {SPEED_STEP:g} m/s, so LO must "
                                 f"be at least {SPEED_STEP:g}, got {lo:g}", "speed")


SPEED_DIGITS = 3
"""Decimals a generated mover's speed is rounded to in the world file [-]."""
SPEED_STEP = 10.0**-SPEED_DIGITS
"""So the step its speeds are written in [m/s]."""


def mover_elements(spec: MoverSpec, kind: str, size: Sequence[float], start: Sequence[float],
                   rgba: str) -> tuple[str, str]:
    """A mover's mocap ``<body>`` and its custom ``<text>``, standing just above the floor.

    ``kind`` is ``person`` (a capsule; ``size`` its radius and height [m]), ``cylinder``
    (radius, height [m]) or ``box`` (half-extents x, y and height [m]); ``start`` is x, y [m]
    and yaw [rad].
    """
    x, y, yaw = (float(v) for v in start)
    if kind == "person":
        radius, height = size
        geom = f'type="capsule" size="{radius:g} {0.5 * height - radius:g}"'
    elif kind == "cylinder":
        radius, height = size
        geom = f'type="cylinder" size="{radius:g} {0.5 * height:g}"'
    else:
        a, b, height = size
        geom = f'type="box" size="{a:g} {b:g} {0.5 * height:g}"'
    z = LIFT + 0.5 * height
    half = 0.5 * yaw
    body = (f'<body name="{spec.name}" mocap="true" pos="{x:.3f} {y:.3f} {z:g}" '
            f'quat="{math.cos(half):.6g} 0 0 {math.sin(half):.6g}"><geom {geom} '
            f'rgba="{rgba}"/></body>')
    return body, f'<text name="apf_mj:mover:{spec.name}" data="{spec.text()}"/>'


def curve_movers(rng: np.random.Generator, params: MoverParams, lower: Sequence[float],
                 upper: Sequence[float], start: Sequence[float],
                 radius: tuple[float, float] = (0.25, 0.5)) -> list[tuple[str, str]]:
    """Cylinders on smooth closed random curves through the box ``lower``-``upper`` [m].

    Each curve runs through 4 to 6 points drawn in the box; the first (where the mover
    starts) is at least :data:`KEEP_AWAY` from ``start`` [m]. Every segment's speed is drawn
    from ``params.speed``; the radius from ``radius`` [m].
    """
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    found = []
    for k in range(params.count):
        n = int(rng.integers(4, 7))
        points = rng.uniform(lo, hi, (n, 2))
        while math.dist(points[0], start[:2]) < KEEP_AWAY:
            points[0] = rng.uniform(lo, hi)
        speeds = tuple(round(float(v), SPEED_DIGITS) for v in rng.uniform(*params.speed, n))
        r = round(float(rng.uniform(*radius)), 3)
        spec = MoverSpec(f"mover_{k:02d}", "curve",
                         tuple((round(float(x), 3), round(float(y), 3)) for x, y in points),
                         speeds)
        where, velocity = Scripted([spec]).at(0.0)
        yaw = math.atan2(velocity[0, 1], velocity[0, 0])
        found.append(mover_elements(spec, "cylinder", (r, 1.0), (*where[0], yaw),
                                    "0.85 0.2 0.2 1"))
    return found


def _route(field: np.ndarray, blocked: np.ndarray, cell: tuple[int, int], origin: np.ndarray,
           resolution: float, longest: float = 2.0) -> list[tuple[float, float]] | None:
    """Down the geodesic ``field`` from ``cell`` to its source, as few straight legs [m].

    Each leg runs through unblocked cells only and is at most ``longest`` [m]; None when the
    descent finds no way.
    """
    i, j = cell
    cells = [(i, j)]
    shape = field.shape
    for _ in range(field.size):
        if field[i, j] <= resolution:
            break
        best, step = field[i, j], None
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di or dj) and 0 <= a < shape[0] and 0 <= b < shape[1] and field[a, b] < best:
                    best, step = field[a, b], (a, b)
        if step is None:
            return None
        i, j = step
        cells.append(step)

    def clear(a: tuple[int, int], b: tuple[int, int]) -> bool:
        n = 2 * max(abs(b[0] - a[0]), abs(b[1] - a[1])) + 1
        line = np.rint(np.linspace(a, b, n)).astype(int)
        return not blocked[line[:, 0], line[:, 1]].any()

    jump = max(2, round(longest / resolution))
    picked, k, last = [], 0, len(cells) - 1
    while k < last:
        m = min(last, k + jump)
        while m > k + 1 and not clear(cells[k], cells[m]):
            m -= 1
        picked.append(cells[m])
        k = m
    return [(round(float(origin[0] + (a + 0.5) * resolution), 3),
             round(float(origin[1] + (b + 0.5) * resolution), 3)) for a, b in picked]


FIELDS_KEPT = 32
"""Most distance fields :func:`people` keeps, the latest used: a 40 m maze has some 700
anchors, and 200 people kept one field of 5 MB for each anchor they drew, 2.3 GB in all. A
field dropped is computed again when drawn again, the same, so the world is too."""


def people(rng: np.random.Generator, params: MoverParams, anchors: np.ndarray,
           free: np.ndarray, origin: np.ndarray, resolution: float,
           start: Sequence[float]) -> list[tuple[str, str]]:
    """Pedestrians walking back and forth between two of the ``anchors`` (K, 2) [m].

    ``free`` is every floor cell's distance to the nearest wall [m] (grid from ``origin``,
    cells of ``resolution`` [m]). Each walks from an anchor at least :data:`KEEP_AWAY` from
    ``start`` to another 4 to 30 m away along the free path, at a speed drawn from
    ``params.speed``; a world with no such pair gets fewer.
    """
    from apf_mj.model.indoor import _geodesic

    blocked = free - 0.5 * resolution <= PERSON_RADIUS + 0.05
    cells = np.floor((anchors - origin) / resolution).astype(int)
    roomy = free[cells[:, 0], cells[:, 1]] >= PERSON_RADIUS + 0.2
    anchors, cells = anchors[roomy], cells[roomy]
    away = np.linalg.norm(anchors - np.asarray(start[:2]), axis=1) >= KEEP_AWAY
    found: list[tuple[str, str]] = []
    fields: OrderedDict[int, np.ndarray] = OrderedDict()  # the latest FIELDS_KEPT, by anchor
    for _ in range(4 * params.count):
        if len(found) == params.count or not away.any() or len(anchors) < 2:
            break
        a = int(rng.choice(np.flatnonzero(away)))
        b = int(rng.integers(len(anchors)))
        if b not in fields:
            fields[b] = _geodesic(blocked, tuple(cells[b]))
            if len(fields) > FIELDS_KEPT:
                fields.popitem(last=False)
        fields.move_to_end(b)
        length = fields[b][tuple(cells[a])]
        if a == b or not 4.0 <= length <= 30.0:
            continue
        route = _route(fields[b], blocked, tuple(cells[a]), origin, resolution)
        if route is None:
            continue
        begin = (float(anchors[a][0]), float(anchors[a][1]))
        speed = round(float(rng.uniform(*params.speed)), SPEED_DIGITS)
        spec = MoverSpec(f"person_{len(found):02d}", "person", (begin, *route), (speed,),
                         "bounce")
        found.append(mover_elements(spec, "person", (PERSON_RADIUS, PERSON_HEIGHT),
                                    (*begin, 0.0), "0.95 0.75 0.3 1"))
    return found


DYNABARN_START = (11.0, 0.0, math.pi)
"""The start of the BARN challenge's dynamic worlds (DynaBARN, 300-359): x, y [m] and yaw
[rad], facing -x (the challenge's ``run.py``)."""
DYNABARN_GOAL = (-9.0, 0.0)
"""Their goal, 20 m ahead of the start [m]."""
DYNABARN_AREA = ((-10.0, -10.0), (10.0, 10.0))
"""The 20 x 20 m box DynaBARN's cylinders run through, which the robot crosses [m]."""
COMPACT_AREA = ((-6.25, 4.5), (1.75, 11.5))
"""The compact variant's box: 8 m wide round static BARN's start-goal line, from 1.5 m past
the start to 1.5 m short of the goal [m]. Its 56 m2 hold the same 2-5 cylinders as
DynaBARN's 400 m2."""


def dynabarn(seed: int, compact: bool = False) -> tuple[str, int]:
    """The DynaBARN-like world of ``seed``: its MJCF text and how many movers it has.

    2 to 5 cylinders of 0.5 m radius run smooth closed random curves, every segment at a
    speed from 0.3 to 1.5 m/s, on open floor. As DynaBARN: through :data:`DYNABARN_AREA`,
    which the robot crosses from :data:`DYNABARN_START` to :data:`DYNABARN_GOAL`. With
    ``compact``: through :data:`COMPACT_AREA`, between static BARN's start (-2.25, 3),
    facing +y, and its goal (-2.25, 13), 10 m ahead. The same seed and variant give the
    same world.
    """
    from apf_mj.bench import barn
    from apf_mj.model.generators import check_seed

    check_seed(seed)
    rng = np.random.default_rng([31, seed])
    count = int(rng.integers(2, 6))
    if compact:
        start, goal, area = barn.START, barn.GOAL, COMPACT_AREA
        comment = (f"dynabarn_{seed:04d}: generated by apf-mj world dynabarn --compact, seed "
                   f"{seed}. BARN's start\nand goal on open floor, 10 m apart; {count} "
                   "cylinders of 0.5 m radius on smooth closed random curves at 0.3-1.5 m/s\n"
                   "through an 8 x 7 m box between them.")
    else:
        start, goal, area = DYNABARN_START, DYNABARN_GOAL, DYNABARN_AREA
        comment = (f"dynabarn_{seed:04d}: generated by apf-mj world dynabarn, seed {seed}. "
                   "The BARN challenge's\ndynamic start and goal on open floor, 20 m apart; "
                   f"{count} cylinders of 0.5 m radius on smooth closed\nrandom curves at "
                   "0.3-1.5 m/s through the 20 x 20 m box the robot crosses.")
    movers = curve_movers(rng, MoverParams(count, (0.3, 1.5)), *area, start, radius=(0.5, 0.5))
    sites = [start_site(*start), goal_site(*goal)]
    return world_document(f"dynabarn_{seed:04d}", comment, 15.0, sites, [], movers), count


MAX_MOVER_SHARE = 0.4
"""Most of the floor a world's movers may cover, their discs counted at their mean size [-]:
the share the densest random world's obstacles cover (``--density 0.4``)."""


def check_room(count: int, radius: tuple[float, float], area: float, where: str) -> None:
    """Refuse more movers than ``area`` holds: discs of a radius drawn in ``radius`` [m].

    ``area`` is the floor they run through [m2]; their discs, at their mean area, may cover
    :data:`MAX_MOVER_SHARE` of it. ``where`` names the world in the message.

    Raises:
        ParameterError: Too many (``count``), naming how many fit.
    """
    lo, hi = radius
    disc = math.pi * (lo * lo + lo * hi + hi * hi) / 3.0  # the mean area of a uniform radius
    most = int(MAX_MOVER_SHARE * area / disc)
    if count > most:
        sizes = f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"
        raise ParameterError(f"{count} movers do not fit {where}: its {area:.0f} m2 of floor "
                             f"hold at most {most}, whose discs of {sizes} m radius cover "
                             f"{MAX_MOVER_SHARE:g} of it; ask for fewer, or a larger world",
                             "count")


CURVE_RADIUS = (0.25, 0.5)
"""Radii of the cylinders :func:`scattered_with_movers` adds [m]."""


def scattered_with_movers(seed: int, params: RandomWorldParams,
                          movers: MoverParams) -> tuple[str, float]:
    """A random world of boxes and cylinders (:mod:`apf_mj.model.generators`) with movers.

    The movers are cylinders of 0.25-0.5 m radius on curves through the floor, 1 m in from
    its edge. Returns the MJCF text and the free path's length [m].
    """
    from apf_mj.model import generators

    check_kind(params, generators.RandomWorldParams, "params")
    check_kind(movers, MoverParams, "movers")
    half = 0.5 * params.size - 1.0
    check_room(movers.count, CURVE_RADIUS, (2 * half) ** 2, f"a {params.size:g} m world")
    obstacles, length = generators.generate(seed, params)
    rng = np.random.default_rng([seed, 31])
    elements = curve_movers(rng, movers, (-half, -half), (half, half), params.start,
                            CURVE_RADIUS)
    about = _about(movers, "cylinders on smooth closed random curves")
    return generators.world_xml(seed, params, obstacles, length, elements, about), length


def indoor_with_people(seed: int, params: IndoorParams,
                       movers: MoverParams) -> tuple[str, float]:
    """An indoor world (:mod:`apf_mj.model.indoor`) with people walking between its rooms.

    Returns the MJCF text and the free path's length [m].
    """
    from apf_mj.model import indoor
    from apf_mj.model.floorplan import floor_plan

    check_kind(params, indoor.IndoorParams, "params")
    check_kind(movers, MoverParams, "movers")
    world = indoor.generate(seed, params)
    half = 0.5 * params.size
    occupied, origin = floor_plan(indoor.obstacles(world.plan, params.wall_height),
                                  np.array([-half, -half]), np.array([half, half]),
                                  indoor.RESOLUTION, [indoor.RAY_HEIGHT])
    occupied[[0, -1], :] = True
    occupied[:, [0, -1]] = True
    check_room(movers.count, (PERSON_RADIUS, PERSON_RADIUS),
               float(np.count_nonzero(~occupied)) * indoor.RESOLUTION ** 2,
               f"this {params.size:g} m {params.layout}")
    rng = np.random.default_rng([seed, 31])
    elements = people(rng, movers, world.plan.anchors, indoor._distance(occupied), origin,
                      indoor.RESOLUTION, world.start)
    about = _about(MoverParams(len(elements), movers.speed), "people walking between rooms")
    return indoor.world_xml(world, elements, about), world.length


def _about(movers: MoverParams, what: str) -> str:
    lo, hi = movers.speed
    return f"\n{movers.count} movers: {what}, {lo:g}-{hi:g} m/s." if movers.count else ""
