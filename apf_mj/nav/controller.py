"""The controller: sensed obstacle points -> potential field -> twist -> wheel speeds.

It knows nothing of MuJoCo. The run loop calls :meth:`Controller.update` once per control
period with the robot's pose and the obstacle points its perception found. A field
controller's update is one kernel, :func:`field_update`: the points grown by the outline, the
field, then :func:`steer`: the twist, the safety layer over the rays' hits and the wheel
limits. A method with state of its own (:class:`~apf_mj.nav.escape.EscapeController`) makes
its forces its own way and steers with :meth:`Controller._steer`, through the same kernels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np

from apf_mj.errors import ParameterError, check_kind, did_you_mean
from apf_mj.nav.drive import DiffDrive, HeadingParams, Twist, WheelSpeeds, twists, wheel_speeds
from apf_mj.nav.fields import (
    CLASSIC,
    FIELDS,
    ApfParams,
    Field,
    FieldKind,
    classic_forces,
    modified_forces,
)
from apf_mj.nav.jit import kernel
from apf_mj.nav.noise import NoiseParams
from apf_mj.nav.params import check_length, factory_kinds, is_number, override, short
from apf_mj.nav.perception import GROW_FLOOR, Outline, Percept, View, grow_points
from apf_mj.nav.roughness import NoiseBand
from apf_mj.nav.safety import SafetyParams, safe_twists, safe_wheels
from apf_mj.nav.stacking import stack_one
from apf_mj.nav.wall_fill import wall_points


def field_method(name: str) -> FieldKind:
    """The field of a field's name (:data:`~apf_mj.nav.fields.FIELDS`).

    Raises:
        ParameterError: ``name`` is not a known field; the message lists the known ones.
    """
    try:
        return FIELDS[name]
    except KeyError:
        raise ParameterError(
            f"unknown method {name!r}{did_you_mean(name, FIELDS, True)}; known: "
            f"{', '.join(FIELDS)}"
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
        scan_noise: The noise the run puts on the scan this controller is given: the
            simulation's, carried here from the settings to the run loop
            (:func:`~apf_mj.nav.methods.controller_for` sets it); the controller never reads it.
        yaw_limit: The robot's own yaw-rate limit [rad/s], which no setting exceeds, mid-run
            (:meth:`retune`) as at the start (:func:`~apf_mj.nav.methods.robot_settings`);
            none if not given.
        field_of_view: Where the robot's rays look from, and how far round
            (:func:`~apf_mj.nav.methods.controller_for` sets it): a ring's if not given.
    """

    method: str
    params: ApfParams
    drive: DiffDrive
    radius: float
    heading: HeadingParams = field(default_factory=HeadingParams)
    outline: Outline | None = None
    safety: SafetyParams = field(default_factory=SafetyParams)
    scan_noise: NoiseParams = field(default_factory=NoiseParams)
    yaw_limit: float = math.inf
    field_of_view: View = View()

    mode = "field"
    """What it is doing: ``field``, following its field; a controller of several modes
    (``escape``, ``recover``, ``boxed in``) sets its own."""
    reason = ""
    """Why it is in its mode, set with the mode; '' for a field controller."""

    def __post_init__(self) -> None:
        """Check the parts, resolve the method and start from rest.

        Raises:
            ParameterError: A part of the wrong kind, named: ``params must be ApfParams, not
                dict``; a ``radius`` or ``yaw_limit`` that is no number > 0.
        """
        self._check_parts()
        self._code = self._resolve_field().code  # a number: the controller pickles
        self._apf = stack_one(self.params)
        if self.outline is None:
            self.outline = Outline.circle(self.radius)
        self._heading = self.heading.capped(self.drive.max_speed)
        self._noise, self._band = NoiseBand(), 0.0
        self._settings = self._steering()
        self.field_settings = self._code, self._apf, self._settings
        """What :func:`field_update` takes of this controller, as it is now.

        Its field's code (:data:`~apf_mj.nav.fields.CLASSIC` or
        :data:`~apf_mj.nav.fields.MODIFIED`), the field's settings (a stack of one) and the
        steering's. The same tuple until the settings change (:meth:`retune`); an attribute,
        not a property, since a field run's drivers look at it every update.
        """
        self._wheels = WheelSpeeds(0.0, 0.0)

    def _check_parts(self) -> None:
        """Refuse parts of the wrong kind, naming the field, as a direct construction may give.

        A part made by a default factory (a subclass's too: ``escape``, ``tracking``) must be
        of the kind the factory makes.
        """
        check_kind(self.method, str, "method")
        check_kind(self.params, ApfParams, "params")
        check_kind(self.drive, DiffDrive, "drive")
        check_kind(self.outline, Outline, "outline", none_ok=True)
        check_kind(self.field_of_view, View, "field_of_view")
        for name, value, kind in factory_kinds(self):
            check_kind(value, kind, name)
        check_length(self.radius, "radius")
        if not (is_number(self.yaw_limit) and self.yaw_limit > 0):
            raise ParameterError(f"yaw_limit must be a number > 0 [rad/s], got "
                                 f"{short(self.yaw_limit)}")

    def _steering(self) -> SteerSettings:
        """The settings :func:`steer` takes, stacked for this one robot."""
        assert self.outline is not None  # set before
        return SteerSettings(stack_one(self._heading), stack_one(self.drive),
                             stack_one(self.band_safety), self.outline)

    @property
    def band_safety(self) -> SafetyParams:
        """The safety layer's settings with its band at least what the scans show."""
        if self._band <= self.safety.safety_band:
            return self.safety
        return replace(self.safety, safety_band=self._band)

    def _sense_noise(self, percept: Percept, position: np.ndarray, yaw: float) -> float:
        """Take the scan's ranges into the noise estimate; the safety band now [m].

        The layer's settings follow the band when it changes (:mod:`apf_mj.nav.roughness`).
        """
        band = self._noise.update(percept.ranges, position, yaw)
        if band != self._band:
            self._band = band
            self._settings = self._steering()
            self.field_settings = self._code, self._apf, self._settings
        return self.band_safety.safety_band

    def _resolve_field(self) -> FieldKind:
        """The field this controller follows."""
        return field_method(self.method)

    @property
    def rectangular(self) -> bool:
        """Whether the robot's outline is a rectangle (the Jackal's), not a circle."""
        return self.outline is not None and self.outline.rectangle

    @property
    def reach(self) -> float:
        """How far from the robot's centre obstacles matter to the field [m]."""
        return self.params.rho0 + self.radius

    def reset(self) -> None:
        """Forget the previous command and the scans' noise: the robot is at rest."""
        self._wheels = WheelSpeeds(0.0, 0.0)
        self._noise = NoiseBand()
        if self._band:
            self._band = 0.0
            self._settings = self._steering()
            self.field_settings = self._code, self._apf, self._settings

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

        The heading control stays within the drive's top speed and the robot's yaw-rate limit
        (:attr:`yaw_limit`), as at the start.

        Raises:
            ParameterError: As :meth:`tuned`; then nothing is changed.
        """
        self.params, heading, self.safety = self.tuned(values)
        self.heading = heading.turning_within(self.yaw_limit)
        self._heading = self.heading.capped(self.drive.max_speed)
        self._settings = self._steering()
        self._apf = stack_one(self.params)
        self.field_settings = self._code, self._apf, self._settings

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
        """Compute the wheel command for the current state, in one :func:`field_update`.

        Args:
            position: Robot centre in the world (2,) [m].
            yaw: Robot heading [rad].
            goal: Goal position (2,) [m].
            percept: What perception found; its ``points`` are the obstacles' nearest points,
                and the safety layer keeps the outline from its ``hits``.
            dt: Time since the previous update [s].
        """
        attractive, repulsive, v, omega, wheels, grown = field_update(
            _rows(percept.points), _rows(percept.hits), _rows(position), np.array([float(yaw)]),
            _rows(goal), np.array([self._wheels], dtype=float), float(dt), *self.field_settings)
        self._wheels = WheelSpeeds(float(wheels[0, 0]), float(wheels[0, 1]))
        return Command(Field(attractive[0], repulsive[0]), Twist(float(v[0]), float(omega[0])),
                       self._wheels, grown)

    def _steer(self, forces: Field, mode: str, grown: np.ndarray, position: np.ndarray,
               yaw: float, goal: np.ndarray, percept: Percept, dt: float) -> Command:
        """The command for ``forces`` through ``grown`` points: the second half of an update.

        The twist, the safety layer over the points :meth:`_known` gives, and the wheels; for
        methods that make their forces their own way.
        """
        known, slack = self._known(position, yaw, percept)
        known = np.ascontiguousarray(known, dtype=float).reshape(-1, 2)
        grown = np.ascontiguousarray(grown, dtype=float).reshape(-1, 2)
        v, omega, wheels = steer(
            np.ascontiguousarray(forces.total, dtype=float).reshape(1, 2),
            np.ascontiguousarray(position, dtype=float).reshape(1, 2), np.array([float(yaw)]),
            np.ascontiguousarray(goal, dtype=float).reshape(1, 2), grown,
            np.zeros(len(grown), dtype=np.intp),
            KnownPoints(known, np.zeros(len(known), dtype=np.intp), np.zeros(len(known))
                        if slack is None else np.ascontiguousarray(slack, dtype=float)),
            np.array([self._wheels], dtype=float), float(dt), self._settings)
        self._wheels = WheelSpeeds(float(wheels[0, 0]), float(wheels[0, 1]))
        return Command(forces, Twist(float(v[0]), float(omega[0])), self._wheels, grown, mode)

    def _known(self, position: np.ndarray, yaw: float, percept: Percept
               ) -> tuple[np.ndarray, np.ndarray | None]:
        """The points the safety layer keeps the outline from, (K, 2) [m], and their radii.

        Here every ray hit now, each a point (no radii: None), as :func:`field_update` takes
        them, and for a rectangle the points between two hits of one surface
        (:func:`~apf_mj.nav.wall_fill.wall_points`). Methods with a map of their own add what it
        remembers.
        """
        assert self.outline is not None  # Controller.__post_init__ sets it
        return wall_points(_rows(percept.hits), self.outline), None


class KnownPoints(NamedTuple):
    """The points the safety layer keeps the outlines from.

    Attributes:
        points: The points of every robot, shape (K, 2) [m].
        owner: Robot index of each point, shape (K,).
        slack: Radius of each point, shape (K,) [m]: a point stands for a disc around it.
    """

    points: np.ndarray
    owner: np.ndarray
    slack: np.ndarray


class SteerSettings(NamedTuple):
    """What :func:`steer` takes of the robots' settings.

    Attributes:
        heading: Their capped :class:`~apf_mj.nav.drive.HeadingParams`, stacked.
        drive: Their :class:`~apf_mj.nav.drive.DiffDrive`, stacked.
        safety: Their :class:`~apf_mj.nav.safety.SafetyParams`, stacked.
        outline: Their one :class:`~apf_mj.nav.perception.Outline`.
    """

    heading: Any
    drive: Any
    safety: Any
    outline: Outline


@kernel
def steer(force: np.ndarray, position: np.ndarray, yaw: np.ndarray, goal: np.ndarray,
          grown: np.ndarray, owner: np.ndarray, known: KnownPoints, previous: np.ndarray,
          dt: float, settings: SteerSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From resultant forces to limited wheel speeds, for ``B`` robots at once.

    Each robot turns toward its force, slows so that it can stop before the nearest obstacle
    ahead (and, for a rectangle, so that its swinging corners can stop before the nearest
    obstacle) (:func:`~apf_mj.nav.drive.twists`); the safety layer
    (:func:`~apf_mj.nav.safety.safe_twists`) then holds the twist to what can stop short of
    every known point, the wheels are held within the drive's limits
    (:func:`~apf_mj.nav.drive.wheel_speeds`), and the safety layer checks the motion of that
    wheel command (:func:`~apf_mj.nav.safety.safe_wheels`). A robot whose ``safety`` is 0 is
    left to the twist and the limits.

    Args:
        force: Resultant forces, shape (B, 2).
        position: Robot centres, shape (B, 2) [m].
        yaw: Headings, shape (B,) [rad].
        goal: Goals, shape (B, 2) [m].
        grown: Grown obstacle points of every robot, shape (K, 2) [m].
        owner: Robot index of each point, shape (K,).
        known: The points the safety layer keeps the outlines from.
        previous: The previous wheel command, shape (B, 2) [rad/s].
        dt: Time since the previous command [s].
        settings: The robots' settings.

    Returns:
        Forward speeds [m/s] and yaw rates [rad/s], shape (B,), and wheel speeds (B, 2) [rad/s].
    """
    heading, drive, safety, outline = settings
    points, point_owner, slack = known
    v, omega = twists(force, position, yaw, goal, grown, owner, heading, drive, outline)
    v, omega = safe_twists(v, omega, position, yaw, points, point_owner, slack, outline, drive,
                           safety, dt)
    wheels = wheel_speeds(v, omega, previous, dt, drive)
    wheels = safe_wheels(wheels, previous, position, yaw, points, point_owner, slack, outline,
                         drive, safety, dt)
    return v, omega, wheels


