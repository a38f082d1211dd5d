"""The closed loop: physics, sensing, control, and when a run ends.

Every control period the loop reads the sensors, asks the controller for wheel speeds, writes
them to the actuators and advances the physics by the period's steps in one ``mj_step`` call.
Observers see every update and the outcome; the loop does not know what they do with them.
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from enum import StrEnum
from typing import NamedTuple, Protocol

import mujoco
import numpy as np

from apf_mj.controller import Command, Controller
from apf_mj.errors import ParameterError
from apf_mj.perception import Percept
from apf_mj.progress import MotionMonitor, ProgressMonitor
from apf_mj.sensing import Clearance, OraclePerception, Perception, RangefinderPerception
from apf_mj.validation import check_numbers
from apf_mj.world import ObstacleContacts, Scenario


class Status(StrEnum):
    """How a run ended."""

    REACHED = "reached"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    STUCK = "stuck"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"


PERCEPTIONS = ("rangefinder", "oracle")
"""Perception modes: the robot's rangefinders, or the exact geometry for comparison."""


@dataclass(frozen=True)
class RunConfig:
    """How a run is stepped and when it ends.

    Attributes:
        control_period: Time between controller updates; rounded to whole physics steps [s].
        time_limit: Simulated time after which the run is a timeout [s].
        goal_tolerance: Distance to the goal that counts as reached [m].
        stuck_window: Time without progress after which the run is stuck; a change of the
            controller's mode starts the window again [s].
        stuck_progress: Improvement of the best goal distance that counts as progress [m].
        stuck_motion: While the controller follows a plan of its own (a mode other than
            ``field``, such as an escape), it is only stuck if it also stays within this
            distance of one spot for the window: a detour is not a stall [m].
        perception: ``rangefinder`` (default) or ``oracle``.
        sense_every_step: Evaluate the sensors at every physics step, as MuJoCo does by
            default. Off (the default), they are evaluated only in the last step before each
            controller update, the only readings the controller uses: the same readings, the
            same run, without the ray casts nobody reads.
    """

    control_period: float = 0.02
    time_limit: float = 200.0
    goal_tolerance: float = 0.15
    stuck_window: float = 30.0
    stuck_progress: float = 0.1
    stuck_motion: float = 1.0
    perception: str = "rangefinder"
    sense_every_step: bool = False

    def __post_init__(self) -> None:
        check_numbers(self, label="run setting", only=(
            "control_period", "time_limit", "goal_tolerance", "stuck_window", "stuck_progress",
            "stuck_motion"))
        if self.perception not in PERCEPTIONS:
            raise ParameterError(
                f"unknown perception {self.perception!r}; known: {', '.join(PERCEPTIONS)}"
            )

    def steps_per_update(self, timestep: float) -> int:
        """Physics steps per control period for a model ``timestep`` [s]."""
        return max(1, round(self.control_period / timestep))


class StepInfo(NamedTuple):
    """One controller update, as observers see it.

    Attributes:
        iteration: Number of the update, from 0.
        time: Simulated time [s].
        position: Robot centre (2,) [m].
        yaw: Robot heading [rad].
        goal_distance: Distance to the goal [m].
        clearance: Exact distance from the footprint to the nearest obstacle [m].
        percept: What perception found.
        command: What the controller commanded.
        measured: Measured wheel speeds (left, right) [rad/s].
        data: The live MuJoCo data; valid only during the call.
    """

    iteration: int
    time: float
    position: np.ndarray
    yaw: float
    goal_distance: float
    clearance: float
    percept: Percept
    command: Command
    measured: tuple[float, float]
    data: mujoco.MjData


@dataclass(frozen=True)
class Outcome:
    """The summary of one run. Distances in metres, times in seconds."""

    status: str
    sim_time: float
    iterations: int
    path_length: float
    min_clearance: float | None
    final_distance: float
    wall_time: float
    realtime_factor: float
    world: str
    method: str
    perception: str
    detail: str

    @property
    def reached(self) -> bool:
        """Whether the goal was reached."""
        return self.status == Status.REACHED.value

    def to_dict(self) -> dict[str, object]:
        """The outcome as plain JSON-ready values, ``reached`` included."""
        return {"status": self.status, "reached": self.reached, **{
            k: v for k, v in asdict(self).items() if k != "status"}}


