"""Start/goal pairs on real occupancy maps, easy and tight, as worlds for ``apf-mj bench``.

Real SLAM maps (``../shared/maps/``: a small house and a bookstore, ROS ``map_server`` YAML and
PGM at 0.05 m) are where a user's building will test the navigator. This picks seeded start and
goal pairs on each map and imports each pair with ``apf-mj world import-map``'s own code::

    python benchmarks/map_pairs.py ../shared/maps/*/map.yaml --seed 0 --out logs/real-maps/tune
    python benchmarks/map_pairs.py ../shared/maps/*/map.yaml --seed 1 --out logs/real-maps/held
    apf-mj bench --suite logs/real-maps/held --methods escape --robot jackal --time-limit 400

Half the pairs of a map are *easy*: joined by a path with ``--easy`` (0.45 m) of clearance. The
other half are *tight*: joined at ``--tight`` (0.26 m: the Jackal's half width, 0.21 m, and
0.05 m) by a way at least a fifth shorter than any with 0.1 m more clearance (or with no such
way at all), so that the shortest way between them squeezes through a gap. Starts and
goals themselves keep ``--room`` (0.5 m) from every wall, so that either robot can turn there,
and lie ``--near`` to ``--far`` metres apart along the path. The start faces a random way.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import skfmm

from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.errors import InputError
from apf_mj.model.rosmap import MapImportParams, convert, read_map, walls_of
from apf_mj.outputs import make_folder


def _clearance(solid: np.ndarray, resolution: float) -> np.ndarray:
    """Distance from each cell's centre to the nearest wall, the map's edge a wall [m]."""
    framed = np.pad(solid, 1, constant_values=True)
    return np.ma.filled(skfmm.distance(np.where(framed, -1.0, 1.0), dx=resolution),
                        np.inf)[1:-1, 1:-1]


def _path_lengths(free: np.ndarray, start: tuple[int, int], radius: float,
                  resolution: float) -> np.ndarray:
    """Path length from ``start`` to every cell for a disc of ``radius`` [m]; inf if none."""
    phi = np.ones(free.shape)
    phi[start] = -1.0
    blocked = free < radius
    blocked[start] = False
    distance = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=resolution)
    return np.ma.filled(distance.astype(float), np.inf)


def pick_pairs(free: np.ndarray, resolution: float, count: int, rng: np.random.Generator,
               args: argparse.Namespace) -> list[tuple[tuple[int, int], tuple[int, int], str]]:
    """Up to ``count`` (start cell, goal cell, kind) pairs, half easy and half tight."""
    roomy = np.argwhere(free >= args.room)
    pairs: list[tuple[tuple[int, int], tuple[int, int], str]] = []
    kinds = ["easy", "tight"] * count
    tries = {"easy": 0, "tight": 0}
    for _ in range(40 * count):
        if len(pairs) == count or not len(roomy):
            break
        kind = kinds[len(pairs)]
        start = tuple(int(v) for v in roomy[rng.integers(len(roomy))])
        radius = args.easy if kind == "easy" else args.tight
        reach = _path_lengths(free, start, radius, resolution)
        tries[kind] += 1
        ok = (reach >= args.near) & (reach <= args.far) & (free >= args.room)
        if kind == "tight":  # the way at 0.1 m more clearance is a fifth longer, or none
            wider = _path_lengths(free, start, args.tight + 0.1, resolution)
            ok &= wider > 1.2 * reach
        goals = np.argwhere(ok)
        if not len(goals):
            continue
        goal = tuple(int(v) for v in goals[rng.integers(len(goals))])
        pairs.append((start, goal, kind))  # type: ignore[arg-type]
    print(f"  {len(pairs)} pairs from {tries['easy']} easy and {tries['tight']} tight tries")
    return pairs


def main() -> int:
    """Write the worlds; say where each pair lies and how long its shortest path is."""
    parser = common.Parser(prog="map_pairs.py", description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="+", type=common.file_path, help="map_server YAML files")
    parser.add_argument("--pairs", type=common.count, default=8, help="pairs per map (default: 8)")
    parser.add_argument("--seed", type=common.seed, default=0, help="a whole number >= 0")
    parser.add_argument("--out", type=common.path, default=Path("logs/real-maps"))
    parser.add_argument("--easy", type=common.positive, default=0.45,
                        help="easy path clearance [m]")
    parser.add_argument("--tight", type=common.positive, default=0.26,
                        help="tight path clearance [m]")
    parser.add_argument("--room", type=common.non_negative, default=0.5,
                        help="start/goal clearance [m]")
    parser.add_argument("--near", type=common.non_negative, default=3.0,
                        help="shortest pair path [m]")
    parser.add_argument("--far", type=common.positive, default=15.0,
                        help="longest pair path [m]")
    args = parser.parse_args()
    for option in ("--easy", "--tight"):  # each a clearance the import takes
        with common.option(option):
            MapImportParams(clearance=getattr(args, option[2:]))
    if args.near > args.far:
        raise InputError(f"--near {args.near:g} is beyond --far {args.far:g}")
    maps = [(source, read_map(source)) for source in args.maps]  # every one, before writing
    make_folder(args.out, "--out")
    made = 0
    for number, (source, occupancy) in enumerate(maps):
        solid = walls_of(occupancy, MapImportParams())
        res = occupancy.resolution
        free = _clearance(solid, res)
        rng = np.random.default_rng([args.seed, number])
        name = source.parent.name if source.stem == "map" else source.stem
        for k, (start, goal, kind) in enumerate(pick_pairs(free, res, args.pairs, rng, args)):
            at = occupancy.to_world((np.array([start, goal], dtype=float) + 0.5) * res)
            yaw = float(rng.uniform(-math.pi, math.pi))
            target = args.out / f"{name}_{args.seed}_{k:02d}_{kind}.xml"
            params = MapImportParams(clearance=args.easy if kind == "easy" else args.tight)
            done = convert(source, target, (float(at[0, 0]), float(at[0, 1]), yaw),
                           (float(at[1, 0]), float(at[1, 1])), params, overwrite=True)
            made += 1
            print(f"{target.name}: ({at[0, 0]:.2f}, {at[0, 1]:.2f}) -> ({at[1, 0]:.2f}, "
                  f"{at[1, 1]:.2f}), shortest path {done.length:.1f} m, {done.boxes} boxes")
    print(f"{made} worlds in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(guarded(main, "map_pairs.py"))
