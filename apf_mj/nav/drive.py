"""From a force to wheel speeds: heading control and differential-drive kinematics.

The robot turns toward the resultant force and drives forward more slowly the larger its heading
error, and never faster than it can stop before the obstacles ahead (:func:`twists`); the twist
``(v, omega)`` then becomes wheel angular speeds, held within the wheels' speed and acceleration
limits (:func:`wheel_speeds`). The kernels work on many robots at once: settings come as stacks of
:data:`DriveStack` and :data:`HeadingStack` rows (:mod:`~apf_mj.nav.stacking`). Frames follow
REP-103: x forward, y left, yaw counter-clockwise.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from apf_mj.nav.jit import kernel
from apf_mj.nav.params import check_numbers
from apf_mj.nav.perception import Outline
from apf_mj.nav.stacking import stack_one, stack_type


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
        w = limit_wheels(np.array([wanted], dtype=float), np.array([previous], dtype=float),
                         float(dt), stack_one(self))
        return WheelSpeeds(float(w[0, 0]), float(w[0, 1]))


DriveStack = stack_type(DiffDrive)
""":class:`DiffDrive` stacked over robots: the row type of their stack (:mod:`.stacking`)."""


@kernel
def limit_wheels(wanted: np.ndarray, previous: np.ndarray, dt: float, drive: Any
                 ) -> np.ndarray:
    """:meth:`DiffDrive.limit` for ``B`` robots.

    Args:
        wanted: Wanted wheel speeds, shape (B, 2) [rad/s].
        previous: The previous command, shape (B, 2) [rad/s].
        dt: Time since the previous command [s].
        drive: The robots' :data:`DriveStack`.

    Returns:
        The limited wheel speeds, shape (B, 2) [rad/s].
    """
    out = np.empty((len(wanted), 2))
    for b in range(len(wanted)):
        _limit(wanted[b, 0], wanted[b, 1], previous, b, dt, drive[b].max_wheel_speed,
               drive[b].max_wheel_accel, out)
    return out


@kernel
def wheel_speeds(v: np.ndarray, omega: np.ndarray, previous: np.ndarray, dt: float,
                 drive: Any) -> np.ndarray:
    """The wheel speeds (B, 2) [rad/s] of twists ``v`` [m/s], ``omega`` [rad/s] (B,) each.

    Held within the drive's limits (:func:`limit_wheels`) from the previous command
    ``previous`` (B, 2) [rad/s], ``dt`` [s] ago; ``drive`` is the robots' :data:`DriveStack`.
    """
    runs = len(v)
    out = np.empty((runs, 2))
    for b in range(runs):
        half = 0.5 * drive[b].track_width * omega[b]
        left = (v[b] - half) / drive[b].wheel_radius
        right = (v[b] + half) / drive[b].wheel_radius
        _limit(left, right, previous, b, dt, drive[b].max_wheel_speed, drive[b].max_wheel_accel,
               out)
    return out


@kernel
def _limit(left: float, right: float, previous: np.ndarray, b: int, dt: float, top: float,
           accel: float, out: np.ndarray) -> None:
    """Robot ``b``'s wheels, scaled to ``top`` [rad/s] and stepped at ``accel``, into ``out``."""
    peak = max(abs(left), abs(right))
    scale = top / peak if peak > top else 1.0
    step = accel * dt
    out[b, 0] = min(max(left * scale, previous[b, 0] - step), previous[b, 0] + step)
    out[b, 1] = min(max(right * scale, previous[b, 1] - step), previous[b, 1] + step)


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

    def turning_within(self, yaw_limit: float) -> HeadingParams:
        """These settings with the yaw rate at most ``yaw_limit``, a robot's own [rad/s]."""
        return dataclasses.replace(self, max_yaw_rate=min(self.max_yaw_rate, yaw_limit))


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-pi, pi) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


HeadingStack = stack_type(HeadingParams)
""":class:`HeadingParams` stacked over robots: the row type of their stack."""


def force_to_twist(
    force: np.ndarray, yaw: float, goal_distance: float, params: HeadingParams
) -> Twist:
    """Turn toward ``force`` and drive forward as far as the heading error allows.

    :func:`twists` of one robot with no obstacle in sight.

    Args:
        force: Resultant force in the world frame, shape (2,).
        yaw: Robot heading in the world frame [rad].
        goal_distance: Distance from the robot to the goal [m].
        params: Gains and speed limits.

    Returns:
        The commanded twist; zero when the force is zero.
    """
    v, omega = twists(np.asarray(force, dtype=float).reshape(1, 2), np.zeros((1, 2)),
                      np.array([float(yaw)]), np.array([[float(goal_distance), 0.0]]),
                      np.zeros((0, 2)), np.zeros(0, dtype=np.intp), stack_one(params),
                      _NO_BRAKE, Outline(0.0, 0.0, False))
    return Twist(float(v[0]), float(omega[0]))


