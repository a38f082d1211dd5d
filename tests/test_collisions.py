"""Collisions are caught at the physics step they begin, not only at controller updates."""

from __future__ import annotations

import math

import pytest

from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import make_controller
from apf_mj.sim import loop
from apf_mj.sim.loop import Episode, RunConfig, run

WALL = """<mujoco model="wall">
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <geom name="wall" type="box" pos="{x} 0 0.25" size="0.05 2 0.25"/>
    <site name="start" pos="0 0 0"/>
    <site name="goal" pos="3 0 0"/>
  </worldbody>
</mujoco>
"""


def wall_scenario(tmp_path, x):
    world = tmp_path / "wall.xml"
    world.write_text(WALL.format(x=x))
    return load_scenario(world, default_robot())


def test_a_touch_within_a_period_ends_the_run_at_that_step(tmp_path):
    scenario = wall_scenario(tmp_path, 0.45)
    config = RunConfig(control_period=0.5)  # 250 physics steps between updates
    episode = Episode(scenario, config)
    episode.observe()
    assert episode.careful  # the wall is within what the robot covers in one period
    top = scenario.robot.drive.max_wheel_speed
    episode.command([top, top], "field")
    assert episode.step_checked(every=False)
    assert episode.status == "collision" and "wall" in episode.detail
    assert episode.data.time < config.control_period - scenario.model.opt.timestep


def test_far_from_everything_a_period_is_one_call():
    scenario = load_scenario(builtin_worlds()["empty"], default_robot())
    episode = Episode(scenario, RunConfig())
    episode.observe()
    assert math.isinf(episode.near) and not episode.careful


def test_stepping_with_checks_changes_nothing_when_nothing_is_touched(monkeypatch):
    def outcome():
        scenario = load_scenario(builtin_worlds()["gnron"], default_robot())
        controller = make_controller("modified", scenario.robot.drive, scenario.robot.radius)
        return run(scenario, controller, RunConfig(time_limit=30.0))

    default = outcome()
    monkeypatch.setattr(loop, "_guard_distance", lambda *args: math.inf)
    checked = outcome()  # every period stepped one physics step at a time
    assert checked.status == default.status
    assert checked.path_length == pytest.approx(default.path_length, abs=0.0)
    assert checked.sim_time == default.sim_time
