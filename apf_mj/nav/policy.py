"""A learned policy as a method: observation -> normalised twist -> the drive every method has.

A policy sees one flat observation per robot (:func:`observations`) and answers one action,
a twist normalised by the robot's limits (:class:`TwistLimits`). The twist then goes through
the same layers as every method's (:func:`drive_actions`): the safety layer
(:func:`~apf_mj.nav.safety.safe_twists`), the wheels' speed and acceleration limits
(:func:`~apf_mj.nav.drive.wheel_speeds`) and the check of the wheel command
(:func:`~apf_mj.nav.safety.safe_wheels`). :class:`PolicyController` is that method for the
loop; the Gymnasium environment (:mod:`apf_mj.rl`) uses the same kernels.

The observation of a robot with ``N`` rays is ``N + 5`` numbers, each within [-1, 1]:

========  ==========================================================  =========
index     what                                                        range
========  ==========================================================  =========
0..N-1    each ray's range over its cutoff, by bearing; 1 for no hit  [0, 1]
N         goal distance ``d`` [m] as ``d / (d + distance_scale)``     [0, 1)
N+1       cosine of the goal's bearing in the robot's frame           [-1, 1]
N+2       sine of that bearing (positive: the goal is to the left)    [-1, 1]
N+3       measured left wheel speed over the wheels' limit            [-1, 1]
N+4       measured right wheel speed over the wheels' limit           [-1, 1]
========  ==========================================================  =========

The action is (v / v_max, omega / omega_max), each within [-1, 1]: forward speed over the
robot's top speed [m/s], yaw rate (counter-clockwise positive) over its top yaw rate [rad/s].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from apf_mj.errors import InputError
from apf_mj.nav.controller import Command, Controller, KnownPoints
from apf_mj.nav.drive import DiffDrive, Twist, WheelSpeeds, wheel_speeds
from apf_mj.nav.fields import FIELDS, Field, FieldKind
from apf_mj.nav.jit import kernel
from apf_mj.nav.params import check_numbers
from apf_mj.nav.perception import Percept
from apf_mj.nav.safety import safe_twists, safe_wheels
from apf_mj.nav.stacking import stack_one
from apf_mj.nav.wall_fill import wall_points

POLICY_PREFIX = "policy:"
"""A method named ``policy:SPEC`` runs the policy ``SPEC`` (:mod:`apf_mj.nav.policy_spec`)."""

EXTRA = 5
"""Observation entries past the rays: goal distance, bearing's cosine and sine, two wheels."""

Policy = Callable[[np.ndarray], Any]
"""A policy: one observation (``N + 5``,) float32 -> one action (2,) in [-1, 1]."""


def is_policy(method: str) -> bool:
    """Whether ``method`` names a policy (``policy:SPEC``)."""
    return method.startswith(POLICY_PREFIX)


@dataclass(frozen=True)
class ObservationParams:
    """How the observation is scaled.

    Attributes:
        distance_scale: The goal distance ``d`` [m] is observed as ``d / (d + distance_scale)``:
            0 at the goal, 1/2 at this distance, never quite 1 [m].
    """

    distance_scale: float = 2.0

    def __post_init__(self) -> None:
        check_numbers(self, label="observation setting")


class TwistLimits(NamedTuple):
    """What an action of 1 means.

    Attributes:
        speed: Forward speed of an action ``v`` of 1 [m/s].
        yaw_rate: Yaw rate of an action ``omega`` of 1 [rad/s].
    """

    speed: float
    yaw_rate: float

    @classmethod
    def of(cls, drive: DiffDrive, max_yaw_rate: float) -> TwistLimits:
        """The robot's top speed, and the least of ``max_yaw_rate`` [rad/s] and a spin's."""
        spin = 2.0 * drive.max_speed / drive.track_width
        return cls(drive.max_speed, min(float(max_yaw_rate), spin))

    def action(self, twist: Twist) -> np.ndarray:
        """``twist`` as an action (2,) float32, each part clipped to [-1, 1]."""
        return np.clip(np.array([twist.v / self.speed, twist.omega / self.yaw_rate],
                                dtype=np.float32), -1.0, 1.0)


def observation_size(rays: int) -> int:
    """The observation's length for a robot of ``rays`` rays."""
    return rays + EXTRA


