"""Worlds with movers: loaded from the file, moved by the loop, seen, touched and scored."""

from __future__ import annotations

import numpy as np
import pytest

from apf_mj.errors import ModelError
from apf_mj.model.resources import default_robot
from apf_mj.model.world import load_scenario
from apf_mj.movers.paths import Scripted
from apf_mj.nav.methods import make_controller
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.loop import run, step_runs
from apf_mj.sim.sensing import RangefinderPerception

WORLD = """<mujoco model="moving">
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.05"/>
    <site name="start" pos="0 0 0"/>
    <site name="goal" pos="{goal} 0 0"/>
    <geom name="wall" type="box" pos="0 4 0.25" size="3 0.1 0.25"/>
    <body name="cart" mocap="true" pos="{x0} {y0} 0.51">
      <geom type="{shape}" size="{size}"/>
    </body>
  </worldbody>
  <custom>
    <text name="apf_mj:mover:cart" data="{motion}"/>
  </custom>
</mujoco>
"""


def moving(tmp_path, motion, x0=2.0, y0=0.0, shape="cylinder", size="0.3 0.5", goal=4.0):
    path = tmp_path / "moving.xml"
    path.write_text(WORLD.format(motion=motion, x0=x0, y0=y0, shape=shape, size=size,
                                 goal=goal))
    return load_scenario(path, default_robot())


class Standing:
    """Drivers that keep every run's wheels at ``speed`` [rad/s] (still by default)."""

    def __init__(self, episodes, speed=0.0):
        self.episodes, self.speed = episodes, speed

    def update(self, live, told):
        for i, exact in zip(live, told, strict=True):
            self.episodes[i].observe(exact)
        return np.full((len(live), 2), self.speed), ["field"] * len(live), [None] * len(live)


def test_a_mover_is_no_static_obstacle_and_its_text_is_read(tmp_path):
    scenario = moving(tmp_path, "motion=path mode=bounce speeds=1 points=2,-2;2,2")
    assert [o.name for o in scenario.obstacles] == ["wall"]
    (mover,) = scenario.movers
    assert (mover.name, mover.kind, mover.radius, mover.spec.motion) == (
        "cart", "cylinder", pytest.approx(0.3), "path")


def test_a_text_naming_no_mocap_body_is_refused(tmp_path):
    path = tmp_path / "bad.xml"
    path.write_text(WORLD.format(motion="motion=still", x0=2, y0=0, shape="box",
                                 size="0.2 0.2 0.5", goal=4).replace(
        'name="apf_mj:mover:cart"', 'name="apf_mj:mover:trolley"'))
    with pytest.raises(ModelError, match="trolley names no mocap body"):
        load_scenario(path, default_robot())


def test_the_loop_moves_the_mover_along_its_path_each_period(tmp_path):
    scenario = moving(tmp_path, "motion=path mode=bounce speeds=1 points=2,2;2,3.5", y0=2.0)
    config = RunConfig(time_limit=2.0)
    episode = Episode(scenario, config)
    step_runs([episode], Standing([episode]), ["none"], [[]])
    script = Scripted([scenario.movers[0].spec])
    # The last period started one period before the end: the mover stood there since.
    expected, _ = script.at(episode.data.time - episode.dt)
    assert episode.data.mocap_pos[0, :2] == pytest.approx(expected[0], abs=1e-9)
    body = scenario.movers[0].body
    assert episode.data.xpos[body, :2] == pytest.approx(expected[0], abs=1e-9)


def test_the_rangefinders_see_a_mover_where_it_is_now(tmp_path):
    scenario = moving(tmp_path, "motion=path mode=loop speeds=1 points=1.5,0;3,0", x0=1.5)
    config = RunConfig(time_limit=1.0)
    episode = Episode(scenario, config)
    step_runs([episode], Standing([episode]), ["none"], [[]])
    ranges, _ = RangefinderPerception(scenario.robot).scan(episode.data)
    ahead = int(np.argmin(np.abs(scenario.robot.ray_bearings)))
    # The sensors were read at the start of the period's last step, the mover then where
    # the period's start put it: 1.5 m + 1 m/s x that time, less its radius.
    centre = 1.5 + (episode.data.time - episode.dt)
    site = episode.data.site_xpos[scenario.robot.ray_sites[ahead]]
    assert ranges[ahead] == pytest.approx(centre - 0.3 - site[0], abs=0.01)


