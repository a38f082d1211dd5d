"""How much recording slows a run: the same scenario with and without MCAP recording.

Runs both variants alternately in one process and prints the median wall time of each::

    python benchmarks/recording_overhead.py [--world clutter] [--repeats 5]
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

import foxglove

from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.model.resources import default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import make_controller
from apf_mj.record.publisher import Publisher
from apf_mj.record.writer import McapRecording
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run


def main() -> None:
    """Measure and print."""
    parser = common.Parser(prog="recording_overhead.py", description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="clutter")
    parser.add_argument("--repeats", type=common.count, default=5)
    args = parser.parse_args()
    scenario = load_scenario(common.resolve_world(args.world), default_robot())
    times: dict[str, list[float]] = {"off": [], "on": []}
    with tempfile.TemporaryDirectory() as folder:
        for i in range(args.repeats):
            for mode in ("off", "on"):
                controller = make_controller("modified", scenario.robot.drive,
                                             scenario.robot.radius)
                observers = []
                if mode == "on":
                    context = foxglove.Context()
                    observers = [Publisher(context),
                                 McapRecording(Path(folder) / f"{i}.mcap", context)]
                outcome = run(scenario, controller, RunConfig(), observers)
                times[mode].append(outcome.wall_time)
    off, on = statistics.median(times["off"]), statistics.median(times["on"])
    per_update = (on - off) / outcome.iterations * 1e6
    print(f"{args.world}: {outcome.iterations} updates, {outcome.sim_time:.1f} s simulated")
    print(f"  without recording  {off:6.3f} s  ({outcome.sim_time / off:5.1f}x real time)")
    print(f"  with recording     {on:6.3f} s  ({outcome.sim_time / on:5.1f}x real time)")
    print(f"  recording adds {100 * (on / off - 1):.1f} % ({per_update:.0f} us per update)")


if __name__ == "__main__":
    raise SystemExit(guarded(main, "recording_overhead.py"))