@kernel
def observations(ranges: np.ndarray, cutoff: np.ndarray, position: np.ndarray,
                 yaw: np.ndarray, goal: np.ndarray, measured: np.ndarray, top: float,
                 distance_scale: float) -> np.ndarray:
    """The observations of ``B`` robots, (B, N + 5) float32 (the module's table).

    Args:
        ranges: Ranges by bearing, ``inf`` for no hit, (B, N) [m].
        cutoff: The rays' cutoffs, (N,) [m].
        position: Robot centres, (B, 2) [m].
        yaw: Headings, (B,) [rad].
        goal: Goals, (B, 2) [m].
        measured: Measured wheel speeds (left, right), (B, 2) [rad/s].
        top: The wheels' speed limit [rad/s].
        distance_scale: As :class:`ObservationParams` [m].
    """
    runs, rays = ranges.shape
    out = np.empty((runs, rays + EXTRA), dtype=np.float32)
    for b in range(runs):
        for k in range(rays):
            r = ranges[b, k]
            out[b, k] = 1.0 if not r < cutoff[k] else max(r, 0.0) / cutoff[k]
        dx, dy = goal[b, 0] - position[b, 0], goal[b, 1] - position[b, 1]
        d = math.sqrt(dx * dx + dy * dy)
        bearing = math.atan2(dy, dx) - yaw[b]
        out[b, rays] = d / (d + distance_scale)
        out[b, rays + 1] = math.cos(bearing)
        out[b, rays + 2] = math.sin(bearing)
        out[b, rays + 3] = min(max(measured[b, 0] / top, -1.0), 1.0)
        out[b, rays + 4] = min(max(measured[b, 1] / top, -1.0), 1.0)
    return out


