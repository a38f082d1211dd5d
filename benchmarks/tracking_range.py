"""What a robot's rays can track at range: a mover crossing in front of a standing robot.

A mocap cylinder crosses the robot's view at ``range`` metres, from 3 m on one side to 3 m on
the other, at a constant speed; the robot stands, and its own rangefinders (MuJoCo's) feed the
tracker (:mod:`apf_mj.nav.tracking`) at 50 Hz. For each robot and range it prints the share of
the crossing's middle 4 m during which the tracker reports the cylinder as a mover, how long
after the cylinder came into the middle it first did, and the error of the velocity it
estimates (median and 90th percentile)::

    python benchmarks/tracking_range.py --robots diffbot,diffbot_lidar --ranges 1,2,3,4,5
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.model.resources import robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav.tracking import Tracker, TrackParams
from apf_mj.sim.sensing import RangefinderPerception


def world(distance: float, radius: float) -> str:
    """An open floor, the robot at the origin facing +x, a mover ``distance`` ahead."""
    return f"""<mujoco model="crossing">
  <worldbody>
    <geom name="floor" type="plane" size="20 20 0.05"/>
    <site name="start" pos="0 0 0"/>
    <site name="goal" pos="-3 0 0"/>
    <body name="mover" mocap="true" pos="{distance} -3 0.5">
      <geom name="mover" type="cylinder" size="{radius} 0.5"/>
    </body>
  </worldbody>
</mujoco>"""


def crossing(robot: str, distance: float, speed: float, radius: float, folder: Path
             ) -> tuple[float, float, float, float]:
    """Tracked share, first report [s], velocity error median and p90 [m/s] of one crossing."""
    path = folder / "crossing.xml"
    path.write_text(world(distance, radius))
    scenario = load_scenario(path, robot_path(robot))
    model, data = scenario.model, scenario.make_data()
    perception = RangefinderPerception(scenario.robot)
    tracker = Tracker(TrackParams(track=1), scenario.robot.ray_bearings,
                      scenario.robot.ray_spacing, scenario.robot.ray_circular)
    dt, steps = 0.02, round(0.02 / model.opt.timestep)
    middle, seen, errors, first = 0, 0, [], math.nan
    t = 0.0
    while -3.0 + speed * t <= 3.0:
        y = -3.0 + speed * t
        data.mocap_pos[0, :2] = distance, y
        for _ in range(steps):
            mujoco.mj_step(model, data)
        base = data.xpos[scenario.robot.body]
        yaw = math.atan2(data.xmat[scenario.robot.body][3], data.xmat[scenario.robot.body][0])
        percept = perception.sense(data)
        movers = tracker.update(base[:2], yaw, percept.hits, percept.ranges, dt)
        if abs(y) <= 2.0:
            middle += 1
            near = [k for k in range(len(movers.radii))
                    if math.hypot(movers.centres[k, 0] - distance, movers.centres[k, 1] - y)
                    < 0.6]
            if near:
                seen += 1
                if math.isnan(first):
                    first = t - 1.0 / speed  # since it came within 2 m of the middle
                errors.append(math.hypot(*(movers.velocities[near[0]] - (0.0, speed))))
        t += dt
    errs = np.array(errors) if errors else np.array([math.nan])
    return seen / max(middle, 1), first, float(np.median(errs)), float(np.percentile(errs, 90))


def main() -> None:
    """Print the table of robots x ranges."""
    parser = common.Parser(prog="tracking_range.py", description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="diffbot,diffbot_lidar")
    parser.add_argument("--ranges", type=common.comma_list(common.positive),
                        default=[1.0, 2.0, 3.0, 4.0, 5.0])
    parser.add_argument("--speed", type=common.positive, default=1.0)
    parser.add_argument("--radius", type=common.positive, default=0.25)
    args = parser.parse_args()
    print(f"mover radius {args.radius} m at {args.speed} m/s")
    print("| robot | range [m] | tracked | first report [s] | speed error median / p90 [m/s] |")
    print("| --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as folder:
        for robot in args.robots.split(","):
            for distance in args.ranges:
                share, first, median, p90 = crossing(robot, distance, args.speed, args.radius,
                                                     Path(folder))
                print(f"| {robot} | {distance:g} | {share:.0%} | {first:.2f} | "
                      f"{median:.2f} / {p90:.2f} |", flush=True)


if __name__ == "__main__":
    raise SystemExit(guarded(main, "tracking_range.py"))
