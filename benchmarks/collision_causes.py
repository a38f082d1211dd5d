"""What led to each collision among movers: the mover that hit, what the robot knew, what it did.

Each world of the suites (or world files) given is run with ``escape`` (``--method``), as
``apf-mj run`` runs it. For each run that ends in a collision with a mover, the last
``--last`` seconds of controller updates are kept and told as one row:

- **mover**: the mover the robot touched (the nearest to its outline at the end), its speed,
  its bearing from the robot's heading (beyond 135 degrees each side is the Jackal's blind
  arc) and how far its way turned over the last second;
- **reported**: how long before the contact the tracker had reported it as a mover without a
  break (0 if not at the last update), and the error of the reported centre and velocity at
  the last update where it was reported;
- **robot**: its mode at the last update, its wheel rim speed then (``shoved`` where it stood
  still at that update, so that only the contact's own period moved its wheels; such a
  run is not at fault), the largest speed over the last half second, and the
  share of the last second spent dodging.

The true movers (mocap poses, velocities by finite difference over a control period) are
used for the telling only::

    python benchmarks/collision_causes.py dynamic-tuning --robot jackal
    python benchmarks/collision_causes.py /tmp/worlds --robot diffbot --last 3
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

import apf_mj
from apf_mj.bench.suite import resolve_suites
from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.nav.methods import Settings
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import STOPPED
from apf_mj.sim.loop import StepInfo
from apf_mj.sim.outcome import Outcome

MATCH = 0.7
"""A reported mover stands for a true one whose centre is within this [m]."""


@dataclass
class Row:
    """One controller update, as kept for the telling."""

    time: float
    mode: str
    speed: float
    gaps: np.ndarray
    bearings: np.ndarray
    truth: np.ndarray
    velocity: np.ndarray
    reported: np.ndarray
    reported_velocity: np.ndarray


class Watch:
    """An observer that keeps the last updates of a run among movers."""

    def __init__(self, last: float) -> None:
        """Keep ``last`` [s] of updates."""
        self.last = last
        self.rows: deque[Row] = deque()
        self.outcome: Outcome | None = None

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Note the movers, the outline and the period."""
        self.controller = controller
        self.mocap = np.array([m.mocap for m in scenario.movers], dtype=np.int64)
        self.radius = np.array([m.radius for m in scenario.movers], dtype=float)
        self.dt = config.control_period
        self.previous: np.ndarray | None = None

    def on_step(self, info: StepInfo) -> None:
        """Keep this update."""
        if not len(self.mocap):
            return
        truth = np.array(info.data.mocap_pos[self.mocap, :2], dtype=float)
        velocity = (np.zeros_like(truth) if self.previous is None
                    else (truth - self.previous) / self.dt)
        self.previous = truth
        c, s = math.cos(info.yaw), math.sin(info.yaw)
        d = truth - info.position[:2]
        x, y = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
        half_length, half_width, rectangle = self.controller.outline or (0.0, 0.0, False)
        if rectangle:
            edge = np.hypot(np.maximum(np.abs(x) - half_length, 0.0),
                            np.maximum(np.abs(y) - half_width, 0.0))
        else:
            edge = np.hypot(x, y) - half_length
        movers = getattr(self.controller, "sight", None)
        centres = movers.movers.centres.copy() if movers is not None else np.zeros((0, 2))
        velocities = movers.movers.velocities.copy() if movers is not None else np.zeros((0, 2))
        rim = self.controller.drive.wheel_radius
        self.rows.append(Row(info.time, info.command.mode,
                             max(abs(w) for w in info.measured) * rim, edge - self.radius,
                             np.degrees(np.arctan2(y, x)), truth, velocity, centres,
                             velocities))
        while self.rows and self.rows[0].time < info.time - self.last:
            self.rows.popleft()

    def on_end(self, outcome: Outcome) -> None:
        """Keep the outcome."""
        self.outcome = outcome

    def tell(self) -> str | None:
        """The row of a collision with a mover; None for any other ending."""
        outcome = self.outcome
        if outcome is None or outcome.status != "collision" or not self.rows:
            return None
        end = self.rows[-1]
        k = int(np.argmin(end.gaps))
        if end.gaps[k] > 0.1:
            return None  # a wall, not a mover
        since, errors = 0.0, "-"
        for row in reversed(self.rows):
            near = (np.hypot(*(row.reported - row.truth[k]).T) if len(row.reported)
                    else np.zeros(0))
            if not len(near) or near.min() > MATCH:
                break
            j = int(np.argmin(near))
            if since == 0.0:
                error = float(np.hypot(*(row.reported_velocity[j] - row.velocity[k])))
                errors = f"{near[j]:.2f} m, {error:.2f} m/s"
            since = end.time - row.time + self.dt
        first = next(r for r in self.rows if r.time >= end.time - 1.0).velocity[k]
        turn = math.degrees(abs((math.atan2(end.velocity[k][1], end.velocity[k][0])
                                 - math.atan2(first[1], first[0]) + math.pi)
                                % (2 * math.pi) - math.pi))
        recent = [r.speed for r in self.rows if r.time >= end.time - 0.5]
        dodging = np.mean([r.mode == "dodge" for r in self.rows if r.time >= end.time - 1.0])
        standing = "shoved" if end.speed < STOPPED else f"{end.speed:.2f} m/s"
        return (f"{outcome.sim_time:6.2f} s, at fault {outcome.at_fault!s:5} | mover {k} "
                f"{np.hypot(*end.velocity[k]):.2f} m/s, bearing {end.bearings[k]:4.0f}, "
                f"turned {turn:3.0f} deg | reported {since:.2f} s ({errors}) | "
                f"{end.mode}, {standing}, peak {max(recent):.2f} m/s, dodging {dodging:.0%}")


def main() -> None:
    """Run the worlds and tell each collision with a mover."""
    parser = common.Parser(prog="collision_causes.py", description=__doc__.splitlines()[0])
    parser.add_argument("suites", nargs="+", help="suite names, folders of worlds or files")
    parser.add_argument("--robot", default="jackal")
    parser.add_argument("--method", default="escape")
    parser.add_argument("--time-limit", type=common.positive, default=200.0)
    parser.add_argument("--last", type=common.positive, default=2.0, help="seconds kept [s]")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        type=common.assignment)
    args = parser.parse_args()
    with common.option("--set"):
        settings = Settings().with_values(dict(args.set))
    for world in resolve_suites(args.suites):
        watch = Watch(args.last)
        apf_mj.simulate(world=world, robot=args.robot, method=args.method,
                        settings=settings, config=RunConfig(time_limit=args.time_limit),
                        observers=[watch])
        told = watch.tell()
        if told is not None:
            print(f"{world.stem:<24} {told}", flush=True)


if __name__ == "__main__":
    raise SystemExit(guarded(main, "collision_causes.py"))
