"""Where an environment's worlds come from: one world, a list, a suite, BARN, or random ones.

A :class:`WorldSource` gives the compiled scenario of each reset from the reset's random
generator, so that the same seed gives the same world. Scenarios are compiled once and kept;
generated and converted worlds are written to a folder of the source's own.
"""

from __future__ import annotations

import numbers
import shutil
import tempfile
import weakref
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

import numpy as np

from apf_mj.errors import InputError, ParameterError
from apf_mj.model.generators import RandomWorldParams, generate, world_xml
from apf_mj.model.resources import builtin_worlds, robot_path, suite_worlds
from apf_mj.model.world import Scenario, load_scenario

RANDOM = "random"
"""The ``worlds`` that generates a new random world at each reset."""

BARN = "barn:"
"""``barn:DIR`` takes the BARN worlds of ``DIR`` (converted from SDF on first use)."""

TRAINING_WORLDS = RandomWorldParams(size=8.0, density=0.12, keep_clear=0.8)
"""The random worlds of training, unless told otherwise: 8 m across, 12 % covered."""

KEPT = 256
"""Most compiled scenarios a source keeps; past that the oldest goes."""

Compiled = TypeVar("Compiled")


class Kept(Generic[Compiled]):
    """A source's compiled worlds, by file and key, for later resets: the oldest go first."""

    def __init__(self, compile_world: Callable[[Path], Compiled], most: int = KEPT) -> None:
        """Worlds compiled by ``compile_world``, at most ``most`` of them."""
        self._compile, self._most = compile_world, most
        self._worlds: dict[tuple[str, int], Compiled] = {}

    def __contains__(self, name: tuple[str, int]) -> bool:
        """Whether the world of (file, key) ``name`` is kept."""
        return name in self._worlds

    def get(self, world: Path, key: int = -1) -> Compiled:
        """The compiled ``world`` of ``key``, compiled now if it is not kept."""
        name = (str(world), key)
        found = self._worlds.get(name)
        if found is None:
            if len(self._worlds) >= self._most:
                del self._worlds[next(iter(self._worlds))]
            found = self._worlds[name] = self._compile(world)
        return found


class Scratch:
    """A temporary folder, made on first use and removed on :meth:`close`.

    It is removed too when its owner is collected or the interpreter exits, so that an
    environment nobody closed leaves nothing behind.
    """

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self._path: Path | None = None
        self._remove: weakref.finalize[[str, bool], Scratch] | None = None

    def path(self) -> Path:
        """The folder, made now if it does not exist yet."""
        if self._path is None:
            self._path = Path(tempfile.mkdtemp(prefix=self.prefix))
            self._remove = weakref.finalize(self, shutil.rmtree, str(self._path), True)
        return self._path

    def close(self) -> None:
        """Remove the folder, if it was made."""
        if self._remove is not None:
            self._remove()
        self._path = None
        self._remove = None


@dataclass(frozen=True)
class WorldChoice:
    """What a reset picked.

    Attributes:
        scenario: The compiled world with the robot at its start.
        index: Its place in the source's list, or the random world's seed.
    """

    scenario: Scenario
    index: int


