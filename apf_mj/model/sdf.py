"""Gazebo SDF worlds -> apf-mj world MJCF.

Static models whose collisions are boxes, cylinders or spheres become obstacle geoms at the
composed pose (model, nested models, link, collision; each ``x y z roll pitch yaw``). A
ground plane becomes the floor. Everything else (meshes, other shapes, plugins, models that are
not static, poses relative to named frames) is reported by name and left out.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import overload
from xml.parsers import expat
from xml.sax.saxutils import escape

import mujoco
import numpy as np

from apf_mj.errors import InputError, PlacementError
from apf_mj.model.mjcf import (
    CLASSES,
    check_world_target,
    goal_site,
    start_site,
    world_document,
    write_whole,
)
from apf_mj.model.mjcf_files import compile_spec
from apf_mj.model.resources import not_a_file
from apf_mj.model.world import check_outside, static_obstacles
from apf_mj.model.world_checks import MAX_EXTENT


@dataclass(frozen=True)
class Shape:
    """One converted collision geometry.

    Attributes:
        name: ``model/link/collision`` path of the collision.
        kind: ``box``, ``cylinder`` or ``sphere``.
        size: MJCF size: half-extents (box), radius and half-length (cylinder), radius (sphere).
        pos: Position in the world (3,) [m].
        quat: Orientation in the world, (w, x, y, z).
    """

    name: str
    kind: str
    size: tuple[float, ...]
    pos: np.ndarray
    quat: np.ndarray


@dataclass
class Conversion:
    """The result of reading an SDF world.

    Attributes:
        shapes: Obstacles converted.
        skipped: What was left out, one line each, naming the element.
        floor: Whether a ground plane was found.
    """

    shapes: list[Shape] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    floor: bool = False


def pose_matrix(text: str | None, degrees: bool = False) -> np.ndarray:
    """A 4 x 4 transform from an SDF pose ``x y z roll pitch yaw`` (fixed axes x, y, z).

    Args:
        text: The pose: position [m] and angles [rad, or deg with ``degrees``].
        degrees: Whether the angles are in degrees (``<pose degrees="true">``).

    Raises:
        ValueError: Not six numbers, or a number that is not finite.
    """
    values = [float(v) for v in (text or "").split()] or [0.0] * 6
    if len(values) != 6:
        raise ValueError(f"a pose needs 6 numbers, got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise NonFinitePose(f"a pose must be finite, got {' '.join((text or '').split())!r}")
    x, y, z, roll, pitch, yaw = values
    if degrees:
        roll, pitch, yaw = (math.radians(a) for a in (roll, pitch, yaw))
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    rot = np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])
    transform = np.eye(4)
    transform[:3, :3] = rot
    transform[:3, 3] = (x, y, z)
    return transform


def _quat(rot: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a rotation matrix, w >= 0."""
    m = rot
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
                      (m[1, 0] - m[0, 1]) / s])
    else:
        i = int(np.argmax([m[0, 0], m[1, 1], m[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.zeros(4)
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def _pose(element: ET.Element, where: str) -> np.ndarray:
    pose = element.find("pose")
    if pose is None:
        return np.eye(4)
    frame = pose.get("frame") or pose.get("relative_to")
    if frame:
        raise _Unsupported(f"{where}: pose relative to frame {frame!r}")
    degrees = pose.get("degrees")
    if degrees is not None and degrees.strip().lower() not in ("1", "0", "true", "false"):
        raise _Unsupported(f"{where}: pose degrees={degrees!r} is neither true nor false")
    try:
        return pose_matrix(pose.text, _truthy(pose.get("degrees")))
    except NonFinitePose as exc:
        raise _Refused(f"line {pose.get(_LINE, '?')}: <pose> of {where}: {exc}") from None
    except ValueError as exc:
        raise _Unsupported(f"{where}: bad pose ({exc})") from None


class NonFinitePose(ValueError):
    """A pose with a NaN or infinite number in it."""


class _Unsupported(Exception):
    pass


MAX_NESTING = 100
"""Deepest nesting of models a converted world may have."""


class _Refused(Exception):
    """Input that makes the whole conversion wrong, not one element."""


_LINE = "{apf-mj}line"
"""Attribute under which :func:`_parse` keeps an element's line (no XML name has braces)."""


def _parse(path: Path) -> ET.Element:
    """The root of an XML file, each element with its line number under :data:`_LINE`."""
    builder = ET.TreeBuilder()
    parser = expat.ParserCreate()

    def start(tag: str, attrs: dict[str, str]) -> None:
        builder.start(tag, {**attrs, _LINE: str(parser.CurrentLineNumber)})

    parser.StartElementHandler = start
    parser.EndElementHandler = builder.end
    parser.CharacterDataHandler = builder.data
    with path.open("rb") as f:
        parser.ParseFile(f)
    return builder.close()


@overload
def _text(element: ET.Element, path: str, default: str) -> str: ...


@overload
def _text(element: ET.Element, path: str, default: None = None) -> str | None: ...


def _text(element: ET.Element, path: str, default: str | None = None) -> str | None:
    found = element.find(path)
    return found.text.strip() if found is not None and found.text else default


def _truthy(text: str | None) -> bool:
    return (text or "").strip().lower() in ("1", "true")


def read_sdf(path: Path) -> Conversion:
    """Convert the static obstacles of an SDF world file.

    Raises:
        InputError: The file is missing or not well-formed XML (with its line), or has no world.
    """
    if not path.is_file():  # a pipe or a device would be read for ever, or never end
        raise InputError(f"SDF file {path}: {not_a_file(path) or 'no such file'}")
    try:
        root = _parse(path)
    except expat.ExpatError as exc:
        raise InputError(f"SDF file {path}: malformed XML at line {exc.lineno}, column "
                         f"{exc.offset + 1} ({expat.errors.messages[exc.code]})") from None
    except LookupError as exc:  # <?xml encoding="..."?> of no codec Python knows
        raise InputError(f"SDF file {path}: {exc} in its XML declaration") from None
    world = root if root.tag == "world" else root.find("world")
    if world is None:
        raise InputError(f"SDF file {path}: no <world> element")
    result = Conversion()
    for plugin in world.findall("plugin"):
        result.skipped.append(f"world plugin {plugin.get('name', '?')!r}: plugins are not "
                              "converted")
    for other in root.findall("world")[1:]:
        result.skipped.append(f"world {other.get('name', '?')!r}: only the first world is "
                              "converted")
    _includes(world, "", result)
    for actor in world.findall("actor"):
        result.skipped.append(f"actor {actor.get('name', '?')!r}: actors (moving people) are "
                              "not converted")
    try:
        for model in world.findall("model"):
            _model(model, np.eye(4), "", result)
    except _Refused as exc:
        raise InputError(f"SDF file {path}: {exc}") from None
    for shape in result.shapes:
        values = np.concatenate([shape.pos, shape.size])
        if not (np.isfinite(values).all() and np.abs(values).max() <= MAX_EXTENT):
            raise InputError(f"SDF file {path}: collision {shape.name!r} lies or reaches "
                             f"beyond {MAX_EXTENT:g} m (pose and size must be finite and "
                             f"at most {MAX_EXTENT:g} m)")
    return result


def _includes(element: ET.Element, where: str, result: Conversion) -> None:
    """Report the ``<include>`` s of a world or a model (``where``: the model, or empty)."""
    for include in element.findall("include"):
        result.skipped.append(f"{where}include {_text(include, 'uri', '?')!r}: included models "
                              "are not converted")


def _placed(element: ET.Element, parent: np.ndarray, where: str,
            result: Conversion) -> np.ndarray | None:
    """``parent`` composed with the element's pose; None (and reported) if unusable."""
    try:
        return parent @ _pose(element, where)
    except _Unsupported as exc:
        result.skipped.append(str(exc))
        return None


def _model(model: ET.Element, parent: np.ndarray, prefix: str, result: Conversion,
           depth: int = 0) -> None:
    name = prefix + model.get("name", "?")
    if depth >= MAX_NESTING:
        raise _Refused(f"model {name[:80]!r}...: models nested more than {MAX_NESTING} deep")
    transform = _placed(model, parent, f"model {name!r}", result)
    if transform is None:
        return
    for plugin in model.findall("plugin"):
        result.skipped.append(f"model {name!r}: plugin {plugin.get('name', '?')!r} is not "
                              "converted")
    if not _truthy(_text(model, "static")) and prefix == "":
        if _is_ground(model):
            result.floor = True
            return
        result.skipped.append(f"model {name!r}: not static")
        return
    _includes(model, f"model {name!r}: ", result)
    for nested in model.findall("model"):
        _model(nested, transform, name + "/", result, depth + 1)
    for link in model.findall("link"):
        link_name = f"{name}/{link.get('name', '?')}"
        link_transform = _placed(link, transform, f"link {link_name!r}", result)
        if link_transform is None:
            continue
        for collision in link.findall("collision"):
            _collision(collision, link_transform, f"{link_name}/{collision.get('name', '?')}",
                       result)


def _is_ground(model: ET.Element) -> bool:
    return model.find("link/collision/geometry/plane") is not None


def _collision(collision: ET.Element, parent: np.ndarray, name: str,
               result: Conversion) -> None:
    transform = _placed(collision, parent, f"collision {name!r}", result)
    if transform is None:
        return
    geometry = collision.find("geometry")
    shape = list(geometry)[0] if geometry is not None and len(geometry) else None
    if shape is None:
        result.skipped.append(f"collision {name!r}: no geometry")
        return
    size: tuple[float, ...]
    try:
        if shape.tag == "box":
            sx, sy, sz = (float(v) for v in (_text(shape, "size", "") or "").split())
            kind, size = "box", (sx / 2, sy / 2, sz / 2)
        elif shape.tag == "cylinder":
            kind = "cylinder"
            size = (float(_text(shape, "radius", "")), float(_text(shape, "length", "")) / 2)
        elif shape.tag == "sphere":
            kind, size = "sphere", (float(_text(shape, "radius", "")),)
        elif shape.tag == "plane":
            result.floor = True
            return
        else:
            result.skipped.append(f"collision {name!r}: {shape.tag} geometry is not converted")
            return
    except (TypeError, ValueError):
        result.skipped.append(f"collision {name!r}: unreadable {shape.tag} size")
        return
    if not all(math.isfinite(v) and v > 0 for v in size):
        result.skipped.append(f"collision {name!r}: {shape.tag} size must be positive")
        return
    result.shapes.append(Shape(name, kind, size, transform[:3, 3].copy(),
                               _quat(transform[:3, :3])))


def world_xml(name: str, source: Path, conversion: Conversion,
              start: tuple[float, float, float] | None, goal: tuple[float, float] | None) -> str:
    """The apf-mj world MJCF of a conversion."""
    geoms = []
    for i, s in enumerate(conversion.shapes):
        size = " ".join(f"{v:.9g}" for v in s.size)
        pos = " ".join(f"{v:.9g}" for v in s.pos)
        quat = " ".join(f"{v:.9g}" for v in s.quat)
        safe = escape(s.name, {'"': "&quot;"})  # any name, well-formed in an attribute
        geoms.append(f'<geom name="{i:04d}:{safe}" class="{CLASSES[s.kind]}" pos="{pos}" '
                     f'quat="{quat}" size="{size}"/>')
    sites = ([start_site(*start)] if start is not None else []) + (
        [goal_site(*goal)] if goal is not None else [])
    comment = "\n".join([f"{name}: converted from {source.name} by apf-mj world import-sdf.",
                         f"{len(conversion.shapes)} obstacles from static models."]
                        + [f"left out: {line}" for line in conversion.skipped])
    return world_document(name, comment, _floor_half(conversion, start, goal), sites, geoms)


FLOOR_HALF = 50.0
"""Half the side of the square floor an imported world gets at least [m]."""


def _floor_half(conversion: Conversion, start: tuple[float, float, float] | None,
                goal: tuple[float, float] | None) -> float:
    """Half the side of a floor under every obstacle, the start and the goal, 1 m to spare [m].

    At least :data:`FLOOR_HALF`: a start or goal past it had no floor under it, and the run
    refused the world that ``import-sdf`` had written.
    """
    reach = [abs(v) for point in (start, goal) if point is not None for v in point[:2]]
    reach += [float(np.abs(s.pos[:2]).max()) + max(s.size) for s in conversion.shapes]
    return max(FLOOR_HALF, max(reach, default=0.0) + 1.0)


def convert(source: Path, target: Path, start: tuple[float, float, float] | None = None,
            goal: tuple[float, float] | None = None, overwrite: bool = False) -> Conversion:
    """Convert ``source`` (SDF) into the world file ``target``, written whole or not at all.

    Args:
        source: The SDF world.
        target: The MJCF world to write; never ``source``, and an existing one only with
            ``overwrite``.
        start: Start pose for the world's start site [m, m, rad].
        goal: Goal for its goal site [m].
        overwrite: Whether an existing ``target`` (a regular file) may be replaced.

    Raises:
        PlacementError: ``start`` or ``goal`` lies beyond any world's reach or inside an
            obstacle (up to :data:`CHECK_HEIGHT`).
        InputError: The SDF cannot be read, or ``target`` must not or cannot be written.
    """
    for label, point in (("start", start), ("goal", goal)):
        if point is not None and not all(math.isfinite(v) and abs(v) <= MAX_EXTENT
                                         for v in point[:2]):
            raise PlacementError(f"{label} ({point[0]:g}, {point[1]:g}) must be finite and "
                                 f"within {MAX_EXTENT:g} m of the origin", label, True)
    check_world_target(target, overwrite, (source,))
    conversion = read_sdf(source)
    text = world_xml(target.stem, source, conversion, start, goal)
    _check_clear(text, source, start, goal)
    write_whole(target, text, overwrite, (source,))
    return conversion


CHECK_HEIGHT = 0.2
"""Up to which height a start or goal is checked against the obstacles at import: the
shortest shipped robot's footprint [m] (``run`` checks the robot's own)."""


def _check_clear(text: str, source: Path, start: tuple[float, float, float] | None,
                 goal: tuple[float, float] | None) -> None:
    """Refuse a ``start`` or ``goal`` inside an obstacle of the world ``text``, as ``run`` would.

    Raises:
        PlacementError: The first of them inside an obstacle, naming it.
    """
    if start is None and goal is None:
        return
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as exc:  # of the converted world, whose faults are the source's
        raise InputError(f"SDF file {source}: the converted world does not load ({exc})") from None
    model = compile_spec(spec, "SDF", source)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    obstacles = static_obstacles(model, data, set())
    for label, point in (("start", start), ("goal", goal)):
        if point is not None:
            try:
                check_outside(obstacles, point[:2], CHECK_HEIGHT, label)
            except PlacementError as exc:  # given, in the world of this file
                raise PlacementError(f"SDF file {source}: {exc}", label, True) from None
