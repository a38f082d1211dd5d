"""Many independent runs stepped together: threaded physics, one vectorised controller.

A sweep runs the same robot through many worlds and parameter sets. Run one at a time, each
controller update pays Python's cost per NumPy call for one robot; here one update serves all of
them. Each update, for the runs still going:

1. the rangefinder scans of every run are grouped into obstacles in one call
   (:meth:`~apf_mj.sim.sensing.RangefinderPerception.scan_many`);
2. the field, the steering and the wheel limits are evaluated for all runs at once, with each
   run's own parameters stacked into arrays (:func:`~apf_mj.nav.fields.modified_forces`,
   :func:`~apf_mj.nav.controller.steer`);
3. the physics of every run advances one control period on a thread pool; ``mj_step`` releases
   the GIL, so the threads use separate cores (with one thread, in this one).

The kernels a single run uses are the same, with a batch of one, and each run's numbers do not
depend on the others in its batch, so a run's outcome here is the outcome it has alone
(``tests/test_batch.py`` checks it). What each run's bookkeeping needs (its clearance, contacts,
monitors and ending) is :class:`~apf_mj.sim.episode.Episode`, shared with the single loop.

``mujoco.rollout`` steps many states in C too, but it returns states and sensor readings only:
the loop needs each run's contacts, sites and distance queries after every control period, which
it would have to rebuild with an extra ``mj_forward`` per run. Stepping each run's own
``MjData`` on a thread pool gives them for free.

The field methods (``classic``, ``modified``) run batched; ``escape`` keeps a map and a planner
per run and is refused with an error. Observers work as in a single run (recorders included).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.model.world import Scenario
from apf_mj.nav import jit
from apf_mj.nav.controller import Command, Controller, KnownPoints, SteerSettings, steer
from apf_mj.nav.drive import Twist, WheelSpeeds
from apf_mj.nav.fields import FIELDS, Field
from apf_mj.nav.perception import Percept, grow
from apf_mj.nav.stacking import stack, take
from apf_mj.nav.wall_fill import wall_points
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.loop import EpisodeDrivers, Observer, step_runs
from apf_mj.sim.outcome import Outcome
from apf_mj.sim.sensing import RangefinderPerception


def run_batch(
    scenarios: Sequence[Scenario],
    controllers: Sequence[Controller],
    config: RunConfig = RunConfig(),
    observers: Sequence[Sequence[Observer]] | None = None,
    threads: int | None = None,
    on_done: Callable[[int, Outcome], None] | None = None,
    stop: Callable[[], str | None] | None = None,
) -> list[Outcome]:
    """Run every scenario to its end with its controller, all runs stepped together.

    As :func:`~apf_mj.sim.loop.run` for each pair, with the same outcome, through the same loop
    (:func:`~apf_mj.sim.loop.step_runs`).

    Args:
        scenarios: The runs; one robot (the same robot file) for all. Each run needs its own
            compiled scenario, even for the same world.
        controllers: One per run, all of one field method (``classic`` or ``modified``); each
            with its own parameters.
        config: Control period and ending conditions, shared by all runs; rangefinder
            perception, sensors at the control rate.
        observers: Per run, the observers told of its start, updates and outcome.
        threads: Threads stepping the physics (default: the CPUs this process may use).
        on_done: Called with a run's index and outcome as it ends.
        stop: Asked after every update; a non-empty answer ends every run still going as
            ``interrupted``.

    Returns:
        The outcomes, in the order of ``scenarios``.

    Raises:
        ParameterError: A controller that cannot run batched, mixed methods, counts that do
            not match, runs of different robots, a shared scenario, or a perception other
            than the rangefinders.
    """
    _check(scenarios, controllers, config, observers)
    if not scenarios:
        return []
    watchers = [list(o) for o in observers] if observers is not None else [[] for _ in scenarios]
    method = controllers[0].method
    jit.warm(method)  # the kernels' loading is start-up, not the runs' own time
    episodes = [Episode(s, config, c.scan_noise)
                for s, c in zip(scenarios, controllers, strict=True)]
    for scenario, controller, mine in zip(scenarios, controllers, watchers, strict=True):
        controller.reset()
        for observer in mine:
            observer.on_start(scenario, controller, config)
    drivers = FieldBatch(scenarios, controllers, episodes)
    outcomes = step_runs(episodes, drivers, [c.method for c in controllers], watchers, stop,
                         threads or len(os.sched_getaffinity(0)), on_done)
    jit.remember(method)
    return outcomes


class FieldBatch(EpisodeDrivers):
    """One vectorised field controller for many runs: the :class:`Drivers` of a batch."""

    def __init__(self, scenarios: Sequence[Scenario], controllers: Sequence[Controller],
                 episodes: Sequence[Episode]) -> None:
        """Stack the runs' parameters; every run starts at rest."""
        runs = len(scenarios)
        self.episodes = episodes
        outline = controllers[0].outline
        assert outline is not None  # Controller.__post_init__ sets it
        self.outline = outline
        self.kernel = FIELDS[controllers[0].method].forces
        self.perception = RangefinderPerception(scenarios[0].robot)
        self.apf = stack([c.params for c in controllers])
        self.heading = stack([c.heading.capped(c.drive.max_speed) for c in controllers])
        # The drive's geometry is read from each compiled model and may differ in the last bits.
        self.drive = stack([c.drive for c in controllers])
        self.safety = stack([c.safety for c in controllers])
        self.goals = np.array([s.goal for s in scenarios], dtype=float).reshape(runs, 2)
        self.wheels = np.zeros((runs, 2))
        self.dt = episodes[0].dt
        self._shown: tuple[int, ...] = ()
        self._now: tuple = ()

    def update(self, live: Sequence[int], told: Sequence[bool]
               ) -> tuple[np.ndarray, list[str], list[tuple[Percept, Command] | None]]:
        """Observe, scan, field, steer and limit every live run, in vectorised kernels."""
        observed = self.observe(live, told)
        index = np.asarray(live, dtype=np.intp)
        if tuple(live) != self._shown:  # runs only ever leave: take their parameters anew then
            self._shown = tuple(live)
            self._now = (self.goals[index], take(self.apf, index), SteerSettings(
                take(self.heading, index), take(self.drive, index), take(self.safety, index),
                self.outline))
        goal, apf_now, settings = self._now
        position = np.array([o[0] for o in observed])
        yaw = np.array([o[1] for o in observed])
        scans = self.perception.scan_many([self.episodes[i].data for i in live])
        points, owner = scans.obstacles
        grown = grow(points, position[owner], yaw[owner], self.outline)
        attractive, repulsive = self.kernel(position, goal, grown, owner, apf_now)
        hit = np.isfinite(scans.hits[..., 0])
        known, known_owner = scans.hits[hit], np.nonzero(hit)[0]
        if self.outline.rectangle:  # the points between two hits of one surface too
            walls = [wall_points(np.ascontiguousarray(scans.hits[j]), self.outline)
                     for j in range(len(live))]
            known = np.concatenate(walls)
            known_owner = np.repeat(np.arange(len(live)), [len(w) for w in walls])
        v, omega, command = steer(
            attractive + repulsive, position, yaw, goal, grown, owner,
            KnownPoints(known, known_owner, np.zeros(len(known))),
            np.ascontiguousarray(self.wheels[index]), self.dt, settings)
        self.wheels[index] = command
        seen: list[tuple[Percept, Command] | None] = []
        for j in range(len(live)):
            if not told[j]:
                seen.append(None)
                continue
            done = Command(Field(attractive[j], repulsive[j]),
                           Twist(float(v[j]), float(omega[j])),
                           WheelSpeeds(float(command[j, 0]), float(command[j, 1])),
                           grown[owner == j])
            seen.append((scans.percept(j), done))
        return command, ["field"] * len(live), seen


