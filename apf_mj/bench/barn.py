"""The BARN benchmark (Perille et al. 2020) and the ICRA BARN Navigation Challenge's protocol.

Worlds are Gazebo SDF files of static cylinders, ``world_I.world``; ``path_files/path_I.npy``
holds a collision-free path as grid cells, from which the optimal time comes. The protocol:
start (-2.25, 3) facing +y, goal (-2.25, 13); success is being within 1 m of the goal with no
collision within 100 s; score = success * T_opt / clip(T, 2 T_opt, 8 T_opt) with T_opt the
path's length at 2 m/s.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from apf_mj.errors import InputError
from apf_mj.model.resources import not_a_file
from apf_mj.model.world_checks import MAX_EXTENT

START = (-2.25, 3.0, math.pi / 2)
"""Start pose [m, m, rad]."""
GOAL = (-2.25, 13.0)
"""Goal [m]."""
SUCCESS_RADIUS = 1.0
"""Distance to the goal that counts as success [m]."""
TIME_LIMIT = 100.0
"""Time allowed [s]."""
OPTIMAL_SPEED = 2.0
"""Speed the optimal time is taken at [m/s]."""
CELL = 0.15
"""Grid cell size of the path files [m]."""
def is_tuning_world(index: int) -> bool:
    """Whether world ``index`` was used to tune the ``barn`` profile.

    The even ones were (100 of the 250 development worlds, spread over the whole range of
    difficulty); the odd ones (150) are held out.
    """
    return index % 2 == 0

_WORLD = re.compile(r"^world_(\d+)\.world$")


def cell_to_xy(cells: np.ndarray) -> np.ndarray:
    """World (x, y) of path-file cells (row, col): the challenge's path_coord_to_gazebo_coord."""
    cells = np.asarray(cells, dtype=float).reshape(-1, 2)
    return np.c_[-4.425 + CELL * cells[:, 0], 5.175 + CELL * cells[:, 1]]


def optimal_time(cells: np.ndarray) -> float:
    """T_opt: the length of start -> every path cell -> goal, at 2 m/s [s]."""
    points = np.vstack([START[:2], cell_to_xy(cells), GOAL])
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1))) / OPTIMAL_SPEED


CLOCK_DISTANCE = 0.1
"""The challenge's clock starts when the robot has moved this far from its start [m]."""


def clock_start(times: np.ndarray, positions: np.ndarray, start: np.ndarray,
                distance: float = CLOCK_DISTANCE) -> float:
    """When the challenge's clock starts: the first time the robot is ``distance`` from start.

    Args:
        times: Update times (N,) [s].
        positions: Robot positions (N, 2) at those times [m].
        start: The start position (2,) [m].
        distance: How far the robot must have moved [m].

    Returns:
        That time [s]; the last time given if the robot never moved so far.
    """
    if len(times) == 0:
        return 0.0
    moved = np.linalg.norm(np.asarray(positions, dtype=float) - start, axis=1) >= distance
    index = int(np.argmax(moved)) if moved.any() else len(times) - 1
    return float(times[index])


def score(success: bool, time: float, t_opt: float) -> float:
    """One run's score: success * T_opt / clip(T, 2 T_opt, 8 T_opt) (at most 0.5)."""
    if not success:
        return 0.0
    return t_opt / min(max(time, 2.0 * t_opt), 8.0 * t_opt)


class Selection(NamedTuple):
    """World indices chosen with ``--worlds``.

    Attributes:
        indices: Every index, in the order given, each once.
        listed: Those given one by one (``6`` in ``1-4,6``), not as part of a range.
    """

    indices: tuple[int, ...]
    listed: frozenset[int]


def find_worlds(folder: Path, selection: Sequence[int] | Selection | None = None
                ) -> list[tuple[int, Path]]:
    """The ``world_I.world`` files of a folder, by index, optionally only ``selection``.

    An index of a range (``1-49``) that has no world is skipped (:func:`select_worlds` says
    which); one listed alone, or in a plain sequence, must be there.

    Raises:
        InputError: The folder is missing, holds no BARN worlds, lacks a listed index, or
            holds none of the selection.
    """
    return select_worlds(folder, selection)[0]


def select_worlds(folder: Path, selection: Sequence[int] | Selection | None = None
                  ) -> tuple[list[tuple[int, Path]], list[int]]:
    """:func:`find_worlds`, and the indices of ranges that were skipped, having no world.

    Raises:
        InputError: As :func:`find_worlds`.
    """
    if not folder.is_dir():
        raise InputError(f"bench barn {folder}: no such folder")
    try:
        found = _worlds_in(folder)
    except OSError as exc:
        raise InputError(f"bench barn {folder}: cannot be read ({exc.strerror})") from None
    if not found:
        inner = [sub for sub in sorted(folder.iterdir()) if _has_worlds(sub)]
        hint = f"; {inner[0]} has them: give that folder" if inner else ""
        raise InputError(f"bench barn {folder}: no world_I.world files in it{hint}")
    if selection is None:
        return sorted(found.items()), []
    if not isinstance(selection, Selection):
        selection = Selection(tuple(selection), frozenset(selection))
    missing = [i for i in selection.indices if i in selection.listed and i not in found]
    if missing:
        raise InputError(f"{folder} has no world_{missing[0]}.world")
    skipped = [i for i in selection.indices if i not in found]
    chosen = [(i, found[i]) for i in selection.indices if i in found]
    if not chosen:
        raise InputError(f"{folder} has none of the worlds selected (world_{skipped[0]}.world "
                         f"to world_{skipped[-1]}.world)")
    return chosen, skipped


