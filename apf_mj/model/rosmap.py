"""ROS ``map_server`` occupancy maps -> apf-mj world MJCF.

A map is a YAML file with the keys ``image``, ``resolution`` [m/pixel], ``origin`` (the pose of
the lower-left pixel, ``[x, y, yaw]`` [m, m, rad]), ``negate``, ``occupied_thresh``,
``free_thresh`` and optionally ``mode`` (``trinary``, the default, ``scale`` or ``raw``), and an
image, PGM (P2 or P5) or PNG, named relative to the YAML file. As in ``map_server``, a pixel's
occupancy is ``p = (255 - v) / 255`` for the mean ``v`` of its colour channels (``v / 255``
with ``negate``); ``p > occupied_thresh`` is occupied, ``p < free_thresh`` is free, anything
between is unknown (in ``scale`` mode too, and so is a pixel of zero alpha). In ``raw`` mode the
value is the occupancy in percent, 255 unknown.

Occupied cells, and unknown cells unless they are to count as free, grown by ``inflate``,
become boxes merged into rectangles (:mod:`apf_mj.model.rectangles`). The world frame is the
map frame: the start and goal are given in it, and must lie on the map, off every wall, and be
joined by a free path for a disc of ``clearance``; the edge of the map counts as a wall for that
path. Nothing is written unless all of this holds.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import skfmm
import yaml

from apf_mj.errors import InputError, ParameterError
from apf_mj.model.floorplan import shortest_path_length
from apf_mj.model.mjcf import (
    check_world_target,
    goal_site,
    start_site,
    world_document,
    write_whole,
)
from apf_mj.model.rectangles import merge_cells
from apf_mj.model.resources import not_a_file
from apf_mj.model.world_checks import MAX_EXTENT

UNKNOWN_AS = ("wall", "free")
"""What unknown cells may become."""

MODES = ("trinary", "scale", "raw")
"""The ``mode`` values of a map YAML."""

_TOKEN = re.compile(rb"(?:\s|#[^\n]*\n?)*([^\s#]+)")

KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
"""Keys every map YAML must have."""


@dataclass(frozen=True)
class MapImportParams:
    """How a map becomes a world.

    Attributes:
        height: Height of the wall boxes [m].
        inflate: Occupied space is grown by this much on every side [m].
        unknown: ``wall`` or ``free``: what the map's unknown cells are.
        clearance: The free path is checked for a disc of this radius [m] (the diffbot's
            footprint by default).
    """

    height: float = 0.5
    inflate: float = 0.0
    unknown: str = "wall"
    clearance: float = 0.2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.height) and 0.0 < self.height <= 10.0):
            raise ParameterError(f"wall height must be above 0 and at most 10 m, "
                                 f"got {self.height:g}", "height")
        if not (math.isfinite(self.inflate) and 0.0 <= self.inflate <= 5.0):
            raise ParameterError(f"inflation must be from 0 to 5 m, got {self.inflate:g}",
                                 "inflate")
        if self.unknown not in UNKNOWN_AS:
            raise ParameterError(f"unknown cells must be 'wall' or 'free', got {self.unknown!r}",
                                 "unknown")
        if not (math.isfinite(self.clearance) and 0.0 < self.clearance <= 2.0):
            raise ParameterError(f"clearance must be above 0 and at most 2 m, "
                                 f"got {self.clearance:g}", "clearance")


@dataclass(frozen=True)
class OccupancyMap:
    """A map as read, in the map frame.

    Attributes:
        cells: Occupancy (nx, ny), ``[i, j]`` the cell ``i`` along x and ``j`` along y from the
            lower-left corner: 1 occupied, 0 free, -1 unknown.
        resolution: Side of a cell [m].
        origin: Pose of the lower-left corner of cell ``[0, 0]``: x, y [m], yaw [rad].
        image: The image file.
    """

    cells: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    image: Path

    def to_grid(self, point: tuple[float, float]) -> np.ndarray:
        """A world point [m] in the grid's frame: metres from the lower-left corner, unrotated."""
        c, s = math.cos(self.origin[2]), math.sin(self.origin[2])
        dx, dy = point[0] - self.origin[0], point[1] - self.origin[1]
        return np.array([c * dx + s * dy, -s * dx + c * dy])

    def to_world(self, grid: np.ndarray) -> np.ndarray:
        """Grid-frame points (N, 2) [m] in the world (map) frame [m]."""
        c, s = math.cos(self.origin[2]), math.sin(self.origin[2])
        rot = np.array([[c, -s], [s, c]])
        return np.asarray(grid, dtype=float) @ rot.T + np.array(self.origin[:2])


