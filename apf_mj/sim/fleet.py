"""The closed loop of several robots in one world: one physics state, one step for all.

Every control period each robot still going is observed through its own
:class:`~apf_mj.sim.episode.Episode` (all of them keep the books of the one shared
``MjData``), senses through its own rangefinders and is commanded by its own controller;
then the physics advances the period in one ``mj_step(m, d, nstep)`` for everyone. Near an
obstacle or another robot (within the sum of their guards) the period is stepped a step at
a time with a contact check after each, as a single run's is.

Each robot ends on its own, as a single run does (reached, collision, stuck, timeout); a
robot that has ended stands still, wheels at zero, and stays in the world as an obstacle for
the others. A collision between two robots ends both, each ``at_fault`` unless it stood
still then. The run ends when every robot has.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from apf_mj.model.fleet import Fleet
from apf_mj.model.world import Scenario
from apf_mj.nav import jit
from apf_mj.nav.controller import Controller
from apf_mj.nav.noise import NoiseParams
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.loop import ControllerDrivers, Observer, StepInfo, make_perception, step_runs
from apf_mj.sim.moving import MovingWorld
from apf_mj.sim.outcome import Outcome, Status
from apf_mj.sim.stepping import single_steps, step_period


@dataclass(frozen=True)
class FleetOutcome:
    """How a multi-robot run went: each robot's outcome and the run's summary.

    Each robot's :class:`~apf_mj.sim.outcome.Outcome` is its own, as a single run's is;
    its ``min_mover_distance`` is the least distance between its footprint's circle and
    another robot's [m] (the other robots are the movers it meets).

    Attributes:
        world: The world's name.
        names: The robots' names.
        outcomes: Each robot's outcome, in the order of ``names``.
    """

    world: str
    names: tuple[str, ...]
    outcomes: tuple[Outcome, ...]

    @property
    def all_reached(self) -> bool:
        """Whether every robot reached its goal."""
        return all(o.reached for o in self.outcomes)

    @property
    def collisions(self) -> int:
        """How many robots ended in a collision."""
        return sum(o.status == Status.COLLISION.value for o in self.outcomes)

    @property
    def at_fault(self) -> int:
        """How many robots drove into something (collisions at fault)."""
        return sum(bool(o.at_fault) for o in self.outcomes)

    @property
    def deadlock(self) -> bool:
        """Whether a robot got stuck (no progress for the stuck window)."""
        return any(o.status == Status.STUCK.value for o in self.outcomes)

    def summary(self) -> dict[str, object]:
        """The run-level figures, as JSON-ready values."""
        return {"world": self.world, "robots": len(self.names),
                "reached": sum(o.reached for o in self.outcomes),
                "all_reached": self.all_reached, "collisions": self.collisions,
                "at_fault": self.at_fault, "deadlock": self.deadlock,
                "makespan": max((o.sim_time for o in self.outcomes if o.reached),
                                default=None) if self.all_reached else None}

    def to_dict(self) -> dict[str, object]:
        """The summary and each robot's outcome by name."""
        return {**self.summary(), "per_robot": {
            name: outcome.to_dict() for name, outcome in zip(self.names, self.outcomes,
                                                             strict=True)}}

    def __str__(self) -> str:
        """One line for the run, then one per robot."""
        head = (f"{self.world}: {sum(o.reached for o in self.outcomes)}/{len(self.names)} "
                f"robots reached, {self.collisions} collisions ({self.at_fault} at fault)"
                + (", deadlock" if self.deadlock else ""))
        return "\n".join([head, *(f"  {name}: {outcome}" for name, outcome in zip(
            self.names, self.outcomes, strict=True))])