def _worlds_in(folder: Path) -> dict[int, Path]:
    """The ``world_I.world`` files right in ``folder``, by index.

    Raises:
        OSError: ``folder`` cannot be listed.
        InputError: Two names of one index (``world_1.world`` and ``world_01.world``): which
            one runs would depend on the order the folder lists them in.
    """
    found: dict[int, Path] = {}
    for path in sorted(folder.iterdir()):
        match = _WORLD.match(path.name)
        if match:
            index = int(match.group(1))
            if index in found:
                raise InputError(f"bench barn {folder}: {found[index].name} and {path.name} are "
                                 f"both world {index}; keep one")
            found[index] = path
    return found


def _has_worlds(folder: Path) -> bool:
    """Whether ``folder`` is a readable folder with ``world_I.world`` files in it."""
    try:
        return folder.is_dir() and bool(_worlds_in(folder))
    except InputError:  # worlds of one index twice: worlds all the same
        return True
    except OSError:
        return False


def skipped_note(skipped: Sequence[int], folder: Path) -> str:
    """One line naming the indices of a range that have no world in ``folder``."""
    shown = ", ".join(str(i) for i in skipped[:10]) + (", ..." if len(skipped) > 10 else "")
    count = f"{len(skipped)} {'index' if len(skipped) == 1 else 'indices'}"
    return f"note: --worlds: skipped {count} of its ranges with no world in {folder}: {shown}"


def path_file(folder: Path, index: int) -> Path:
    """``path_I.npy`` in ``folder/path_files`` or ``folder/../path_files``.

    Raises:
        InputError: Neither exists.
    """
    for candidate in (folder / "path_files", folder.parent / "path_files"):
        path = candidate / f"path_{index}.npy"
        if path.is_file():
            return path
        instead = not_a_file(path)
        if instead is not None:  # there, but no file: not "no path file"
            raise InputError(f"path file {path}: {instead}")
    raise InputError(f"bench barn {folder}: no path_files/path_{index}.npy next to the worlds "
                     "or in ../path_files")


def load_optimal_time(folder: Path, index: int) -> float:
    """T_opt of world ``index`` from its path file [s].

    Raises:
        InputError: The path file is missing or not an (N, 2) array of cells.
    """
    path = path_file(folder, index)
    try:
        with path.open("rb") as file:
            if file.read(6) != b"\x93NUMPY":  # else NumPy's word is "pickled data"
                raise InputError(f"path file {path}: not a NumPy .npy file")
        cells = np.load(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"path file {path}: cannot be read ({exc})") from None
    if cells.ndim != 2 or cells.shape[1] != 2 or len(cells) == 0:
        raise InputError(f"path file {path}: expected an (N, 2) array of cells, got "
                         f"{cells.shape}")
    if not np.issubdtype(cells.dtype, np.number) or np.iscomplexobj(cells):
        raise InputError(f"path file {path}: expected cells as numbers, got {cells.dtype}")
    with np.errstate(all="ignore"):
        far = np.abs(cell_to_xy(cells)).max()
    if not far <= MAX_EXTENT:  # NaN too: T_opt, and so every score, would be nonsense
        raise InputError(f"path file {path}: its cells must be finite and lie within "
                         f"{MAX_EXTENT:g} m of the origin, got one at {far:g} m")
    return optimal_time(cells)


def _whole(text: str) -> bool:
    """Whether ``text`` is a whole number of the digits 0-9 (``²`` is a digit to Python)."""
    return text.isascii() and text.isdigit()


def parse_selection(text: str) -> list[int]:
    """``0,6,12`` or ``0-9,20`` -> indices."""
    return list(parse_worlds(text).indices)


MOST_SELECTED = 100_000
"""Most world indices ``--worlds`` may select (BARN has 300): ``1-1000000000`` would be a list
of a billion numbers in memory before any world is looked for."""


def parse_worlds(text: str) -> Selection:
    """``0,6,12`` or ``0-9,20`` -> the indices, and which were listed one by one.

    Raises:
        ValueError: Not a list of indices and ranges, or one of more than
            :data:`MOST_SELECTED`.
    """
    indices: list[int] = []
    listed: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        if not _whole(lo) or (sep and not _whole(hi)):
            raise ValueError(f"expected indices like 0,6,12 or 0-9, got {text!r}")
        if sep and int(hi) < int(lo):
            raise ValueError(f"range {part} runs backwards; write {hi}-{lo}")
        if len(indices) + (int(hi) - int(lo) + 1 if sep else 1) > MOST_SELECTED:
            raise ValueError(f"{text!r} names more than {MOST_SELECTED:,} indices; select "
                             "fewer (BARN has 300)")
        if sep:
            indices.extend(range(int(lo), int(hi) + 1))
        else:
            indices.append(int(lo))
            listed.add(int(lo))
    if not indices:
        raise ValueError("expected at least one world index")
    return Selection(tuple(dict.fromkeys(indices)), frozenset(listed))
