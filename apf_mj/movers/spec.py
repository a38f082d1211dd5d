"""One mover's motion as a world file stores it: ``key=value`` words in an MJCF custom text.

A mover is a mocap body of the world; its motion is the custom text
``apf_mj:mover:<body name>`` (see ``docs/worlds.md``), for example::

    <custom>
      <text name="apf_mj:mover:person_0"
            data="motion=person speeds=1.2 mode=bounce points=1,2;6,2;6,7"/>
    </custom>

Keys:

- ``motion``: ``still`` (stays where it is), ``path`` (waypoints at the segments' speeds),
  ``curve`` (a smooth closed curve through the points, DynaBARN-like) or ``person`` (a
  pedestrian walking the points as its route, steered by the social force).
- ``points``: ``x,y`` pairs [m], joined by ``;``.
- ``speeds``: one speed [m/s] for every segment, or one per segment (``path``, ``curve``:
  segment ``i`` runs from point ``i`` to the next); a person's desired walking speed.
- ``mode``: ``loop`` (back to the first point and round again) or ``bounce`` (back along the
  way); ``curve`` always loops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from apf_mj.errors import ModelError, counted
from apf_mj.nav.params import plain_number, shown_number

TEXT_PREFIX = "apf_mj:mover:"
"""What the name of a mover's custom text starts with; the body's name follows."""

MOTIONS = ("still", "path", "curve", "person")
"""The motion models."""
MODES = ("loop", "bounce")
"""How a path or a person's route goes on after its last point."""
MAX_SPEED = 5.0
"""Fastest speed a mover may be given [m/s]."""
MIN_SPEED = 1e-3
"""Slowest speed a mover may be given [m/s]: at a slower one (1e-320) the time round its route
is beyond any float, and the mover nowhere (the generators write speeds to this step)."""
MIN_SPAN = 1e-3
"""Least distance from a ``path``'s or ``curve``'s first point to its farthest [m]: a shorter
route (1e-300 m) has a length that rounds to 0, and a mover nowhere."""
MAX_COORDINATE = 1e4
"""Farthest a point may lie from the origin along x or y [m]: the limit a world's geoms have."""


@dataclass(frozen=True)
class MoverSpec:
    """One mover's motion.

    Attributes:
        name: The mocap body's name.
        motion: One of :data:`MOTIONS`.
        points: Waypoints, curve points or route, each (x, y) [m].
        speeds: Per segment, or one for all [m/s]; a person's desired speed.
        mode: One of :data:`MODES`.
    """

    name: str
    motion: str = "still"
    points: tuple[tuple[float, float], ...] = ()
    speeds: tuple[float, ...] = ()
    mode: str = "loop"

    def __post_init__(self) -> None:
        where = f"mover {self.name!r}"
        if self.motion not in MOTIONS:
            raise ModelError(f"{where}: motion {self.motion!r} is not one of "
                             f"{', '.join(MOTIONS)}")
        if self.mode not in MODES:
            raise ModelError(f"{where}: mode {self.mode!r} is not one of {', '.join(MODES)}")
        if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE
                   for p in self.points for v in p):
            raise ModelError(f"{where}: every point must be finite and within "
                             f"{MAX_COORDINATE:g} m of the origin")
        if not all(math.isfinite(v) and MIN_SPEED <= v <= MAX_SPEED for v in self.speeds):
            raise ModelError(f"{where}: every speed must be from {MIN_SPEED:g} to "
                             f"{MAX_SPEED:g} m/s")
        if self.motion == "still":
            if self.points or self.speeds:  # they would be ignored: say so, once
                given = " and ".join(k for k, v in (("points", self.points),
                                                   ("speeds", self.speeds)) if v)
                raise ModelError(f"{where}: {given} given, but its motion is still, which "
                                 "takes none; give motion=path, curve or person, or drop them")
            return
        least = 3 if self.motion == "curve" else 2 if self.motion == "path" else 1
        if len(self.points) < least:
            raise ModelError(f"{where}: motion {self.motion} needs at least "
                             f"{counted(least, 'point')} (points=x,y;x,y;...), got "
                             f"{len(self.points) or 'none'}")
        if len(self.speeds) not in (1, self.segments):
            raise ModelError(f"{where}: give 1 speed or {self.segments} (one per segment), "
                             f"not {len(self.speeds)}")
        if self.motion != "person" and max(math.dist(p, self.points[0])
                                           for p in self.points) < MIN_SPAN:
            # A route of no length takes no time to go round: the mover would be nowhere.
            raise ModelError(f"{where}: motion {self.motion} needs points that are not all "
                             f"the same (some {MIN_SPAN:g} m apart at least)")

    @property
    def segments(self) -> int:
        """How many segments the points make: a closed loop has one more."""
        closed = self.motion == "curve" or (self.motion != "person" and self.mode == "loop")
        return len(self.points) if closed else max(len(self.points) - 1, 1)

    def segment_speeds(self) -> tuple[float, ...]:
        """The speed of every segment [m/s]."""
        return self.speeds * self.segments if len(self.speeds) == 1 else self.speeds

    @property
    def fastest(self) -> float:
        """The fastest speed it is given [m/s]; 0 when it stays still."""
        if self.motion == "still":
            return 0.0
        return max(self.speeds) * (PERSON_SPEED_UP if self.motion == "person" else 1.0)

    def text(self) -> str:
        """The custom text's data, as :func:`parse` reads it."""
        words = [f"motion={self.motion}"]
        if self.motion != "still":
            words += [f"mode={self.mode}", "speeds=" + ",".join(f"{v:g}" for v in self.speeds),
                      "points=" + ";".join(f"{x:.3f},{y:.3f}" for x, y in self.points)]
        return " ".join(words)


PERSON_SPEED_UP = 1.3
"""A pedestrian walks at most this times its desired speed (Helbing and Molnar's cap)."""


def parse(name: str, data: str) -> MoverSpec:
    """The mover ``name``'s motion from its custom text's ``data``.

    Raises:
        ModelError: A word is not ``key=value``, a key is unknown or given twice, or a value
            is bad.
    """
    where = f"mover {name!r}"
    fields: dict[str, str] = {}
    for word in data.split():
        key, sep, value = word.partition("=")
        if not sep or key not in ("motion", "points", "speeds", "mode"):
            raise ModelError(f"{where}: {word!r} is not one of motion=, points=, speeds=, "
                             "mode=")
        if key in fields:
            raise ModelError(f"{where}: {key}= is given twice")
        fields[key] = value
    items = {}
    for key, sep in (("points", ";"), ("speeds", ",")):
        items[key] = fields[key].split(sep) if fields.get(key) else []
        if not all(item.strip() for item in items[key]):
            # 1,,2 is a number left out (or a comma too many), not two speeds.
            raise ModelError(f"{where}: {key}={fields[key]} has an empty item; put one "
                             f"{sep!r} between two and none at either end")
    pairs, values = items["points"], items["speeds"]
    given = f"points={fields.get('points', '')} speeds={fields.get('speeds', '')}"
    try:
        points = tuple((float(plain_number(x)), float(plain_number(y)))
                       for x, y in (pair.split(",") for pair in pairs))
        speeds = tuple(float(plain_number(v)) for v in values)
    except ValueError:
        raise ModelError(f"{where}: points must be x,y pairs joined by ';' and speeds numbers "
                         f"joined by ',', got {shown_number(given)}") from None
    return MoverSpec(name, fields.get("motion", "still"), points, speeds,
                     fields.get("mode", "loop"))
