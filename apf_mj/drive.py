"""From a force to wheel speeds: heading control and differential-drive kinematics.

Pure NumPy. The robot turns toward the resultant force and drives forward more slowly the larger
its heading error; the twist ``(v, omega)`` then becomes wheel angular speeds, held within the
wheels' speed and acceleration limits. Frames follow REP-103: x forward, y left, yaw
counter-clockwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from apf_mj.validation import check_numbers


class Twist(NamedTuple):
    """Planar body velocity."""

    v: float
    """Forward speed [m/s]."""
    omega: float
    """Yaw rate, counter-clockwise positive [rad/s]."""


class WheelSpeeds(NamedTuple):
    """Angular speeds of the two wheels, positive driving forward [rad/s]."""

    left: float
    right: float


@dataclass(frozen=True)
class DiffDrive:
    """Geometry and limits of a differential drive, as read from the robot model.

    Attributes:
        wheel_radius: Radius of each drive wheel [m].
        track_width: Distance between the two wheel contact points [m].
        max_wheel_speed: Largest wheel angular speed [rad/s].
        max_wheel_accel: Largest wheel angular acceleration [rad/s^2].
    """

    wheel_radius: float
    track_width: float
    max_wheel_speed: float
    max_wheel_accel: float

    def __post_init__(self) -> None:
        check_numbers(self, label="drive")

    @property
    def max_speed(self) -> float:
        """Forward speed with both wheels at their limit [m/s]."""
        return self.wheel_radius * self.max_wheel_speed

    def wheels(self, twist: Twist) -> WheelSpeeds:
        """Inverse kinematics: the wheel speeds that produce ``twist`` [rad/s]."""
        half = 0.5 * self.track_width * twist.omega
        return WheelSpeeds(
            (twist.v - half) / self.wheel_radius, (twist.v + half) / self.wheel_radius
        )

    def twist(self, wheels: WheelSpeeds) -> Twist:
        """Forward kinematics: the body twist that ``wheels`` produce."""
        r = self.wheel_radius
        return Twist(
            0.5 * r * (wheels.left + wheels.right),
            r * (wheels.right - wheels.left) / self.track_width,
        )

    def limit(self, wanted: WheelSpeeds, previous: WheelSpeeds, dt: float) -> WheelSpeeds:
        """Hold a command within the speed and acceleration limits.

        Speed saturation scales both wheels by one factor, so the path's curvature is kept;
        the acceleration limit then bounds each wheel's change over ``dt`` [s].
        """
        w = np.array(wanted, dtype=float)
        peak = float(np.max(np.abs(w)))
        if peak > self.max_wheel_speed:
            w *= self.max_wheel_speed / peak
        step = self.max_wheel_accel * dt
        prev = np.array(previous, dtype=float)
        w = np.clip(w, prev - step, prev + step)
        return WheelSpeeds(float(w[0]), float(w[1]))


@dataclass(frozen=True)
class HeadingParams:
    """How a force becomes a twist.

    Attributes:
        cruise_speed: Forward speed with the heading on target, far from the goal [m/s].
        heading_gain: Yaw rate per radian of heading error [1/s].
        max_yaw_rate: Largest commanded yaw rate [rad/s].
        align_exponent: Speed scales with ``cos(error)**align_exponent``; none beyond 90 deg [-].
        approach_gain: Forward speed is at most this times the distance to the goal [1/s].
        brake_fraction: Forward speed is at most what lets the robot stop, braking at this
            fraction of its largest deceleration, before the nearest obstacle ahead [-].
        stop_margin: ...with this much room left [m].
        ahead_angle: Obstacles within this angle of the heading count as ahead [rad].
        min_turn: A rectangular robot near obstacles turns at least this fast, so it can
            always turn away [rad/s].
    """

    cruise_speed: float = 0.6
    heading_gain: float = 3.0
    max_yaw_rate: float = 2.5
    align_exponent: float = 2.0
    approach_gain: float = 1.0
    brake_fraction: float = 0.5
    stop_margin: float = 0.05
    ahead_angle: float = 0.8
    min_turn: float = 0.3

    def __post_init__(self) -> None:
        check_numbers(self)


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-pi, pi) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def force_to_twist(
    force: np.ndarray, yaw: float, goal_distance: float, params: HeadingParams
) -> Twist:
    """Turn toward ``force`` and drive forward as far as the heading error allows.

    Args:
        force: Resultant force in the world frame, shape (2,).
        yaw: Robot heading in the world frame [rad].
        goal_distance: Distance from the robot to the goal [m].
        params: Gains and speed limits.

    Returns:
        The commanded twist; zero when the force is zero.
    """
    fx, fy = float(force[0]), float(force[1])
    if fx == 0.0 and fy == 0.0:
        return Twist(0.0, 0.0)
    error = wrap_angle(math.atan2(fy, fx) - yaw)
    omega = max(-params.max_yaw_rate, min(params.max_yaw_rate, params.heading_gain * error))
    alignment = max(0.0, math.cos(error)) ** params.align_exponent
    v = min(params.cruise_speed, params.approach_gain * goal_distance) * alignment
    return Twist(v, omega)


def stopping_speed(clearance_ahead: float, deceleration: float, margin: float) -> float:
    """The fastest forward speed that can still stop before an obstacle [m/s].

    Args:
        clearance_ahead: Free distance ahead of the robot's outline [m].
        deceleration: Deceleration the robot can count on [m/s^2].
        margin: Room to leave when stopped [m].
    """
    room = clearance_ahead - margin
    return math.sqrt(2.0 * deceleration * room) if room > 0 else 0.0