def pair_gaps(centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Distances between the robots' footprint circles (n, n) [m]; ``inf`` on the diagonal.

    ``centres`` (n, 2) [m] and ``radii`` (n,) [m] are the circles'.
    """
    gaps = np.linalg.norm(centres[:, None, :] - centres[None, :, :], axis=2)
    gaps -= radii[:, None] + radii[None, :]
    np.fill_diagonal(gaps, math.inf)
    return gaps


class SharedPhysics:
    """The :class:`~apf_mj.sim.stepping.Physics` of robots that share one physics state.

    The period is stepped once for all the robots going; near an obstacle or another robot
    (within the sum of their guards) a step at a time, every robot going checked for contacts
    after each. It keeps the robots' least gaps (:attr:`least`) and stops a robot that has
    ended (:meth:`stop`), which stays in the world as an obstacle.
    """

    def __init__(self, fleet: Fleet, episodes: Sequence[Episode], data: mujoco.MjData,
                 every: bool = False, moving: MovingWorld | None = None) -> None:
        """The physics of ``fleet``'s robots, kept by ``episodes`` on ``data``.

        ``moving`` holds the world's movers, if it has any: they move once a period among
        every robot, and one within a robot's guard makes the period careful.
        """
        self.moving_world = moving
        self.model, self.data, self.opt = fleet.model, data, fleet.model.opt
        self.episodes, self.every = episodes, every
        self.footprints = np.array([r.footprint for r in fleet.robots])
        self.radii = np.array([r.radius for r in fleet.robots])
        self.guards = np.array([e.guard for e in episodes])
        self.least = np.full(len(episodes), math.inf)
        self.moving = np.ones(len(episodes), dtype=bool)
        self.actuators = [list(r.actuators) for r in fleet.robots]

    def advance(self, going: Sequence[int]) -> list[bool]:
        """Step the period once for the robots ``going``; which of them ended in it."""
        episodes = self.episodes
        gaps = self._gaps(going)
        nstep = min(episodes[i].nstep for i in going)
        ended = dict.fromkeys(going, False)
        movers = self._move(going, nstep)
        if self._careful(going, gaps, movers):
            self._step_checked(going, nstep, ended)
        else:
            step_period(self.model, self.data, nstep, self.every, self.opt)
        for i in going:
            if not ended[i] and episodes[i].settled():
                ended[i] = True
                self.stop(i)
        return [ended[i] for i in going]

    def close(self) -> None:
        """Nothing to let go of."""

    def stop(self, i: int) -> None:
        """Robot ``i`` stands still from now on."""
        self.data.ctrl[self.actuators[i]] = 0.0
        self.moving[i] = False

    def _gaps(self, going: Sequence[int]) -> np.ndarray:
        """The gaps now (:func:`pair_gaps`); the least so far of the robots ``going``."""
        gaps = pair_gaps(self.data.geom_xpos[self.footprints, :2], self.radii)
        nearest = gaps.min(axis=1)
        for i in going:
            self.least[i] = min(self.least[i], nearest[i])
            if math.isfinite(self.least[i]):
                self.episodes[i].robot_gap = float(self.least[i])
        return gaps

    def _move(self, going: Sequence[int], nstep: int) -> np.ndarray | None:
        """Move the movers to the period's start among the robots; each one's least gap [m].

        None in a world without movers. The robots that have ended stand where they were
        last observed, in the pedestrians' way as any robot is.
        """
        moving = self.moving_world
        if moving is None:
            return None
        here = np.array([(e.x, e.y) for e in self.episodes])
        counted = np.zeros(len(self.episodes), dtype=bool)
        counted[list(going)] = True
        return moving.period(here, self.data.time, nstep * self.opt.timestep, counted)

    def _careful(self, going: Sequence[int], gaps: np.ndarray,
                 movers: np.ndarray | None = None) -> bool:
        """Whether a robot going may touch something in this period.

        An obstacle or a mover (``movers``: each robot's least gap to one [m]) within its
        guard, or another robot within their guards' sum (an ended one stands still: its own
        guard does not count).
        """
        others = np.where(self.moving, self.guards, 0.0)  # the guards of the robots going
        for i in going:
            if self.episodes[i].near < self.guards[i]:
                return True
            if movers is not None and movers[i] < self.guards[i]:
                return True
            if (gaps[i] < self.guards[i] + others).any():
                return True
        return False

    def _step_checked(self, going: Sequence[int], nstep: int, ended: dict[int, bool]) -> None:
        """The period a step at a time, every robot going checked for contacts after each.

        A robot that touches something ends there (:meth:`Episode.end`) and stands still for
        the rest of the period; the others go on.
        """
        for _ in single_steps(self.model, self.data, nstep, self.every, self.opt):
            for i in going:
                if not ended[i] and self.episodes[i].ended_by_touch():
                    ended[i] = True
                    self.stop(i)


class SharedObserver:
    """Observers of the whole run of several robots, as seen by the one robot it follows.

    Each robot's list of observers takes its :meth:`seat`. The observers are told of the
    followed robot's start, of each update time once (the robots update at the same times)
    with the followed robot's update, and of the end after the last robot's, with the followed
    robot's outcome. Once the followed robot has ended, each later update time still comes
    (with the followed robot's last update, at that time and on that state): a live server
    paces the whole run, a camera films to its end, a viewer shows it.
    """

    def __init__(self, observers: Sequence[Observer], robots: int, follow: int = 0) -> None:
        """Share ``observers`` among ``robots`` robots, following robot number ``follow``."""
        if not 0 <= follow < robots:
            raise ValueError(f"robot {follow} followed, of {robots}")
        self.observers, self.follow, self._left = list(observers), follow, robots
        self._last = -math.inf
        self._followed: StepInfo | None = None
        self._ended: Outcome | None = None
        self._seats = [_Seat(self, i) for i in range(robots)]

    def seat(self, robot: int) -> Observer:
        """The observer to put in robot number ``robot``'s list."""
        return self._seats[robot]

    def on_start(self, robot: int, scenario: Scenario, controller: Controller,
                 config: RunConfig) -> None:
        """Robot ``robot`` starts: the run's start, if it is the followed one."""
        if robot == self.follow:
            for observer in self.observers:
                observer.on_start(scenario, controller, config)

    def on_step(self, robot: int, info: StepInfo) -> None:
        """Robot ``robot``'s update: the followed one's, or its last at this new time."""
        if robot == self.follow:
            self._followed = info
        elif self._ended is None or self._followed is None:
            return
        else:
            info = self._followed._replace(time=info.time, data=info.data)
        if info.time != self._last:
            self._last = info.time
            for observer in self.observers:
                observer.on_step(info)

    def on_end(self, robot: int, outcome: Outcome) -> None:
        """Robot ``robot`` ended; after the last one, the run has, with the followed's outcome."""
        if robot == self.follow:
            self._ended = outcome
        self._left -= 1
        if self._left == 0:
            for observer in self.observers:
                observer.on_end(self._ended if self._ended is not None else outcome)


class _Seat:
    """Robot number ``robot``'s observer of a :class:`SharedObserver`."""

    def __init__(self, shared: SharedObserver, robot: int) -> None:
        self.shared, self.robot = shared, robot

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        self.shared.on_start(self.robot, scenario, controller, config)

    def on_step(self, info: StepInfo) -> None:
        self.shared.on_step(self.robot, info)

    def on_end(self, outcome: Outcome) -> None:
        self.shared.on_end(self.robot, outcome)


def shared_runs(fleet: Fleet, config: RunConfig,
                noises: Sequence[NoiseParams | None] | None = None
                ) -> tuple[list[Episode], SharedPhysics]:
    """The robots' runs on one new physics state, every robot at its start, and its physics.

    Each robot's :class:`~apf_mj.sim.episode.Episode` counts a touch of another robot as a
    collision; in a world with movers they move among every robot.

    Args:
        fleet: The compiled multi-robot world.
        config: Control period and ending conditions, the same for every robot.
        noises: Each robot's scan noise, in the order of ``fleet.members``; none if not given.

    Returns:
        The episodes, in the order of ``fleet.members``, and the physics that advances them.
    """
    data = fleet.make_data()
    episodes = [Episode(m.scenario, config, noise, data) for m, noise in zip(
        fleet.members, noises if noises is not None else [None] * len(fleet.members),
        strict=True)]
    for i, episode in enumerate(episodes):
        for j, other in enumerate(fleet.members):
            if j != i:
                episode.count_as_obstacles(other.scenario.robot.geoms.tolist(), other.name)
    moving = None
    if fleet.members[0].scenario.movers:
        moving = MovingWorld(fleet.members[0].scenario, data, [
            (np.array(m.scenario.start.xy, dtype=float), float(m.scenario.robot.radius))
            for m in fleet.members])
        for i, episode in enumerate(episodes):
            episode.among(moving, i)
    return episodes, SharedPhysics(fleet, episodes, data, config.sense_every_step, moving)


def run_fleet(
    fleet: Fleet,
    controllers: Sequence[Controller],
    config: RunConfig = RunConfig(),
    observers: Sequence[Sequence[Observer]] | None = None,
    stop: Callable[[], str | None] | None = None,
) -> FleetOutcome:
    """Drive every robot of ``fleet`` until each has reached its goal or ended otherwise.

    The one loop of every run (:func:`~apf_mj.sim.loop.step_runs`), with one episode per
    robot on the shared state and :class:`SharedPhysics` to advance it.

    Args:
        fleet: The compiled multi-robot world, each robot at its start.
        controllers: One per robot, in the order of ``fleet.members``; each is reset first.
        config: Control period and ending conditions, the same for every robot.
        observers: Per robot, told of its start, its updates and its outcome.
        stop: Asked after every update; a non-empty answer ends every robot still going as
            ``interrupted``.

    Returns:
        The outcome of each robot and the run's summary.
    """
    from apf_mj.nav.policy import kernels_label

    count = len(fleet.members)
    if len(controllers) != count:
        raise ValueError(f"{count} robots but {len(controllers)} controllers")
    observers = [list(o) for o in observers] if observers is not None else [[]] * count
    for controller in controllers:
        jit.warm(kernels_label(controller.method))
    episodes, physics = shared_runs(fleet, config, [c.scan_noise for c in controllers])
    perceptions = [make_perception(m.scenario, config, e.clearance, c.reach)
                   for m, e, c in zip(fleet.members, episodes, controllers, strict=True)]
    for member, controller, told_of in zip(fleet.members, controllers, observers,
                                           strict=True):
        controller.reset()
        for observer in told_of:
            observer.on_start(member.scenario, controller, config)
    outcomes = step_runs(episodes, ControllerDrivers(episodes, controllers, perceptions),
                         [c.method for c in controllers], observers, stop,
                         on_done=lambda i, _: physics.stop(i), physics=physics)
    for label in {kernels_label(c.method) for c in controllers}:
        jit.remember(label)
    return FleetOutcome(fleet.name, fleet.names, tuple(outcomes))