def test_a_mover_running_into_a_robot_standing_still_is_not_its_fault(tmp_path):
    scenario = moving(tmp_path, "motion=path mode=loop speeds=1 points=2,0;-2,0")
    episode = Episode(scenario, RunConfig(time_limit=5.0))
    (outcome,) = step_runs([episode], Standing([episode]), ["none"], [[]])
    assert outcome.status == "collision" and outcome.at_fault is False
    assert "cart" in outcome.detail and "standing still" in outcome.detail
    assert outcome.min_mover_distance is not None and outcome.min_mover_distance <= 0.05


def test_a_shove_that_spins_a_standing_robots_wheels_is_not_its_fault(tmp_path):
    # A cart at 3 m/s shoves the standing robot within the period of the contact: by the
    # update that finds it, the wheels turn at 0.04 m/s, which was counted as driving.
    scenario = moving(tmp_path, "motion=path mode=loop speeds=3 points=2,0;-2,0")
    episode = Episode(scenario, RunConfig(time_limit=5.0))
    (outcome,) = step_runs([episode], Standing([episode]), ["none"], [[]])
    rim = max(abs(w) for w in episode.measured()) * scenario.robot.drive.wheel_radius
    assert rim > 0.02  # the wheels turn now: the shove's, not the robot's
    assert outcome.status == "collision" and outcome.at_fault is False
    assert "standing still" in outcome.detail


def test_driving_into_a_mover_that_stands_is_the_robots_fault(tmp_path):
    scenario = moving(tmp_path, "motion=still", x0=1.0)
    episode = Episode(scenario, RunConfig(time_limit=10.0))
    (outcome,) = step_runs([episode], Standing([episode], 5.0), ["none"], [[]])
    assert outcome.status == "collision" and outcome.at_fault is True
    assert "cart" in outcome.detail and "standing still" not in outcome.detail


def test_people_are_measured_and_static_worlds_keep_their_outcome_keys(tmp_path, write_world):
    scenario = moving(tmp_path, "motion=person speeds=1 mode=bounce points=2,1;2,-1",
                      y0=1.0, shape="capsule", size="0.25 0.25")
    episode = Episode(scenario, RunConfig(time_limit=3.0))
    (outcome,) = step_runs([episode], Standing([episode]), ["none"], [[]])
    assert outcome.status == "timeout"  # the person walked round the standing robot
    assert 0.0 < outcome.min_person_distance < 2.0
    assert outcome.time_near_person == pytest.approx(0.0) or outcome.min_person_distance < 0.5
    static = load_scenario(write_world('<geom name="post" type="cylinder" pos="2 1 0.25" '
                                       'size="0.2 0.25"/>'), default_robot())
    still = Episode(static, RunConfig(time_limit=1.0))
    (plain,) = step_runs([still], Standing([still]), ["none"], [[]])
    keys = set(plain.to_dict())
    assert not keys & {"at_fault", "min_mover_distance", "min_person_distance",
                       "time_near_person"}
    assert still.moving is None and "advance" not in vars(still)


def test_a_batch_moves_each_runs_movers_as_a_run_alone_does(tmp_path):
    from apf_mj.sim.batch import run_batch

    text = (tmp_path / "crowd.xml")
    text.write_text(WORLD.format(
        motion="motion=person speeds=1.2 mode=bounce points=2,1.5;2,-1.5", x0=2.0, y0=1.5,
        shape="capsule", size="0.25 0.6", goal=4.0))
    config = RunConfig(time_limit=8.0)

    def make():
        scenario = load_scenario(text, default_robot())
        return scenario, make_controller("modified", scenario.robot.drive,
                                         scenario.robot.radius)

    alone = [run(*make(), config) for _ in range(2)]
    pairs = [make() for _ in range(2)]
    batched = run_batch([s for s, _ in pairs], [c for _, c in pairs], config, threads=2)
    for a, b in zip(alone, batched, strict=True):
        assert (a.status, a.iterations, a.path_length, a.min_person_distance,
                a.time_near_person) == (b.status, b.iterations, b.path_length,
                                        b.min_person_distance, b.time_near_person)
    assert alone[0].min_person_distance is not None
