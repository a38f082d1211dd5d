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
from itertools import compress
from typing import NamedTuple, Protocol

import mujoco
import numpy as np

from apf_mj.errors import ParameterError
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
from apf_mj.sim.stepping import OwnPhysics, Physics


class StepInfo(NamedTuple):
    """One controller update, as observers see it.

    Attributes:
        iteration: Number of the update, from 0.
        time: Simulated time [s].
        position: Robot centre (2,) [m].
        yaw: Robot heading [rad].
        goal_distance: Distance to the goal [m].
        clearance: Exact distance from the footprint to the nearest obstacle [m].
        percept: What perception found. Its arrays, as ``command``'s, may be buffers the
            next update overwrites: valid only during the call, so copy what you keep.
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


def check_config(config: object) -> RunConfig:
    """``config``, or the default :class:`RunConfig` for None.

    Raises:
        ParameterError: It is neither.
    """
    if config is None:
        return RunConfig()
    if not isinstance(config, RunConfig):
        raise ParameterError(f"config must be a RunConfig or None, not "
                             f"{type(config).__name__}")
    return config


def check_observers(observers: object) -> list[Observer]:
    """``observers`` as a list, each with ``on_start``, ``on_step`` and ``on_end``.

    Raises:
        ParameterError: It is no sequence, or one of it lacks one of them.
    """
    if isinstance(observers, (str, bytes)) or not isinstance(observers, Sequence):
        raise ParameterError(f"observers must be a sequence of observers, not "
                             f"{type(observers).__name__}")
    for observer in observers:
        missing = [m for m in ("on_start", "on_step", "on_end")
                   if not callable(getattr(observer, m, None))]
        if missing:
            raise ParameterError(f"observer {observer!r} has no {', '.join(missing)}: an "
                                 "observer has on_start, on_step and on_end")
    return list(observers)


def _check_run(scenario: object, controller: object, stop: object) -> None:
    """Refuse what :func:`run` cannot use as its scenario, controller or ``stop``.

    Raises:
        ParameterError: A scenario that is no :class:`Scenario` (a world's name: use
            :func:`apf_mj.scenario`), a controller with no ``method``, ``reset`` and
            ``update`` (a method's name), or a ``stop`` that cannot be called.
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError(f"scenario must be a Scenario (apf_mj.scenario or "
                             f"apf_mj.load_scenario make one), not {type(scenario).__name__}")
    if not all(hasattr(controller, a) for a in ("method", "reset", "update")):
        # Duck-typed: a stand-in that times a controller's updates (``perf``) is one too.
        raise ParameterError(f"controller must be a Controller (apf_mj.nav.methods."
                             f"controller_for makes one), not {type(controller).__name__}")
    if stop is not None and not callable(stop):
        raise ParameterError(f"stop must be a function of no arguments or None, not "
                             f"{type(stop).__name__}")


def make_perception(scenario: Scenario, config: RunConfig, clearance: Clearance,
                    reach: float) -> Perception:
    """The perception ``config`` asks for."""
    if config.perception == "oracle":
        return OraclePerception(clearance, reach)
    return RangefinderPerception(scenario.robot)


Wheels = np.ndarray | Sequence[Sequence[float]]
"""For each run of an update, its wheel speeds (left, right) [rad/s]: (n, 2) or n pairs."""

Seen = Sequence[tuple[Percept, Command] | None]
"""For each run of an update, its percept and command if it has observers, else None."""


class Drivers(Protocol):
    """What turns the runs' state into wheel commands at each controller update."""

    def update(self, live: Sequence[int], told: Sequence[bool]
               ) -> tuple[Wheels, Sequence[str], Seen]:
        """Observe the runs ``live`` (indices into the episodes) and work out their commands.

        Each live run is observed through its episode first (:meth:`Episode.observe`, or
        :meth:`Episode.observed` with the answers of its kernel), its clearance exact where
        ``told``.

        Args:
            live: The runs still going.
            told: Whether each live run has observers (the percept and command it needs).

        Returns:
            Each run's wheel speeds (left, right) [rad/s] (an (n, 2) array will do), its mode,
            and for each run that has observers its percept and command (None for the others).
        """
        ...  # pragma: no cover

    def reason(self, i: int) -> str:
        """Why run ``i``'s controller is in the mode its run is in, '' if it does not say.

        The end of a ``stuck`` run names it (``4 recoveries at this place``).
        """
        ...  # pragma: no cover


class EpisodeDrivers:
    """Drivers that observe each run through its own :meth:`Episode.observe`."""

    episodes: Sequence[Episode]

    def reason(self, i: int) -> str:
        """Nothing: the mode of a field controller's run is ``field``, the field's."""
        return ""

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

    def reason(self, i: int) -> str:
        """The controller's reason, where its mode is its run's (see :class:`Drivers`)."""
        controller = self.controllers[i]
        return controller.reason if controller.mode == self.episodes[i].mode else ""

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

    def update(self, live: Sequence[int], told: Sequence[bool]
               ) -> tuple[np.ndarray, list[str], list[tuple[Percept, Command] | None]]:
        """Observe, sense and update each live run's controller."""
        wheels = np.empty((len(live), 2))
        modes: list[str] = []
        seen: list[tuple[Percept, Command] | None] = []
        for j, i in enumerate(live):
            episode = self.episodes[i]
            position, yaw, _, _ = episode.observe(told[j])
            self._take_requests(i)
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
    physics: Physics | None = None,
) -> list[Outcome]:
    """The loop of every run: sense, command, tell the observers, judge, step the physics.

    One run or many: every live run is updated, and once every run is judged, the runs still
    going advance one control period together, until each has ended. Observers must already
    have been told of the start.

    Args:
        episodes: The runs, each from its start.
        drivers: What commands the runs.
        methods: Each run's method name, for its outcome.
        observers: Per run, the observers told of its updates and outcome.
        stop: Asked after each update's observers; a non-empty answer (such as ``SIGTERM``)
            ends every run still going as ``interrupted`` there.
        threads: Physics threads, for runs of their own physics each.
        on_done: Told each run's index and outcome as it ends.
        physics: What advances the runs: each its own physics (:class:`OwnPhysics`, on
            ``threads`` threads) unless given, such as one physics state that several robots
            share.

    Returns:
        The outcomes, in the order of ``episodes``. A Ctrl-C (``KeyboardInterrupt``) ends the
        runs still going as ``interrupted``, and their observers still see the end.
    """
    outcomes: list[Outcome | None] = [None] * len(episodes)
    every = episodes[0].config.sense_every_step if episodes else False

    def finish(i: int) -> None:
        if episodes[i].status == Status.STUCK:
            episodes[i].explain(drivers.reason(i))
        outcome = episodes[i].outcome(methods[i])
        outcomes[i] = outcome
        for observer in observers[i]:
            observer.on_end(outcome)
        if on_done is not None:
            on_done(i, outcome)

    live = list(range(len(episodes)))
    if physics is None:
        physics = OwnPhysics(episodes, every, threads)
    told = [bool(observers[i]) for i in live]
    reason = None
    try:
        while live:
            wheels, modes, seen = drivers.update(live, told)
            going = []
            for j, i in enumerate(live):
                episode = episodes[i]
                episode.command(wheels[j], modes[j])
                if told[j]:
                    info = _step_info(episode, seen[j])  # type: ignore[arg-type]
                    for observer in observers[i]:
                        observer.on_step(info)
                if j == 0 and stop is not None:
                    reason = stop()
                if reason:
                    episode.end(Status.INTERRUPTED, reason)
                    finish(i)
                elif episode.judge():
                    finish(i)  # ended at its update
                else:
                    going.append(i)
            ended = physics.advance(going) if going else []
            if any(ended):  # ended in the period
                for i in compress(going, ended):
                    finish(i)
                going = [i for i, end in zip(going, ended, strict=True) if not end]
            if len(going) != len(live):
                told = [bool(observers[i]) for i in going]
            live = going
    except KeyboardInterrupt as exc:
        for i, outcome in enumerate(outcomes):
            if outcome is None:
                episodes[i].end(Status.INTERRUPTED, str(exc) or "SIGINT")
                finish(i)
    finally:
        physics.close()
    return outcomes  # type: ignore[return-value]