_NO_BRAKE = stack_one(DiffDrive(1.0, 1.0, 1.0, 1.0))
"""A drive for :func:`force_to_twist`: with no obstacle, the drive's limits play no part."""


@kernel
def stopping_speed(clearance_ahead: float, deceleration: float, margin: float) -> float:
    """The fastest forward speed that can still stop before an obstacle [m/s].

    Args:
        clearance_ahead: Free distance ahead of the robot's outline [m]; ``inf`` gives ``inf``.
        deceleration: Deceleration the robot can count on [m/s^2].
        margin: Room to leave when stopped [m].
    """
    return math.sqrt(2.0 * deceleration * max(clearance_ahead - margin, 0.0))


@kernel
def twists(force: np.ndarray, position: np.ndarray, yaw: np.ndarray, goal: np.ndarray,
           grown: np.ndarray, owner: np.ndarray, heading: Any, drive: Any, outline: Any
           ) -> tuple[np.ndarray, np.ndarray]:
    """The twists of ``B`` robots before the safety layer: forward speeds, yaw rates (B,).

    Each robot turns toward its force (zero force: stand still), drives at its cruise speed
    scaled by ``cos(error)**align_exponent`` and slowed near the goal, and no faster than it
    can stop, braking at ``brake_fraction`` of its deceleration, ``stop_margin`` short of the
    nearest grown point within ``ahead_angle`` of its heading. A rectangle also turns no faster
    than its corners can stop before the nearest point, but at least ``min_turn``.

    Args:
        force: Resultant forces, shape (B, 2).
        position: Robot centres, shape (B, 2) [m].
        yaw: Headings, shape (B,) [rad].
        goal: Goals, shape (B, 2) [m].
        grown: Grown obstacle points of every robot, shape (K, 2) [m].
        owner: Robot index of each point, shape (K,).
        heading: The robots' :data:`HeadingStack`.
        drive: The robots' :data:`DriveStack`.
        outline: The robots' :class:`~apf_mj.nav.perception.Outline`.
    """
    half_length, half_width, rectangle = outline
    corner = math.hypot(half_length, half_width)
    runs = len(position)
    v, omega = np.empty(runs), np.empty(runs)
    nearest_ahead = np.full(runs, np.inf)
    nearest = np.full(runs, np.inf)
    for i in range(len(grown)):
        b = owner[i]
        ox, oy = grown[i, 0] - position[b, 0], grown[i, 1] - position[b, 1]
        clearance = math.hypot(ox, oy)
        bearing = math.atan2(oy, ox) - yaw[b]
        if abs((bearing + math.pi) % (2.0 * math.pi) - math.pi) <= heading[b].ahead_angle:
            nearest_ahead[b] = min(nearest_ahead[b], clearance)
        nearest[b] = min(nearest[b], clearance)
    for b in range(runs):
        fx, fy = force[b, 0], force[b, 1]
        if fx == 0.0 and fy == 0.0:
            v[b], omega[b] = 0.0, 0.0
        else:
            error = (math.atan2(fy, fx) - yaw[b] + math.pi) % (2.0 * math.pi) - math.pi
            top = heading[b].max_yaw_rate
            omega[b] = min(max(heading[b].heading_gain * error, -top), top)
            alignment = max(0.0, math.cos(error)) ** heading[b].align_exponent
            distance = math.hypot(goal[b, 0] - position[b, 0], goal[b, 1] - position[b, 1])
            v[b] = min(heading[b].cruise_speed, heading[b].approach_gain * distance) * alignment
        if len(grown) == 0:
            continue
        deceleration = heading[b].brake_fraction * drive[b].max_wheel_accel * \
            drive[b].wheel_radius
        margin = heading[b].stop_margin
        if v[b] > 0:
            v[b] = min(v[b], stopping_speed(nearest_ahead[b], deceleration, margin))
        if rectangle and omega[b] != 0.0:
            swing = stopping_speed(nearest[b], deceleration, margin) / corner
            omega[b] = math.copysign(min(abs(omega[b]), max(swing, heading[b].min_turn)),
                                     omega[b])
    return v, omega