class WorldSource:
    """The worlds of an environment, picked or generated from a reset's generator."""

    def __init__(self, worlds: str | Path | Sequence[str | Path] = RANDOM,
                 robot: str | Path = "diffbot",
                 random: RandomWorldParams = TRAINING_WORLDS) -> None:
        """Take ``worlds``: ``random``, a suite's name, ``barn:DIR``, or world names or files.

        Raises:
            InputError: A name that is none of these, or a world that does not load (each
                listed world is loaded now, so that a bad one fails before training).
        """
        self.robot = robot_path(str(robot))
        if not isinstance(random, RandomWorldParams):
            raise ParameterError(f"random_worlds must be RandomWorldParams, not "
                                 f"{type(random).__name__}")
        self.random = random
        self._scratch = Scratch("apf_mj_rl_")
        self._kept: Kept[Scenario] = Kept(lambda world: load_scenario(world, self.robot))
        self.files: list[Path] = []
        self.generated = isinstance(worlds, str) and worlds == RANDOM
        if not self.generated:
            self.files = self._files(worlds)
            self.load(self.files[0], 0)  # the robot and the first world load, now

    def _files(self, worlds: str | Path | Sequence[str | Path]) -> list[Path]:
        if isinstance(worlds, str) and worlds.startswith(BARN):
            return self._barn(Path(worlds[len(BARN):]))
        names = listed_worlds(worlds, "'random', a suite's name, barn:DIR, or world names or "
                                      "files")
        if not names:
            raise InputError("worlds: none given")
        files: list[Path] = []
        shipped = builtin_worlds()
        for name in names:
            suite = suite_worlds(str(name)) if isinstance(name, str) else None
            if suite is not None:
                files += suite
            elif Path(name).is_file():
                files.append(Path(name))
            elif str(name) in shipped:
                files.append(shipped[str(name)])
            else:
                raise InputError(f"worlds: {name}: not 'random', a suite, barn:DIR, a shipped "
                                 "world or a world file")
        return files

    def _barn(self, folder: Path) -> list[Path]:
        from apf_mj.bench import barn
        from apf_mj.model.sdf import convert

        target = self.folder() / "barn"
        target.mkdir(exist_ok=True)
        files = []
        for index, source in barn.find_worlds(folder):
            world = target / f"world_{index}.xml"
            convert(source, world, barn.START, barn.GOAL, overwrite=True)
            files.append(world)
        return files

    def folder(self) -> Path:
        """The source's own folder, for the worlds it writes; made on first use."""
        return self._scratch.path()

    def load(self, world: Path, key: int = -1) -> Scenario:
        """The compiled scenario of ``world``, kept for later resets."""
        return self._kept.get(world, key)

    def pick(self, rng: np.random.Generator) -> WorldChoice:
        """The world of a reset, from its generator ``rng``."""
        if not self.generated:
            index = int(rng.integers(len(self.files)))
            return WorldChoice(self.load(self.files[index], index), index)
        seed = int(rng.integers(2**31 - 1))
        return WorldChoice(self.generate(seed), seed)

    def generate(self, seed: int) -> Scenario:
        """The random world of ``seed`` (:mod:`apf_mj.model.generators`), compiled."""
        path = self.folder() / f"random_{seed}.xml"
        if (str(path), seed) not in self._kept:
            obstacles, length = generate(seed, self.random)
            path.write_text(world_xml(seed, self.random, obstacles, length))
        return self.load(path, seed)

    def close(self) -> None:
        """Remove the source's folder, if it made one."""
        self._scratch.close()


def listed_worlds(worlds: object, what: str) -> list[str | Path]:
    """``worlds``, one name or file or a sequence of them, as a list.

    Raises:
        ParameterError: ``worlds`` is neither, saying it must be ``what``.
    """
    if isinstance(worlds, (str, Path)):
        return [worlds]
    if not isinstance(worlds, Iterable) or isinstance(worlds, Mapping):
        raise ParameterError(f"worlds must be {what}, not {type(worlds).__name__}")
    names = list(worlds)
    for name in names:
        if not isinstance(name, (str, Path)):
            raise ParameterError(f"worlds must be {what}; {name!r} is no name or file")
    return names


def wanted_world(options: object, listed: int | None) -> int | None:
    """The ``world`` a reset's ``options`` ask for; None if they ask for none.

    Args:
        options: A reset's options: None or a dict, maybe with ``world``.
        listed: How many worlds the source lists (the ``world`` is an index into them), or
            None where it generates them (the ``world`` is a seed).

    Raises:
        ParameterError: ``options`` is no dict, or its ``world`` is no whole number in range.
    """
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise ParameterError(f"options must be a dict or None, not {type(options).__name__}")
    wanted = options.get("world")
    if wanted is None:
        return None
    index = int(wanted) if isinstance(wanted, numbers.Integral) else -1
    if isinstance(wanted, bool) or index < 0 or (listed is not None and index >= listed):
        what = (f"0 to {listed - 1}, the index of a listed world" if listed is not None
                else "a whole number >= 0, the seed of a generated world")
        raise ParameterError(f"options['world'] must be {what}, got {wanted!r}")
    return index


def write_random_worlds(folder: Path, seeds: Sequence[int],
                        params: RandomWorldParams = TRAINING_WORLDS) -> list[Path]:
    """Write the random worlds of ``seeds`` into ``folder`` (made if missing), for a bench.

    Training draws its worlds' seeds from [0, 2**31 - 1); a few fixed seeds are held-out
    worlds in all but name (a clash is one chance in millions per training episode).

    Returns:
        The world files, ``random_<seed>.xml``, in the order of ``seeds``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for seed in seeds:
        path = folder / f"random_{seed}.xml"
        obstacles, length = generate(seed, params)
        path.write_text(world_xml(seed, params, obstacles, length))
        files.append(path)
    return files
