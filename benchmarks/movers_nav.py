"""What each part of the navigation among movers buys: seeded crossings, each part on and off.

A walled hall 14 x 10 m, the robot from (-5, 0) to (5, 0), and ``--movers`` mocap cylinders
that walk back and forth across its way at speeds drawn from ``--speed``: looping paths in the
world file (docs/worlds.md), which the loop follows. Each seed is run with every
configuration of ``CONFIGS``, for each method::

    python benchmarks/movers_nav.py --seeds 0-19 --methods modified,escape --robot diffbot

A run that ends in a collision is the robot's fault when it was driving (faster than 5 cm/s)
at the update the contact was found; else a mover walked into a robot standing still.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np

from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.cli.world import speed_range
from apf_mj.model.resources import robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.outputs import check_target, write_whole
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run

CONFIGS: dict[str, dict[str, float]] = {
    "static": {},
    "tracking": {"track": 1, "eta_move": 0, "predict_horizon": 0, "map_movers": 0,
                 "map_clear": 0},
    "+field": {"track": 1, "predict_horizon": 0, "map_movers": 0, "map_clear": 0},
    "+predict": {"track": 1, "eta_move": 0, "map_movers": 0, "map_clear": 0},
    "+map": {"track": 1, "eta_move": 0, "predict_horizon": 0},
    "all": {"track": 1},
}
"""The configurations compared: the plain method, the tracker alone, each part (``+map`` is
both of escape's map parts), all parts."""


def movers_of(seed: int, count: int, speeds: tuple[float, float], radius: float) -> list[dict]:
    """Each mover's line across the hall, speed and phase, drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    xs = np.sort(rng.uniform(-3.0, 3.5, count))
    return [{"x": float(x), "speed": float(rng.uniform(*speeds)), "phase": float(rng.uniform()),
             "radius": radius} for x in xs]


def world_xml(movers: list[dict]) -> str:
    """The hall with its movers as mocap bodies."""
    walls = "\n".join(
        f'<geom name="wall{i}" type="box" pos="{x} {y} 0.5" size="{sx} {sy} 0.5"/>'
        for i, (x, y, sx, sy) in enumerate([(0, 5.1, 7.2, 0.1), (0, -5.1, 7.2, 0.1),
                                            (7.1, 0, 0.1, 5.0), (-7.1, 0, 0.1, 5.0)]))
    bodies = "\n".join(
        f'<body name="mover{i}" mocap="true" pos="{m["x"]} {_y(m, 0.0):.3f} 0.5">'
        f'<geom name="mover{i}" type="cylinder" size="{m["radius"]} 0.5"/></body>'
        for i, m in enumerate(movers))
    motions = "\n".join(
        f'<text name="apf_mj:mover:mover{i}" data="motion=path speeds={m["speed"]:.4f} '
        f'mode=loop points={_route(m)}"/>' for i, m in enumerate(movers))
    return f"""<mujoco model="movers">
  <custom>
    {motions}
  </custom>
  <worldbody>
    <geom name="floor" type="plane" size="8 6 0.05"/>
    <site name="start" pos="-5 0 0"/>
    <site name="goal" pos="5 0 0"/>
    {walls}
    {bodies}
  </worldbody>
</mujoco>"""


SPAN = 3.5
"""A mover walks between y = -SPAN and y = SPAN [m]."""


def _route(mover: dict) -> str:
    """The mover's walk as a looping path from where it starts: the triangle wave of ``_y``."""
    x, y0 = mover["x"], _y(mover, 0.0)
    rising = mover["phase"] % 1.0 < 0.5
    first, second = (SPAN, -SPAN) if rising else (-SPAN, SPAN)
    return f"{x},{y0:.4f};{x},{first};{x},{second}"


def _y(mover: dict, t: float) -> float:
    """Where a mover is across the hall at time ``t`` [s]: a triangle wave [m]."""
    period = 4.0 * SPAN / mover["speed"]
    u = (t / period + mover["phase"]) % 1.0
    return -SPAN + 4.0 * SPAN * (u if u < 0.5 else 1.0 - u)


class MoverDriver:
    """An observer that notes how close the movers came and how fast the robot drove.

    The loop moves the movers, along the paths the world file gives them (docs/worlds.md).
    """

    def __init__(self, movers: list[dict], dt: float) -> None:
        """Watch ``movers``; ``dt`` [s] is the control period."""
        self.movers, self.dt = movers, dt
        self.closest, self.speed = math.inf, 0.0

    def on_start(self, scenario, controller, config) -> None:  # noqa: ANN001, D102
        self.wheel_radius = scenario.robot.drive.wheel_radius
        self.body = scenario.robot.radius

    def on_step(self, info) -> None:  # noqa: ANN001, D102
        for m in self.movers:
            gap = math.hypot(m["x"] - info.position[0], _y(m, info.time) - info.position[1])
            self.closest = min(self.closest, gap - m["radius"] - self.body)
        left, right = info.measured
        self.speed = abs(0.5 * self.wheel_radius * (left + right))

    def on_end(self, outcome) -> None:  # noqa: ANN001, D102
        pass


def one(seed: int, method: str, config: str, args: argparse.Namespace, folder: Path) -> dict:
    """One seeded run of ``method`` with the parts ``config`` names."""
    movers = movers_of(seed, args.movers, args.speed, args.radius)
    path = folder / f"movers_{seed}.xml"
    path.write_text(world_xml(movers))
    scenario = load_scenario(path, robot_path(args.robot))
    settings = Settings().with_values({**CONFIGS[config], **dict(args.set)})
    controller = controller_for(scenario.robot, method, settings)
    run_config = RunConfig(time_limit=args.time_limit)
    driver = MoverDriver(movers, run_config.control_period)
    outcome = run(scenario, controller, run_config, observers=[driver])
    status = str(outcome.status)
    return {"seed": seed, "method": method, "config": config, "status": status,
            "time": outcome.sim_time, "closest": driver.closest,
            "at_fault": status == "collision" and driver.speed > 0.05}


def _config(text: str) -> str:
    """``--configs``' values: one of :data:`CONFIGS`."""
    if text not in CONFIGS:
        raise argparse.ArgumentTypeError(f"unknown configuration {text!r}; known: "
                                         f"{', '.join(CONFIGS)}")
    return text


def main() -> None:
    """Run the seeds x methods x configurations and print the table."""
    parser = common.Parser(prog="movers_nav.py", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=common.seed_range, default=range(10))
    parser.add_argument("--methods", default="modified,escape")
    parser.add_argument("--configs", type=common.comma_list(_config), default=list(CONFIGS))
    parser.add_argument("--robot", default="diffbot")
    parser.add_argument("--movers", type=common.whole_number, default=3)
    parser.add_argument("--speed", type=speed_range, default=(0.5, 1.5))
    parser.add_argument("--radius", type=common.positive, default=0.25)
    parser.add_argument("--time-limit", type=common.positive, default=60.0)
    parser.add_argument("--json", type=common.file_path)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        type=common.assignment,
                        help="a setting on top of every configuration (repeatable)")
    args = parser.parse_args()
    if args.movers < 0:
        raise common.UsageError(f"argument --movers: expected a whole number >= 0, got "
                                f"{args.movers}")
    if args.json:  # refused now, not after the runs
        check_target(args.json, overwrite=True, label="--json")
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for method in args.methods.split(","):
            for config in args.configs:
                for seed in args.seeds:
                    rows.append(one(seed, method, config, args, Path(folder)))
                done = [r for r in rows if r["method"] == method and r["config"] == config]
                reached = [r for r in done if r["status"] == "reached"]
                print(f"{args.robot} {method:9s} {config:9s} reached {len(reached)}/{len(done)}"
                      f"  collisions {sum(r['status'] == 'collision' for r in done)}"
                      f" (at fault {sum(r['at_fault'] for r in done)})"
                      f"  mean time {np.mean([r['time'] for r in reached]) if reached else 0:.1f}"
                      f"  closest {np.median([r['closest'] for r in done]):.2f}", flush=True)
    if args.json:
        write_whole(args.json, json.dumps(rows, indent=1), overwrite=True, label="--json")


if __name__ == "__main__":
    raise SystemExit(guarded(main, "movers_nav.py"))
