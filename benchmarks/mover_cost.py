"""What movers cost per controller update: the movers' own step, and the whole loop.

Builds a 20 x 20 m hall with 40 wall boxes and N movers (people walking back and forth across
it, or cylinders on curves), then measures, alternating the cases to spread the machine's
noise over them:

1. the movers' own update (:meth:`~apf_mj.sim.moving.MovingWorld.period`: the motion, the
   mocap write, the distances and the social measures), per call;
2. the whole loop (``modified``, rangefinders, no recording) per controller update, with the
   movers and in the same world without them::

    python benchmarks/mover_cost.py --counts 0,10,50 --repeats 5
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.model.mjcf import world_document
from apf_mj.model.moving_worlds import PERSON_HEIGHT, PERSON_RADIUS, mover_elements
from apf_mj.model.resources import default_robot
from apf_mj.model.world import load_scenario
from apf_mj.movers.spec import MoverSpec
from apf_mj.nav import jit
from apf_mj.nav.methods import make_controller
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.loop import run


def hall(count: int, kind: str, seed: int = 0) -> str:
    """The hall with ``count`` movers of ``kind`` (``person`` or ``curve``)."""
    rng = np.random.default_rng(seed)
    geoms = []
    for k in range(40):
        x, y = rng.uniform(-8, 8, 2)
        if np.hypot(x + 8, y + 8) < 2.5 or np.hypot(x - 8, y - 8) < 2.5:
            continue
        geoms.append(f'<geom name="wall_{k:02d}" class="crate" pos="{x:.2f} {y:.2f} 0.25" '
                     f'size="{rng.uniform(0.1, 1.0):.2f} 0.1 0.25"/>')
    movers = []
    for k in range(count):
        a = rng.uniform(-9, 9, 2)
        while np.hypot(*(a + 8)) < 3:
            a = rng.uniform(-9, 9, 2)
        b = rng.uniform(-9, 9, 2)
        points = ((float(a[0]), float(a[1])), (float(b[0]), float(b[1])))
        if kind == "person":
            spec = MoverSpec(f"person_{k:02d}", "person", points, (1.0,), "bounce")
            movers.append(mover_elements(spec, "person", (PERSON_RADIUS, PERSON_HEIGHT),
                                         (*a, 0.0), "0.9 0.7 0.3 1"))
        else:
            c = rng.uniform(-9, 9, 2)
            spec = MoverSpec(f"post_{k:02d}", "curve", (*points, (float(c[0]), float(c[1]))),
                             (1.0,))
            movers.append(mover_elements(spec, "cylinder", (0.3, 1.0), (*a, 0.0),
                                         "0.8 0.2 0.2 1"))
    sites = ['<site name="start" pos="-8 -8 0" quat="0.924 0 0 0.383"/>',
             '<site name="goal" pos="8 8 0"/>']
    return world_document("hall", "mover cost", 12.0, sites, geoms, movers)


def period_cost(path: Path, calls: int) -> float:
    """Median cost of one :meth:`MovingWorld.period` call [us]."""
    scenario = load_scenario(path, default_robot())
    episode = Episode(scenario, RunConfig())
    moving = episode.moving
    assert moving is not None
    times = []
    for k in range(calls):
        t0 = time.perf_counter()
        moving.period(np.array([[-8.0, -8.0]]), 0.05 * (k + 1), 0.05)  # a new array each time
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times)


def loop_cost(path: Path, duration: float) -> float:
    """Wall time per controller update of a ``modified`` run [us]."""
    scenario = load_scenario(path, default_robot())
    controller = make_controller("modified", scenario.robot.drive, scenario.robot.radius)
    outcome = run(scenario, controller, RunConfig(time_limit=duration))
    return 1e6 * outcome.wall_time / max(outcome.iterations, 1)


def _movers(text: str) -> int:
    """``--counts``' values: how many movers, a whole number >= 0."""
    value = common.whole_number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def main() -> None:
    """Measure and print a table."""
    parser = common.Parser(prog="mover_cost.py", description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=common.comma_list(_movers), default=[0, 10, 50])
    parser.add_argument("--repeats", type=common.count, default=5)
    parser.add_argument("--duration", type=common.positive, default=10.0)
    parser.add_argument("--calls", type=common.count, default=2000)
    args = parser.parse_args()
    counts = args.counts
    jit.warm("modified")
    folder = Path(tempfile.mkdtemp())
    worlds = {}
    for kind in ("person", "curve"):
        for n in counts:
            worlds[kind, n] = folder / f"{kind}_{n}.xml"
            worlds[kind, n].write_text(hall(n, kind))
    period: dict[tuple[str, int], list[float]] = {key: [] for key in worlds}
    loop: dict[tuple[str, int], list[float]] = {key: [] for key in worlds}
    for _ in range(args.repeats):  # alternated: every case once a round
        for key, path in worlds.items():
            if key[1]:
                period[key].append(period_cost(path, args.calls))
            loop[key].append(loop_cost(path, args.duration))
    print("| movers | kind | movers' update [us] | whole update [us] |")
    print("| --- | --- | --- | --- |")
    for (kind, n), path in worlds.items():
        own = f"{statistics.median(period[kind, n]):.0f}" if n else "-"
        print(f"| {n} | {kind if n else 'none (static)'} | {own} "
              f"| {statistics.median(loop[kind, n]):.0f} |")
        del path


if __name__ == "__main__":
    raise SystemExit(guarded(main, "mover_cost.py"))
