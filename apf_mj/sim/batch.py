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
monitors and ending) is :class:`~apf_mj.sim.loop.Episode`, shared with the single loop.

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
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Command, Controller, steer
from apf_mj.nav.drive import Twist, WheelSpeeds
from apf_mj.nav.fields import Field, classic_forces, modified_forces
from apf_mj.nav.perception import grow
from apf_mj.nav.stacking import stack
from apf_mj.sim.loop import _SENSORS_OFF, Episode, Observer, Outcome, RunConfig, StepInfo
from apf_mj.sim.sensing import RangefinderPerception

KERNELS = {"classic": classic_forces, "modified": modified_forces}
"""The vectorised force of each method that runs batched."""


def run_batch(
    scenarios: Sequence[Scenario],
    controllers: Sequence[Controller],
    config: RunConfig = RunConfig(),
    observers: Sequence[Sequence[Observer]] | None = None,
    threads: int | None = None,
    on_done: Callable[[int, Outcome], None] | None = None,
) -> list[Outcome]:
    """Run every scenario to its end with its controller, all runs stepped together.

    As :func:`~apf_mj.sim.loop.run` for each pair, with the same outcome.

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

    Returns:
        The outcomes, in the order of ``scenarios``.

    Raises:
        ParameterError: A controller that cannot run batched, mixed methods, counts that do
            not match, runs of different robots, a shared scenario, or a perception other
            than the rangefinders.
    """
    runs = len(scenarios)
    _check(scenarios, controllers, config, observers)
    if runs == 0:
        return []
    watchers = [list(o) for o in observers] if observers is not None else [[] for _ in scenarios]
    robot = scenarios[0].robot
    outline = controllers[0].outline
    method = controllers[0].method
    kernel = KERNELS[method]
    perception = RangefinderPerception(robot)
    apf = stack([c.params for c in controllers])
    heading = stack([c.heading.capped(c.drive.max_speed) for c in controllers])
    # The drive's geometry is read from each compiled model and may differ in the last bits.
    drive = stack([c.drive for c in controllers])
    safety = stack([c.safety for c in controllers])
    goals = np.array([s.goal for s in scenarios], dtype=float).reshape(runs, 2)
    episodes = [Episode(s, config) for s in scenarios]
    for scenario, controller, mine in zip(scenarios, controllers, watchers, strict=True):
        controller.reset()
        for observer in mine:
            observer.on_start(scenario, controller, config)
    wheels = np.zeros((runs, 2))
    outcomes: list[Outcome | None] = [None] * runs
    live = np.arange(runs)
    workers = threads or len(os.sched_getaffinity(0))
    dt = episodes[0].dt

    def finish(i: int) -> None:
        outcomes[i] = episodes[i].outcome(method)
        for observer in watchers[i]:
            observer.on_end(outcomes[i])
        if on_done is not None:
            on_done(int(i), outcomes[i])

    with ThreadPoolExecutor(max_workers=workers) as pool:
        shown = -1
        while len(live):
            if len(live) != shown:  # runs only ever leave: take their parameters anew then
                shown = len(live)
                now = (goals[live], apf.take(live), heading.take(live), drive.take(live),
                       safety.take(live))
            goal, apf_now, heading_now, drive_now, safety_now = now
            observed = [episodes[i].observe() for i in live]
            position = np.array([o[0] for o in observed])
            yaw = np.array([o[1] for o in observed])
            scans = perception.scan_many([episodes[i].data for i in live])
            points, owner = scans.obstacles
            grown = grow(points, position[owner], yaw[owner], outline)
            forces = kernel(position, goal, grown, owner, apf_now)
            hit = np.isfinite(scans.hits[..., 0])
            v, omega, command = steer(forces.total, position, yaw, goal, grown, owner,
                                      heading_now, drive_now, outline, wheels[live], dt,
                                      scans.hits[hit], np.nonzero(hit)[0], safety_now)
            wheels[live] = command
            going = []
            for j, i in enumerate(live):
                episode = episodes[i]
                if watchers[i]:
                    mine = owner == j
                    done = Command(Field(forces.attractive[j], forces.repulsive[j]),
                                   Twist(float(v[j]), float(omega[j])),
                                   WheelSpeeds(float(command[j, 0]), float(command[j, 1])),
                                   grown[mine])
                    info = StepInfo(episode.iteration, float(episode.data.time),
                                    observed[j][0], observed[j][1], observed[j][2],
                                    observed[j][3], scans.percept(j), done,
                                    episode.measured(), episode.data)
                episode.command(command[j], "field")
                for observer in watchers[i]:
                    observer.on_step(info)
                if episode.judge(observed[j][0], observed[j][2]):
                    finish(i)
                else:
                    going.append(i)
            _advance_all(pool, workers, [episodes[i] for i in going])
            still = []
            for i in going:
                if episodes[i].diverged():
                    finish(i)
                else:
                    still.append(i)
            live = np.array(still, dtype=np.intp)
    return outcomes  # type: ignore[return-value]


def batchable(controller: Controller) -> bool:
    """Whether ``controller`` can run batched: a plain field controller of a kernel's method."""
    return type(controller) is Controller and controller.method in KERNELS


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
                f"batched; batched methods: {', '.join(KERNELS)}")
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


def _advance_all(pool: ThreadPoolExecutor, workers: int, episodes: Sequence[Episode]) -> None:
    """Advance every episode one control period: sensors off, then on for the last step."""
    if not episodes:
        return
    models = [e.scenario.model for e in episodes]
    flags = [m.opt.disableflags for m in models]
    chunks = [episodes[k::workers] for k in range(min(workers, len(episodes)))]

    def step(chunk: Sequence[Episode], last: bool) -> None:
        for e in chunk:
            mujoco.mj_step(e.scenario.model, e.data, 1 if last else e.nstep - 1)

    def each(last: bool) -> None:
        if len(chunks) == 1:
            step(chunks[0], last)
        else:
            list(pool.map(step, chunks, [last] * len(chunks)))

    if episodes[0].nstep > 1:
        for model, flag in zip(models, flags, strict=True):
            model.opt.disableflags = flag | _SENSORS_OFF
        try:
            each(last=False)
        finally:
            for model, flag in zip(models, flags, strict=True):
                model.opt.disableflags = flag
    each(last=True)
