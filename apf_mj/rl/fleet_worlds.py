"""Where a multi-agent environment's worlds come from: world files of several robots, or scenes.

A :class:`FleetSource` gives the compiled world of each reset (:class:`~apf_mj.model.fleet.Fleet`)
from the reset's random generator, so that the same seed gives the same world: one of listed
world files, or a seeded scene of :mod:`apf_mj.model.fleet_scenes` (``swap``, ``circle``,
``corridor``) generated from a seed drawn from it. Worlds are compiled once and kept; the
generated ones are written to a folder of the source's own.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from apf_mj.errors import InputError, ParameterError
from apf_mj.model import fleet_scenes
from apf_mj.model.fleet import Fleet, is_fleet_world, load_fleet
from apf_mj.model.resources import robot_path
from apf_mj.rl.worlds import Kept, Scratch, listed_worlds

SCENES = ("swap", "circle", "corridor")
"""The scenes a source generates anew from each reset's seed."""


@dataclass(frozen=True)
class FleetChoice:
    """What a reset picked.

    Attributes:
        fleet: The compiled world, every robot at its start.
        index: Its place in the source's list, or the generated scene's seed.
    """

    fleet: Fleet
    index: int


class FleetSource:
    """The worlds of several robots of an environment, picked or generated from a generator."""

    def __init__(self, worlds: str | Path | Sequence[str | Path] = "swap",
                 robot: str | Path = "diffbot", robots: int | None = None) -> None:
        """Take ``worlds``: a scene's name (``swap``, ``circle``, ``corridor``) or world files.

        Args:
            worlds: A scene generated from each reset's seed, or one or more world files of
                several robots (``apf-mj world swap -o FILE`` writes one).
            robot: The robot of the robots whose entry names no model.
            robots: How many robots a ``circle`` (4-8, default 8) or ``corridor`` (2-4,
                default 2) scene holds; a ``swap`` always holds two.

        Raises:
            InputError: A name that is neither a scene nor a file, or a file without robot
                entries; a listed world that does not load fails now, before training.
            ParameterError: ``robots`` out of its range, or given for a file or a swap.
        """
        self.robot = robot_path(str(robot))
        self._scratch = Scratch("apf_mj_rl_fleet_")
        self._kept: Kept[Fleet] = Kept(lambda world: load_fleet(world, self.robot))
        self.scene = worlds if isinstance(worlds, str) and worlds in SCENES else None
        self.robots = robots
        self.files: list[Path] = []
        if self.scene is None or self.scene == "swap":
            if robots is not None:
                raise ParameterError("robots: only a circle or corridor scene takes a count",
                                     "robots")
        if self.scene is None:
            names = listed_worlds(worlds, f"a scene's name ({', '.join(SCENES)}) or world "
                                          "files")
            if not names:
                raise InputError("worlds: none given")
            for name in names:
                if not Path(name).is_file():
                    raise InputError(f"worlds: {name}: neither a scene ({', '.join(SCENES)}) "
                                     "nor a world file")
                if not is_fleet_world(name):
                    raise InputError(f"worlds: {name}: no robot entries (apf_mj:robot:NAME); "
                                     "the multi-agent environment needs a world of several "
                                     "robots")
                self.files.append(Path(name))
            for index, path in enumerate(self.files):
                self.load(path, index)
        else:
            self.text(0)  # a bad count fails now

    def text(self, seed: int) -> str:
        """The scene's world file of ``seed``, its MJCF text."""
        if self.scene == "swap":
            return fleet_scenes.swap(seed)
        make = fleet_scenes.circle if self.scene == "circle" else fleet_scenes.corridor
        return make(seed) if self.robots is None else make(seed, self.robots)

    def name(self, seed: int) -> str:
        """The scene's world name of ``seed``, as its generator names it (``swap_0007``)."""
        if self.scene == "circle":
            return f"circle_{self.robots or fleet_scenes.CIRCLE_ROBOTS[1]}_{seed:04d}"
        return f"{self.scene}_{seed:04d}"

    def load(self, world: Path, key: int = -1) -> Fleet:
        """The compiled world of ``world``, kept for later resets."""
        return self._kept.get(world, key)

    def pick(self, rng: np.random.Generator) -> FleetChoice:
        """The world of a reset, from its generator ``rng``."""
        if self.scene is None:
            index = int(rng.integers(len(self.files)))
            return FleetChoice(self.load(self.files[index], index), index)
        seed = int(rng.integers(2**31 - 1))
        return FleetChoice(self.generate(seed), seed)

    def choose(self, index: int) -> FleetChoice:
        """The ``index``-th listed world, or the scene of seed ``index``."""
        if self.scene is None:
            return FleetChoice(self.load(self.files[index], index), index)
        return FleetChoice(self.generate(index), index)

    def generate(self, seed: int) -> Fleet:
        """The scene of ``seed``, written to the source's folder and compiled."""
        path = self.folder() / f"{self.name(seed)}.xml"
        if (str(path), seed) not in self._kept:
            path.write_text(self.text(seed))
        return self.load(path, seed)

    def folder(self) -> Path:
        """The source's own folder, for the worlds it writes; made on first use."""
        return self._scratch.path()

    def close(self) -> None:
        """Remove the source's folder, if it made one."""
        self._scratch.close()
