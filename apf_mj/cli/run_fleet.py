"""``apf-mj run`` on a multi-robot world: every robot at once, each one's outcome printed."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from apf_mj import stops
from apf_mj.cli import common
from apf_mj.errors import InputError, did_you_mean, one_line
from apf_mj.model.fleet import Fleet, load_fleet
from apf_mj.nav.methods import Settings, controller_for, robot_settings, settings_now
from apf_mj.outputs import partial_path
from apf_mj.sim.config import RunConfig
from apf_mj.sim.fleet import FleetOutcome, SharedObserver, run_fleet
from apf_mj.sim.loop import Observer

SINGLE_ONLY = ("start", "goal")
"""``run``'s options that a multi-robot world does not take: each robot has its own start and
goal in the file."""
VIEWS = ("camera", "video", "viewer")
"""``run``'s options that show the run; ``--follow`` chooses the robot they follow."""
STEERING = "a world of several robots takes no settings or goal from a viewer"
"""Why a live view of several robots refuses the Parameters panel and goal clicks."""


def followed(args: argparse.Namespace, fleet: Fleet) -> int:
    """The number of the robot ``--follow`` names in ``fleet``: the first if it names none.

    Raises:
        InputError: No robot of that name, or nothing to follow it with.
    """
    if args.follow is None:
        return 0
    if args.follow not in fleet.names:
        raise InputError(f"--follow {args.follow}: no such robot in {fleet.world_path}; there "
                         f"are {', '.join(fleet.names)}{did_you_mean(args.follow, fleet.names)}")
    if not any(getattr(args, name) for name in VIEWS):
        raise InputError("--follow: chooses the robot that --camera, --video and --viewer "
                         "follow; add one of them, or drop --follow")
    return fleet.names.index(args.follow)


def execute(args: argparse.Namespace, world: Path, robot: Path, settings: Settings,
            config: RunConfig) -> int:
    """Run every robot of the multi-robot ``world``; 0 when all reached their goals."""
    for name in SINGLE_ONLY:
        if getattr(args, name):
            raise InputError(f"--{name}: not for a world of several robots ({world}); each "
                             "robot's start and goal are in the file")
    from apf_mj.cli.run import check_map

    fleet = load_fleet(world, robot)
    follow = followed(args, fleet)
    settings = settings.for_world(True)
    controllers = []
    for member in fleet.members:
        method = member.entry.method or args.method
        if method.startswith("policy:"):
            where = (f"world file {world}: robot {member.name}" if member.entry.method
                     else f"--method {method}")
            raise InputError(f"{where}: a learned policy drives one robot only, not a world of "
                             "several robots")
        with common.option(f"world file {world}: robot {member.name!r}"):
            controller = controller_for(member.scenario.robot, method, settings)
        check_map(member.scenario, controller)
        controllers.append(controller)
    with common.option("--control-rate"):
        config.steps_per_update(fleet.model.opt.timestep)
    from apf_mj.cli.run import (
        announce_live,
        live_options,
        make_cameras,
        open_video,
        recording_target,
        report_video,
    )

    live = live_options(args)
    # Cameras that follow a robot follow the one --follow names; without it, a video films
    # the whole world.
    member = fleet.members[follow]
    cameras = make_cameras(args, member.scenario, "chase" if args.follow else "overview",
                           [m.scenario.goal for m in fleet.members])
    video = open_video(args, cameras, (world, robot))
    recording: Path | None = None
    recorder = camera = None
    try:  # the partial files go, whatever stops the run before it is finished
        shared: list[Observer] = []
        viewer = None
        if args.viewer:
            from apf_mj.record.viewer import MujocoViewer

            viewer = MujocoViewer()  # no display: an error now, before the recording is opened
        recording, label = recording_target(args, fleet.name)
        if recording is not None or live is not None:
            from apf_mj.record.fleet_recorder import FleetRecorder

            recorder = FleetRecorder(recording, fleet, args.force, (world, robot), label,
                                     follow=member.name if args.camera else None)
            shared.append(recorder)  # first: an update is all logged before the live pacing
        server = None
        if live is not None and recorder is not None:
            from apf_mj.record.live import LiveServer

            server = LiveServer(recorder.context, live.host, live.port, live.speed,
                                end=live.end, steering=STEERING)
            shared.append(server)
            announce_live(live.host, server.port)
        if cameras is not None:
            from apf_mj.record.camera import CameraRecorder

            context = recorder.context if recorder is not None and args.camera else None
            camera = CameraRecorder(cameras, context, video, member.name)
            shared.append(camera)
        if viewer is not None:
            shared.append(viewer)
        seats = SharedObserver(shared, len(fleet.members), follow)
        own = recorder.observers if recorder is not None else [[] for _ in fleet.members]
        observers = [[*robot_observers, seats.seat(i)] if shared else list(robot_observers)
                     for i, robot_observers in enumerate(own)]
        with common.signals_end_the_run() as stop:
            if server is not None:
                server.stop_when = stop  # the live pacing stops waiting on a signal
            outcome = run_fleet(fleet, controllers, config, observers, stop)
    except BaseException:
        # Stopped on an error: no half-written recording or video.
        if video is not None:
            video.discard()
        if recorder is not None:
            recorder.discard()
        raise
    failure = None
    if recorder is not None:
        recorder.close()
        failure = recorder.failure
    # A recording that could not be finished is still its partial file: no more is promised.
    unfinished = None if recording is None or failure is None else partial_path(recording)
    if unfinished is not None:
        recording = None
    outcome = FleetOutcome(outcome.world, outcome.names, tuple(
        o.with_settings(settings_now(c, robot_settings(m.scenario.robot, settings)), recording,
                    unfinished)
        for o, m, c in zip(outcome.outcomes, fleet.members, controllers, strict=True)))
    if args.json:
        print(json.dumps(outcome.to_dict()))
    else:
        print(outcome)
        shown = recording if recording is not None else (
            f"unfinished: {unfinished}" if unfinished is not None else "off")
        print(f"  recording: {one_line(str(shown))}")
    failed = report_video(camera, video)
    if failed is not None:
        return failed
    if failure is not None:
        print(f"apf-mj: error: {one_line(failure)} (apf-mj recover salvages it)",
              file=sys.stderr)
        return common.EXIT_WRITE_FAILED
    statuses = {o.status for o in outcome.outcomes}
    if "interrupted" in statuses:
        detail = next(o.detail for o in outcome.outcomes if o.status == "interrupted")
        return stops.exit_code(detail)
    return common.EXIT_REACHED if outcome.all_reached else common.EXIT_NOT_REACHED
