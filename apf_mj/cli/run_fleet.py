"""``apf-mj run`` on a multi-robot world: every robot at once, each one's outcome printed."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

from apf_mj import stops
from apf_mj.cli import common
from apf_mj.errors import InputError
from apf_mj.model.fleet import load_fleet
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.sim.config import RunConfig
from apf_mj.sim.fleet import FleetOutcome, run_fleet
from apf_mj.sim.limits import check_run
from apf_mj.sim.loop import Observer

SINGLE_ONLY = ("start", "goal", "camera", "video", "viewer")
"""``run``'s options that a multi-robot world does not take (each robot has its own start and
goal in the file; cameras and MuJoCo's viewer follow one robot)."""
STEERING = "a world of several robots takes no settings or goal from a viewer"
"""Why a live view of several robots refuses the Parameters panel and goal clicks."""


def execute(args: argparse.Namespace, world: Path, robot: Path, settings: Settings,
            config: RunConfig) -> int:
    """Run every robot of the multi-robot ``world``; 0 when all reached their goals."""
    for name in SINGLE_ONLY:
        if getattr(args, name):
            raise InputError(f"--{name}: not for a world of several robots ({world}); each "
                             "robot's start and goal are in the file")
    fleet = load_fleet(world, robot)
    settings = settings.for_world(True)
    controllers = []
    for member in fleet.members:
        method = member.entry.method or args.method
        if method.startswith("policy:"):
            raise InputError(f"robot {member.name}: a learned policy drives one robot only")
        with common.option(f"world file {world}: robot {member.name!r}"):
            controller = controller_for(member.scenario.robot, method, settings)
        with common.parameters_as_options({"resolution": "--set resolution"}):
            check_run(member.scenario, controller)
        controllers.append(controller)
    with common.option("--control-rate"):
        config.steps_per_update(fleet.model.opt.timestep)
    recording = None
    observers: Sequence[Sequence[Observer]] | None = None
    recorder = None
    if args.out is not None and args.no_record:
        raise InputError("--out goes with recording; drop --no-record or --out")
    from apf_mj.cli.run import announce_live, live_options

    live = live_options(args)
    if not args.no_record or live is not None:
        from apf_mj.record.fleet_recorder import FleetRecorder
        from apf_mj.record.writer import default_path

        if not args.no_record:
            recording = args.out
            if recording is None:
                common.DEFAULT_LOGS.mkdir(exist_ok=True)
                recording = default_path(common.DEFAULT_LOGS, fleet.name, args.method)
        recorder = FleetRecorder(recording, fleet, args.force, (world, robot),
                                 "--out" if args.out is not None else "recording")
        observers = recorder.observers
    server = None
    if live is not None and recorder is not None:
        from apf_mj.record.live import LiveServer
        from apf_mj.sim.fleet import SharedObserver

        try:
            server = LiveServer(recorder.context, live.host, live.port, live.speed,
                                end=live.end, steering=STEERING)
        except BaseException:
            recorder.discard()  # nothing was recorded: leave no partial file behind
            raise
        shared = SharedObserver(server, len(fleet.members))
        observers = [[*robot_observers, shared] for robot_observers in recorder.observers]
        announce_live(live.host, server.port)
    try:
        with common.signals_end_the_run() as stop:
            if server is not None:
                server.stop_when = stop  # the live pacing stops waiting on a signal
            outcome = run_fleet(fleet, controllers, config, observers, stop)
    except BaseException:
        if recorder is not None:
            recorder.discard()  # stopped on an error: no half-written recording
        raise
    if recorder is not None:
        recorder.close()
    outcome = FleetOutcome(outcome.world, outcome.names, tuple(
        o.with_settings(settings, recording) for o in outcome.outcomes))
    if args.json:
        print(json.dumps(outcome.to_dict()))
    else:
        print(outcome)
        print(f"  recording: {recording if recording is not None else 'off'}")
    statuses = {o.status for o in outcome.outcomes}
    if "interrupted" in statuses:
        detail = next(o.detail for o in outcome.outcomes if o.status == "interrupted")
        return stops.exit_code(detail)
    return common.EXIT_REACHED if outcome.all_reached else common.EXIT_NOT_REACHED
