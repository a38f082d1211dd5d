"""One run's bookkeeping: its data, path, clearance, monitors, and when it ends.

Reached, stuck, timeout, collision and divergence are judged here, once, for every run the loop
steps (:class:`Episode`).
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from apf_mj.model.robot import base_pose
from apf_mj.model.world import ObstacleContacts, Scenario
from apf_mj.nav.jit import bound, kernel
from apf_mj.nav.noise import NoiseParams
from apf_mj.nav.progress import MotionMonitor, ProgressMonitor, motion_step, progress_step
from apf_mj.sim import stepping
from apf_mj.sim.config import RunConfig
from apf_mj.sim.moving import MovingWorld
from apf_mj.sim.outcome import Outcome, Status
from apf_mj.sim.scan_noise import ScanNoise
from apf_mj.sim.sensing import Clearance, ObstacleBounds, guard_distance, lower_bounds
from apf_mj.sim.stepping import NOT_FINITE, WARNED, divergence, first_warning

Observation = tuple[np.ndarray, float, float, float]
"""What a run's bookkeeping sees at an update: position (2,) [m], yaw [rad], goal distance [m]
and clearance [m] (:meth:`Episode.observe`)."""


class Episode:
    """One run's bookkeeping: its data, path, clearance, monitors, and when it ends.

    The single-run loop (:func:`run`) and the batched one (:mod:`apf_mj.sim.batch`) share it, so a
    run ends the same way in both.
    """

    def __init__(self, scenario: Scenario, config: RunConfig,
                 noise: NoiseParams | None = None, data: mujoco.MjData | None = None) -> None:
        """Start ``scenario`` from its initial state, with ``noise`` (if any) on its scan.

        ``data`` is the state to keep the books of, where several robots share one
        (:mod:`apf_mj.sim.fleet`); a fresh one of ``scenario`` if not given.
        """
        self.scenario, self.config = scenario, config
        self.data = scenario.make_data() if data is None else data
        self._noise = None
        if noise is not None and not noise.exact:
            self._noise = ScanNoise(scenario.model, scenario.robot, noise)
            self._noise.apply(self.data)
        self.clearance = Clearance(scenario)
        self._contacts = ObstacleContacts(scenario.model, scenario.robot, scenario.obstacles,
                                          scenario.movers)
        self.moving: MovingWorld | None = None
        """The movers, in a world that has them (:mod:`apf_mj.sim.moving`)."""
        self.at_fault: bool | None = None
        self.robot_gap: float | None = None
        """The least gap to another robot sharing the state so far [m] (kept by
        :class:`~apf_mj.sim.fleet.SharedPhysics`); None for a robot alone."""
        self._mover_index = 0
        if scenario.movers and data is None:
            self.moving = MovingWorld(scenario, self.data)
            self.advance = self._advance_moving  # type: ignore[method-assign]
        # Views of the live state, made once: they show every later step.
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._warnings = self.data.warning.number
        self._ctrl = self.data.ctrl
        self._model = scenario.model
        self._opt = scenario.model.opt  # looked up once: each lookup makes a new wrapper
        self._left, self._right = scenario.robot.actuators
        self._wheel_dofs = int(scenario.robot.wheel_dofs[0]), int(scenario.robot.wheel_dofs[1])
        self._wheel_radius = scenario.robot.drive.wheel_radius
        self._period_start = (0.0, 0.0)  # the wheels' speeds as this period began [rad/s]
        self._period_time = 0.0  # the time as this period began [s]
        self._progress = ProgressMonitor(config.stuck_window, config.stuck_progress)
        self._motion = MotionMonitor(config.stuck_window, config.stuck_motion)
        self._timestep = scenario.model.opt.timestep
        self.nstep = config.steps_per_update(self._timestep)
        self.dt = self.nstep * self._timestep
        self.status, self.detail = Status.TIMEOUT, ""
        self.iteration = 0
        self.min_clearance = math.inf
        start, _ = scenario.robot.pose(self.data)
        # The path so far: its length [m] and where the robot was at the last update [m].
        self._track = np.array([0.0, start[0], start[1]])
        self._qpos_adr = scenario.robot.qpos_adr
        self._centre = self.data.geom_xpos[scenario.robot.footprint]
        self._lower = np.empty(len(scenario.obstacle_geoms))
        self.goal = np.array(scenario.goal, dtype=float)
        self.mode = "field"
        self.field = True
        """Whether the mode is ``field`` (:func:`verdict` takes it)."""
        # The last observation (observed): position [m], yaw [rad], goal distance [m] and
        # clearance [m], exact or a lower bound that decides the same.
        self.x, self.y = float(start[0]), float(start[1])
        self.yaw = self.distance = 0.0
        self.near = math.inf
        self.guard = guard_distance(scenario, self.dt, self.data)
        # Clearances from here up decide nothing (observed): the guard or the least clearance
        # so far, whichever is larger.
        self._past = math.inf
        self._contacts_checked = False
        self._pose_arguments()
        self._ends = Ends(*(float(value) for value in (
            config.goal_tolerance, config.time_limit, config.stuck_window,
            config.stuck_progress, config.stuck_motion, self._timestep)))
        self.judge_arguments = (self._ends, self._progress.state, self._motion.state)
        """The first arguments of :func:`verdict` for this run: its ends and monitors."""
        # The verdict's numbers at the last observation and the next period's steps; None
        # once used, or when the monitors started again since (judge works them out then).
        self._found: int | None = None
        self._next = self.nstep
        # The per-update kernels, bound to the types of the arguments they are given.
        self._observation = bound(observation, self.pose_arguments, self.judge_arguments, 0.0,
                                  True, self.nstep)
        self._verdict = bound(verdict, *self.judge_arguments, 0.0, 0.0, 0.0, 0.0, True,
                              self.nstep)
        self._physics = (self._warnings, self._qpos, self._qvel)
        self._divergence = bound(divergence, *self._physics)
        self._started = wallclock.perf_counter()

    @property
    def path_length(self) -> float:
        """Length of the path so far [m], measured between updates."""
        return float(self._track[0])

    def _pose_arguments(self) -> None:
        """:attr:`pose_arguments`, made again when the goal changes."""
        self.pose_arguments = (self._qpos, self._qpos_adr, self.goal, self._track,
                               self._centre, self.clearance.shapes, self.clearance.reach,
                               self._lower)
        """The arguments of :func:`track_pose` for this run: views of its live state."""

    def _monitors(self) -> None:
        """Start the stuck monitors again; the judge works out its numbers anew."""
        self._progress.reset()
        self._motion.reset()
        self._found = None

    def observe(self, exact: bool = True) -> Observation:
        """Position (2,) [m], yaw [rad], goal distance [m] and clearance [m] now.

        The clearance is exact, unless not ``exact`` (nobody is shown it): then it may be a
        lower bound of it, where that bound already clears both the least clearance so far
        and the guard, and so decides the same (:meth:`careful`, the least clearance).
        """
        x, y, yaw, distance, bound, found, nstep = self._observation(
            self.pose_arguments, self.judge_arguments, self.data.time, self.field, self.nstep)
        self.observed(x, y, yaw, distance, bound, found, nstep, exact)
        return np.array([x, y]), yaw, distance, self.near

    def observed(self, x: float, y: float, yaw: float, distance: float, bound: float,
                 found: int, nstep: int, exact: bool = True) -> None:
        """:meth:`observe`, where :func:`observation` was called as it calls it.

        ``x``, ``y`` [m], ``yaw`` [rad], ``distance`` [m], ``bound`` [m], ``found`` and
        ``nstep`` are its answers; a kernel that takes the observation for more
        (:func:`~apf_mj.sim.field_drivers.scan_update`) calls it within. The observation is
        kept in :attr:`x`, :attr:`y`, :attr:`yaw`, :attr:`distance` and :attr:`near` (the
        clearance [m]) for the update's observers, the verdict's numbers for its judge.
        """
        if exact or bound < self._past:
            near = self.clearance.nearest_from_bounds(self.data, self._lower, bound)
            if near < self.min_clearance:
                self.min_clearance = near
                self._past = max(near, self.guard)
        else:  # the bound clears the least clearance and the guard: it decides the same
            near = bound
        self.x, self.y, self.yaw, self.distance, self.near = x, y, yaw, distance, near
        self._found, self._next = found, nstep

    @property
    def position(self) -> np.ndarray:
        """The last observation's position (2,) [m], in an array of its own."""
        return np.array([self.x, self.y])

    def command(self, wheels: Sequence[float], mode: str) -> None:
        """Apply one update's wheel speeds (left, right) [rad/s]; a new ``mode`` opens a window."""
        ctrl = self._ctrl
        ctrl[self._left], ctrl[self._right] = wheels
        self._period_start = self.measured()  # for end(): did the robot stand this period?
        self._period_time = float(self.data.time)  # for outcome(), if the physics diverges
        if mode != self.mode:
            # A change of strategy (an escape starting or ending) opens a new window.
            self.mode, self.field = mode, mode == "field"
            self._monitors()
        self.iteration += 1

    def retarget(self, goal: np.ndarray) -> None:
        """Head for a new goal (2,) [m] from here on: the stuck monitors start again."""
        self.goal = np.asarray(goal, dtype=float).reshape(2).copy()
        self._pose_arguments()
        self._monitors()

    def measured(self) -> tuple[float, float]:
        """Measured wheel speeds (left, right) [rad/s]."""
        qvel, (left, right) = self._qvel, self._wheel_dofs
        return float(qvel[left]), float(qvel[right])

    def _rim(self, *wheels: float) -> float:
        """The fastest of ``wheels`` [rad/s] at the wheels' rim [m/s]."""
        return max(map(abs, wheels)) * self._wheel_radius

    def end(self, status: Status, detail: str = "") -> bool:
        """End the run with ``status``; returns True.

        A collision is the robot's fault (:attr:`at_fault`) unless its wheels turned slower
        than :data:`STOPPED` then, or at the start of its period with a command to stand: a
        mover's shove spins a standing robot's wheels within the period.
        """
        self.status, self.detail = status, detail
        if status == Status.COLLISION:
            ctrl = self._ctrl  # still the period's command
            stood = self._rim(*self._period_start, ctrl[self._left], ctrl[self._right]) < STOPPED
            self.at_fault = self._rim(*self.measured()) >= STOPPED and not stood
            if not self.at_fault:
                self.detail += " while standing still"
        return True

    def explain(self, reason: str) -> None:
        """Add the controller's ``reason`` for the mode it ended in to the detail, if any."""
        if reason:
            self.detail += f" ({reason})"

    def judge(self) -> bool:
        """Whether the run ends after this update's observation, before the physics steps.

        The numbers are :func:`verdict`'s at the observation (:meth:`observed`), or, where the
        monitors started again since (a new mode, a new goal), its numbers now, on the
        observation's distance and position.
        """
        found = self._found
        if found is None:
            found, self.nstep = self._verdict(*self.judge_arguments, self.data.time,
                                              self.distance, self.x, self.y, self.field,
                                              self.nstep)
        else:
            self._found, self.nstep = None, self._next
        if found == GOING and self._contacts_checked:
            return False
        if found == REACHED:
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
        config = self.config
        if found == STUCK:
            detail = f"no {config.stuck_progress:g} m of progress in {config.stuck_window:g} s"
            if self.mode != "field":
                detail += f" and no {config.stuck_motion:g} m of motion while in {self.mode}"
            return self.end(Status.STUCK, detail)
        if found == TIMEOUT:
            return self.end(Status.TIMEOUT, f"time limit {config.time_limit:g} s")
        return False

    @property
    def careful(self) -> bool:
        """Whether an obstacle is near enough that the robot might touch it this period.

        Then the period is stepped one physics step at a time with a contact check after each
        (:meth:`step_checked`); farther out no contact can begin before the next update.
        """
        return self.near < self.guard

    def advance(self, every: bool = False) -> bool:
        """Step one control period and check the physics; True if the run ended in it.

        Near an obstacle (:attr:`careful`) a step at a time with a contact check after each
        (:meth:`step_checked`), else in one call (:func:`~apf_mj.sim.stepping.step_period`);
        then whether the physics diverged (:meth:`diverged`). Sensors as
        :func:`~apf_mj.sim.stepping.step_period` has them, ``every`` as it takes it.
        """
        if self.near >= self.guard:  # not careful
            stepping.step_period(self._model, self.data, self.nstep, every, self._opt)
        elif self.step_checked(every):
            return True
        return self._settled()

    def _advance_moving(self, every: bool = False) -> bool:
        """:meth:`advance` in a world with movers: they move to the period's start first.

        They stand for the period; one nearer than the guard makes it careful too.
        """
        moving = self.moving
        assert moving is not None
        least = moving.period(np.array([[self.x, self.y]]), self.data.time,
                              self.nstep * self._timestep)[0]
        if self.near >= self.guard and least >= self.guard:
            stepping.step_period(self._model, self.data, self.nstep, every, self._opt)
        elif self.step_checked(every):
            return True
        return self._settled()

    def among(self, moving: MovingWorld, index: int) -> None:
        """Keep the books of robot ``index`` of ``moving``'s, in a state several robots share.

        Whoever steps the shared state moves the movers (:class:`~apf_mj.sim.fleet.SharedPhysics`);
        the outcome takes this robot's measures.
        """
        self.moving, self._mover_index = moving, index

    def mover_measures(self) -> dict[str, float | None]:
        """The social measures so far (:meth:`MovingWorld.measures`); none in a static world."""
        return self.moving.measures(self._mover_index) if self.moving is not None else {}

    def count_as_obstacles(self, geoms: Sequence[int], name: str) -> None:
        """Count a touch of ``geoms`` (another robot's, named ``name``) as a collision."""
        self._contacts.add(geoms, name)

    def settled(self) -> bool:
        """After a period stepped by someone else: :meth:`_settled`; True if the run ended."""
        return self._settled()

    def _settled(self) -> bool:
        """After a period's steps: the noise on the scan, then whether the physics diverged."""
        if self._noise is not None:
            self._noise.apply(self.data)
        return self._divergence(*self._physics) != 0 and self.diverged()

    def step_checked(self, every: bool) -> bool:
        """Step one control period a physics step at a time; True if the robot touched.

        The same steps as :func:`step_period` (sensors on in the last only, unless ``every``),
        so the run is the same when nothing is touched.
        """
        for _ in stepping.single_steps(self._model, self.data, self.nstep, every, self._opt):
            if self.ended_by_touch():
                return True
        return False

    def ended_by_touch(self) -> bool:
        """After a physics step between updates: end the run as a collision if it touches."""
        hit = self.touched()
        if hit is None:
            return False
        return self.end(Status.COLLISION, f"touched {hit} at t={self.data.time:.3f} s, "
                                          "between controller updates")

    def touched(self) -> str | None:
        """Name of an obstacle the robot touches now, else None."""
        return self._contacts.hit(self.data)

    def diverged(self) -> bool:
        """After stepping: whether MuJoCo warned or the state is no longer finite."""
        state = self._divergence(*self._physics)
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
        time = float(data.time)
        if self.status == Status.DIVERGED and time < self._period_time:
            # MuJoCo reset a state it warned of: the last update's time and pose stand.
            time, position = self._period_time, self.position
        measures = self.mover_measures()
        # The other robots sharing the state are movers to this one too.
        gaps = [g for g in (measures.get("min_mover_distance"), self.robot_gap) if g is not None]
        return Outcome(
            status=self.status.value,
            sim_time=time,
            iterations=self.iteration,
            path_length=self.path_length,
            min_clearance=None if math.isinf(self.min_clearance) else self.min_clearance,
            final_distance=float(np.linalg.norm(self.goal - position)),
            wall_time=wall,
            realtime_factor=time / wall if wall > 0 else math.inf,
            world=scenario.name,
            method=method,
            perception=self.config.perception,
            detail=self.detail,
            world_file=str(scenario.world_path),
            robot_file=str(scenario.robot_path),
            start=(float(scenario.start.x), float(scenario.start.y), float(scenario.start.yaw)),
            goal=(float(scenario.goal[0]), float(scenario.goal[1])),
            at_fault=self.at_fault,
            min_mover_distance=min(gaps) if gaps else None,
            min_person_distance=measures.get("min_person_distance"),
            time_near_person=measures.get("time_near_person"),
        )


