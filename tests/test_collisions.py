"""Collisions are caught at the physics step they begin, not only at controller updates."""

from __future__ import annotations

import math

import pytest

from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import make_controller
from apf_mj.sim import episode as episode_module
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.loop import run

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
    monkeypatch.setattr(episode_module, "guard_distance", lambda *args: math.inf)
    checked = outcome()  # every period stepped one physics step at a time
    assert checked.status == default.status
    assert checked.path_length == pytest.approx(default.path_length, abs=0.0)
    assert checked.sim_time == default.sim_time


class _Watcher:
    """An observer that only listens: with it, the loop measures every clearance exactly."""

    def on_start(self, scenario, controller, config) -> None:
        self.clearances: list[float] = []

    def on_step(self, info) -> None:
        self.clearances.append(info.clearance)

    def on_end(self, outcome) -> None:
        pass


def _same(a, b) -> bool:
    keys = set(a.to_dict()) - {"wall_time", "realtime_factor"}
    return all(a.to_dict()[k] == b.to_dict()[k] for k in keys)


@pytest.mark.parametrize(("world", "method"), [("gnron", "escape"), ("u_trap", "escape"),
                                               ("narrow_gap", "escape")])
def test_a_run_nobody_watches_ends_as_one_watched(world, method):
    """Unwatched, the loop takes a lower bound for the clearance where it decides the same."""
    scenario = load_scenario(builtin_worlds()[world], default_robot())
    config = RunConfig(time_limit=15.0)
    watcher = _Watcher()
    watched = run(scenario, make_controller(method, scenario.robot.drive, scenario.robot.radius),
                  config, [watcher])
    alone = run(scenario, make_controller(method, scenario.robot.drive, scenario.robot.radius),
                config)
    assert _same(watched, alone)
    assert alone.min_clearance == min(watcher.clearances)

