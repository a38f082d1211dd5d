"""Writing world files: the MJCF every generated or imported apf-mj world shares.

A world has a floor, a light, ``start`` and ``goal`` sites and one ``obstacles`` body whose
geoms use the default classes ``crate`` (box), ``post`` (cylinder) and ``ball`` (sphere).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

from apf_mj import outputs
from apf_mj.errors import InputError

CLASSES = {"box": "crate", "cylinder": "post", "sphere": "ball"}
"""Default class of each obstacle geom type."""


def start_site(x: float, y: float, yaw: float) -> str:
    """The ``start`` site at a pose [m, m, rad]."""
    half = 0.5 * yaw
    return (f'<site name="start" type="box" size="0.1 0.05 0.01" pos="{x:g} {y:g} 0" '
            f'quat="{math.cos(half):.9g} 0 0 {math.sin(half):.9g}"/>')


def goal_site(x: float, y: float) -> str:
    """The ``goal`` site at a position [m]."""
    return f'<site name="goal" type="sphere" size="0.15" pos="{x:g} {y:g} 0"/>'


def world_document(name: str, comment: str, floor_half_size: float, sites: Sequence[str],
                   geoms: Sequence[str], movers: Sequence[tuple[str, str]] = ()) -> str:
    """A whole world file.

    Args:
        name: Model name.
        comment: What the world is, for its opening comment (no ``--`` in it).
        floor_half_size: Half the side of the square floor [m].
        sites: ``<site>`` elements (start, goal).
        geoms: ``<geom>`` elements of the obstacles, with their default classes.
        movers: Each mover's mocap ``<body>`` element and its custom ``<text>`` element
            (:func:`apf_mj.model.moving_worlds.mover_elements`); a static world has none.
    """
    body = "\n".join(f"      {g}" for g in geoms)
    moving = "".join(f"\n    {b}" for b, _ in movers)
    custom = ("\n  <custom>\n" + "\n".join(f"    {t}" for _, t in movers) + "\n  </custom>"
              if movers else "")
    site_lines = "\n".join(f"    {s}" for s in sites)
    text = "\n    ".join(re.sub("-{2,}", "-", comment).splitlines())
    return f"""<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>

  <!--
    {text}
  -->

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <asset>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="1 1"/>
  </asset>

  <default>
    <default class="obstacle">
      <geom rgba="0.75 0.45 0.25 1"/>
      <default class="crate">
        <geom type="box"/>
      </default>
      <default class="post">
        <geom type="cylinder" rgba="0.15 0.38 0.72 1"/>
      </default>
      <default class="ball">
        <geom type="sphere"/>
      </default>
    </default>
    <site group="5" rgba="0.1 0.9 0.1 0.6"/>
  </default>

  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="{floor_half_size:g} {floor_half_size:g} 0.05"
      material="groundplane"/>
{site_lines}

    <body name="obstacles" childclass="obstacle">
{body}
    </body>{moving}
  </worldbody>{custom}
</mujoco>
"""


WORLD_SUFFIX = ".xml"
"""How a world file's name ends (in any case): ``bench`` reads a folder's worlds by it."""


def check_world_target(path: Path, overwrite: bool = False,
                       inputs: Sequence[Path] = ()) -> Path:
    """:func:`~apf_mj.outputs.check_target` for a world file, whose name must end in .xml.

    A world named ``x.mcap``, ``x.png`` or ``x.yaml`` would be MJCF under another format's
    name: taken for a recording, a picture or a map by whoever opens it, and skipped by
    ``bench`` in a folder of worlds.

    Raises:
        InputError: ``path`` names no .xml file, or must not be written (see
            :func:`~apf_mj.outputs.check_target`).
    """
    path = outputs.check_target(path, overwrite, inputs, "world file")  # an input, a link first
    if path.suffix.lower() != WORLD_SUFFIX:
        shown = f"ends in {path.suffix}" if path.suffix else "has no suffix"
        raise InputError(f"world file {path}: {shown}, but a world file is MJCF and ends in "
                         f"{WORLD_SUFFIX}; name it {path.stem}{WORLD_SUFFIX}")
    return path


def write_whole(path: Path, text: str, overwrite: bool = False,
                inputs: Sequence[Path] = (), label: str = "world file") -> None:
    """Write ``text`` to ``path`` whole or not at all (see :mod:`apf_mj.outputs`).

    Args:
        path: The world file to write.
        text: Its MJCF.
        overwrite: Whether an existing regular file may be replaced.
        inputs: Files the command reads, which ``path`` must not be.
        label: How messages name the file.

    Raises:
        OutputError: The folder is missing, the file is an input, exists (and ``overwrite``
            is off) or is not a regular file, another process writes it, or it cannot be
            written.
    """
    outputs.write_whole(path, text, overwrite, inputs, label)
