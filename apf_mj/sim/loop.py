"""The closed loop: physics, sensing, control, and when a run ends.

Every control period the loop reads the sensors, asks for wheel speeds, writes them to the
actuators and advances the physics by the period's steps in one ``mj_step`` call. Observers see
every update and the outcome; the loop does not know what they do with them.

There is one loop, :func:`step_runs`, for one run or many: :func:`run` steps one run with its
controller; :func:`apf_mj.sim.batch.run_batch` steps many with one vectorised controller. Both
end runs, stop on request and tell observers in the same way.
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from enum import StrEnum
from typing import NamedTuple, Protocol

import mujoco
import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.model.robot import reach_beyond_footprint
from apf_mj.model.world import ObstacleContacts, Scenario
from apf_mj.nav import jit
from apf_mj.nav.controller import Command, Controller
from apf_mj.nav.jit import kernel
from apf_mj.nav.params import check_numbers
from apf_mj.nav.perception import Percept
from apf_mj.nav.progress import MotionMonitor, ProgressMonitor
from apf_mj.sim.inbox import Inbox
from apf_mj.sim.sensing import Clearance, OraclePerception, Perception, RangefinderPerception


class Status(StrEnum):
    """How a run ended."""

    REACHED = "reached"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    STUCK = "stuck"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"


MAX_STEPS_PER_UPDATE = 500
"""Most physics steps between two controller updates: a robot left alone longer is not driven."""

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
        """Physics steps per control period for a model ``timestep`` [s].

        Raises:
            ParameterError: The period is more than :data:`MAX_STEPS_PER_UPDATE` steps.
        """
        steps = max(1, round(self.control_period / timestep))
        if steps > MAX_STEPS_PER_UPDATE:
            raise ParameterError(
                f"control period {self.control_period:g} s is {steps} physics steps of "
                f"{timestep:g} s; at most {MAX_STEPS_PER_UPDATE} are allowed (a control rate of "
                f"at least {1.0 / (MAX_STEPS_PER_UPDATE * timestep):g} Hz)", "control_period")
        return steps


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
        goal: The goal the run heads for (2,) [m]; a live viewer may move it.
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
    goal: np.ndarray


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


Observation = tuple[np.ndarray, float, float, float]
"""What a run's bookkeeping sees at an update: position (2,) [m], yaw [rad], goal distance [m]
and exact clearance [m]."""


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


def first_warning(data: mujoco.MjData) -> str | None:
    """Name of the first MuJoCo warning raised so far, else None."""
    raised = data.warning.number
    if not raised.any():
        return None
    return _WARNING_NAMES[int(np.flatnonzero(raised)[0])]


class Episode:
    """One run's bookkeeping: its data, path, clearance, monitors, and when it ends.

    The single-run loop (:func:`run`) and the batched one (:mod:`apf_mj.sim.batch`) share it, so a
    run ends the same way in both.
    """

    def __init__(self, scenario: Scenario, config: RunConfig) -> None:
        """Start ``scenario`` from its initial state."""
        self.scenario, self.config = scenario, config
        self.data = scenario.make_data()
        self.clearance = Clearance(scenario)
        self._contacts = ObstacleContacts(scenario.model, scenario.robot, scenario.obstacles)
        # Views of the live state, made once: they show every later step.
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._warnings = self.data.warning.number
        self._ctrl = self.data.ctrl
        self._left, self._right = scenario.robot.actuators
        self._wheel_dofs = int(scenario.robot.wheel_dofs[0]), int(scenario.robot.wheel_dofs[1])
        self._monitors(config)
        self._timestep = scenario.model.opt.timestep
        self.nstep = config.steps_per_update(self._timestep)
        self.dt = self.nstep * self._timestep
        self.status, self.detail = Status.TIMEOUT, ""
        self.iteration = 0
        self.path_length = 0.0
        self.min_clearance = math.inf
        self._previous, _ = scenario.robot.pose(self.data)
        self.goal = np.array(scenario.goal, dtype=float)
        self.mode = "field"
        self.near = math.inf
        self.guard = _guard_distance(scenario, self.dt, self.data)
        self._contacts_checked = False
        self._started = wallclock.perf_counter()

    def _monitors(self, config: RunConfig) -> None:
        self._progress = ProgressMonitor(config.stuck_window, config.stuck_progress)
        self._motion = MotionMonitor(config.stuck_window, config.stuck_motion)

    def observe(self, exact: bool = True) -> Observation:
        """Position (2,) [m], yaw [rad], goal distance [m] and clearance [m] now.

        The clearance is exact, unless not ``exact`` (nobody is shown it): then it may be a
        lower bound of it, where that bound already clears both the least clearance so far
        and the guard, and so decides the same (:meth:`careful`, the least clearance).
        """
        position, yaw = self.scenario.robot.pose(self.data)
        x, y = position.tolist()
        previous, goal = self._previous, self.goal
        # sqrt(v . v) in plain floats: np.linalg.norm's value, without its Python overhead.
        dx, dy = x - previous[0], y - previous[1]
        self.path_length += math.sqrt(dx * dx + dy * dy)
        self._previous = position
        gx, gy = goal[0] - x, goal[1] - y
        distance = math.sqrt(gx * gx + gy * gy)
        near = (self.clearance.nearest(self.data) if exact else
                self.clearance.nearest_below(self.data, max(self.min_clearance, self.guard)))
        if near < self.min_clearance:
            self.min_clearance = near
        self.near = near
        return position, yaw, distance, near

    def command(self, wheels: Sequence[float], mode: str) -> None:
        """Apply one update's wheel speeds [rad/s]; a change of ``mode`` opens a new window."""
        ctrl = self._ctrl
        ctrl[self._left], ctrl[self._right] = wheels[0], wheels[1]
        if mode != self.mode:
            # A change of strategy (an escape starting or ending) opens a new window.
            self.mode = mode
            self._monitors(self.config)
        self.iteration += 1

    def retarget(self, goal: np.ndarray) -> None:
        """Head for a new goal (2,) [m] from here on: the stuck monitors start again."""
        self.goal = np.asarray(goal, dtype=float).reshape(2).copy()
        self._monitors(self.config)

    def measured(self) -> tuple[float, float]:
        """Measured wheel speeds (left, right) [rad/s]."""
        qvel, (left, right) = self._qvel, self._wheel_dofs
        return float(qvel[left]), float(qvel[right])

    def end(self, status: Status, detail: str = "") -> bool:
        """End the run with ``status``; returns True."""
        self.status, self.detail = status, detail
        return True

    def judge(self, position: np.ndarray, distance: float) -> bool:
        """Whether the run ends after this update, before the physics steps again."""
        config, data = self.config, self.data
        if distance <= config.goal_tolerance:
            return self.end(Status.REACHED)
        # Contacts are looked for at the first update only. Every later one follows a period
        # stepped either with a contact check after each step, the last included (the
        # contacts MuJoCo still holds), or from beyond the guard, from where nothing can be
        # touched within the period (careful).
        if not self._contacts_checked:
            self._contacts_checked = True
            hit = self.touched()
            if hit is not None:
                return self.end(Status.COLLISION, f"touched {hit}")
        no_progress = self._progress.update(data.time, distance)
        stationary = self._motion.update(data.time, position[0], position[1])
        if no_progress and (self.mode == "field" or stationary):
            detail = f"no {config.stuck_progress:g} m of progress in {config.stuck_window:g} s"
            if self.mode != "field":
                detail += f" and no {config.stuck_motion:g} m of motion while in {self.mode}"
            return self.end(Status.STUCK, detail)
        if data.time >= config.time_limit:
            return self.end(Status.TIMEOUT, f"time limit {config.time_limit:g} s")
        # The last period stops at the limit, to within one physics step.
        timestep = self._timestep
        left = math.ceil((config.time_limit - data.time) / timestep - 1e-6)
        if left < self.nstep:
            self.nstep = max(1, left)
        return False

    @property
    def careful(self) -> bool:
        """Whether an obstacle is near enough that the robot might touch it this period.

        Then the period is stepped one physics step at a time with a contact check after each
        (:meth:`step_checked`); farther out no contact can begin before the next update.
        """
        return self.near < self.guard

    def step_checked(self, every: bool) -> bool:
        """Step one control period a physics step at a time; True if the robot touched.

        The same steps as :func:`step_period` (sensors on in the last only, unless ``every``),
        so the run is the same when nothing is touched.
        """
        model, data = self.scenario.model, self.data
        flags = model.opt.disableflags
        for k in range(self.nstep):
            last = k == self.nstep - 1
            model.opt.disableflags = flags if (every or last) else flags | SENSORS_OFF
            try:
                mujoco.mj_step(model, data, 1)
            finally:
                model.opt.disableflags = flags
            hit = self.touched()
            if hit is not None:
                return self.end(Status.COLLISION, f"touched {hit} at t={data.time:.3f} s, "
                                                  "between controller updates")
        return False

    def touched(self) -> str | None:
        """Name of an obstacle the robot touches now, else None."""
        return self._contacts.hit(self.data)

    def diverged(self) -> bool:
        """After stepping: whether MuJoCo warned or the state is no longer finite."""
        state = divergence(self._warnings, self._qpos, self._qvel)
        if state == WARNED:
            return self.end(Status.DIVERGED, first_warning(self.data) or "warning")
        if state == NOT_FINITE:
            return self.end(Status.DIVERGED, "non-finite state")
        return False

    def outcome(self, method: str) -> Outcome:
        """The outcome, as it stands now."""
        wall = wallclock.perf_counter() - self._started
        scenario, data = self.scenario, self.data
        position, _ = scenario.robot.pose(data)
        return Outcome(
            status=self.status.value,
            sim_time=float(data.time),
            iterations=self.iteration,
            path_length=self.path_length,
            min_clearance=None if math.isinf(self.min_clearance) else self.min_clearance,
            final_distance=float(np.linalg.norm(self.goal - position)),
            wall_time=wall,
            realtime_factor=float(data.time) / wall if wall > 0 else math.inf,
            world=scenario.name,
            method=method,
            perception=self.config.perception,
            detail=self.detail,
        )


