"""The controller: sensed obstacle points -> potential field -> twist -> wheel speeds.

Pure NumPy; it knows nothing of MuJoCo. The run loop calls :meth:`Controller.update` once per
control period with the robot's pose and the obstacle points its perception found.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.nav import compiled
from apf_mj.nav.drive import (
    DiffDrive,
    HeadingParams,
    Twist,
    WheelSpeeds,
    forces_to_twists,
    limit_wheels,
    stopping_speeds,
)
from apf_mj.nav.fields import FIELDS, MIN_RHO, ApfParams, Field, classic_field, modified_field
from apf_mj.nav.params import override
from apf_mj.nav.perception import GROW_FLOOR, Outline, Percept, grow
from apf_mj.nav.safety import SAMPLES, SafetyParams, safe_twists, safe_wheels
from apf_mj.nav.stacking import Stack, stack_one

FieldFunction = Callable[[np.ndarray, np.ndarray, np.ndarray, ApfParams], Field]

def field_method(name: str) -> FieldFunction:
    """The field function of a field's name (:data:`~apf_mj.nav.fields.FIELDS`).

    Raises:
        ParameterError: ``name`` is not a known field; the message lists the known ones.
    """
    try:
        return FIELDS[name].field
    except KeyError:
        raise ParameterError(
            f"unknown method {name!r}; known: {', '.join(FIELDS)}"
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
        method: Name of the field method, a key of :data:`~apf_mj.nav.fields.FIELDS`.
        params: Field gains and distances.
        drive: The robot's wheel geometry and limits.
        radius: Radius obstacles are grown by where a circle stands for the robot (planning,
            reach) [m].
        heading: How a force becomes a twist.
        outline: The robot's outline, from which the field measures clearance; a circle of
            ``radius`` if not given.
        safety: The safety layer under the commands (:mod:`apf_mj.nav.safety`).
    """

    method: str
    params: ApfParams
    drive: DiffDrive
    radius: float
    heading: HeadingParams = field(default_factory=HeadingParams)
    outline: Outline | None = None
    safety: SafetyParams = field(default_factory=SafetyParams)

    def __post_init__(self) -> None:
        """Resolve the method and start from rest."""
        self._field = self._resolve_field()
        if self.outline is None:
            self.outline = Outline.circle(self.radius)
        self._heading = self.heading.capped(self.drive.max_speed)
        self._heading_stack, self._drive_stack = stack_one(self._heading), stack_one(self.drive)
        self._safety_stack = stack_one(self.safety)
        self._wheels = WheelSpeeds(0.0, 0.0)
        self._pack()

    def _pack(self) -> None:
        """The settings as the fused kernel takes them, where this controller can use it.

        A plain field controller (the paper's two fields, nothing overridden) runs its whole
        update in one compiled call (:func:`~apf_mj.nav.compiled.field_update`), the same
        kernels in the same order as :meth:`update` calls them one by one.
        """
        kinds: dict[FieldFunction, int] = {classic_field: compiled.CLASSIC,
                                           modified_field: compiled.MODIFIED}
        plain = type(self)._forces is Controller._forces and type(self)._known is Controller._known
        self._fused = kinds.get(self._field) if plain else None
        assert self.outline is not None  # set before
        self._packed = compiled.pack_field_settings(self.params, self._heading, self.drive,
                                                    self.safety, self.outline)

    def _resolve_field(self) -> FieldFunction:
        """The field function this controller follows."""
        return field_method(self.method)

    @property
    def reach(self) -> float:
        """How far from the robot's centre obstacles matter to the field [m]."""
        return self.params.rho0 + self.radius

    def reset(self) -> None:
        """Forget the previous command: the robot is at rest."""
        self._wheels = WheelSpeeds(0.0, 0.0)

    def tuned(self, values: Mapping[str, str | float]) -> tuple[ApfParams, HeadingParams,
                                                                 SafetyParams]:
        """The field's, heading control's and safety layer's settings with ``values`` set.

        Checks without changing anything, as ``--set`` checks.

        Raises:
            ParameterError: A name is not one of these settings, or a value is out of range.
        """
        params, heading, safety = override([self.params, self.heading, self.safety], values)
        return params, heading, safety

    def retune(self, values: Mapping[str, str | float]) -> None:
        """Set settings by name mid-run (:meth:`tuned`); the next update uses them.

        The heading control stays within the drive's top speed, as at the start.

        Raises:
            ParameterError: As :meth:`tuned`; then nothing is changed.
        """
        self.params, self.heading, self.safety = self.tuned(values)
        self._heading = self.heading.capped(self.drive.max_speed)
        self._heading_stack, self._safety_stack = stack_one(self._heading), stack_one(self.safety)
        self._pack()

    @property
    def wheels(self) -> WheelSpeeds:
        """The last command's wheel speeds, from which the next update's limits start [rad/s]."""
        return self._wheels

    @wheels.setter
    def wheels(self, wheels: WheelSpeeds) -> None:
        self._wheels = wheels

    def new_goal(self, goal: np.ndarray) -> None:
        """The goal has moved to ``goal`` (2,) [m] mid-run; the field has nothing to forget."""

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
        assert self.outline is not None  # __post_init__ sets it
        if self._fused is not None and compiled.enabled():
            return self._fused_update(position, yaw, goal, percept, dt)
        grown = grow(percept.points, position, yaw, self.outline)
        forces, mode, grown = self._forces(position, yaw, goal, grown, percept, dt)
        return self._steer(forces, mode, grown, position, yaw, goal, percept, dt)

    def _steer(self, forces: Field, mode: str, grown: np.ndarray, position: np.ndarray,
               yaw: float, goal: np.ndarray, percept: Percept, dt: float) -> Command:
        """The command for ``forces`` through ``grown`` points: the second half of an update.

        The twist, the safety layer over the points :meth:`_known` gives, and the wheels.
        """
        assert self.outline is not None  # __post_init__ sets it
        known, slack = self._known(position, yaw, percept)
        previous = np.array([self._wheels], dtype=float)
        if compiled.enabled():
            known = np.ascontiguousarray(known, dtype=float).reshape(-1, 2)
            v, omega, wheels = compiled.steer_update(
                self._packed, np.ascontiguousarray(forces.total, dtype=float).reshape(1, 2),
                np.ascontiguousarray(position, dtype=float).reshape(1, 2),
                np.array([yaw], dtype=float), np.ascontiguousarray(goal, dtype=float).reshape(1, 2),
                np.ascontiguousarray(grown, dtype=float).reshape(-1, 2), known,
                np.zeros(len(known)) if slack is None else np.ascontiguousarray(slack, dtype=float),
                previous, float(dt), SAMPLES)
        else:
            v, omega, wheels = steer(
                forces.total.reshape(1, 2), position.reshape(1, 2), np.array([yaw]),
                goal.reshape(1, 2), grown, np.zeros(len(grown), dtype=np.intp),
                self._heading_stack, self._drive_stack, self.outline, previous, dt,
                known, np.zeros(len(known), dtype=np.intp), self._safety_stack, slack)
        self._wheels = WheelSpeeds(float(wheels[0, 0]), float(wheels[0, 1]))
        return Command(forces, Twist(float(v[0]), float(omega[0])), self._wheels, grown, mode)

    def _fused_update(self, position: np.ndarray, yaw: float, goal: np.ndarray,
                      percept: Percept, dt: float) -> Command:
        """:meth:`update` in one call of :func:`~apf_mj.nav.compiled.field_update`."""
        assert self._fused is not None  # asked only then
        attractive, repulsive, v, omega, wheels, grown = compiled.field_update(
            self._fused, self._packed, np.ascontiguousarray(position, dtype=float).reshape(1, 2),
            np.array([yaw], dtype=float), np.ascontiguousarray(goal, dtype=float).reshape(1, 2),
            np.ascontiguousarray(percept.points, dtype=float).reshape(-1, 2),
            np.ascontiguousarray(percept.hits, dtype=float).reshape(-1, 2),
            np.array([self._wheels], dtype=float), float(dt), MIN_RHO, GROW_FLOOR, SAMPLES)
        self._wheels = WheelSpeeds(float(wheels[0, 0]), float(wheels[0, 1]))
        return Command(Field(attractive[0], repulsive[0]), Twist(float(v[0]), float(omega[0])),
                       self._wheels, grown, "field")

    def _forces(self, position: np.ndarray, yaw: float, goal: np.ndarray, grown: np.ndarray,
                percept: Percept, dt: float) -> tuple[Field, str, np.ndarray]:
        """The field at the robot, the mode, and the grown obstacle points the field used.

        Methods with state of their own override it.
        """
        return self._field(position, goal, grown, self.params), "field", grown

    def _known(self, position: np.ndarray, yaw: float, percept: Percept
               ) -> tuple[np.ndarray, np.ndarray | None]:
        """The points the safety layer keeps the outline from, (K, 2) [m], and their radii.

        Here every ray hit now, each a point (no radii: None). Methods with a map of their own
        add what it remembers.
        """
        hits = percept.hits
        return (hits[np.isfinite(hits[:, 0])] if len(hits) else hits.reshape(0, 2)), None


