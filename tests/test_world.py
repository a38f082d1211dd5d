import math
import re

import mujoco
import numpy as np
import pytest

from apf_mj.errors import ModelError
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import Pose2D, load_scenario
from apf_mj.sim.sensing import RangefinderPerception, read_ranges


def test_robot_is_attached_at_the_start_pose():
    scenario = load_scenario(builtin_worlds()["clutter"], default_robot())
    position, yaw = scenario.robot.pose(scenario.make_data())
    np.testing.assert_allclose(position, [-12.0, -12.0], atol=1e-9)
    assert yaw == pytest.approx(0.7854, abs=1e-4)
    np.testing.assert_allclose(scenario.goal, [12.0, 12.0])
    assert scenario.model.opt.timestep == 0.002
    assert scenario.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_start_and_goal_options_override_the_sites():
    scenario = load_scenario(builtin_worlds()["empty"], default_robot(),
                             start=Pose2D(1.0, -2.0, 1.2), goal=(-3.0, 4.0))
    position, yaw = scenario.robot.pose(scenario.make_data())
    np.testing.assert_allclose(position, [1.0, -2.0], atol=1e-9)
    assert yaw == pytest.approx(1.2)
    np.testing.assert_allclose(scenario.goal, [-3.0, 4.0])


@pytest.mark.parametrize("yaw", [1.2 + 4 * math.pi, 1.2 - 6 * math.pi, 1e300, -1e300])
def test_a_start_heading_past_a_turn_is_the_same_heading_within_pi(yaw):
    pose = Pose2D(1.0, -2.0, yaw)
    assert -math.pi <= pose.yaw <= math.pi
    assert math.cos(pose.yaw) == pytest.approx(math.cos(yaw), abs=1e-9)
    assert math.sin(pose.yaw) == pytest.approx(math.sin(yaw), abs=1e-9)
    scenario = load_scenario(builtin_worlds()["empty"], default_robot(), start=pose)
    _, seen = scenario.robot.pose(scenario.make_data())
    assert seen == pytest.approx(pose.yaw, abs=1e-9)
    assert [Pose2D(0.0, 0.0, a).yaw for a in (3.0, -math.pi, 3.141593, 6.0)] == [
        3.0, -math.pi, 3.141593, 6.0]  # within a turn: as written


def test_a_fleet_robots_start_heading_is_taken_within_pi():
    from apf_mj.model.fleet_spec import parse

    entry = parse("r1", "start=1,2,1e300 goal=3,4")
    assert -math.pi <= entry.start[2] <= math.pi
    assert math.sin(entry.start[2]) == pytest.approx(math.sin(1e300), abs=1e-9)
    assert parse("r1", "start=1,2,0.5 goal=3,4").start == (1.0, 2.0, 0.5)


def test_obstacles_in_nested_rotated_bodies_are_at_their_world_pose():
    scenario = load_scenario(builtin_worlds()["clutter"], default_robot())
    by_name = {o.name: o for o in scenario.obstacles}
    assert len(by_name) == 20 and "floor" not in by_name
    assert {o.kind for o in scenario.obstacles} == {"box", "cylinder"}
    c, s = math.cos(0.6), math.sin(0.6)
    expected = np.array([-2.0, 7.0]) + np.array([[c, -s], [s, c]]) @ np.array([-1.0, 2.0])
    np.testing.assert_allclose(by_name["shed_post"].pos[:2], expected, atol=1e-9)
    yard_yaw = 0.9
    np.testing.assert_allclose(by_name["shed_post"].rot[:2, 0],
                               [math.cos(yard_yaw), math.sin(yard_yaw)], atol=1e-9)
    log_axis = by_name["log_14"].rot[:, 2]
    assert abs(log_axis[2]) < 1e-4  # lying down (euler 1.5708 is pi/2 to 4e-6)