@kernel
def drive_actions(actions: np.ndarray, limits: np.ndarray, position: np.ndarray,
                  yaw: np.ndarray, known: KnownPoints, previous: np.ndarray, dt: float,
                  drive: Any, safety: Any, outline: Any
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The wheel commands of ``B`` robots' actions, through the layers of every method.

    Each action is clipped to [-1, 1] and scaled by its robot's limits; the safety layer
    holds the twist to what can stop short of every known point
    (:func:`~apf_mj.nav.safety.safe_twists`; nothing where ``safety`` is 0), the wheels
    are held within the drive's limits (:func:`~apf_mj.nav.drive.wheel_speeds`) and the
    wheel command's motion is checked (:func:`~apf_mj.nav.safety.safe_wheels`), as
    :func:`~apf_mj.nav.controller.steer` does for the fields.

    Args:
        actions: Normalised twists (v, omega), (B, 2).
        limits: Each robot's :class:`TwistLimits`, (B, 2) [m/s, rad/s].
        position: Robot centres, (B, 2) [m].
        yaw: Headings, (B,) [rad].
        known: The points the safety layer keeps the outlines from.
        previous: The previous wheel commands, (B, 2) [rad/s].
        dt: Time since the previous command [s].
        drive: The robots' :data:`~apf_mj.nav.drive.DriveStack`.
        safety: The robots' :data:`~apf_mj.nav.safety.SafetyStack`.
        outline: The robots' one :class:`~apf_mj.nav.perception.Outline`.

    Returns:
        Forward speeds [m/s] and yaw rates [rad/s] after the safety layer, (B,) each, and the
        wheel speeds (B, 2) [rad/s].
    """
    runs = len(actions)
    v, omega = np.empty(runs), np.empty(runs)
    for b in range(runs):
        a, w = actions[b, 0], actions[b, 1]
        a = 0.0 if not math.isfinite(a) else min(max(a, -1.0), 1.0)
        w = 0.0 if not math.isfinite(w) else min(max(w, -1.0), 1.0)
        v[b], omega[b] = a * limits[b, 0], w * limits[b, 1]
    points, owner, slack = known
    v, omega = safe_twists(v, omega, position, yaw, points, owner, slack, outline, drive,
                           safety, dt)
    wheels = wheel_speeds(v, omega, previous, dt, drive)
    wheels = safe_wheels(wheels, previous, position, yaw, points, owner, slack, outline, drive,
                         safety, dt)
    return v, omega, wheels


@dataclass
class PolicyController(Controller):
    """A learned policy driving the robot: the ``policy:SPEC`` method.

    The field settings it carries are unused; its heading settings give its top yaw rate, its
    safety settings the safety layer under its actions.

    Attributes:
        policy: Observation -> action; None where the actions come from elsewhere (the
            Gymnasium environment's ``step``).
        observation: How the observation is scaled.
    """

    policy: Policy | None = None
    observation: ObservationParams = field(default_factory=ObservationParams)

    def __getstate__(self) -> dict[str, Any]:
        """Its state for pickling, without its policy.

        A recorder in another process needs its settings only, and a policy from a file or a
        model need not pickle.
        """
        state = dict(self.__dict__)
        state["policy"] = None
        return state

    def _resolve_field(self) -> FieldKind:
        """A policy follows no field; the field settings' code is the modified field's."""
        return FIELDS["modified"]

    @property
    def limits(self) -> TwistLimits:
        """What an action of 1 means: the top speed and yaw rate this method allows."""
        return TwistLimits.of(self.drive, self.heading.max_yaw_rate)

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The policy's action (2,) for one observation.

        Raises:
            InputError: There is no policy, it raised an exception, or it answered something
                other than two finite numbers.
        """
        if self.policy is None:
            raise InputError(f"method {self.method}: no policy to ask")
        try:
            answer = self.policy(observation)
        except Exception as exc:  # noqa: BLE001 - the user's code: its failure is bad input
            words = str(exc).strip().splitlines()
            raise InputError(f"method {self.method}: the policy failed with "
                             f"{type(exc).__name__}" + (f": {words[0]}" if words else "")) \
                from None
        if isinstance(answer, tuple) and len(answer) == 2 and not np.isscalar(answer[0]):
            answer = answer[0]  # Stable-Baselines3's predict: (action, state)
        try:
            action = np.asarray(answer, dtype=float).reshape(2)
        except (TypeError, ValueError):
            raise InputError(f"method {self.method}: the policy answered {_described(answer)}, "
                             "not two numbers (v, omega)") from None
        if not np.isfinite(action).all():
            raise InputError(f"method {self.method}: the policy answered {action.tolist()}, "
                             "not finite numbers")
        return action

    def update(self, position: np.ndarray, yaw: float, goal: np.ndarray, percept: Percept,
               dt: float, measured: tuple[float, float] | None = None,
               cutoff: np.ndarray | None = None) -> Command:
        """One update: observe, ask the policy, drive its action (:func:`drive_actions`).

        Args:
            position: Robot centre (2,) [m].
            yaw: Heading [rad].
            goal: Goal (2,) [m].
            percept: What the rangefinders found; its ``ranges`` are observed.
            dt: Time since the previous update [s].
            measured: Measured wheel speeds [rad/s]; the last command's where not given.
            cutoff: The rays' cutoffs [m]; the largest finite range, or 1 m, where not given.
        """
        ranges = np.asarray(percept.ranges, dtype=float).reshape(1, -1)
        if cutoff is None:
            finite = ranges[np.isfinite(ranges)]
            cutoff = np.full(ranges.shape[1], max(1.0, float(finite.max(initial=0.0))))
        wheels = self.wheels if measured is None else measured
        obs = observations(ranges, np.asarray(cutoff, dtype=float),
                           np.asarray(position, dtype=float).reshape(1, 2),
                           np.array([float(yaw)]), np.asarray(goal, dtype=float).reshape(1, 2),
                           np.array([wheels], dtype=float), self.drive.max_wheel_speed,
                           self.observation.distance_scale)
        return self.command(self.act(obs[0]), position, yaw, percept.hits, dt)

    def command(self, action: np.ndarray, position: np.ndarray, yaw: float, hits: np.ndarray,
                dt: float) -> Command:
        """The command of ``action`` (2,) for one robot, the rays' ``hits`` known (N, 2) [m]."""
        assert self.outline is not None  # Controller.__post_init__ sets it
        known = wall_points(np.ascontiguousarray(hits, dtype=float).reshape(-1, 2), self.outline)
        v, omega, wheels = drive_actions(
            np.asarray(action, dtype=float).reshape(1, 2), np.array([self.limits]),
            np.asarray(position, dtype=float).reshape(1, 2), np.array([float(yaw)]),
            KnownPoints(known, np.zeros(len(known), dtype=np.intp), np.zeros(len(known))),
            np.array([self.wheels], dtype=float), float(dt), stack_one(self.drive),
            stack_one(self.safety), self.outline)
        self.wheels = WheelSpeeds(float(wheels[0, 0]), float(wheels[0, 1]))
        zero = np.zeros(2)
        return Command(Field(zero, zero), Twist(float(v[0]), float(omega[0])), self.wheels,
                       np.zeros((0, 2)), "policy")


def kernels_label(method: str) -> str:
    """The name ``method``'s kernels are recorded under (:func:`~apf_mj.nav.jit.warm`)."""
    return "policy" if is_policy(method) else method


def file_label(method: str) -> str:
    """``method`` as a part of a file name: ``policy:logs/ppo.zip`` -> ``policy-ppo``."""
    if not is_policy(method):
        return method
    spec = method[len(POLICY_PREFIX):].replace("\\", "/").rsplit("/", 1)[-1]
    stem = spec.rsplit(".", 1)[0] if spec.lower().endswith((".zip", ".py")) else spec
    safe = "".join(c if c.isalnum() or c in "-_" else "-" for c in stem.split(":")[-1])
    return f"policy-{safe.strip('-') or 'spec'}"


def _described(answer: object) -> str:
    """A policy's answer in one line: an array by its shape, anything else by its repr, cut.

    NumPy prints a long array over several lines, and an error is one line.
    """
    if isinstance(answer, np.ndarray) and answer.size > 2:
        return f"an array of shape {answer.shape} ({answer.dtype})"
    text = " ".join(repr(answer).split())
    return text if len(text) <= 80 else f"{text[:77]}..."