def _per_run_min(owner: np.ndarray, values: np.ndarray, runs: int) -> np.ndarray:
    """The smallest of each run's ``values``, ``inf`` for a run with none, shape (B,)."""
    if runs == 1:
        return np.array([values.min() if len(values) else np.inf])
    smallest = np.full(runs, np.inf)
    np.minimum.at(smallest, owner, values)
    return smallest


def steer(force: np.ndarray, position: np.ndarray, yaw: np.ndarray, goal: np.ndarray,
          grown: np.ndarray, owner: np.ndarray, heading: Stack, drive: Stack,
          outline: Outline, previous: np.ndarray, dt: float,
          known: np.ndarray | None = None, known_owner: np.ndarray | None = None,
          safety: Stack | None = None, known_slack: np.ndarray | None = None
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From resultant forces to limited wheel speeds, for ``B`` robots at once.

    Each robot turns toward its force, slows so that it can stop before the nearest obstacle
    ahead (and, for a rectangle, so that its swinging corners can stop before the nearest
    obstacle); the safety layer (:func:`~apf_mj.nav.safety.safe_twists`) then holds the twist
    to what can stop short of every known point, and the wheels are held within the drive's
    limits.

    Args:
        force: Resultant forces, shape (B, 2).
        position: Robot centres, shape (B, 2) [m].
        yaw: Headings, shape (B,) [rad].
        goal: Goals, shape (B, 2) [m].
        grown: Grown obstacle points of every robot, shape (K, 2) [m].
        owner: Robot index of each point, shape (K,).
        heading: :class:`HeadingParams` stacked over the robots.
        drive: :class:`DiffDrive` stacked over the robots.
        outline: The robots' outline.
        previous: The previous wheel command, shape (B, 2) [rad/s].
        dt: Time since the previous command [s].
        known: Every point the safety layer keeps the outlines from, shape (L, 2) [m]; none
            (no safety layer) if not given.
        known_owner: Robot index of each known point, shape (L,).
        safety: :class:`~apf_mj.nav.safety.SafetyParams` stacked over the robots.
        known_slack: Radius of each known point, shape (L,) [m]; all 0 if not given.

    Returns:
        Forward speeds [m/s] and yaw rates [rad/s], shape (B,), and wheel speeds (B, 2) [rad/s].
    """
    v, omega = twists(force, position, yaw, goal, grown, owner, heading, drive, outline)
    if known is not None and safety is not None:
        assert known_owner is not None  # given with ``known``
        v, omega = safe_twists(v, omega, position, yaw, known, known_owner, outline, drive,
                               safety, dt, known_slack)
    wheels = wheel_speeds(v, omega, previous, dt, drive)
    if known is not None and safety is not None:
        assert known_owner is not None  # given with ``known``
        wheels = safe_wheels(wheels, previous, position, yaw, known, known_owner, outline, drive,
                             safety, dt, known_slack)
    return v, omega, wheels


def wheel_speeds(v: np.ndarray, omega: np.ndarray, previous: np.ndarray, dt: float,
                 drive: Stack) -> np.ndarray:
    """The wheel speeds (B, 2) [rad/s] of twists ``v`` [m/s], ``omega`` [rad/s] (B,) each.

    Held within the drive's limits (:func:`~apf_mj.nav.drive.limit_wheels`) from the previous
    command ``previous`` (B, 2) [rad/s], ``dt`` [s] ago.
    """
    if compiled.enabled():
        return compiled.wheels(
            np.ascontiguousarray(v, dtype=float), np.ascontiguousarray(omega, dtype=float),
            np.ascontiguousarray(previous, dtype=float), float(dt), drive.track_width,
            drive.wheel_radius, drive.max_wheel_speed, drive.max_wheel_accel)
    half = 0.5 * drive.track_width * omega
    wanted = np.empty((len(v), 2))
    wanted[:, 0] = (v - half) / drive.wheel_radius
    wanted[:, 1] = (v + half) / drive.wheel_radius
    return limit_wheels(wanted, previous, dt, drive)


def twists(force: np.ndarray, position: np.ndarray, yaw: np.ndarray, goal: np.ndarray,
           grown: np.ndarray, owner: np.ndarray, heading: Stack, drive: Stack,
           outline: Outline) -> tuple[np.ndarray, np.ndarray]:
    """The twists of :func:`steer` before the safety layer: forward speeds, yaw rates (B,).

    Arguments as there.
    """
    if compiled.enabled():
        corner = math.hypot(outline.half_length, outline.half_width)
        return compiled.twists(
            np.ascontiguousarray(force, dtype=float), np.ascontiguousarray(position, dtype=float),
            np.ascontiguousarray(yaw, dtype=float), np.ascontiguousarray(goal, dtype=float),
            np.ascontiguousarray(grown, dtype=float).reshape(-1, 2),
            np.ascontiguousarray(owner, dtype=np.intp), heading.cruise_speed,
            heading.heading_gain, heading.max_yaw_rate, heading.align_exponent,
            heading.approach_gain, heading.brake_fraction, heading.stop_margin,
            heading.ahead_angle, heading.min_turn, drive.max_wheel_accel, drive.wheel_radius,
            bool(outline.rectangle), corner)
    to_goal = goal - position
    v, omega = forces_to_twists(force, yaw, np.hypot(to_goal[:, 0], to_goal[:, 1]), heading)
    if len(grown):
        runs = len(position)
        offsets = grown - position[owner]
        clearances = np.hypot(offsets[:, 0], offsets[:, 1])
        bearing = np.arctan2(offsets[:, 1], offsets[:, 0]) - yaw[owner]
        off_heading = np.abs((bearing + math.pi) % (2.0 * math.pi) - math.pi)
        ahead = off_heading <= heading.ahead_angle[owner]
        deceleration = heading.brake_fraction * drive.max_wheel_accel * drive.wheel_radius
        nearest_ahead = _per_run_min(owner[ahead], clearances[ahead], runs)
        v = np.where(v > 0, np.minimum(v, stopping_speeds(nearest_ahead, deceleration,
                                                          heading.stop_margin)), v)
        if outline.rectangle:
            nearest = _per_run_min(owner, clearances, runs)
            corner = math.hypot(outline.half_length, outline.half_width)
            swing = stopping_speeds(nearest, deceleration, heading.stop_margin) / corner
            omega = np.where(omega != 0.0, np.copysign(
                np.minimum(np.abs(omega), np.maximum(swing, heading.min_turn)), omega), omega)
    return v, omega