@kernel
def all_finite(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every entry of ``a`` and of ``b`` is finite."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    for i in range(b.shape[0]):
        if not math.isfinite(b[i]):
            return False
    return True


WARNED, NOT_FINITE = -1, -2
""":func:`divergence`'s answers when the last period's physics diverged."""


@kernel
def divergence(warnings: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> int:
    """How the last physics steps ended: 0 if well.

    :data:`WARNED` if MuJoCo has warned (any of ``warnings``, ``MjData.warning.number``),
    else :data:`NOT_FINITE` if ``qpos`` or ``qvel`` holds a non-finite value.
    """
    for i in range(len(warnings)):
        if warnings[i] != 0:
            return WARNED
    if not all_finite(qpos, qvel):
        return NOT_FINITE
    return 0



SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
"""The ``disableflags`` bit that turns the sensors off for the steps nobody reads."""


GUARD_SLACK = 0.05
"""The least room [m] the guard leaves for parts of the robot beyond its footprint."""


def _guard_distance(scenario: Scenario, dt: float, data: mujoco.MjData) -> float:
    """A clearance beyond which the robot cannot touch anything within one period of ``dt`` [m].

    No point of a differential drive moves faster than a wheel at its limit, times
    ``1 + 2 r / track`` for a point ``r`` from the centre; the bound is doubled. On top, the
    room for what can touch beyond the footprint the clearance is measured from: the robot's
    parts that reach past it (:func:`~apf_mj.model.robot.reach_beyond_footprint`, in
    ``data``'s pose) and the geoms' contact margins, at least :data:`GUARD_SLACK`.
    """
    robot = scenario.robot
    beyond = reach_beyond_footprint(scenario.model, robot, data)
    margins = (float(scenario.model.geom_margin[robot.geoms].max(initial=0.0))
               + float(scenario.model.geom_margin[list(scenario.obstacle_geoms)].max(
                   initial=0.0)))
    drive = robot.drive
    fastest = drive.max_speed * (1.0 + 2.0 * (robot.radius + beyond) / drive.track_width)
    return 2.0 * fastest * dt + max(GUARD_SLACK, beyond + margins)


def step_period(model: mujoco.MjModel, data: mujoco.MjData, nstep: int, every: bool = False
                ) -> None:
    """Step one run ``nstep`` times; unless ``every``, with the sensors on in the last only."""
    if every or nstep == 1:
        mujoco.mj_step(model, data, nstep)
        return
    opt = model.opt  # looked up once: each lookup makes a new wrapper
    flags = opt.disableflags
    opt.disableflags = flags | SENSORS_OFF
    try:
        mujoco.mj_step(model, data, nstep - 1)
    finally:
        opt.disableflags = flags
    mujoco.mj_step(model, data, 1)


def advance(episodes: Sequence[Episode], every: bool = False,
            pool: ThreadPoolExecutor | None = None, workers: int = 1) -> None:
    """Advance every episode one control period.

    Unless ``every``, the sensors are off for all but the last physics step of the period, the
    only one whose readings the controller uses. ``mj_step`` releases the GIL, so with a
    ``pool`` of several ``workers`` the episodes step on separate cores.
    """
    if len(episodes) == 1:
        one = episodes[0]
        step_period(one.scenario.model, one.data, one.nstep, every)
        return
    if not episodes:
        return
    chunks = [episodes[k::workers] for k in range(min(workers, len(episodes)))]

    def step(chunk: Sequence[Episode], last: bool) -> None:
        for e in chunk:
            nstep = e.nstep if every else (1 if last else e.nstep - 1)
            mujoco.mj_step(e.scenario.model, e.data, nstep)

    def each(last: bool) -> None:
        if len(chunks) == 1 or pool is None:
            for chunk in chunks:
                step(chunk, last)
        else:
            list(pool.map(step, chunks, [last] * len(chunks)))

    if every or episodes[0].nstep == 1:
        each(last=True)
        return
    models = [e.scenario.model for e in episodes]
    flags = [m.opt.disableflags for m in models]
    for model, flag in zip(models, flags, strict=True):
        model.opt.disableflags = flag | SENSORS_OFF
    try:
        each(last=False)
    finally:
        for model, flag in zip(models, flags, strict=True):
            model.opt.disableflags = flag
    each(last=True)


class Drivers(Protocol):
    """What turns the runs' state into wheel commands at each controller update."""

    def update(self, live: Sequence[int], observed: Sequence[Observation], told: Sequence[bool]
               ) -> tuple[np.ndarray, list[str], list[tuple[Percept, Command] | None]]:
        """The commands of the runs ``live`` (indices into the episodes).

        Args:
            live: The runs still going.
            observed: Each live run's :meth:`Episode.observe`.
            told: Whether each live run has observers (the percept and command it needs).

        Returns:
            Wheel speeds (n, 2) [rad/s], each run's mode, and for each run that has observers
            its percept and command (None for the others).
        """
        ...  # pragma: no cover


class ControllerDrivers:
    """Each run's own controller and perception, one run after the other."""

    def __init__(self, episodes: Sequence[Episode], controllers: Sequence[Controller],
                 perceptions: Sequence[Perception],
                 inboxes: Sequence[Inbox | None] | None = None) -> None:
        """Drive ``episodes[i]`` with ``controllers[i]`` through ``perceptions[i]``.

        Requests in ``inboxes[i]`` (new settings, a new goal) are taken before each update.
        """
        self.episodes, self.controllers, self.perceptions = episodes, controllers, perceptions
        self.inboxes = list(inboxes) if inboxes is not None else [None] * len(episodes)

    def _take_requests(self, i: int) -> None:
        inbox = self.inboxes[i]
        requests = inbox.take() if inbox is not None else None
        if requests is None:
            return
        if requests.settings:
            self.controllers[i].retune(requests.settings)
        if requests.goal is not None:
            self.episodes[i].retarget(requests.goal)
            self.controllers[i].new_goal(requests.goal)

    def update(self, live: Sequence[int], observed: Sequence[Observation], told: Sequence[bool]
               ) -> tuple[np.ndarray, list[str], list[tuple[Percept, Command] | None]]:
        """Sense and update each live run's controller."""
        wheels = np.empty((len(live), 2))
        modes: list[str] = []
        seen: list[tuple[Percept, Command] | None] = []
        for j, i in enumerate(live):
            episode = self.episodes[i]
            self._take_requests(i)
            position, yaw = observed[j][0], observed[j][1]
            percept = self.perceptions[i].sense(episode.data)
            command = self.controllers[i].update(position, yaw, episode.goal, percept,
                                                 episode.dt)
            wheels[j] = command.wheels
            modes.append(command.mode)
            seen.append((percept, command))
        return wheels, modes, seen


def step_runs(
    episodes: Sequence[Episode],
    drivers: Drivers,
    methods: Sequence[str],
    observers: Sequence[Sequence[Observer]],
    stop: Callable[[], str | None] | None = None,
    threads: int = 1,
    on_done: Callable[[int, Outcome], None] | None = None,
) -> list[Outcome]:
    """The loop of every run: sense, command, tell the observers, judge, step the physics.

    One run or many: every live run is updated, then every run still going advances one
    control period (on ``threads`` threads), until each has ended. Observers must already have
    been told of the start.

    Args:
        episodes: The runs, each from its start.
        drivers: What commands the runs.
        methods: Each run's method name, for its outcome.
        observers: Per run, the observers told of its updates and outcome.
        stop: Asked after each update's observers; a non-empty answer (such as ``SIGTERM``)
            ends every run still going as ``interrupted`` there.
        threads: Physics threads.
        on_done: Told each run's index and outcome as it ends.

    Returns:
        The outcomes, in the order of ``episodes``. A Ctrl-C (``KeyboardInterrupt``) ends the
        runs still going as ``interrupted``, and their observers still see the end.
    """
    outcomes: list[Outcome | None] = [None] * len(episodes)
    every = episodes[0].config.sense_every_step if episodes else False

    def finish(i: int) -> None:
        outcome = episodes[i].outcome(methods[i])
        outcomes[i] = outcome
        for observer in observers[i]:
            observer.on_end(outcome)
        if on_done is not None:
            on_done(i, outcome)

    live = list(range(len(episodes)))
    pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 and len(live) > 1 else None
    try:
        while live:
            told = [bool(observers[i]) for i in live]
            observed = [episodes[i].observe(exact) for i, exact in zip(live, told, strict=True)]
            wheels, modes, seen = drivers.update(live, observed, told)
            going, reason, asked = [], None, False
            for j, i in enumerate(live):
                episode = episodes[i]
                info = None
                if told[j]:
                    percept, command = seen[j]  # type: ignore[misc]
                    info = StepInfo(episode.iteration, float(episode.data.time), *observed[j],
                                    percept, command, episode.measured(), episode.data,
                                    episode.goal)
                episode.command(wheels[j], modes[j])
                for observer in observers[i]:
                    observer.on_step(info)  # type: ignore[arg-type]
                if not asked:
                    reason, asked = (stop() if stop is not None else None), True
                if reason:
                    episode.end(Status.INTERRUPTED, reason)
                    finish(i)
                elif episode.judge(observed[j][0], observed[j][2]):
                    finish(i)
                else:
                    going.append(i)
            careful = [i for i in going if episodes[i].careful]
            advance([episodes[i] for i in going if not episodes[i].careful], every, pool,
                    threads)
            touched = {i for i in careful if episodes[i].step_checked(every)}
            live = []
            for i in going:
                if i in touched or episodes[i].diverged():
                    finish(i)
                else:
                    live.append(i)
    except KeyboardInterrupt as exc:
        for i, outcome in enumerate(outcomes):
            if outcome is None:
                episodes[i].end(Status.INTERRUPTED, str(exc) or "SIGINT")
                finish(i)
    finally:
        if pool is not None:
            pool.shutdown()
    return outcomes  # type: ignore[return-value]


def run(
    scenario: Scenario,
    controller: Controller,
    config: RunConfig = RunConfig(),
    observers: Sequence[Observer] = (),
    stop: Callable[[], str | None] | None = None,
    perception: Perception | None = None,
    inbox: Inbox | None = None,
) -> Outcome:
    """Drive the robot until it reaches the goal or another end.

    Args:
        scenario: The compiled world with the robot at its start.
        controller: The controller; it is reset first.
        config: Control period and ending conditions.
        observers: Told of the start, every update and the outcome.
        stop: Asked after every update; a non-empty answer (such as ``SIGTERM``) ends the run
            as ``interrupted`` there, so every observer has seen whole updates only.
        perception: What senses the obstacles; the one ``config.perception`` names if not
            given.
        inbox: Requests from a live viewer (new settings, a new goal), taken before each
            update.

    Returns:
        The outcome. ``stop`` or a Ctrl-C (``KeyboardInterrupt``) ends the run as
        ``interrupted``, and the observers still see the end.
    """
    jit.warm(controller.method)  # the kernels' loading is start-up, not the run's own time
    episode = Episode(scenario, config)
    if perception is None:
        perception = make_perception(scenario, config, episode.clearance, controller.reach)
    controller.reset()
    for observer in observers:
        observer.on_start(scenario, controller, config)
    drivers = ControllerDrivers([episode], [controller], [perception], [inbox])
    outcome = step_runs([episode], drivers, [controller.method], [list(observers)], stop)[0]
    jit.remember(controller.method)
    return outcome
