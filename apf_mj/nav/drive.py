"""From a force to wheel speeds: heading control and differential-drive kinematics.

Pure NumPy. The robot turns toward the resultant force and drives forward more slowly the larger
its heading error; the twist ``(v, omega)`` then becomes wheel angular speeds, held within the
wheels' speed and acceleration limits. Frames follow REP-103: x forward, y left, yaw
counter-clockwise.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from apf_mj.nav import compiled
from apf_mj.nav.params import check_numbers
from apf_mj.nav.stacking import Stack, stack_one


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
        w = limit_wheels(np.array([wanted], dtype=float), np.array([previous], dtype=float), dt,
                         stack_one(self))
        return WheelSpeeds(float(w[0, 0]), float(w[0, 1]))


def limit_wheels(wanted: np.ndarray, previous: np.ndarray, dt: float, drive: Stack
                 ) -> np.ndarray:
    """:meth:`DiffDrive.limit` for ``B`` robots.

    Args:
        wanted: Wanted wheel speeds, shape (B, 2) [rad/s].
        previous: The previous command, shape (B, 2) [rad/s].
        dt: Time since the previous command [s].
        drive: :class:`DiffDrive` stacked over the robots.

    Returns:
        The limited wheel speeds, shape (B, 2) [rad/s].
    """
    if compiled.enabled():
        return compiled.limit_wheels(np.ascontiguousarray(wanted, dtype=float),
                                     np.ascontiguousarray(previous, dtype=float), float(dt),
                                     drive.max_wheel_speed, drive.max_wheel_accel)
    peak = np.maximum(np.abs(wanted[:, 0]), np.abs(wanted[:, 1]))
    top = drive.max_wheel_speed
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(peak > top, top / peak, 1.0)
    step = (drive.max_wheel_accel * dt)[:, None]
    return np.minimum(np.maximum(wanted * scale[:, None], previous - step), previous + step)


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

    def capped(self, max_speed: float) -> HeadingParams:
        """These settings with the cruise speed at most ``max_speed`` [m/s]."""
        return dataclasses.replace(self, cruise_speed=min(self.cruise_speed, max_speed))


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
    v, omega = forces_to_twists(np.asarray(force, dtype=float).reshape(1, 2),
                                np.array([yaw]), np.array([goal_distance]), stack_one(params))
    return Twist(float(v[0]), float(omega[0]))


def forces_to_twists(force: np.ndarray, yaw: np.ndarray, goal_distance: np.ndarray,
                     params: Stack) -> tuple[np.ndarray, np.ndarray]:
    """:func:`force_to_twist` for ``B`` robots.

    Args:
        force: Resultant forces, shape (B, 2).
        yaw: Headings, shape (B,) [rad].
        goal_distance: Distances to the goal, shape (B,) [m].
        params: :class:`HeadingParams` stacked over the robots.

    Returns:
        Forward speeds [m/s] and yaw rates [rad/s], each shape (B,).
    """
    fx, fy = force[:, 0], force[:, 1]
    error = (np.arctan2(fy, fx) - yaw + math.pi) % (2.0 * math.pi) - math.pi
    omega = np.minimum(np.maximum(params.heading_gain * error, -params.max_yaw_rate),
                       params.max_yaw_rate)
    alignment = np.maximum(0.0, np.cos(error)) ** params.align_exponent
    v = np.minimum(params.cruise_speed, params.approach_gain * goal_distance) * alignment
    still = (fx == 0.0) & (fy == 0.0)
    return np.where(still, 0.0, v), np.where(still, 0.0, omega)


def stopping_speed(clearance_ahead: float, deceleration: float, margin: float) -> float:
    """The fastest forward speed that can still stop before an obstacle [m/s].

    Args:
        clearance_ahead: Free distance ahead of the robot's outline [m].
        deceleration: Deceleration the robot can count on [m/s^2].
        margin: Room to leave when stopped [m].
    """
    return float(stopping_speeds(np.array([clearance_ahead]), deceleration, margin)[0])


def stopping_speeds(clearance_ahead: np.ndarray, deceleration: np.ndarray | float,
                    margin: np.ndarray | float) -> np.ndarray:
    """:func:`stopping_speed` elementwise [m/s]; ``inf`` clearance gives ``inf``."""
    room = clearance_ahead - margin
    return np.sqrt(2.0 * deceleration * np.maximum(room, 0.0))
