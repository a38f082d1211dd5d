"""The closed loop: physics, sensing, control, and when a run ends.

Every control period the loop reads the sensors, asks for wheel speeds, writes them to the
actuators and advances the physics by the period's steps in one ``mj_step`` call. Observers see
every update and the outcome; the loop does not know what they do with them.

There is one loop, :func:`step_runs`, for one run or many: :func:`run` steps one run with its
controller; :func:`apf_mj.sim.batch.run_batch` steps many with one vectorised controller. Both
end runs, stop on request and tell observers in the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple, Protocol

import mujoco
import numpy as np

from apf_mj.model.world import Scenario
from apf_mj.nav import jit
from apf_mj.nav.controller import Command, Controller
from apf_mj.nav.perception import Percept
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode, Observation
from apf_mj.sim.field_drivers import FieldDrivers
from apf_mj.sim.inbox import Inbox
from apf_mj.sim.outcome import Outcome, Status
from apf_mj.sim.sensing import Clearance, OraclePerception, Perception, RangefinderPerception
from apf_mj.sim.stepping import advance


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


class Drivers(Protocol):
    """What turns the runs' state into wheel commands at each controller update.

    The loop asks for each update's observations (:meth:`observe`) and then for its commands
    (:meth:`update`). Drivers that compute both in one kernel call do so in :meth:`observe`.
    """

    def observe(self, live: Sequence[int], told: Sequence[bool]) -> list[Observation]:
        """Each live run's :meth:`Episode.observe`, its clearance exact where ``told``."""
        ...  # pragma: no cover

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


class EpisodeDrivers:
    """Drivers that observe each run through its own :meth:`Episode.observe`."""

    episodes: Sequence[Episode]

    def observe(self, live: Sequence[int], told: Sequence[bool]) -> list[Observation]:
        """Each live run's :meth:`Episode.observe`, its clearance exact where ``told``."""
        episodes = self.episodes
        return [episodes[i].observe(exact) for i, exact in zip(live, told, strict=True)]


class ControllerDrivers(EpisodeDrivers):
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
    told = [bool(observers[i]) for i in live]
    try:
        while live:
            observed = drivers.observe(live, told)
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
            # Near an obstacle, a period is stepped a step at a time, with a contact check.
            careful = [episodes[i].careful for i in going]
            advance([episodes[i] for i, near in zip(going, careful, strict=True) if not near],
                    every, pool, threads)
            still = []
            for i, near in zip(going, careful, strict=True):
                episode = episodes[i]
                if (near and episode.step_checked(every)) or episode.diverged():
                    finish(i)
                else:
                    still.append(i)
            if len(still) != len(live):
                told = [bool(observers[i]) for i in still]
            live = still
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
    drivers: Drivers
    if inbox is None and FieldDrivers.fits(controller, perception, scenario.robot):
        drivers = FieldDrivers(episode, controller, perception)  # type: ignore[arg-type]
    else:
        drivers = ControllerDrivers([episode], [controller], [perception], [inbox])
    outcome = step_runs([episode], drivers, [controller.method], [list(observers)], stop)[0]
    jit.remember(controller.method)
    return outcome