@dataclass(frozen=True)
class MapConversion:
    """What an import made.

    Attributes:
        boxes: Number of wall boxes.
        shape: Map size in cells (nx, ny).
        resolution: Cell side [m].
        length: Shortest free path from start to goal [m].
    """

    boxes: int
    shape: tuple[int, int]
    resolution: float
    length: float


def _pgm_tokens(data: bytes, count: int) -> tuple[list[bytes], int]:
    """The first ``count`` header tokens of a PGM and the offset just past the last one."""
    tokens: list[bytes] = []
    pos = 2
    while len(tokens) < count:
        match = _TOKEN.match(data, pos)
        if match is None:
            raise ValueError("the PGM header is cut short")
        tokens.append(match.group(1))
        pos = match.end()
    return tokens, pos


MAX_PIXELS = 100_000_000
"""Most pixels a map image may declare: 10 000 x 10 000, 500 m square at 5 cm a pixel."""


def read_pgm(path: Path) -> np.ndarray:
    """Grey values (rows, cols) scaled to 0-255 of a PGM file, P2 (text) or P5 (binary).

    Raises:
        ValueError: Not a PGM, or one that is malformed.
    """
    data = path.read_bytes()
    magic = data[:2]
    if magic not in (b"P2", b"P5"):
        raise ValueError("not a PGM (P2 or P5)")
    (width, height, maxval), pos = _pgm_tokens(data, 3)
    try:
        w, h, top = int(width), int(height), int(maxval)
    except ValueError:
        raise ValueError("the PGM header has a size or maximum that is not a number") from None
    if w <= 0 or h <= 0 or not 0 < top < 65536:
        raise ValueError(f"the PGM header is out of range ({w} x {h}, maximum {top})")
    if w * h > MAX_PIXELS:
        raise ValueError(f"the PGM declares {w} x {h} pixels, more than the {MAX_PIXELS:,} a "
                         "map may have")
    if magic == b"P5":
        pixels = data[pos + 1:]
        dtype = np.dtype(">u2") if top > 255 else np.dtype(np.uint8)
        if len(pixels) < w * h * dtype.itemsize:
            raise ValueError(f"the PGM has {len(pixels)} bytes of pixels, {w} x {h} need "
                             f"{w * h * dtype.itemsize}")
        values = np.frombuffer(pixels, dtype=dtype, count=w * h).astype(float)
    else:
        try:
            values = np.array(data[pos:].split(), dtype=float)
        except ValueError:
            raise ValueError("the PGM has a pixel that is not a number") from None
        if values.size < w * h:
            raise ValueError(f"the PGM has {values.size} pixels, {w} x {h} need {w * h}")
        values = values[: w * h]
        if not (np.isfinite(values).all() and (values >= 0).all()
                and (values == np.floor(values)).all()):
            raise ValueError(f"the PGM has a pixel that is not a whole number from 0 to {top}")
    if values.max(initial=0.0) > top:
        raise ValueError(f"the PGM has a pixel above its maximum {top}")
    return (values.reshape(h, w) * (255.0 / top))