@kernel
def field_update(points: np.ndarray, hits: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                 goal: np.ndarray, previous: np.ndarray, dt: float, kind: int, apf: np.ndarray,
                 settings: SteerSettings
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                            np.ndarray]:
    """One update of a field controller: grow, field, :func:`steer` through the rays' hits.

    Args:
        points: The obstacles' nearest points, (M, 2) [m].
        hits: Every ray's hit point, NaN where it hit nothing, (N, 2) [m]: the safety layer's
            (:func:`~apf_mj.nav.wall_fill.wall_points`).
        position: The robot's centre, (1, 2) [m].
        yaw: Its heading, (1,) [rad].
        goal: The goal, (1, 2) [m].
        previous: The previous wheel command, (1, 2) [rad/s].
        dt: Time since the previous command [s].
        kind: The field (:data:`~apf_mj.nav.fields.CLASSIC` or
            :data:`~apf_mj.nav.fields.MODIFIED`).
        apf: The field's settings, a stack of one :data:`~apf_mj.nav.fields.ApfStack` row.
        settings: The robot's steering settings.

    Returns:
        The attractive and repulsive forces (1, 2), the twist ``v`` [m/s], ``omega`` [rad/s]
        (1,) each, the wheel speeds (1, 2) [rad/s] and the grown points (M, 2) [m].
    """
    grown = grow_points(points, position, yaw, settings.outline, GROW_FLOOR)
    owner = np.zeros(len(grown), dtype=np.intp)
    if kind == CLASSIC:
        attractive, repulsive = classic_forces(position, goal, grown, owner, apf)
    else:
        attractive, repulsive = modified_forces(position, goal, grown, owner, apf)
    known = wall_points(hits, settings.outline)
    v, omega, wheels = steer(attractive + repulsive, position, yaw, goal, grown, owner,
                             KnownPoints(known, np.zeros(len(known), dtype=np.intp),
                                         np.zeros(len(known))), previous, dt, settings)
    return attractive, repulsive, v, omega, wheels, grown


@kernel
def finite_rows(points: np.ndarray) -> np.ndarray:
    """The rows of ``points`` (N, 2) whose x is finite, in order: the rays that hit something."""
    count = 0
    for i in range(len(points)):
        if math.isfinite(points[i, 0]):
            count += 1
    finite = np.empty((count, 2))
    count = 0
    for i in range(len(points)):
        if math.isfinite(points[i, 0]):
            finite[count, 0], finite[count, 1] = points[i, 0], points[i, 1]
            count += 1
    return finite


def _rows(values: np.ndarray) -> np.ndarray:
    """``values`` as C-contiguous float rows (K, 2), the layout the kernels take."""
    return np.ascontiguousarray(values, dtype=float).reshape(-1, 2)
