"""Who drives in a multi-robot world: each robot's entry, as the world file stores it.

A world holds several robots when it has custom texts named ``apf_mj:robot:<name>``, one per
robot, of ``key=value`` words (see ``docs/worlds.md``)::

    <custom>
      <text name="apf_mj:robot:r1" data="start=-2,0,0 goal=2,0"/>
      <text name="apf_mj:robot:r2" data="start=2,0,3.14159 goal=-2,0 method=modified"/>
    </custom>

Keys:

- ``start``: ``x,y,yaw`` [m, m, rad], where the robot starts (required);
- ``goal``: ``x,y`` [m], where it goes (required);
- ``model``: a shipped robot's name (``diffbot``, ``jackal``, ...) or a robot file, relative
  to the world file; the run's robot where not given;
- ``method``: the robot's method (``classic``, ``modified``, ``escape``, ...); the run's
  method where not given.

The name (letters, digits and ``_``, a letter first) prefixes the robot's elements in the
compiled model (``r1/left_wheel``) and names its topics and frames in a recording
(``/r1/scan``, ``r1/base_link``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import mujoco

from apf_mj.errors import ModelError
from apf_mj.model.world import wrap_yaw
from apf_mj.model.world_checks import MAX_EXTENT
from apf_mj.nav.params import plain_number, shown_number

TEXT_PREFIX = "apf_mj:robot:"
"""What the name of a robot's custom text starts with; the robot's name follows."""

NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")
"""What a robot's name may be."""

KEYS = ("start", "goal", "model", "method")
"""The words of a robot's text."""


@dataclass(frozen=True)
class RobotEntry:
    """One robot of a multi-robot world.

    Attributes:
        name: Its name, the prefix of its elements and its topics' namespace.
        start: Where it starts: x, y [m] and yaw [rad].
        goal: Where it goes: x, y [m].
        model: A shipped robot's name or a robot file (relative to the world file); empty
            for the run's robot.
        method: Its method; empty for the run's method.
    """

    name: str
    start: tuple[float, float, float]
    goal: tuple[float, float]
    model: str = ""
    method: str = ""

    def __post_init__(self) -> None:
        if not NAME.fullmatch(self.name):
            raise ModelError(f"robot name {self.name!r}: use letters, digits and _, a letter "
                             "first, at most 32")
        if not all(math.isfinite(v) for v in (*self.start, *self.goal)):
            raise ModelError(f"robot {self.name!r}: start and goal must be finite")
        if max(abs(v) for v in (*self.start[:2], *self.goal)) > MAX_EXTENT:
            raise ModelError(f"robot {self.name!r}: start and goal must be within "
                             f"{MAX_EXTENT:g} m of the origin")
        for key, value in (("model", self.model), ("method", self.method)):
            if any(c.isspace() for c in value):
                raise ModelError(f"robot {self.name!r}: {key} {value!r} has a space")

    @property
    def prefix(self) -> str:
        """The prefix of its elements' names in the compiled model."""
        return f"{self.name}/"

    def text(self) -> str:
        """The custom text's data, as :func:`parse` reads it."""
        x, y, yaw = self.start
        words = [f"start={x:.4f},{y:.4f},{yaw:.6f}",
                 f"goal={self.goal[0]:.4f},{self.goal[1]:.4f}"]
        words += [f"{key}={value}" for key, value in (("model", self.model),
                                                       ("method", self.method)) if value]
        return " ".join(words)

    def element(self) -> str:
        """The whole ``<text>`` element."""
        return f'<text name="{TEXT_PREFIX}{self.name}" data="{self.text()}"/>'


def parse(name: str, data: str) -> RobotEntry:
    """The robot ``name``'s entry from its custom text's ``data``.

    Raises:
        ModelError: A word is not ``key=value``, a key is unknown, missing, empty or given
            twice, or a value is bad.
    """
    where = f"robot {name!r}"
    fields: dict[str, str] = {}
    for word in data.split():
        key, sep, value = word.partition("=")
        if not sep or key not in KEYS:
            raise ModelError(f"{where}: {word!r} is not one of "
                             + ", ".join(f"{k}=" for k in KEYS))
        if key in fields:
            raise ModelError(f"{where}: {key}= is given twice")
        if not value:  # ``model=`` ran the run's robot, as if the key were not there
            raise ModelError(f"{where}: {key}= has no value; give one or leave {key}= out")
        fields[key] = value
    for key in ("start", "goal"):
        if key not in fields:
            raise ModelError(f"{where}: no {key}=")
    try:
        start = tuple(float(plain_number(v)) for v in fields["start"].split(","))
        goal = tuple(float(plain_number(v)) for v in fields["goal"].split(","))
    except ValueError:
        raise ModelError(f"{where}: start must be x,y,yaw and goal x,y, numbers, got start="
                         f"{shown_number(fields['start'])}, goal={shown_number(fields['goal'])}") \
            from None
    if len(start) == 2:
        start = (*start, 0.0)
    if len(start) != 3 or len(goal) != 2:
        raise ModelError(f"{where}: start must be x,y,yaw and goal x,y")
    start = (start[0], start[1], wrap_yaw(start[2]))
    return RobotEntry(name, start, goal, fields.get("model", ""),
                      fields.get("method", ""))


def read_entries(model: mujoco.MjModel, where: str) -> tuple[RobotEntry, ...]:
    """Every robot entry of a compiled world, in the order of its texts.

    Args:
        model: The compiled world.
        where: What names the world in messages (``world file PATH``).

    Raises:
        ModelError: A text is bad.
    """
    found = []
    raw = bytes(model.text_data)
    for t in range(model.ntext):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, t) or ""
        if name.startswith(TEXT_PREFIX):
            adr, size = int(model.text_adr[t]), int(model.text_size[t])
            text = raw[adr:adr + size].rstrip(b"\0").decode()
            try:
                found.append(parse(name.removeprefix(TEXT_PREFIX), text))
            except ModelError as exc:
                raise ModelError(f"{where}: {exc}") from None
    return tuple(found)


def fleet_names(model: mujoco.MjModel) -> list[str]:
    """The names of the robots a compiled world's custom texts hold (none: a one-robot world)."""
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, t) or ""
             for t in range(model.ntext))
    return [n.removeprefix(TEXT_PREFIX) for n in names if n.startswith(TEXT_PREFIX)]