def _read_other(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Mean colour (rows, cols) 0-255 and alpha (or None) of an image Pillow reads (PNG, ...)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():  # the size is checked here, in one line
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            opened = Image.open(path)
        with opened:
            width, height = opened.size  # from the header: checked before any pixel is decoded
            if width * height > MAX_PIXELS:
                raise ValueError(f"the image declares {width} x {height} pixels, more than "
                                 f"the {MAX_PIXELS:,} a map may have")
            opened.load()
            image: Image.Image = opened
            if image.mode == "P":
                image = image.convert("RGBA")
            if image.mode in ("I;16", "I;16B", "I;16L", "I"):
                grey = np.asarray(image, dtype=float)
                wide = image.mode.startswith("I;16") or grey.max(initial=0.0) > 255
                top = 65535.0 if wide else 255.0
                return grey * (255.0 / top), None
            if image.mode not in ("L", "LA", "RGB", "RGBA"):
                image = image.convert("RGBA" if "A" in image.mode else "RGB")
            pixels = np.asarray(image, dtype=float)
    except (UnidentifiedImageError, OSError, Image.DecompressionBombError) as exc:
        raise ValueError(f"not a PGM or an image that can be read ({exc})") from None
    if pixels.ndim == 2:
        return pixels, None
    has_alpha = image.mode in ("LA", "RGBA")
    colour = pixels[..., :-1] if has_alpha else pixels
    return colour.mean(axis=2), pixels[..., -1] if has_alpha else None


def _finite(value: object) -> float | None:
    """``value`` as a finite number, or None.

    YAML 1.1 reads ``1e-3`` (an exponent without a point) as text, where map_server's parser
    reads a number: such text is taken as the number it spells.
    """
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value):
        return None
    return float(value)


def _number(doc: dict, key: str, where: str) -> float:
    number = _finite(doc[key])
    if number is None:
        raise InputError(f"{where}: {key} must be a finite number, got {doc[key]!r}")
    return number


def _refuse_twice_given(root: yaml.Node | None, where: str) -> None:
    """Refuse a top-level key given twice: YAML readers differ on which one counts."""
    if not isinstance(root, yaml.MappingNode):
        return
    seen: dict[object, int] = {}
    for key, _ in root.value:
        if not isinstance(key, yaml.ScalarNode):
            continue
        line = key.start_mark.line + 1
        if key.value in seen:
            raise InputError(f"{where}: key {key.value} is given twice (lines {seen[key.value]} "
                             f"and {line}); keep one")
        seen[key.value] = line