def _step_info(episode: Episode, seen: tuple[Percept, Command]) -> StepInfo:
    """The update's :class:`StepInfo`, after :meth:`Episode.command`, for its observers."""
    percept, command = seen
    return StepInfo(episode.iteration - 1, float(episode.data.time), episode.position,
                    episode.yaw, episode.distance, episode.near, percept, command,
                    episode.measured(), episode.data, episode.goal)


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

    Raises:
        ParameterError: An argument of the wrong kind (a world's name for ``scenario``, a
            method's name for ``controller``), before anything runs; ``config`` None is the
            default :class:`RunConfig`.
    """
    from apf_mj.nav.policy import PolicyController, kernels_label

    _check_run(scenario, controller, stop)
    config = check_config(config)
    observers = check_observers(observers)
    label = kernels_label(controller.method)
    jit.warm(label)  # the kernels' loading is start-up, not the run's own time
    episode = Episode(scenario, config, controller.scan_noise)
    if perception is None:
        perception = make_perception(scenario, config, episode.clearance, controller.reach)
    controller.reset()
    for observer in observers:
        observer.on_start(scenario, controller, config)
    drivers: Drivers
    if isinstance(controller, PolicyController):
        from apf_mj.sim.policy_drivers import PolicyDrivers

        drivers = PolicyDrivers([episode], [controller], [perception], [inbox])
    elif inbox is None and FieldDrivers.fits(controller, perception, scenario.robot):
        drivers = FieldDrivers(episode, controller, perception)  # type: ignore[arg-type]
    else:
        drivers = ControllerDrivers([episode], [controller], [perception], [inbox])
    try:
        outcome = step_runs([episode], drivers, [controller.method], [list(observers)],
                            stop)[0]
    finally:
        # Also when the run fails (a policy that raises at its first action): what compiled
        # is recorded, so the next run loads it and does not announce the compile again.
        jit.remember(label)
    return outcome