def batchable_method(method: str) -> bool:
    """Whether runs of ``method`` can run batched: the plain field methods."""
    return method in FIELDS


def batchable(controller: Controller) -> bool:
    """Whether ``controller`` can run batched: a plain field controller of a kernel's method."""
    return type(controller) is Controller and controller.method in FIELDS


def _check(scenarios: Sequence[Scenario], controllers: Sequence[Controller], config: RunConfig,
           observers: Sequence[Sequence[Observer]] | None) -> None:
    runs = len(scenarios)
    if len(controllers) != runs:
        raise ParameterError(f"{len(controllers)} controllers for {runs} runs")
    if observers is not None and len(observers) != runs:
        raise ParameterError(f"{len(observers)} observer lists for {runs} runs")
    for controller in controllers:
        if not batchable(controller):
            raise ParameterError(
                f"method {controller.method!r} keeps state of its own per run and cannot run "
                f"batched; batched methods: {', '.join(FIELDS)}")
    if len({c.method for c in controllers}) > 1:
        raise ParameterError("batched runs must share one method")
    if config.perception != "rangefinder" or config.sense_every_step:
        raise ParameterError("batched runs use the rangefinders, sensed at the control rate")
    if runs == 0:
        return
    if len({s.robot_path for s in scenarios}) != 1:
        raise ParameterError("batched runs must share one robot file")
    if len({c.outline for c in controllers}) != 1:
        raise ParameterError("batched runs must share one robot outline")
    if len({id(s.model) for s in scenarios}) != runs:
        raise ParameterError("each batched run needs its own compiled scenario")
    if len({config.steps_per_update(s.model.opt.timestep) * s.model.opt.timestep
            for s in scenarios}) != 1:
        raise ParameterError("batched runs must share one control period in physics steps")