class Observer(Protocol):
    """Sees a run as it happens: a recorder, a live view, a test probe."""

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Called once, before the first update."""

    def on_step(self, info: StepInfo) -> None:
        """Called after every controller update."""

    def on_end(self, outcome: Outcome) -> None:
        """Called once, with the outcome."""


def make_perception(scenario: Scenario, config: RunConfig, clearance: Clearance,
                    reach: float) -> Perception:
    """The perception ``config`` asks for."""
    if config.perception == "oracle":
        return OraclePerception(clearance, reach)
    return RangefinderPerception(scenario.robot)


_WARNING_NAMES = {
    int(kind): name for name, kind in mujoco.mjtWarning.__members__.items()
    if kind != mujoco.mjtWarning.mjNWARNING
}


def _warning(data: mujoco.MjData) -> str | None:
    """Name of the first MuJoCo warning raised so far, else None."""
    raised = data.warning.number
    if not raised.any():
        return None
    return _WARNING_NAMES[int(np.flatnonzero(raised)[0])]


_SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def _advance(model: mujoco.MjModel, data: mujoco.MjData, nstep: int, every: bool) -> None:
    """Step ``nstep`` times; unless ``every``, with the sensors on in the last step only."""
    if every or nstep == 1:
        mujoco.mj_step(model, data, nstep)
        return
    flags = model.opt.disableflags
    model.opt.disableflags = flags | _SENSORS_OFF
    try:
        mujoco.mj_step(model, data, nstep - 1)
    finally:
        model.opt.disableflags = flags
    mujoco.mj_step(model, data, 1)


def run(
    scenario: Scenario,
    controller: Controller,
    config: RunConfig = RunConfig(),
    observers: Sequence[Observer] = (),
    stop: Callable[[], str | None] | None = None,
) -> Outcome:
    """Drive the robot until it reaches the goal or another end.

    Args:
        scenario: The compiled world with the robot at its start.
        controller: The controller; it is reset first.
        config: Control period and ending conditions.
        observers: Told of the start, every update and the outcome.
        stop: Asked after every update; a non-empty answer (such as ``SIGTERM``) ends the run
            as ``interrupted`` there, so every observer has seen whole updates only.

    Returns:
        The outcome. ``stop`` or a Ctrl-C (``KeyboardInterrupt``) ends the run as
        ``interrupted``, and the observers still see the end.
    """
    model, robot = scenario.model, scenario.robot
    data = scenario.make_data()
    clearance = Clearance(scenario)
    reach = controller.params.rho0 + controller.radius
    perception = make_perception(scenario, config, clearance, reach)
    contacts = ObstacleContacts(model, robot, scenario.obstacles)
    progress = ProgressMonitor(config.stuck_window, config.stuck_progress)
    motion = MotionMonitor(config.stuck_window, config.stuck_motion)
    nstep = config.steps_per_update(model.opt.timestep)
    dt = nstep * model.opt.timestep
    controller.reset()
    for observer in observers:
        observer.on_start(scenario, controller, config)

    status, detail = Status.TIMEOUT, ""
    iteration = 0
    path_length = 0.0
    min_clearance = math.inf
    previous, _ = robot.pose(data)
    mode = "field"
    started = wallclock.perf_counter()
    try:
        while True:
            position, yaw = robot.pose(data)
            path_length += float(np.linalg.norm(position - previous))
            previous = position
            distance = float(np.linalg.norm(scenario.goal - position))
            near = clearance.nearest(data)
            min_clearance = min(min_clearance, near)
            percept = perception.sense(data)
            command = controller.update(position, yaw, scenario.goal, percept, dt)
            data.ctrl[list(robot.actuators)] = command.wheels
            measured = (float(data.qvel[robot.wheel_dofs[0]]),
                        float(data.qvel[robot.wheel_dofs[1]]))
            info = StepInfo(iteration, float(data.time), position, yaw, distance, near,
                            percept, command, measured, data)
            if command.mode != mode:
                # A change of strategy (an escape starting or ending) opens a new window.
                mode = command.mode
                progress = ProgressMonitor(config.stuck_window, config.stuck_progress)
                motion = MotionMonitor(config.stuck_window, config.stuck_motion)
            for observer in observers:
                observer.on_step(info)
            iteration += 1

            reason = stop() if stop is not None else None
            if reason:
                status, detail = Status.INTERRUPTED, reason
                break
            if distance <= config.goal_tolerance:
                status = Status.REACHED
                break
            hit = contacts.hit(data)
            if hit is not None:
                status, detail = Status.COLLISION, f"touched {hit}"
                break
            no_progress = progress.update(data.time, distance)
            stationary = motion.update(data.time, position[0], position[1])
            if no_progress and (mode == "field" or stationary):
                status = Status.STUCK
                detail = f"no {config.stuck_progress:g} m of progress in {config.stuck_window:g} s"
                if mode != "field":
                    detail += f" and no {config.stuck_motion:g} m of motion while in {mode}"
                break
            if data.time >= config.time_limit:
                status, detail = Status.TIMEOUT, f"time limit {config.time_limit:g} s"
                break

            _advance(model, data, nstep, config.sense_every_step)
            warning = _warning(data)
            if warning is not None or not (np.all(np.isfinite(data.qpos))
                                           and np.all(np.isfinite(data.qvel))):
                status, detail = Status.DIVERGED, warning or "non-finite state"
                break
    except KeyboardInterrupt:
        status, detail = Status.INTERRUPTED, "SIGINT"
    wall = wallclock.perf_counter() - started
    position, _ = robot.pose(data)
    outcome = Outcome(
        status=status.value,
        sim_time=float(data.time),
        iterations=iteration,
        path_length=path_length,
        min_clearance=None if math.isinf(min_clearance) else min_clearance,
        final_distance=float(np.linalg.norm(scenario.goal - position)),
        wall_time=wall,
        realtime_factor=float(data.time) / wall if wall > 0 else math.inf,
        world=scenario.name,
        method=controller.method,
        perception=config.perception,
        detail=detail,
    )
    for observer in observers:
        observer.on_end(outcome)
    return outcome
