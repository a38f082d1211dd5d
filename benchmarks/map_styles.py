"""Occupancy maps of three styles the project's generators do not draw: track, graph, mall.

Outside indoor benchmarks test a navigator on hand-drawn maps of kinds that
``benchmarks/map_worlds.py`` (rooms, offices, mazes, halls) never makes. This draws three such
kinds as ROS ``map_server`` files at 0.1 m, with walls of one or two cells and speckles of
clutter, for ``benchmarks/map_pairs.py`` to pick start/goal pairs on::

    python benchmarks/map_styles.py --seed 1 --count 2 --out logs/map-styles
    python benchmarks/map_pairs.py logs/map-styles/*.yaml --seed 0 --out logs/map-styles/pairs
    apf-mj bench --suite logs/map-styles/pairs --methods escape --robot jackal --time-limit 400

- ``track``: a closed loop 1.0-1.3 m wide round a solid island, with posts on it;
- ``graph``: rooms 1.3-1.9 m square on a grid 4 m apart, joined by corridors 0.9-1.1 m wide
  (a spanning tree and a few loops), the rest unknown;
- ``mall``: a concourse with pillars and benches between two rows of shops, each with a door
  of 0.9-1.3 m and shelves inside.

A track is as wide all the way round, so ``map_pairs.py`` finds few tight pairs on it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from map_worlds import write_map_files

from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.outputs import make_folder

RESOLUTION = 0.1
"""Cell size of every map [m]."""
FREE, WALL, UNKNOWN = 0, 1, 2


def _wall(grid: np.ndarray, a: tuple[int, int], b: tuple[int, int],
          rng: np.random.Generator) -> None:
    """Draw a straight wall of one or two cells from cell ``a`` to cell ``b``."""
    thick = int(rng.integers(1, 3))
    steps = max(abs(b[0] - a[0]), abs(b[1] - a[1])) + 1
    for t in np.linspace(0.0, 1.0, steps):
        r, c = round(a[0] + t * (b[0] - a[0])), round(a[1] + t * (b[1] - a[1]))
        grid[r:r + thick, c:c + thick] = WALL


def track(rng: np.random.Generator, shape: tuple[int, int] = (160, 220)) -> np.ndarray:
    """A loop between two superellipses, 1.0-1.3 m apart; solid outside and inside."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w]
    a, b = w / 2 - 5, h / 2 - 5
    width = rng.uniform(10, 13)

    def level(ax: float, bx: float) -> np.ndarray:
        return np.abs((xx - w / 2) / ax) ** 3 + np.abs((yy - h / 2) / bx) ** 3

    outer, inner = level(a, b), level(a - width, b - width)
    grid = np.full(shape, FREE, np.uint8)
    grid[(outer > 1.0) | (inner < 1.0)] = WALL
    for _ in range(8):
        angle = rng.uniform(0.0, 2 * np.pi)
        c, s = np.cos(angle), np.sin(angle)
        x = w / 2 + (a - width / 2) * np.sign(c) * abs(c) ** (2 / 3)
        y = h / 2 + (b - width / 2) * np.sign(s) * abs(s) ** (2 / 3)
        half = int(rng.integers(1, 2))
        grid[int(y) - half:int(y) + half + 1, int(x) - half:int(x) + half + 1] = WALL
    return grid


