"""Where an update's time goes, for ``apf-mj perf``: its parts, and the recording's topics.

Timers stand in for the parts of one run (perception, the controller, the clearance; each
topic the recording writes) and add up what each takes per update.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from apf_mj.model.world import Scenario
from apf_mj.nav import jit
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import make_perception, run
from apf_mj.sim.sensing import Clearance


def _lasting(config: RunConfig, duration: float) -> RunConfig:
    """``config`` for a run of ``duration`` simulated seconds that is never stopped as stuck."""
    return dataclasses.replace(config, time_limit=duration, stuck_window=2 * duration)


class _Timed:
    """Stands in for ``target``, timing every call of its method ``name``."""

    def __init__(self, target: object, name: str) -> None:
        self._target, self._name, self.seconds, self.calls = target, name, 0.0, 0

        def timed(*args: object, **kwargs: object) -> object:
            started = time.perf_counter()
            try:
                return getattr(target, name)(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - started
                self.calls += 1

        setattr(self, name, timed)

    def __getattr__(self, attribute: str) -> Any:
        return getattr(self._target, attribute)


class _TimedFunction:
    """Calls ``function``, adding up the time it takes."""

    def __init__(self, function: Callable[..., Any]) -> None:
        self.function, self.seconds = function, 0.0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        started = time.perf_counter()
        try:
            return self.function(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - started


def _breakdown(scenario: Scenario, duration: float, config: RunConfig, method: str,
               settings: Settings) -> dict[str, Any]:
    """The parts of an update [us], from one timed run, under ``update_parts_us``.

    ``perception`` (the rays read and grouped), ``controller`` (its whole update: field, drive
    and safety layer, and for ``escape`` its map and plans) and ``clearance`` (the loop's
    clearance for its guard and the least clearance). ``update_plans_us`` is the plans alone,
    within the controller's time. What the loop spends beyond these and the physics is
    :func:`~apf_mj.bench.perf.measure`'s ``loop_us_per_update``. The timers stand in for the
    perception and the controller, so the run is driven by ``ControllerDrivers``, call by
    call; the full case of a plain field run is driven by ``FieldDrivers`` in one kernel call
    an update, so there the parts are the generic path's, and ``loop_us_per_update`` (the full
    case's cost less them) can come out below the loop's true cost.
    """
    jit.compile_all()  # the timers below stand in for methods that call kernels
    controller = controller_for(scenario.robot, method, settings)
    perception = make_perception(scenario, config, Clearance(scenario), controller.reach)
    sensing = _Timed(perception, "sense")
    steering = _Timed(controller, "update")
    original = Clearance.nearest_from_bounds
    clearance = _TimedFunction(original)

    def nearest_from_bounds(self: Clearance, data: mujoco.MjData, lower: np.ndarray,
                            bound: float, past: float = math.inf) -> float:
        return clearance(self, data, lower, bound, past)

    Clearance.nearest_from_bounds = nearest_from_bounds  # type: ignore[method-assign]
    try:
        run(scenario, steering, _lasting(config, duration),  # type: ignore[arg-type]
            perception=sensing)
    finally:
        Clearance.nearest_from_bounds = original  # type: ignore[method-assign]
    updates = max(steering.calls, 1)
    plans = 1e6 * getattr(controller, "plan_seconds", 0.0) / updates
    return {"update_plans_us": plans, "update_parts_us": {
        "perception": 1e6 * sensing.seconds / max(sensing.calls, 1),
        "controller": 1e6 * steering.seconds / updates,
        "clearance": 1e6 * clearance.seconds / updates}}


_TOPIC_PARTS = {"/tf": "_publish_tf", "/robot/pose": "_publish_pose", "/scan": "_publish_scan",
                "/apf/forces": "_publish_forces", "/apf/state and /wheels": "_publish_json",
                "/scene/path (trail)": "_extend_trail", "/scene/path": "_publish_path",
                "/scene/obstacles and /scene/robot": "_publish_scene"}
"""The recording's topics, each with the method of the publisher that builds and writes it."""


def _recording_breakdown(scenario: Scenario, duration: float, config: RunConfig, method: str,
                         settings: Settings, path: Path) -> dict[str, float]:
    """The recording's work per update [us], topic by topic, from one run recorded in-process.

    Each topic's time is that of building its messages and writing them to the MCAP file
    (serialised and compressed as they are logged); what is left of the recording's cost
    (``(other)``) is the publisher's own bookkeeping (the capture of the update's numbers
    included) and the file's chunks being flushed. A recording process does the same work.
    """
    from apf_mj.record.observers import run_observers
    from apf_mj.record.publisher import Publisher

    controller = controller_for(scenario.robot, method, settings)
    observers = run_observers(path, background=False).observers
    publisher = next(o for o in observers if isinstance(o, Publisher))
    parts = {topic: _TimedFunction(getattr(publisher, name))
             for topic, name in _TOPIC_PARTS.items()}
    for topic, name in _TOPIC_PARTS.items():
        setattr(publisher, name, parts[topic])
    stepping = _TimedFunction(publisher.on_step)
    publisher.on_step = stepping  # type: ignore[method-assign]
    outcome = run(scenario, controller, _lasting(config, duration), observers)
    updates = max(outcome.iterations, 1)
    split = {topic: 1e6 * part.seconds / updates for topic, part in parts.items()}
    split["(other)"] = 1e6 * stepping.seconds / updates - sum(split.values())
    return split
