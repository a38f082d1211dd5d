"""The diff-drive model in :mod:`apf_mj.nav.drive` against the motion MuJoCo produces."""

import math

import mujoco
import numpy as np
import pytest

from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.drive import Twist


def drive(twist: Twist, seconds: float):
    scenario = load_scenario(builtin_worlds()["empty"], default_robot())
    model, robot = scenario.model, scenario.robot
    data = scenario.make_data()
    data.ctrl[list(robot.actuators)] = robot.drive.wheels(twist)
    settle = int(0.5 / model.opt.timestep)
    mujoco.mj_step(model, data, settle)
    p0, yaw0 = robot.pose(data)
    yaws = [yaw0]
    steps = int(seconds / model.opt.timestep)
    for _ in range(100):
        mujoco.mj_step(model, data, steps // 100)
        yaws.append(robot.pose(data)[1])
    p1, _ = robot.pose(data)
    turned = float(np.sum(np.angle(np.exp(1j * np.diff(yaws)))))
    return p1 - p0, turned, yaw0


def test_driving_straight_covers_v_times_t():
    moved, turned, yaw0 = drive(Twist(0.5, 0.0), seconds=4.0)
    assert np.linalg.norm(moved) == pytest.approx(0.5 * 4.0, rel=0.03)
    assert math.atan2(moved[1], moved[0]) == pytest.approx(yaw0, abs=0.02)
    assert abs(turned) < 0.02


def test_turning_in_place_turns_at_omega():
    moved, turned, _ = drive(Twist(0.0, 1.5), seconds=4.0)
    assert turned == pytest.approx(1.5 * 4.0, rel=0.06)
    assert np.linalg.norm(moved) < 0.05