def graph(rng: np.random.Generator, rows: int = 5, cols: int = 6, step: int = 40) -> np.ndarray:
    """Rooms on a grid ``step`` cells apart, joined by narrow corridors; unknown elsewhere."""
    grid = np.full((rows * step + 20, cols * step + 20), WALL, np.uint8)
    centre = [(10 + step // 2 + i * step, 10 + step // 2 + j * step)
              for i in range(rows) for j in range(cols)]
    edges: set[tuple[int, int]] = set()
    seen, stack = {0}, [0]
    while stack:  # a random depth-first spanning tree of the grid
        i, j = divmod(stack[-1], cols)
        ahead = [(i + di) * cols + j + dj for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                 if 0 <= i + di < rows and 0 <= j + dj < cols
                 and (i + di) * cols + j + dj not in seen]
        if not ahead:
            stack.pop()
            continue
        node = ahead[int(rng.integers(len(ahead)))]
        edges.add((min(stack[-1], node), max(stack[-1], node)))
        seen.add(node)
        stack.append(node)
    for node in rng.integers(rows * cols, size=rows * cols // 3):  # and a few loops
        if (node + 1) % cols:
            edges.add((int(node), int(node) + 1))
    for first, second in edges:
        (r0, c0), (r1, c1), half = centre[first], centre[second], int(rng.integers(4, 6))
        grid[min(r0, r1) - half:max(r0, r1) + half + 1,
             min(c0, c1) - half:max(c0, c1) + half + 1] = FREE
    for r, c in centre:
        half = int(rng.integers(6, 10))
        grid[r - half:r + half + 1, c - half:c + half + 1] = FREE
    free = grid == FREE
    near = np.zeros_like(free)
    for dr in range(-2, 3):
        for dc in range(-2, 3):
            near |= np.roll(free, (dr, dc), (0, 1))
    grid[(grid == WALL) & ~near] = UNKNOWN  # walls of two cells, unknown beyond
    return grid


def mall(rng: np.random.Generator, shape: tuple[int, int] = (200, 260)) -> np.ndarray:
    """A walled concourse with pillars between two rows of shops, each with a door."""
    h, w = shape
    grid = np.full(shape, FREE, np.uint8)
    for a, b in (((2, 2), (2, w - 3)), ((h - 3, 2), (h - 3, w - 3)),
                 ((2, 2), (h - 3, 2)), ((2, w - 3), (h - 3, w - 3))):
        _wall(grid, a, b, rng)
    depth = 45
    for front, back in ((depth, 2), (h - depth, h - 3)):
        x = 2
        while x < w - 30:
            x2 = min(x + int(rng.integers(30, 55)), w - 3)
            _wall(grid, (min(front, back), x2), (max(front, back), x2), rng)
            door = int(rng.integers(9, 14))
            d0 = x + int(rng.integers(3, max(4, x2 - x - door - 3)))
            _wall(grid, (front, x), (front, d0), rng)
            _wall(grid, (front, min(d0 + door, x2)), (front, x2), rng)
            for _ in range(int(rng.integers(1, 4))):  # shelves
                y = int(rng.integers(min(front, back) + 8, max(front, back) - 10))
                sx = x + int(rng.integers(4, max(5, x2 - x - 10)))
                grid[y:y + 2, sx:sx + int(rng.integers(4, 9))] = WALL
            x = x2
    for _ in range(14):  # pillars and benches
        y, x = int(rng.integers(depth + 8, h - depth - 8)), int(rng.integers(10, w - 10))
        grid[y:y + int(rng.integers(2, 5)), x:x + int(rng.integers(2, 8))] = WALL
    return grid


def write(grid: np.ndarray, name: str, out: Path, rng: np.random.Generator,
          speckle: float = 0.0005) -> Path:
    """Save ``grid`` as ``name``.pgm and .yaml in ``out``, with speckles; the YAML's path."""
    image = np.choose(grid, [254, 0, 205]).astype(np.uint8)
    cells = rng.integers(0, grid.size, size=int(grid.size * speckle))
    flat = image.reshape(-1)
    flat[cells[flat[cells] == 254]] = 0
    h, w = grid.shape
    origin = np.array([-w * RESOLUTION / 2, -h * RESOLUTION / 2])
    return write_map_files(image[::-1], origin, RESOLUTION, out / name)


def main() -> int:
    """Write each style's map for each seed."""
    parser = common.Parser(prog="map_styles.py", description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=common.seed, default=1,
                        help="first seed, a whole number >= 0 (default: 1)")
    parser.add_argument("--count", type=common.count, default=1, help="seeds (default: 1)")
    parser.add_argument("--out", type=common.path, default=Path("logs/map-styles"))
    args = parser.parse_args()
    make_folder(args.out, "--out")
    for seed in range(args.seed, args.seed + args.count):
        rng = np.random.default_rng(seed)
        for style in (track, graph, mall):
            print(write(style(rng), f"{style.__name__}_{seed}", args.out, rng))
    return 0


if __name__ == "__main__":
    raise SystemExit(guarded(main, "map_styles.py"))
