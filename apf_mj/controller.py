"""The controller: sensed obstacle points -> potential field -> twist -> wheel speeds.

Pure NumPy; it knows nothing of MuJoCo. The run loop calls :meth:`Controller.update` once per
control period with the robot's pose and the obstacle points its perception found.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from apf_mj.drive import (
    DiffDrive,
    HeadingParams,
    Twist,
    WheelSpeeds,
    force_to_twist,
    stopping_speed,
)
from apf_mj.errors import ParameterError
from apf_mj.fields import ApfParams, Field, classic_field, modified_field
from apf_mj.perception import Outline, Percept, grow

FieldFunction = Callable[[np.ndarray, np.ndarray, np.ndarray, ApfParams], Field]

METHODS: dict[str, FieldFunction] = {
    "classic": classic_field,
    "modified": modified_field,
}
"""Potential-field methods by name: Khatib's classic APF and the paper's modified one."""


def field_method(name: str) -> FieldFunction:
    """The field function of a method.

    Raises:
        ParameterError: ``name`` is not a known method; the message lists the known ones.
    """
    try:
        return METHODS[name]
    except KeyError:
        raise ParameterError(
            f"unknown method {name!r}; known: {', '.join(METHODS)}"
        ) from None


class Command(NamedTuple):
    """One controller update's output.

    Attributes:
        field: Attractive and repulsive force at the robot [N, nominal].
        twist: Commanded body velocity.
        wheels: Commanded wheel speeds, within the drive's limits [rad/s].
        obstacles: The obstacle points the field acted through, grown by the robot radius [m].
        mode: What the controller is doing: ``field`` while it follows the potential field.
    """

    field: Field
    twist: Twist
    wheels: WheelSpeeds
    obstacles: np.ndarray
    mode: str = "field"


@dataclass
class Controller:
    """A potential-field controller for a differential-drive robot.

    Attributes:
        method: Name of the field method, a key of :data:`METHODS`.
        params: Field gains and distances.
        drive: The robot's wheel geometry and limits.
        radius: Radius obstacles are grown by where a circle stands for the robot (planning,
            reach) [m].
        heading: How a force becomes a twist.
        outline: The robot's outline, from which the field measures clearance; a circle of
            ``radius`` if not given.
    """

    method: str
    params: ApfParams
    drive: DiffDrive
    radius: float
    heading: HeadingParams = field(default_factory=HeadingParams)
    outline: Outline | None = None

    def __post_init__(self) -> None:
        """Resolve the method and start from rest."""
        self._field = self._resolve_field()
        if self.outline is None:
            self.outline = Outline.circle(self.radius)
        self._heading = dataclasses.replace(
            self.heading, cruise_speed=min(self.heading.cruise_speed, self.drive.max_speed)
        )
        self._wheels = WheelSpeeds(0.0, 0.0)

    def _resolve_field(self) -> FieldFunction:
        """The field function this controller follows."""
        return field_method(self.method)

    def reset(self) -> None:
        """Forget the previous command: the robot is at rest."""
        self._wheels = WheelSpeeds(0.0, 0.0)

    def update(
        self, position: np.ndarray, yaw: float, goal: np.ndarray, percept: Percept, dt: float
    ) -> Command:
        """Compute the wheel command for the current state.

        Args:
            position: Robot centre in the world (2,) [m].
            yaw: Robot heading [rad].
            goal: Goal position (2,) [m].
            percept: What perception found; its ``points`` are the obstacles' nearest points.
            dt: Time since the previous update [s].
        """
        grown = grow(percept.points, position, yaw, self.outline)
        forces, mode, grown = self._forces(position, yaw, goal, grown, percept, dt)
        distance = float(np.linalg.norm(goal - position))
        twist = force_to_twist(forces.total, yaw, distance, self._heading)
        twist = self._brake(twist, position, yaw, grown)
        wheels = self.drive.limit(self.drive.wheels(twist), self._wheels, dt)
        self._wheels = wheels
        return Command(forces, twist, wheels, grown, mode)

    def _brake(self, twist: Twist, position: np.ndarray, yaw: float,
               grown: np.ndarray) -> Twist:
        """Slow down so the robot can stop before it touches an obstacle.

        Driving forward, it must be able to stop before the nearest obstacle ahead. Turning, a
        rectangle's corners swing out: they must be able to stop before the nearest obstacle.
        """
        if len(grown) == 0:
            return twist
        offsets = grown - position[None, :]
        clearances = np.hypot(offsets[:, 0], offsets[:, 1])
        deceleration = self._heading.brake_fraction * self.drive.max_wheel_accel \
            * self.drive.wheel_radius
        margin = self._heading.stop_margin
        v, omega = twist
        if v > 0:
            bearings = np.arctan2(offsets[:, 1], offsets[:, 0]) - yaw
            ahead = np.abs(np.angle(np.exp(1j * bearings))) <= self._heading.ahead_angle
            if ahead.any():
                v = min(v, stopping_speed(float(np.min(clearances[ahead])), deceleration,
                                          margin))
        if self.outline.rectangle and omega != 0.0:
            corner = math.hypot(self.outline.half_length, self.outline.half_width)
            swing = stopping_speed(float(np.min(clearances)), deceleration, margin) / corner
            omega = math.copysign(min(abs(omega), max(swing, self._heading.min_turn)), omega)
        return Twist(v, omega)

    def _forces(self, position: np.ndarray, yaw: float, goal: np.ndarray, grown: np.ndarray,
                percept: Percept, dt: float) -> tuple[Field, str, np.ndarray]:
        """The field at the robot, the mode, and the grown obstacle points the field used.

        Methods with state of their own override it.
        """
        return self._field(position, goal, grown, self.params), "field", grown