def test_other_geom_types_are_obstacles_and_seen(write_world):
    world = write_world(
        '<geom name="ball" type="sphere" size="0.3" pos="1.5 0 0.3"/>'
        '<geom name="pill" type="capsule" size="0.2 0.5" pos="0 1.5 0.5"/>'
        '<geom name="decor" type="box" size="0.2 0.2 0.2" pos="0 -1.5 0.2" contype="0" '
        'conaffinity="0"/>')
    scenario = load_scenario(world, default_robot())
    assert sorted(o.name for o in scenario.obstacles) == ["ball", "pill"]
    ranges = read_ranges(scenario.robot, scenario.make_data())
    ahead = scenario.robot.ray_bearings == 0.0
    # The ray runs 0.2 m above the floor, 0.1 m below the ball's centre.
    assert ranges[ahead][0] == pytest.approx(1.5 - math.sqrt(0.3**2 - 0.1**2), abs=1e-6)
    assert len(RangefinderPerception(scenario.robot).sense(scenario.make_data()).points) == 3


@pytest.mark.parametrize("sites, message", [
    ({"goal": ""}, "no 'goal' site and no goal given"),
    ({"start": ""}, "no 'start' site and no start given"),
    ({"goal": '<site name="goal" pos="2 0 0.1"/>'}, "goal (2, 0) is inside obstacle 'block'"),
    ({"start": '<site name="start" pos="1.8 0 0"/>'}, "start (1.8, 0) is inside obstacle 'block'"),
    ({"start": '<site name="start" pos="1.65 0 0"/>'}, "collides with obstacle 'block' at t=0"),
])
def test_unusable_start_or_goal_is_an_error_naming_the_file(write_world, sites, message):
    world = write_world('<geom name="block" type="box" size="0.25 0.25 0.5" pos="2 0 0.5"/>',
                        **sites)
    with pytest.raises(ModelError, match=re.escape(message)) as info:
        load_scenario(world, default_robot())
    assert str(world) in str(info.value)


def test_malformed_world_reports_the_line(tmp_path):
    path = tmp_path / "broken.xml"
    path.write_text("<mujoco>\n<worldbody>\n<geom type='box' size='1 1 1'\n</worldbody>\n")
    with pytest.raises(ModelError, match=r"broken.xml: malformed XML at line 3"):
        load_scenario(path, default_robot())


def test_unknown_attribute_value_reports_mujocos_line(tmp_path):
    path = tmp_path / "bad_kind.xml"
    path.write_text("<mujoco>\n<worldbody>\n<geom type='boxy' size='1 1 1'/>\n</worldbody>\n"
                    "</mujoco>\n")
    with pytest.raises(ModelError, match=r"bad_kind.xml: .*line 3"):
        load_scenario(path, default_robot())


def test_missing_world_file():
    with pytest.raises(ModelError, match=r"world file /nonexistent/w.xml: no such file"):
        load_scenario("/nonexistent/w.xml", default_robot())


def _robot_variant(tmp_path, pattern, replacement, name="robot.xml"):
    text = default_robot().read_text()
    changed = re.sub(pattern, replacement, text, flags=re.S)
    assert changed != text
    path = tmp_path / name
    path.write_text(changed)
    return path


def test_robot_without_wheel_actuators(tmp_path):
    robot = _robot_variant(tmp_path, r"<actuator>.*?</actuator>", "")
    with pytest.raises(ModelError, match=r"robot.xml: robot has no actuator named 'left_wheel'"):
        load_scenario(builtin_worlds()["empty"], robot)


def test_robot_with_one_wheel_actuator_lists_what_it_has(tmp_path):
    robot = _robot_variant(tmp_path, r'<velocity name="right_wheel"[^>]*/>', "")
    with pytest.raises(ModelError, match=r"no actuator named 'right_wheel'; its actuators: left"):
        load_scenario(builtin_worlds()["empty"], robot)


def test_robot_without_rangefinders(tmp_path):
    robot = _robot_variant(tmp_path, r"<sensor>.*?</sensor>", "")
    with pytest.raises(ModelError, match=r"robot.xml: robot has no rangefinder sensors"):
        load_scenario(builtin_worlds()["empty"], robot)