class Ends(NamedTuple):
    """When a run ends, as :func:`verdict` takes it.

    Attributes:
        goal_tolerance: Distance to the goal that counts as reached [m].
        time_limit: Simulated time after which the run is a timeout [s].
        stuck_window: Time without progress after which the run is stuck [s].
        stuck_progress: Improvement of the best goal distance that counts as progress [m].
        stuck_motion: Motion that keeps a run in a mode other than ``field`` going [m].
        timestep: The physics step [s].
    """

    goal_tolerance: float
    time_limit: float
    stuck_window: float
    stuck_progress: float
    stuck_motion: float
    timestep: float


GOING, REACHED, STUCK, TIMEOUT = 0, 1, 2, 3
""":func:`verdict`'s answers."""


@kernel
def verdict(ends: Ends, progress: np.ndarray, motion: np.ndarray, time: float, distance: float,
            x: float, y: float, field: bool, nstep: int) -> tuple[int, int]:
    """Whether a run ends at this update, by its numbers, and its next period's steps.

    :data:`REACHED` within the goal's tolerance; else, with the monitors' states updated
    (``progress`` and ``motion``, :func:`~apf_mj.nav.progress.progress_step` and
    :func:`~apf_mj.nav.progress.motion_step`, at ``time`` [s], ``distance`` [m] and the
    position ``x``, ``y`` [m]), :data:`STUCK` when no progress was made for the window (and,
    unless in the ``field`` mode, the robot stayed put); else :data:`TIMEOUT` at the time
    limit; else :data:`GOING`. The period of ``nstep`` physics steps is cut short so that the
    last one stops at the limit, to within one step.
    """
    if distance <= ends.goal_tolerance:
        return REACHED, nstep
    no_progress = progress_step(progress, time, distance, ends.stuck_window,
                                ends.stuck_progress)
    stationary = motion_step(motion, time, x, y, ends.stuck_window, ends.stuck_motion)
    if no_progress and (field or stationary):
        return STUCK, nstep
    if time >= ends.time_limit:
        return TIMEOUT, nstep
    left = (ends.time_limit - time) / ends.timestep - 1e-6  # steps to the limit, and a bit
    if left <= nstep - 1:  # fewer whole steps than the period's (and no integer overflows)
        nstep = max(1, math.ceil(left))
    return GOING, nstep


