"""Several robots in one world: loading, sensing each other, per-robot outcomes, the loop."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from apf_mj.errors import ModelError
from apf_mj.model.fleet import SHELL, is_fleet_world, load_fleet
from apf_mj.model.fleet_spec import RobotEntry, parse
from apf_mj.model.mjcf import world_document
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.sim.config import RunConfig
from apf_mj.sim.fleet import pair_gaps, run_fleet
from apf_mj.sim.sensing import read_ranges


def fleet_world(tmp_path, entries, geoms=(), name="two"):
    """A world file of ``entries`` on an open floor (with ``geoms``)."""
    path = tmp_path / f"{name}.xml"
    path.write_text(world_document(name, "test", 8.0, [], list(geoms),
                                   [("", e.element()) for e in entries]))
    return path


def head_on(tmp_path, gap=4.0):
    return fleet_world(tmp_path, [RobotEntry("r1", (-gap / 2, 0.0, 0.0), (gap / 2, 0.0)),
                                  RobotEntry("r2", (gap / 2, 0.0, math.pi), (-gap / 2, 0.0))])


class Fixed:
    """A controller that commands fixed wheel speeds [rad/s] and nothing else."""

    def __init__(self, robot, wheels):
        self.real = controller_for(robot, "modified", Settings())
        self.wheels = wheels
        self.method, self.scan_noise, self.reach = "modified", self.real.scan_noise, 1.0

    def reset(self):
        self.real.reset()

    def update(self, position, yaw, goal, percept, dt):
        return self.real.update(position, yaw, goal, percept, dt)._replace(wheels=self.wheels)


def test_every_robots_parts_are_found_by_its_own_name(tmp_path, robot_path):
    fleet = load_fleet(head_on(tmp_path), robot_path)
    assert fleet.names == ("r1", "r2")
    r1, r2 = fleet.robots
    assert r1.prefix == "r1/" and r2.prefix == "r2/"
    assert set(r1.actuators).isdisjoint(r2.actuators)
    assert set(r1.ray_adr.tolist()).isdisjoint(r2.ray_adr.tolist())
    assert set(r1.geoms.tolist()).isdisjoint(r2.geoms.tolist())
    model = fleet.model
    for robot in fleet.robots:
        names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in
                 robot.actuators}
        assert names == {f"{robot.prefix}left_wheel", f"{robot.prefix}right_wheel"}
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, robot.prefix + SHELL) >= 0
    # The other robots are no static obstacles; the goals and starts are each robot's own.
    for member in fleet.members:
        assert not member.scenario.obstacles
    assert fleet.members[0].scenario.goal.tolist() == [2.0, 0.0]
    assert fleet.members[1].scenario.start.yaw == pytest.approx(math.pi)


def test_each_robots_rays_see_the_other_and_not_itself(tmp_path, robot_path):
    fleet = load_fleet(head_on(tmp_path, 4.0), robot_path)
    data = fleet.make_data()
    for robot in fleet.robots:
        ranges = read_ranges(robot, data)
        ahead = int(np.argmin(np.abs(robot.ray_bearings)))
        # 4 m apart, less the other's shell (its footprint's radius): the ray ahead hits it.
        assert ranges[ahead] == pytest.approx(4.0 - robot.radius, abs=0.02)
        # Nothing else is in the world, and its own shell is not seen.
        assert np.isinf(np.delete(ranges, ahead)).all()


def test_a_robot_without_its_shell_would_not_be_seen(tmp_path, robot_path):
    """Why the shell is there: the diffbot's ring passes over the other's colliding parts."""
    fleet = load_fleet(head_on(tmp_path, 4.0), robot_path)
    model, data = fleet.model, fleet.make_data()
    r1 = fleet.robots[0]
    site = int(r1.ray_sites[int(np.argmin(np.abs(r1.ray_bearings)))])
    geom = np.zeros(1, dtype=np.int32)
    groups = np.array([1, 1, 1, 1, 0, 1], dtype=np.uint8)  # all but the shells' group 4
    hit = mujoco.mj_ray(model, data, data.site_xpos[site], data.site_xmat[site][[2, 5, 8]],
                        groups, 1, int(model.site_bodyid[site]), geom)
    assert hit < 0


def test_robots_that_touch_at_the_start_are_refused(tmp_path, robot_path):
    close = fleet_world(tmp_path, [RobotEntry("r1", (0.0, 0.0, 0.0), (3.0, 0.0)),
                                   RobotEntry("r2", (0.3, 0.0, 0.0), (-3.0, 0.0))])
    with pytest.raises(ModelError, match="footprints overlapping"):
        load_fleet(close, robot_path)
    goals = fleet_world(tmp_path, [RobotEntry("r1", (0.0, 0.0, 0.0), (3.0, 0.0)),
                                   RobotEntry("r2", (1.0, 0.0, 0.0), (3.1, 0.0))], name="g")
    with pytest.raises(ModelError, match="goals nearer"):
        load_fleet(goals, robot_path)
    wall = fleet_world(tmp_path, [RobotEntry("r1", (0.0, 0.0, 0.0), (3.0, 0.0)),
                                  RobotEntry("r2", (0.0, 2.0, 0.0), (-3.0, 0.0))],
                       ['<geom name="post" class="post" pos="0.3 2 0.25" size="0.2 0.25"/>'],
                       name="w")
    with pytest.raises(ModelError, match="r2"):
        load_fleet(wall, robot_path)


def test_entries_are_parsed_and_bad_ones_refused():
    entry = parse("a1", "start=1,2,0.5 goal=3,4 method=escape model=jackal")
    assert entry == RobotEntry("a1", (1.0, 2.0, 0.5), (3.0, 4.0), "jackal", "escape")
    assert parse("a1", entry.text()) == entry
    for bad in ("start=1,2,0", "goal=1,2", "start=1,2,0 goal=1,2 speed=3",
                "start=1,x,0 goal=1,2"):
        with pytest.raises(ModelError):
            parse("a1", bad)
    with pytest.raises(ModelError, match="robot name"):
        RobotEntry("1bad", (0, 0, 0), (1, 1))


def test_a_static_world_is_no_fleet(worlds, tmp_path):
    assert not is_fleet_world(worlds["empty"])
    assert is_fleet_world(head_on(tmp_path))


def test_pair_gaps_are_between_the_circles():
    gaps = pair_gaps(np.array([[0.0, 0.0], [3.0, 4.0]]), np.array([0.5, 1.0]))
    assert gaps[0, 1] == gaps[1, 0] == pytest.approx(3.5)
    assert np.isinf(np.diag(gaps)).all()


def test_a_robot_driving_into_one_standing_still_is_at_fault_and_the_other_not(
        tmp_path, robot_path):
    fleet = load_fleet(head_on(tmp_path, 2.0), robot_path)
    r1, r2 = fleet.robots
    result = run_fleet(fleet, [Fixed(r1, (10.0, 10.0)), Fixed(r2, (0.0, 0.0))],
                       RunConfig(time_limit=10.0))
    first, second = result.outcomes
    assert first.status == second.status == "collision"
    assert first.at_fault is True and "r2" in first.detail
    assert second.at_fault is False and "standing still" in second.detail
    assert result.collisions == 2 and result.at_fault == 1 and not result.all_reached
    assert first.min_mover_distance is not None and first.min_mover_distance < 0.05


def test_a_robot_that_arrived_stays_as_an_obstacle_and_others_end_on_their_own(
        tmp_path, robot_path):
    # r2's goal is where it stands: it arrives at once and then stands in r1's way.
    path = fleet_world(tmp_path, [RobotEntry("r1", (-1.0, 0.0, 0.0), (3.0, 0.0)),
                                  RobotEntry("r2", (1.0, 0.0, 0.0), (1.0, 0.0))])
    fleet = load_fleet(path, robot_path)
    r1, _ = fleet.robots
    result = run_fleet(fleet, [Fixed(r1, (10.0, 10.0)),
                               controller_for(fleet.robots[1], "modified", Settings())],
                       RunConfig(time_limit=10.0))
    first, second = result.outcomes
    assert second.status == "reached" and second.sim_time == 0.0
    assert first.status == "collision" and first.at_fault is True
    assert "r2" in first.detail and first.sim_time > 0.3


def test_two_robots_each_steered_by_its_own_method_pass_in_a_corridor(robot_path, tmp_path):
    from apf_mj.model.fleet_scenes import corridor

    path = tmp_path / "corridor.xml"
    path.write_text(corridor(1000))
    fleet = load_fleet(path, robot_path)
    controllers = [controller_for(r, "escape", Settings()) for r in fleet.robots]
    result = run_fleet(fleet, controllers, RunConfig(time_limit=60.0))
    assert result.all_reached and result.collisions == 0 and not result.deadlock
    for outcome, member in zip(result.outcomes, fleet.members, strict=True):
        assert outcome.final_distance <= RunConfig().goal_tolerance
        assert outcome.start == member.entry.start
        assert 0.0 < outcome.min_mover_distance < 2.0  # they passed each other


def test_the_run_is_the_same_twice(tmp_path, robot_path):
    fleet = load_fleet(head_on(tmp_path, 3.0), robot_path)
    runs = []
    for _ in range(2):
        controllers = [controller_for(r, "modified", Settings()) for r in fleet.robots]
        result = run_fleet(fleet, controllers, RunConfig(time_limit=5.0))
        runs.append([(o.status, o.sim_time, o.path_length, o.final_distance)
                     for o in result.outcomes])
    assert runs[0] == runs[1]