def read_map(path: Path) -> OccupancyMap:
    """Read a ``map_server`` YAML and its image.

    Raises:
        InputError: The YAML or the image is missing, unreadable or malformed; a key is
            missing or has a bad value. The message names the file and the key.
    """
    where = f"map {path}"
    instead = None if Path(path).is_file() else not_a_file(Path(path))
    if instead is not None:  # a named pipe would be waited on for ever
        raise InputError(f"{where}: {instead}")
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "not text"
        raise InputError(f"{where}: cannot be read ({reason})") from None
    try:
        # No aliases: a map_server file has none, and a few nested ones expand to gigabytes.
        if any(isinstance(event, yaml.AliasEvent)
               for event in yaml.parse(text, Loader=yaml.SafeLoader)):
            raise InputError(f"{where}: YAML aliases (*name) are not allowed in a map file")
        _refuse_twice_given(yaml.compose(text, Loader=yaml.SafeLoader), where)
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{where}: not valid YAML{line}") from None
    if not isinstance(doc, dict):
        raise InputError(f"{where}: not a map_server YAML (it needs the keys "
                         f"{', '.join(KEYS)})")
    missing = [k for k in KEYS if k not in doc]
    if missing:
        raise InputError(f"{where}: missing key{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(missing)}")
    resolution = _number(doc, "resolution", where)
    if resolution <= 0:
        raise InputError(f"{where}: resolution must be above 0 m, got {resolution:g}")
    origin = doc["origin"]
    if not (isinstance(origin, list) and len(origin) == 3
            and all(_finite(v) is not None for v in origin)):
        raise InputError(f"{where}: origin must be [x, y, yaw], three finite numbers, got "
                         f"{origin!r}")
    origin = [_finite(v) for v in origin]
    negate = doc["negate"]
    if negate not in (0, 1) or isinstance(negate, float):
        raise InputError(f"{where}: negate must be 0 or 1, got {negate!r}")
    occupied_thresh = _number(doc, "occupied_thresh", where)
    free_thresh = _number(doc, "free_thresh", where)
    if not 0.0 <= free_thresh <= occupied_thresh <= 1.0:
        raise InputError(f"{where}: thresholds must satisfy 0 <= free_thresh <= "
                         f"occupied_thresh <= 1, got {free_thresh:g} and {occupied_thresh:g}")
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise InputError(f"{where}: mode must be one of {', '.join(MODES)}, got {mode!r}")
    if not isinstance(doc["image"], str) or not doc["image"] or "\0" in doc["image"]:
        raise InputError(f"{where}: image must be a file name, got {doc['image']!r}")
    image = Path(doc["image"])
    if not image.is_absolute():
        image = Path(path).parent / image
    if not image.is_file():
        raise InputError(f"{where}: image {image}: {not_a_file(image) or 'no such file'}")
    try:
        if image.read_bytes()[:2] in (b"P2", b"P5"):
            value, alpha = read_pgm(image), None
        else:
            value, alpha = _read_other(image)
    except (OSError, ValueError) as exc:
        raise InputError(f"{where}: image {image}: {exc}") from None
    value = 255.0 - value if negate else value
    cells = np.full(value.shape, -1, dtype=np.int8)
    if mode == "raw":
        cells[value >= 100.0 * occupied_thresh] = 1
        cells[value <= 100.0 * free_thresh] = 0
        cells[value > 100.0] = -1
    else:
        p = (255.0 - value) / 255.0
        cells[p > occupied_thresh] = 1
        cells[p < free_thresh] = 0
        if alpha is not None:
            cells[alpha == 0] = -1
    # Image row 0 is the top of the map: cell [i, j] is pixel [rows - 1 - j, i].
    occupancy = OccupancyMap(np.ascontiguousarray(cells[::-1].T), resolution,
                             (float(origin[0]), float(origin[1]), float(origin[2])), image)
    nx, ny = occupancy.cells.shape
    with np.errstate(all="ignore"):
        corners = occupancy.to_world(np.array([[0, 0], [nx, 0], [0, ny], [nx, ny]])
                                     * resolution)
    if not (np.isfinite(corners).all() and np.abs(corners).max() <= MAX_EXTENT):
        # Its walls would be refused when the world loads; say why here, and write nothing.
        raise InputError(f"{where}: the map reaches beyond {MAX_EXTENT:g} m of the origin "
                         f"({nx} x {ny} cells of {resolution:g} m from origin "
                         f"({origin[0]:g}, {origin[1]:g}))")
    return occupancy


def walls_of(occupancy: OccupancyMap, params: MapImportParams) -> np.ndarray:
    """The cells that become walls (nx, ny): occupied, unknown unless free, grown by inflate."""
    solid = occupancy.cells == 1
    if params.unknown == "wall":
        solid |= occupancy.cells == -1
    if params.inflate > 0 and solid.any() and not solid.all():
        distance = skfmm.distance(np.where(solid, -1.0, 1.0), dx=occupancy.resolution)
        solid |= np.ma.filled(distance, np.inf) <= params.inflate
    return solid


def _check_point(occupancy: OccupancyMap, solid: np.ndarray, free: np.ndarray,
                 point: tuple[float, float], label: str, where: str, clearance: float) -> None:
    nx, ny = solid.shape
    # Compared as cells before they are whole numbers: a point far off a map of tiny cells is
    # beyond any integer's reach.
    cell = np.floor(occupancy.to_grid(point) / occupancy.resolution)
    at = f"{where}: {label} ({point[0]:g}, {point[1]:g})"
    if not (0 <= cell[0] < nx and 0 <= cell[1] < ny):
        corners = occupancy.to_world(np.array([[0.0, 0.0], [nx, ny]]) * occupancy.resolution)
        raise InputError(f"{at} is off the map (from ({corners[0, 0]:g}, {corners[0, 1]:g}) "
                         f"to ({corners[1, 0]:g}, {corners[1, 1]:g}) m)")
    i, j = int(cell[0]), int(cell[1])
    if solid[i, j]:
        kind = {1: "an occupied cell", 0: "an inflated wall", -1: "an unknown cell"}
        raise InputError(f"{at} is in a wall ({kind[int(occupancy.cells[i, j])]})")
    if free[i, j] < clearance:
        raise InputError(f"{at} is {max(free[i, j], 0.0):.2f} m from a wall, closer than the "
                         f"clearance {clearance:g} m")


