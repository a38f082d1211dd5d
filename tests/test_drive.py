import math

import numpy as np
import pytest

from apf_mj.errors import ParameterError
from apf_mj.nav.drive import (
    DiffDrive,
    HeadingParams,
    Twist,
    WheelSpeeds,
    force_to_twist,
    wrap_angle,
)

DRIVE = DiffDrive(wheel_radius=0.05, track_width=0.3, max_wheel_speed=20.0, max_wheel_accel=40.0)


def test_inverse_and_forward_kinematics_agree():
    for twist in (Twist(0.5, 0.0), Twist(0.0, 1.0), Twist(0.3, -0.7)):
        back = DRIVE.twist(DRIVE.wheels(twist))
        assert back.v == pytest.approx(twist.v) and back.omega == pytest.approx(twist.omega)


def test_turning_left_speeds_up_the_right_wheel():
    wheels = DRIVE.wheels(Twist(0.0, 1.0))
    assert wheels.right == pytest.approx(-wheels.left) and wheels.right > 0
    assert wheels.right == pytest.approx(0.5 * 0.3 * 1.0 / 0.05)


def test_speed_limit_keeps_the_curvature():
    wanted = WheelSpeeds(30.0, 40.0)
    limited = DRIVE.limit(wanted, wanted, dt=1.0)
    assert max(abs(limited.left), abs(limited.right)) == pytest.approx(20.0)
    assert limited.left / limited.right == pytest.approx(30.0 / 40.0)


def test_acceleration_limit_bounds_each_wheel_change():
    limited = DRIVE.limit(WheelSpeeds(10.0, -10.0), WheelSpeeds(0.0, 0.0), dt=0.02)
    assert limited == pytest.approx((0.8, -0.8))


def test_force_ahead_drives_straight_at_cruise_speed():
    params = HeadingParams(cruise_speed=0.5)
    twist = force_to_twist(np.array([1.0, 0.0]), 0.0, 10.0, params)
    assert twist.v == pytest.approx(0.5) and twist.omega == pytest.approx(0.0)


def test_speed_falls_as_the_heading_error_grows():
    params = HeadingParams()
    speeds = [force_to_twist(np.array([math.cos(a), math.sin(a)]), 0.0, 10.0, params).v
              for a in np.radians([0, 20, 45, 70, 89])]
    assert all(a > b for a, b in zip(speeds, speeds[1:], strict=False))
    behind = force_to_twist(np.array([-1.0, 0.1]), 0.0, 10.0, params)
    assert behind.v == 0.0 and behind.omega > 0  # turns toward the force, counter-clockwise


def test_speed_is_limited_near_the_goal():
    params = HeadingParams(cruise_speed=1.0, approach_gain=1.0)
    assert force_to_twist(np.array([1.0, 0.0]), 0.0, 0.2, params).v == pytest.approx(0.2)


def test_zero_force_stops():
    assert force_to_twist(np.zeros(2), 0.3, 5.0, HeadingParams()) == (0.0, 0.0)


def test_wrap_angle():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)


def test_bad_geometry_is_refused():
    with pytest.raises(ParameterError, match="wheel_radius"):
        DiffDrive(0.0, 0.3, 10.0, 10.0)
    with pytest.raises(ParameterError, match="cruise_speed"):
        HeadingParams(cruise_speed=-1.0)


def test_stopping_speed():
    from apf_mj.nav.drive import stopping_speed

    assert stopping_speed(1.05, 2.0, 0.05) == pytest.approx(2.0)
    assert stopping_speed(0.04, 2.0, 0.05) == 0.0


def test_controller_brakes_for_what_is_ahead_and_turns_a_rectangle_slowly():
    from apf_mj.nav.controller import Controller
    from apf_mj.nav.fields import ApfParams
    from apf_mj.nav.perception import Outline, Percept

    drive = DiffDrive(0.05, 0.3, 40.0, 1e6)  # no acceleration limit gets in the way
    tiny = ApfParams(eta=1e-9, rho0=0.01)

    def command(outline, points, yaw=0.0, goal=(10.0, 0.0)):
        controller = Controller("modified", tiny, drive, 0.2, HeadingParams(cruise_speed=1.5),
                                outline)
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        return controller.update(np.zeros(2), yaw, np.array(goal),
                                 Percept(pts, np.zeros(0), np.zeros(0, dtype=int), pts), 0.02)

    circle = Outline.circle(0.2)
    free = command(circle, np.zeros((0, 2)))
    assert free.twist.v == pytest.approx(1.5)
    near = command(circle, [[0.45, 0.0]])  # 0.25 m ahead of the outline
    decel = 0.5 * 1e6 * 0.05
    assert near.twist.v == pytest.approx(min(1.5, np.sqrt(2 * decel * 0.2)))
    beside = command(circle, [[0.0, 0.3]])  # beside, not ahead: no braking
    assert beside.twist.v == pytest.approx(1.5)
    # A rectangle turning next to an obstacle turns no faster than its corners can stop.
    # 0.03 m from its side, inside the stop margin: it turns at the slowest rate allowed.
    rect = Outline(0.25, 0.2, True)
    pinned = command(rect, [[0.0, 0.23]], goal=(0.0, 10.0))
    assert abs(pinned.twist.omega) == pytest.approx(HeadingParams().min_turn)
    # A circle turns freely there: its outline does not swing.
    spinning = command(Outline.circle(0.2), [[0.0, 0.23]], goal=(0.0, 10.0))
    assert abs(spinning.twist.omega) == pytest.approx(HeadingParams().max_yaw_rate)
