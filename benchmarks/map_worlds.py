"""Indoor worlds the way a real map makes them: rasterised, ragged, speckled, imported.

The issue that asked for indoor navigation measured it on real ROS maps turned into worlds by
``apf-mj world import-map``: walls become staircases of merged boxes, with ragged edges and
small blobs of clutter. This makes worlds of that kind from the generator's floor plans, on
seeds no suite uses, so that the navigator is checked on a world style it was not tuned on::

    python benchmarks/map_worlds.py --seeds 500-539 --out logs/map-worlds

For each seed (layouts ``rooms``, ``office``, ``maze``, ``hall`` in turn) it writes the
generated world, rasterises its walls at ``--resolution`` (0.05 m, as most ROS maps), moves
each wall edge cell in or out at random (``--ragged``), drops small speckles of clutter into
free space away from the start, the goal and the doors (``--speckle``), saves a PGM and its
YAML, and imports them with ``apf-mj world import-map`` (unknown cells are walls). A map whose
import refuses it (no free path left for the diffbot) is skipped and said so. Then::

    apf-mj bench --suite logs/map-worlds/worlds --methods classic,modified,escape --time-limit 400
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np

from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.errors import InputError
from apf_mj.model.rosmap import MAX_PIXELS, MapImportParams
from apf_mj.outputs import make_folder, write_whole

LAYOUTS = ("rooms", "office", "maze", "hall")


def _resolution(text: str) -> float:
    """A map cell from 0.01 m (a 100 m world's map at most 10,000 cells across) to 0.5 m."""
    value = common.positive(text)
    if not 0.01 <= value <= 0.5:
        raise argparse.ArgumentTypeError(f"expected a cell from 0.01 to 0.5 m, got {text!r}")
    return value


def _share(text: str) -> float:
    """A share or a chance, from 0 to 1 [-]."""
    value = common.non_negative(text)
    if value > 1:
        raise argparse.ArgumentTypeError(f"expected a number from 0 to 1, got {text!r}")
    return value


def _occupancy(model: mujoco.MjModel, resolution: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """Occupied cells of every box and cylinder above the floor, and the map's origin (2,)."""
    solids = [g for g in range(model.ngeom)
              if int(model.geom_type[g]) in (mujoco.mjtGeom.mjGEOM_BOX,
                                             mujoco.mjtGeom.mjGEOM_CYLINDER)
              and model.geom_contype[g] + model.geom_conaffinity[g] > 0]
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    reach = np.array([np.abs(data.geom_xpos[g][:2]) + model.geom_rbound[g] for g in solids])
    half = reach.max(axis=0) + 1.0
    origin = -half
    cells = np.ceil(2 * half / resolution)
    if cells.prod() > MAX_PIXELS:
        raise InputError(f"--resolution {resolution:g}: a map of {2 * half[0]:.0f} x "
                         f"{2 * half[1]:.0f} m would have {cells.prod():.3g} cells, more than "
                         f"the {MAX_PIXELS:,} a map may have")
    shape = cells.astype(int)
    xs = origin[0] + (np.arange(shape[0]) + 0.5) * resolution
    ys = origin[1] + (np.arange(shape[1]) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    occupied = np.zeros(shape, dtype=bool)
    for g in solids:
        centre, rot = data.geom_xpos[g][:2], data.geom_xmat[g].reshape(3, 3)[:2, :2]
        dx, dy = gx - centre[0], gy - centre[1]
        u, v = rot[0, 0] * dx + rot[1, 0] * dy, rot[0, 1] * dx + rot[1, 1] * dy
        size = model.geom_size[g]
        if int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_BOX:
            occupied |= (np.abs(u) <= size[0]) & (np.abs(v) <= size[1])
        else:
            occupied |= u * u + v * v <= size[0] ** 2
    if not occupied.any():
        raise InputError(f"--resolution {resolution:g}: cells so wide that no wall covers the "
                         "centre of one")
    # Crop to the walls and a metre around them.
    rows, cols = np.flatnonzero(occupied.any(axis=1)), np.flatnonzero(occupied.any(axis=0))
    room = int(round(1.0 / resolution))
    i0, j0 = max(rows[0] - room, 0), max(cols[0] - room, 0)
    i1, j1 = rows[-1] + room + 1, cols[-1] + room + 1
    return occupied[i0:i1, j0:j1], origin + resolution * np.array([i0, j0])


def _roughen(occupied: np.ndarray, rng: np.random.Generator, ragged: float, speckle: float,
             keep: list[tuple[int, int]], keep_cells: int) -> np.ndarray:
    """Ragged wall edges and speckles of clutter, never near the cells in ``keep``."""
    grid = occupied.copy()
    padded = np.pad(occupied, 1)
    neighbours = sum(np.roll(np.roll(padded, di, 0), dj, 1)[1:-1, 1:-1]
                     for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj)
    edge_out = ~occupied & (neighbours > 0)
    edge_in = occupied & (neighbours < 8)
    grid |= edge_out & (rng.random(grid.shape) < ragged)
    grid &= ~(edge_in & (rng.random(grid.shape) < ragged) & (neighbours >= 3))
    free = np.flatnonzero(~grid.ravel())
    count = int(speckle * len(free) / 4)  # blobs of about 2 x 2 cells
    for flat in rng.choice(free, size=count, replace=False):
        i, j = np.unravel_index(flat, grid.shape)
        grid[i:i + int(rng.integers(1, 4)), j:j + int(rng.integers(1, 4))] = True
    ii, jj = np.indices(grid.shape)
    for ci, cj in keep:
        grid[(ii - ci) ** 2 + (jj - cj) ** 2 <= keep_cells ** 2] = occupied[
            (ii - ci) ** 2 + (jj - cj) ** 2 <= keep_cells ** 2]
    return grid


def _write_map(grid: np.ndarray, origin: np.ndarray, resolution: float, stem: Path) -> Path:
    """PGM (P5; 0 occupied, 254 free, rows from the top) and its map_server YAML."""
    return write_map_files(np.where(grid, 0, 254).astype(np.uint8).T[::-1], origin, resolution,
                           stem)


def write_map_files(image: np.ndarray, origin: np.ndarray, resolution: float, stem: Path
                    ) -> Path:
    """``image`` (rows from the top, uint8) as ``stem``.pgm (P5) and its map_server YAML.

    ``origin`` (2,) [m] is the map's lower-left corner, ``resolution`` [m] its cell.
    """
    pgm = stem.with_suffix(".pgm")
    # Each whole or not at all: a map cut short by a full disk or a Ctrl-C is never left.
    write_whole(pgm, f"P5\n{image.shape[1]} {image.shape[0]}\n255\n".encode()
                + image.tobytes(), overwrite=True, label="map image")
    return write_whole(stem.with_suffix(".yaml"),
                       f"image: {pgm.name}\nresolution: {resolution}\n"
                       f"origin: [{origin[0]:.4f}, {origin[1]:.4f}, 0.0]\nnegate: 0\n"
                       "occupied_thresh: 0.65\nfree_thresh: 0.196\n", overwrite=True,
                       label="map")


def main() -> int:
    """Make the worlds the options ask for; say which were skipped and why."""
    parser = common.Parser(prog="map_worlds.py", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=common.seed_range, default=range(500, 540),
                        help="first-last (default: 500-539)")
    parser.add_argument("--out", type=common.path, default=Path("logs/map-worlds"))
    parser.add_argument("--resolution", type=_resolution, default=0.05,
                        help="map cell, 0.01 to 0.5 [m] (default: 0.05)")
    parser.add_argument("--ragged", type=_share, default=0.3,
                        help="chance that a wall edge cell moves in or out, 0 to 1 [-]")
    parser.add_argument("--speckle", type=_share, default=0.005,
                        help="share of free space covered by small blobs, 0 to 1 [-]")
    parser.add_argument("--clearance", type=common.positive, default=0.26,
                        help="radius of the disc the import checks a free path for: the "
                             "diffbot's 0.2 m and a safety margin (default: 0.26) [m]")
    args = parser.parse_args()
    with common.parameters_as_options({"clearance": "--clearance"}):
        MapImportParams(clearance=args.clearance)  # refused here, not once per world
    for sub in ("generated", "maps", "worlds"):
        make_folder(args.out / sub, "--out")
    made = 0
    for k, seed in enumerate(args.seeds):
        layout = LAYOUTS[k % len(LAYOUTS)]
        name = f"map_{layout}_{seed:04d}"
        source = args.out / "generated" / f"{name}.xml"
        made_it = subprocess.run([sys.executable, "-m", "apf_mj", "world", "random", "--layout",
                                  layout, "--seed", str(seed), "-o", str(source), "--force"],
                                 capture_output=True, text=True)
        if made_it.returncode:  # e.g. a folder in the world file's place: the same for all
            raise InputError(made_it.stderr.strip().removeprefix("apf-mj: error: "))
        model = mujoco.MjModel.from_xml_path(str(source))
        start, goal = model.site("start"), model.site("goal")
        yaw = 2 * np.arctan2(start.quat[3], start.quat[0])
        occupied, origin = _occupancy(model, args.resolution)
        cells = [tuple(np.floor((p[:2] - origin) / args.resolution).astype(int))
                 for p in (start.pos, goal.pos)]
        rng = np.random.default_rng(seed)
        grid = _roughen(occupied, rng, args.ragged, args.speckle, cells,
                        int(np.ceil(0.6 / args.resolution)))
        yaml = _write_map(grid, origin, args.resolution, args.out / "maps" / name)
        world = args.out / "worlds" / f"{name}.xml"
        done = subprocess.run(
            [sys.executable, "-m", "apf_mj", "world", "import-map", str(yaml), "-o", str(world),
             "--force", f"--clearance={args.clearance}",
             f"--start={start.pos[0]:.3f},{start.pos[1]:.3f},{yaw:.4f}",
             f"--goal={goal.pos[0]:.3f},{goal.pos[1]:.3f}"], capture_output=True, text=True)
        if done.returncode:
            print(f"{name}: skipped: {done.stderr.strip()}")
            continue
        made += 1
        print(f"{name}: {grid.shape[0]} x {grid.shape[1]} cells -> {world}")
    print(f"{made} worlds in {args.out / 'worlds'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(guarded(main, "map_worlds.py"))