def convert(source: Path, target: Path, start: tuple[float, float, float],
            goal: tuple[float, float], params: MapImportParams = MapImportParams(),
            overwrite: bool = False) -> MapConversion:
    """Convert the map ``source`` (YAML) into the world file ``target``, whole or not at all.

    Args:
        source: The map YAML.
        target: The MJCF world to write; an existing one only with ``overwrite``.
        start: Start pose in the map frame [m, m, rad].
        goal: Goal in the map frame [m].
        params: Height, inflation, unknown cells and clearance.
        overwrite: Whether an existing ``target`` (a regular file) may be replaced.

    Raises:
        InputError: The map cannot be read; the start or the goal is off the map, in a wall
            or too close to one; no free path joins them; ``target`` must not or cannot be
            written. Nothing is written then.
    """
    occupancy = read_map(source)
    check_world_target(target, overwrite, (source, occupancy.image))
    solid = walls_of(occupancy, params)
    res = occupancy.resolution
    # The map's edge is a wall for the path check (one cell of padding).
    framed = np.pad(solid, 1, constant_values=True)
    if solid.all():
        free = np.zeros(solid.shape)
    else:
        free = np.ma.filled(skfmm.distance(np.where(framed, -1.0, 1.0), dx=res),
                            np.inf)[1:-1, 1:-1]
    where = f"map {source}"
    _check_point(occupancy, solid, free, start[:2], "start", where, params.clearance)
    _check_point(occupancy, solid, free, goal, "goal", where, params.clearance)
    length = shortest_path_length(framed, np.array([-res, -res]), res,
                                  occupancy.to_grid(start[:2]), occupancy.to_grid(goal),
                                  params.clearance)
    if not math.isfinite(length):
        raise InputError(f"{where}: no free path from the start to the goal for a disc of "
                         f"radius {params.clearance:g} m")
    rects = merge_cells(solid)
    write_whole(target, world_xml(target.stem, source, occupancy, rects, params, start, goal,
                                  length), overwrite, (source, occupancy.image))
    return MapConversion(len(rects), (int(solid.shape[0]), int(solid.shape[1])), res, length)


def world_xml(name: str, source: Path, occupancy: OccupancyMap, rects: np.ndarray,
              params: MapImportParams, start: tuple[float, float, float],
              goal: tuple[float, float], length: float) -> str:
    """The MJCF text of an imported map."""
    res, yaw = occupancy.resolution, occupancy.origin[2]
    half_h = 0.5 * params.height
    centres = occupancy.to_world(0.5 * (rects[:, :2] + rects[:, 2:]) * res)
    halves = 0.5 * (rects[:, 2:] - rects[:, :2]) * res
    turn = f' euler="0 0 {yaw:.6g}"' if yaw else ""
    geoms = [f'<geom name="wall_{k:04d}" class="crate" pos="{c[0]:.4f} {c[1]:.4f} {half_h:g}" '
             f'size="{h[0]:.4f} {h[1]:.4f} {half_h:g}"{turn}/>'
             for k, (c, h) in enumerate(zip(centres, halves, strict=True))]
    nx, ny = occupancy.cells.shape
    corners = occupancy.to_world(np.array([[0, 0], [nx, 0], [0, ny], [nx, ny]]) * res)
    floor = float(np.abs(corners).max()) + 1.0
    unknown = "walls" if params.unknown == "wall" else "free"
    comment = (f"{name}: converted from {source.name} (image {occupancy.image.name}, {nx} x {ny} "
               f"cells of {res:g} m)\nby apf-mj world import-map. Occupied cells, unknown cells "
               f"{unknown}, grown by {params.inflate:g} m,\nmerged into {len(geoms)} boxes "
               f"{params.height:g} m tall. A free path of {length:.2f} m exists from the start\n"
               f"to the goal for a disc of radius {params.clearance:g} m.")
    sites = [start_site(*start), goal_site(*goal)]
    return world_document(name, comment, floor, sites, geoms)