@kernel
def track_pose(qpos: np.ndarray, adr: int, goal: np.ndarray, track: np.ndarray,
               centre: np.ndarray, shapes: ObstacleBounds, reach: float, lower: np.ndarray
               ) -> tuple[float, float, float, float, float]:
    """An update's pose (x, y [m], yaw [rad]) and goal distance [m], the path, the bounds.

    The pose is that of the free joint at ``adr`` in ``qpos``
    (:func:`~apf_mj.model.robot.base_pose`). ``track`` (3,) holds the path's length [m] and the
    last update's position [m]; the step from there is added and the position kept. The
    obstacles' lower bounds from the footprint's ``centre`` (3,) [m] go into ``lower``
    (:func:`~apf_mj.sim.sensing.lower_bounds`), and the least of them is returned last [m],
    ``inf`` when there are no obstacles.
    """
    x, y, yaw = base_pose(qpos, adr)
    dx, dy = x - track[1], y - track[2]
    track[0] += math.sqrt(dx * dx + dy * dy)
    track[1], track[2] = x, y
    gx, gy = goal[0] - x, goal[1] - y
    least = lower_bounds(centre, shapes.pos, shapes.rot, shapes.box_centre, shapes.box_half,
                         shapes.rbound, shapes.cylinder, reach, lower)
    return x, y, yaw, math.sqrt(gx * gx + gy * gy), lower[least] if least >= 0 else math.inf


@kernel
def observation(pose: tuple, judging: tuple, time: float, field: bool, nstep: int
                ) -> tuple[float, float, float, float, float, int, int]:
    """An update's observation and the verdict's numbers on it.

    :func:`track_pose` on ``pose`` (:attr:`Episode.pose_arguments`), then :func:`verdict` on
    ``judging`` (:attr:`Episode.judge_arguments`) at ``time`` [s], for the mode (``field``)
    and the period's ``nstep`` steps as they stand. Returns ``track_pose``'s answers and
    then ``verdict``'s.
    """
    x, y, yaw, distance, bound = track_pose(*pose)
    ends, progress, motion = judging
    found, steps = verdict(ends, progress, motion, time, distance, x, y, field, nstep)
    return x, y, yaw, distance, bound, found, steps


STOPPED = 0.02
"""Wheel rim speed below which the robot stands still, not at fault in a collision [m/s]."""
