"""One run of a plain field controller, its whole update in one compiled call.

:func:`apf_mj.sim.loop.step_runs` is the loop of every run; for one run that a plain field
controller (``classic`` or ``modified``, nothing overridden) drives through its rangefinders,
:func:`run_fused` is the same loop with the update's NumPy-sized pieces (the divergence check,
the pose and path, the clearance's bounds, the scan and its obstacles, the field and drive, the
judge's checks) fused into one call of :func:`~apf_mj.nav.compiled.field_tick`. What needs
MuJoCo (the exact clearance, the contacts, the physics) and what needs Python (observers, the
stop request, the ends' details) stays here, in the generic loop's order, so a run is the same,
to the last bit of every outcome, whichever loop steps it (``tests/test_fused.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from apf_mj.model.robot import Robot
from apf_mj.nav import compiled
from apf_mj.nav.controller import Command, Controller
from apf_mj.nav.drive import Twist, WheelSpeeds
from apf_mj.nav.fields import MIN_RHO, Field
from apf_mj.nav.perception import GROW_FLOOR, Percept
from apf_mj.nav.safety import SAMPLES
from apf_mj.sim.loop import (
    Episode,
    Observer,
    Outcome,
    Status,
    StepInfo,
    Tick,
    first_warning,
    step_period,
)
from apf_mj.sim.sensing import Perception, RangefinderPerception


def fusable(controller: Controller, perception: Perception, robot: Robot) -> bool:
    """Whether :func:`run_fused` can step a run of ``controller`` through ``perception``.

    A :class:`~apf_mj.nav.controller.Controller` itself (a subclass may override any part of
    its update), whose field the kernel knows, sensing through ``robot``'s own rangefinders.
    """
    return (type(controller) is Controller and controller.fused is not None
            and type(perception) is RangefinderPerception and perception.robot is robot)


def run_fused(episode: Episode, controller: Controller, perception: RangefinderPerception,
              observers: Sequence[Observer], stop: Callable[[], str | None] | None
              ) -> Outcome:
    """Step ``episode`` from its start to its end, as :func:`~apf_mj.sim.loop.step_runs` does.

    ``controller`` must be :func:`fusable` through ``perception``; it is reset and the
    observers told of the start already. A Ctrl-C ends the run as ``interrupted``, and the
    observers still see the end. The controller is left as the generic loop leaves it, and
    so is the episode, short of its motion monitor (which only a change of mode reads, and a
    field controller's mode never changes).
    """
    fused = controller.fused
    assert fused is not None  # fusable
    kind, packed = fused
    scenario, config, data = episode.scenario, episode.config, episode.data
    robot, grouping, clearance = scenario.robot, perception.grouping, episode.clearance
    model = scenario.model
    settings = np.array([
        robot.ray_spacing, grouping.gap_factor, grouping.min_gap, float(robot.ray_circular),
        episode.dt, MIN_RHO, GROW_FLOOR, config.goal_tolerance, config.stuck_window,
        config.stuck_progress, config.time_limit, model.opt.timestep], dtype=float)
    left, right = robot.actuators
    ints = np.array([robot.qpos_adr, SAMPLES, left, right, episode.nstep, 0], dtype=np.int64)
    start, _ = robot.pose(data)
    wheels = controller.wheels
    state = np.array([episode.path_length, start[0], start[1], wheels.left, wheels.right,
                      math.inf, 0.0])
    n = len(robot.ray_adr)
    out, ranges, hits = np.zeros(len(compiled.TICK_OUT)), np.zeros(n), np.zeros((n, 2))
    labels, obstacles, grown = np.zeros(n, dtype=np.intp), np.zeros((n, 2)), np.zeros((n, 2))
    shapes = clearance.shapes
    lower, order = np.zeros(len(shapes.pos)), np.zeros(len(shapes.pos), dtype=np.intp)
    goal = episode.goal.reshape(1, 2)
    # Views of the live state, made once: they show every later step.
    views = (data.qpos, data.qvel, data.warning.number, data.sensordata, robot.ray_adr,
             robot.ray_cutoff, data.site_xpos, data.site_xmat, robot.ray_sites,
             data.geom_xpos[robot.footprint], *shapes, clearance.reach, lower, order, goal,
             data.ctrl, out, ranges, hits, labels, obstacles, grown)
    tick_of = compiled.field_tick
    # Observers that take a Tick are spared the StepInfo (its arrays, copied, and objects).
    calls = [(observer, _tick_hook(observer)) for observer in observers]
    all_ticked = all(on_tick is not None for _, on_tick in calls)
    every, guard = config.sense_every_step, episode.guard
    iteration, least, near = episode.iteration, episode.min_clearance, episode.near
    status: Status | None = None
    detail = ""
    broken = False
    # Contacts are looked for at the first update only, as loop.Episode.judge does.
    first = True
    try:
        while status is None:
            # An observer may have retuned the controller or set its wheels since.
            if controller.wheels is not wheels:
                state[3], state[4] = controller.wheels
            if (now := controller.fused) is not None:
                kind, packed = now
            time = data.time
            answer = tick_of(kind, packed, settings, ints, state, time, *views)
            if answer < 0:
                detail = (first_warning(data) or "warning" if answer == compiled.TICK_WARNED
                          else "non-finite state")
                status = Status.DIVERGED
                break
            wheels = controller.wheels = WheelSpeeds(float(state[3]), float(state[4]))
            # The nearest obstacle's lower bound: where it already clears both the guard and
            # the least clearance so far, the exact clearance changes nothing but what
            # observers are shown, and without observers it is not asked for.
            near = lower[order[0]] if len(order) else math.inf
            if calls or near < least or near < guard:
                near = clearance.nearest_in_order(data, order, lower)
                if near < least:
                    least = near
            if observers:
                tick = Tick(iteration, time, out.tolist(), near, episode.measured(), data,
                            episode.goal)
                if not all_ticked:
                    info = _step_info(tick, ranges, hits, labels, obstacles, grown)
            iteration += 1
            for observer, on_tick in calls:
                if on_tick is not None:
                    on_tick(tick)
                else:
                    observer.on_step(info)
            reason = stop() if stop is not None else None
            if reason:
                status, detail = Status.INTERRUPTED, reason
            elif answer & compiled.TICK_REACHED:
                status = Status.REACHED
            elif first and (hit := episode.touched()) is not None:
                status, detail = Status.COLLISION, f"touched {hit}"
            elif answer & compiled.TICK_STUCK:
                status = Status.STUCK
                detail = (f"no {config.stuck_progress:g} m of progress in "
                          f"{config.stuck_window:g} s")
            elif answer & compiled.TICK_TIMEOUT:
                status, detail = Status.TIMEOUT, f"time limit {config.time_limit:g} s"
            else:
                episode.nstep = int(ints[4])
                ints[5] = 1
                first = False
                if near < guard:
                    if episode.step_checked(every):
                        status, detail = episode.status, episode.detail
                else:
                    step_period(model, data, episode.nstep, every)
    except KeyboardInterrupt as exc:
        status, detail, broken = Status.INTERRUPTED, str(exc) or "SIGINT", True
    finally:
        episode.take_over(iteration, float(state[0]), state[1:3].copy(), least, near,
                          float(state[5]), float(state[6]))
    episode.end(status, detail)
    outcome = episode.outcome(controller.method)
    try:
        for observer in observers:
            observer.on_end(outcome)
    except KeyboardInterrupt:
        if broken:  # as step_runs: a second Ctrl-C, while the first ends the run, goes on
            raise
    return outcome


def _tick_hook(observer: Observer) -> Callable[[Tick], None] | None:
    """``observer``'s ``on_tick``, unless its ``on_step`` was overridden after it.

    An observer that takes a :class:`~apf_mj.sim.loop.Tick` must do with it what its
    ``on_step`` does; a subclass (or an instance) that gives ``on_step`` anew but inherits
    ``on_tick`` would be passed over, so it is told through ``on_step``.
    """
    on_tick = getattr(observer, "on_tick", None)
    if on_tick is None:
        return None
    owners = (vars(observer) if hasattr(observer, "__dict__") else {}, *(
        vars(kind) for kind in type(observer).__mro__))

    def owner(name: str) -> int:
        return next((k for k, names in enumerate(owners) if name in names), len(owners))

    return None if owner("on_step") < owner("on_tick") else on_tick


def _step_info(tick: Tick, ranges: np.ndarray, hits: np.ndarray, labels: np.ndarray,
               obstacles: np.ndarray, grown: np.ndarray) -> StepInfo:
    """The update's :class:`~apf_mj.sim.loop.StepInfo`, in arrays of its own."""
    x, y, yaw, distance, ax, ay, rx, ry, v, omega, left, right, k = tick.values
    k = int(k)
    percept = Percept(obstacles[:k].copy(), ranges.copy(), labels.copy(), hits.copy())
    command = Command(Field(np.array([ax, ay]), np.array([rx, ry])), Twist(v, omega),
                      WheelSpeeds(left, right), grown[:k].copy(), "field")
    return StepInfo(tick.iteration, tick.time, np.array([x, y]), yaw, distance,
                    tick.clearance, percept, command, tick.measured, tick.data, tick.goal)
