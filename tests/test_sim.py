"""Closed-loop behaviour in MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.drive import HeadingParams
from apf_mj.nav.fields import ApfParams
from apf_mj.nav.methods import Settings, make_controller
from apf_mj.nav.safety import SafetyParams
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import StepInfo, run


class Trace:
    """Keeps what a test needs from every update."""

    def __init__(self) -> None:
        self.time: list[float] = []
        self.distance: list[float] = []
        self.clearance: list[float] = []
        self.outcome = None

    def on_start(self, scenario, controller, config) -> None:
        self.started = True

    def on_step(self, info: StepInfo) -> None:
        self.time.append(info.time)
        self.distance.append(info.goal_distance)
        self.clearance.append(info.clearance)

    def on_end(self, outcome) -> None:
        self.outcome = outcome


def drive(world, method="modified", params=ApfParams(), config=RunConfig(),
          heading=HeadingParams(), safety=None, **kwargs):
    path = builtin_worlds()[world] if isinstance(world, str) else world
    scenario = load_scenario(path, default_robot(), **kwargs)
    controller = make_controller(method, scenario.robot.drive, scenario.robot.radius,
                                 settings=Settings(apf=params, heading=heading,
                                                   safety=safety or SafetyParams()))
    trace = Trace()
    outcome = run(scenario, controller, config, [trace])
    return outcome, trace


def test_modified_reaches_the_goal_in_clutter_without_collision():
    outcome, trace = drive("clutter")
    assert outcome.status == "reached"
    assert outcome.final_distance <= RunConfig().goal_tolerance
    assert outcome.min_clearance > 0
    assert min(trace.clearance) == pytest.approx(outcome.min_clearance)
    assert trace.outcome is outcome
    # The distance to the goal trends down: lower at every 20 s mark than 20 s before.
    time, distance = np.array(trace.time), np.array(trace.distance)
    marks = [distance[np.searchsorted(time, t)] for t in np.arange(0.0, time[-1], 20.0)]
    assert all(later < earlier for earlier, later in zip(marks, marks[1:], strict=False))
    assert outcome.path_length >= np.hypot(24.0, 24.0)


def test_gnron_modified_reaches_and_classic_does_not():
    modified, _ = drive("gnron", "modified")
    classic, trace = drive("gnron", "classic")
    assert modified.status == "reached"
    assert classic.status in ("stuck", "timeout")
    assert classic.final_distance > 0.3  # held off by the crate behind the goal
    assert min(trace.clearance) > 0


def test_oracle_perception_also_reaches_gnron():
    outcome, _ = drive("gnron", config=RunConfig(perception="oracle"))
    assert outcome.status == "reached" and outcome.perception == "oracle"


def test_a_field_too_weak_to_repel_ends_in_collision_without_the_brake(write_world):
    world = write_world('<geom name="wall" type="box" size="0.2 1 0.5" pos="2 0 0.5"/>')
    weak = ApfParams(eta=1e-9, rho0=0.01)
    no_brake = HeadingParams(brake_fraction=1e6, stop_margin=1e-6)
    # Without the safety layer too: with it, the robot stops short (tests/test_safety.py).
    outcome, _ = drive(world, params=weak, heading=no_brake, safety=SafetyParams(safety=0))
    assert outcome.status == "collision"
    assert "wall" in outcome.detail
    assert outcome.min_clearance < 0.05


def test_the_brake_stops_short_of_a_wall_the_field_does_not_see(write_world):
    world = write_world('<geom name="wall" type="box" size="0.2 1 0.5" pos="2 0 0.5"/>')
    weak = ApfParams(eta=1e-9, rho0=0.01)
    outcome, trace = drive(world, params=weak, config=RunConfig(time_limit=15.0))
    assert outcome.status == "timeout"
    assert 0.0 < outcome.min_clearance < 0.2  # it came close, and stopped
    assert trace.clearance[-1] == pytest.approx(outcome.min_clearance, abs=0.01)


def test_time_limit_ends_as_timeout():
    outcome, trace = drive("empty", config=RunConfig(time_limit=1.0))
    assert outcome.status == "timeout"
    assert trace.time[-1] == pytest.approx(1.0)


def test_controller_runs_every_n_physics_steps():
    outcome, trace = drive("empty", config=RunConfig(time_limit=1.0, control_period=0.05))
    assert np.diff(trace.time) == pytest.approx(np.full(len(trace.time) - 1, 0.05))
    assert outcome.iterations == len(trace.time) == 21


def test_same_scenario_gives_the_same_outcome():
    first, _ = drive("gnron")
    second, _ = drive("gnron")
    a, b = first.to_dict(), second.to_dict()
    for volatile in ("wall_time", "realtime_factor"):
        a.pop(volatile), b.pop(volatile)
    assert a == b


@pytest.mark.parametrize("world, method", [("gnron", "modified"), ("u_trap", "escape")])
def test_sensing_only_at_the_control_rate_changes_no_outcome(world, method):
    results = []
    for every in (True, False):
        scenario = load_scenario(builtin_worlds()[world], default_robot())
        flags = scenario.model.opt.disableflags
        controller = make_controller(method, scenario.robot.drive, scenario.robot.radius)
        trace = Trace()
        outcome = run(scenario, controller, RunConfig(sense_every_step=every), [trace])
        assert scenario.model.opt.disableflags == flags  # left as it was
        record = outcome.to_dict()
        record.pop("wall_time"), record.pop("realtime_factor")
        results.append((record, trace.distance, trace.clearance))
    assert results[0] == results[1]
