"""The navigation methods by name, their settings, and the controller each one builds."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, TypeVar

from apf_mj.errors import ParameterError, check_kind, did_you_mean, given_twice
from apf_mj.nav.controller import Controller
from apf_mj.nav.drive import DiffDrive, HeadingParams
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.escape_params import EscapeParams
from apf_mj.nav.fields import FIELDS, ApfParams
from apf_mj.nav.moving import TrackedController, TrackedEscape
from apf_mj.nav.noise import NoiseParams
from apf_mj.nav.params import check_length, factory_kinds, field_names, is_number, override
from apf_mj.nav.perception import Outline, View
from apf_mj.nav.policy import POLICY_PREFIX, PolicyController, is_policy
from apf_mj.nav.safety import SafetyParams
from apf_mj.nav.track_params import RayLayout, TrackParams

T = TypeVar("T")
C = TypeVar("C", bound=Controller)

METHOD_NAMES = (*FIELDS, "escape")
"""``classic``: Khatib's APF. ``modified``: the paper's. ``escape``: modified plus a stuck
detector and a map-guided escape (beyond the paper). Besides these, ``policy:SPEC`` runs a
learned policy (:mod:`apf_mj.nav.policy`)."""


def check_method(name: str) -> str:
    """``name`` if it is a method: one of :data:`METHOD_NAMES`, or ``policy:`` and a spec.

    The spec is not loaded here (:func:`make_controller` does).

    Raises:
        ParameterError: It is not; the message lists the known ones.
    """
    if not isinstance(name, str):
        raise ParameterError(f"a method is a name, not {type(name).__name__} {name!r}; known: "
                             f"{', '.join(METHOD_NAMES)}, policy:PATH.zip, "
                             "policy:MODULE:FUNCTION")
    if name in METHOD_NAMES or (is_policy(name) and name[len(POLICY_PREFIX):].strip()):
        return name
    raise ParameterError(f"unknown method {name!r}{did_you_mean(name, METHOD_NAMES, True)}; "
                         f"known: {', '.join(METHOD_NAMES)}, "
                         "policy:PATH.zip, policy:MODULE:FUNCTION")


def check_once_each(names: Sequence[str]) -> None:
    """Refuse a list of methods that names one twice (``modified,modified``).

    Its runs would be run, written and counted twice over, or the second name dropped
    unsaid; neither is what was asked.

    Raises:
        ParameterError: Naming the method given twice.
    """
    twice = given_twice(names)
    if twice is not None:
        raise ParameterError(f"method {twice!r} is given twice; name each method once")


@dataclass(frozen=True)
class BodyParams:
    """How big the controller takes the robot to be.

    The field always measures clearance from the robot's true outline (its footprint). Where a
    circle has to stand for the robot (the escape's map, the reach of the oracle), its radius
    is the footprint's half width plus ``circle_fraction`` of the difference to the circle the
    footprint fits in.

    Attributes:
        circle_fraction: 0 (default) takes the footprint's half width, which plans a long robot
            through gaps as narrow as it is wide (a door), leaving the safety layer to keep its
            corners clear; 1 takes the circle the robot fits in, which closes gaps narrower
            than its diagonal [-]. A round robot's two are the same.
    """

    circle_fraction: float = 0.0

    def __post_init__(self) -> None:
        value = self.circle_fraction
        if not (math.isfinite(value) and 0.0 <= value <= 1.0):
            raise ParameterError(f"parameter circle_fraction must be from 0 to 1, got {value}")

    def radius(self, circumscribed: float, half_width: float) -> float:
        """The radius of the circle that stands for the robot [m]."""
        return half_width + self.circle_fraction * (circumscribed - half_width)


@dataclass(frozen=True)
class Settings:
    """Every setting a controller takes; ``--set NAME=VALUE`` and profiles set them by name."""

    apf: ApfParams = field(default_factory=ApfParams)
    escape: EscapeParams = field(default_factory=EscapeParams)
    heading: HeadingParams = field(default_factory=HeadingParams)
    body: BodyParams = field(default_factory=BodyParams)
    safety: SafetyParams = field(default_factory=SafetyParams)
    noise: NoiseParams = field(default_factory=NoiseParams)
    """The noise on the robot's rangefinders: a setting of the run, not of the controller;
    :func:`controller_for` hands it to the run with the controller (``scan_noise``)."""
    track: TrackParams = field(default_factory=TrackParams)
    given: frozenset[str] = frozenset()
    """The names a run gave (:meth:`with_values`: ``--set``, a profile, the API's mapping),
    even at their defaults: each wins over a robot file's setting (:func:`robot_settings`)."""

    def __post_init__(self) -> None:
        """Refuse a group of another kind (``Settings(apf={"eta": 1})``), naming it.

        The kernels would fail on it part way, with no word of which setting.
        """
        for name, value, kind in factory_kinds(self):
            if not isinstance(value, kind):
                raise ParameterError(f"Settings.{name} must be {kind.__name__}, not "
                                     f"{type(value).__name__}; or give the values by name, "
                                     "Settings().with_values({'eta': 1.5})")
        if not isinstance(self.given, frozenset) or not all(isinstance(name, str)
                                                            for name in self.given):
            raise ParameterError(f"Settings.given must be a frozenset of setting names, not "
                                 f"{type(self.given).__name__} {self.given!r}")

    def groups(self) -> dict[str, Any]:
        """The parameter dataclasses by field name, in declaration order."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name != "given"}

    def with_values(self, values: Mapping[str, str | float], text: bool = True) -> Settings:
        """A copy with the named settings replaced, and given; strings parsed if ``text``.

        Raises:
            ParameterError: A name is unknown or a value is not a number in range (or, unless
                ``text``, a string).
        """
        groups = self.groups()
        changed = dict(zip(groups, override(list(groups.values()), values, text), strict=True))
        return dataclasses.replace(self, **changed, given=self.given | frozenset(values))

    def for_world(self, moving: bool) -> Settings:
        """These settings for a run in a world that moves (movers or several robots) or not.

        ``track``'s default, -1 (auto), becomes 1 in a moving world and 0 in a static one
        (:meth:`~apf_mj.nav.track_params.TrackParams.for_world`); every other setting stays.
        Each way a run starts (``apf-mj run``, ``bench``, the Python API) asks this once.
        """
        return dataclasses.replace(self, track=self.track.for_world(moving))

    def values(self) -> dict[str, float]:
        """Every setting by name."""
        return {name: getattr(group, name) for group in self.groups().values()
                for name in field_names(group)}

    def overrides(self) -> dict[str, float]:
        """The settings a run chose, by name: what a bench's job hands on to its run.

        Those it gave (:attr:`given`), even at their defaults, and those not at their defaults
        (a ``Settings`` built in Python); ``Settings().with_values(s.overrides())`` is ``s``'s
        run again, with a robot file's settings where ``s`` left them.
        """
        default = Settings().values()
        return {name: value for name, value in self.values().items()
                if name in self.given or value != default[name]}


class RobotBody(Protocol):
    """What a controller needs to know of a robot (:class:`apf_mj.model.robot.Robot` has it).

    Read-only, so that a frozen dataclass such as ``Robot`` satisfies it.
    """

    @property
    def drive(self) -> DiffDrive:
        """Wheel radius, track width and wheel limits."""
        ...

    @property
    def radius(self) -> float:
        """Radius of the circle the robot fits in [m]."""
        ...

    @property
    def half_width(self) -> float:
        """Half the footprint's width across the wheels [m]."""
        ...

    @property
    def outline(self) -> Outline:
        """The footprint as an outline centred on ``base_link``."""
        ...

    @property
    def max_yaw_rate(self) -> float:
        """The robot's own yaw-rate limit; inf where it sets none [rad/s]."""
        ...



def controller_for(robot: RobotBody, method: str, settings: Settings | None = None) -> Controller:
    """The controller of ``method`` for ``robot``: :func:`make_controller` with its body.

    It runs with :func:`robot_settings`. A tracking controller (``track=1``) takes the
    robot's ray layout where it has one (``ray_bearings``, ``ray_spacing``, ``ray_circular``,
    as :class:`~apf_mj.model.robot.Robot` has them), and the run loop applies the scan noise
    (``scan_noise``).
    """
    check_body(robot)
    settings = robot_settings(robot, _settings_or_default(settings))
    controller = make_controller(method, robot.drive, robot.radius, robot.half_width, settings,
                                 robot.outline, ray_layout(robot))
    return fit_to(controller, robot, settings)


def ray_layout(robot: RobotBody) -> RayLayout:
    """Where ``robot``'s rays point, as :class:`~apf_mj.model.robot.Robot` has it.

    A body that does not say (a plain disc) has a ring of rays of bearings not known.
    """
    return RayLayout(getattr(robot, "ray_bearings", None),
                     float(getattr(robot, "ray_spacing", 0.0)),
                     bool(getattr(robot, "ray_circular", True)))


BODY_PARTS = ("drive", "radius", "half_width", "outline", "max_yaw_rate")
"""What :func:`controller_for` reads of a robot (:class:`RobotBody`)."""


def check_body(robot: object) -> None:
    """Refuse a ``robot`` that lacks a part of :class:`RobotBody`, naming what it lacks.

    Raises:
        ParameterError: ``robot must be a Robot (a scenario's .robot), not str: ...``.
    """
    missing = [name for name in BODY_PARTS if not hasattr(robot, name)]
    if missing:
        raise ParameterError(f"robot must be a Robot (a scenario's .robot), not "
                             f"{type(robot).__name__}: it has no {', '.join(missing)}")
    if not is_number(robot.max_yaw_rate) or not robot.max_yaw_rate > 0:  # type: ignore[attr-defined]
        raise ParameterError(f"robot max_yaw_rate must be a number > 0 (inf for none), got "
                             f"{robot.max_yaw_rate!r}")  # type: ignore[attr-defined]


def _settings_or_default(settings: object) -> Settings:
    """``settings``, or the defaults for None; anything else is refused by its kind."""
    if settings is None:
        return Settings()
    if not isinstance(settings, Settings):
        raise ParameterError(f"settings must be Settings or None, not "
                             f"{type(settings).__name__}; values by name are "
                             "Settings().with_values({'eta': 1.5})")
    return settings


def _check_parts(drive: object, radius: object, half_width: object, outline: object,
                 rays: object) -> None:
    """Refuse parts of a controller of the wrong kind, naming the argument.

    Raises:
        ParameterError: ``drive`` no :class:`DiffDrive`; ``radius`` or ``half_width`` (unless
            None) no finite number > 0 [m]; ``outline`` or ``rays`` neither None nor an
            :class:`Outline` or a :class:`RayLayout`.
    """
    if not isinstance(drive, DiffDrive):
        raise ParameterError(f"drive must be a DiffDrive, not {type(drive).__name__}")
    check_length(radius, "radius")
    if half_width is not None:
        check_length(half_width, "half_width")
    check_kind(outline, Outline, "outline", none_ok=True)
    check_kind(rays, RayLayout, "rays", none_ok=True)


def settings_now(controller: Controller, settings: Settings) -> Settings:
    """``settings`` with the field's, heading's and safety layer's as ``controller`` has them.

    What a run's record names, after a live viewer changed some mid-run
    (:meth:`~apf_mj.nav.controller.Controller.retune`).
    """
    return dataclasses.replace(settings, apf=controller.params, heading=controller.heading,
                               safety=controller.safety)


def fit_to(controller: C, robot: RobotBody, settings: Settings) -> C:
    """``controller``, handed what a run takes of ``robot`` beside the steering.

    The scan noise of ``settings`` (:func:`robot_settings`'), which the run loop applies, and
    the robot's yaw-rate limit, which no setting changed mid-run exceeds, and where its rays
    look (:class:`~apf_mj.nav.perception.View`).
    """
    controller.scan_noise = settings.noise
    controller.yaw_limit = robot.max_yaw_rate
    rays = ray_layout(robot)
    controller.field_of_view = View.of_rays(getattr(robot, "ray_origin", (0.0, 0.0)),
                                            rays.bearings, rays.circular)
    return controller


def robot_settings(robot: RobotBody, settings: Settings) -> Settings:
    """The settings ``robot`` runs with: ``settings`` with its robot file's in their place.

    The heading control's yaw rate is held to the robot's own limit where that is lower. The
    scan noise and the tracker's settings are the robot file's (``noise``, ``tracking``;
    a body without them sets none), except where the run gave its own (:func:`robot_first`).
    This is what a run's record names as its settings.
    """
    return dataclasses.replace(
        settings, heading=settings.heading.turning_within(robot.max_yaw_rate),
        track=robot_first(getattr(robot, "tracking", TrackParams()), settings.track,
                          settings.given),
        noise=robot_first(getattr(robot, "noise", NoiseParams()), settings.noise,
                          settings.given))


def robot_first(robot: T, run: T, given: frozenset[str] = frozenset()) -> T:
    """A run's settings (a frozen dataclass) with a robot file's where the run left them be.

    The robot file sets what suits the robot; a run's own setting wins where the run gave it
    (a name in ``given``, even at its default) or it is not the default (a ``Settings`` built
    in Python, or resolved for the world, as ``track``).
    """
    default: Any = type(run)()
    kept = {name: getattr(robot, name) for name in field_names(run)
            if name not in given and getattr(run, name) == getattr(default, name)}
    changed: T = dataclasses.replace(run, **kept)  # type: ignore[type-var]
    return changed


def make_controller(
    method: str,
    drive: DiffDrive,
    radius: float,
    half_width: float | None = None,
    settings: Settings | None = None,
    outline: Outline | None = None,
    rays: RayLayout | None = None,
) -> Controller:
    """The controller of ``method`` for a robot.

    Args:
        method: A name in :data:`METHOD_NAMES`, or ``policy:SPEC``.
        drive: The robot's wheels and limits.
        radius: Radius of the circle the robot fits in [m].
        half_width: Half the robot's width [m]; ``radius`` if not given.
        settings: Parameters of the field, the escape, the heading control, the body and the
            safety layer.
        outline: The robot's outline for the field's clearance; a circle of the grown radius
            if not given.
        rays: The rays' layout, for the tracker of a ``track=1`` controller.

    Raises:
        ParameterError: ``method`` is unknown; the message lists the known ones.
        InputError: ``method`` is a policy that cannot be loaded.
    """
    check_method(method)
    _check_parts(drive, radius, half_width, outline, rays)
    settings = _settings_or_default(settings)
    grown = settings.body.radius(radius, radius if half_width is None else half_width)
    if is_policy(method):
        from apf_mj.nav.policy_spec import load_policy

        return PolicyController(method, settings.apf, drive, grown, settings.heading, outline,
                                settings.safety, policy=load_policy(method))
    if settings.track.tracks:
        rays = rays or RayLayout()
        if method == "escape":
            return TrackedEscape("escape", settings.apf, drive, grown, settings.heading,
                                 outline, safety=settings.safety, escape=settings.escape,
                                 tracking=settings.track, rays=rays)
        if method in FIELDS:
            return TrackedController(method, settings.apf, drive, grown, settings.heading,
                                     outline, settings.safety, tracking=settings.track,
                                     rays=rays)
    if method == "escape":
        return EscapeController("escape", settings.apf, drive, grown, settings.heading,
                                outline, safety=settings.safety, escape=settings.escape)
    if method in FIELDS:
        return Controller(method, settings.apf, drive, grown, settings.heading, outline,
                          settings.safety)
    raise ParameterError(f"unknown method {method!r}{did_you_mean(method, METHOD_NAMES, True)}; "
                         f"known: {', '.join(METHOD_NAMES)}")
