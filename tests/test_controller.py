"""The controller: field -> twist -> wheels, and the batched steer it shares with batches."""

from __future__ import annotations

import math

import numpy as np
import pytest

from apf_mj.errors import ParameterError
from apf_mj.nav.controller import Controller, KnownPoints, SteerSettings, field_method
from apf_mj.nav.controller import steer as steer_kernel
from apf_mj.nav.drive import DiffDrive, HeadingParams
from apf_mj.nav.fields import FIELDS, ApfParams, classic_field, modified_field
from apf_mj.nav.perception import Outline, Percept
from apf_mj.nav.safety import SafetyParams
from apf_mj.nav.stacking import stack, stack_one


def steer(force, position, yaw, goal, grown, owner, heading, drive, outline, previous, dt,
          known=None, known_owner=None, safety=None):
    """The steer kernel with the points and settings spelt out; no safety layer without known."""
    runs = len(position)
    if known is None:
        known, known_owner = np.zeros((0, 2)), np.zeros(0, dtype=np.intp)
        safety = stack([SafetyParams(safety=0)] * runs)
    return steer_kernel(np.ascontiguousarray(force, dtype=float), position, yaw, goal, grown,
                        owner, KnownPoints(known, known_owner, np.zeros(len(known))),
                        np.ascontiguousarray(previous, dtype=float), dt,
                        SteerSettings(heading, drive, safety, outline))

DRIVE = DiffDrive(wheel_radius=0.05, track_width=0.3, max_wheel_speed=20.0, max_wheel_accel=40.0)
FREE_DRIVE = DiffDrive(0.05, 0.3, 20.0, 1e6)  # no acceleration limit in the way
DT = 0.02


def percept(points=()) -> Percept:
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return Percept(pts, np.zeros(0), np.zeros(0, dtype=int), pts)


def controller(method: str = "modified", drive: DiffDrive = FREE_DRIVE, **kw) -> Controller:
    return Controller(method, ApfParams(), drive, 0.2, **kw)


def settle(c: Controller, position, yaw, goal, seen=None, steps: int = 200):
    seen = percept() if seen is None else seen
    command = None
    for _ in range(steps):
        command = c.update(np.asarray(position, float), yaw, np.asarray(goal, float), seen, DT)
    return command


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_update_turns_toward_the_force(side):
    # Goal to the left (or right) of the heading: the robot turns that way; right wheel faster
    # for a left turn.
    command = controller().update(np.zeros(2), 0.0, np.array([0.0, 5.0 * side]), percept(), DT)
    assert math.copysign(1.0, command.twist.omega) == side
    assert command.twist.omega == pytest.approx(side * HeadingParams().max_yaw_rate)
    left, right = command.wheels
    assert (right - left) * side > 0
    assert command.mode == "field"


def test_update_drives_straight_at_a_goal_ahead_and_the_wheels_match_the_twist():
    command = controller().update(np.zeros(2), 0.0, np.array([5.0, 0.0]), percept(), DT)
    assert command.twist.omega == pytest.approx(0.0)
    assert command.twist.v == pytest.approx(HeadingParams().cruise_speed)
    assert command.wheels.left == pytest.approx(command.wheels.right)
    assert FREE_DRIVE.twist(command.wheels).v == pytest.approx(command.twist.v)


def test_cruise_speed_is_capped_by_what_the_wheels_can_do():
    slow = DiffDrive(0.05, 0.3, 4.0, 1e6)  # top speed 0.2 m/s, under the 0.6 m/s cruise
    command = controller(drive=slow).update(np.zeros(2), 0.0, np.array([5.0, 0.0]), percept(),
                                            DT)
    assert command.twist.v == pytest.approx(slow.max_speed)
    assert max(abs(w) for w in command.wheels) <= slow.max_wheel_speed + 1e-12


@pytest.mark.parametrize("method", list(FIELDS))
def test_update_uses_the_named_field_and_grows_obstacles_by_the_outline(method):
    obstacle = np.array([[1.0, 0.3]])
    goal = np.array([4.0, 0.0])
    command = controller(method).update(np.zeros(2), 0.0, goal, percept(obstacle), DT)
    # The point the field acts through is moved toward the robot by the radius.
    grown = command.obstacles
    assert grown.shape == (1, 2)
    assert np.linalg.norm(grown[0]) == pytest.approx(np.linalg.norm(obstacle[0]) - 0.2)
    expected = {"classic": classic_field, "modified": modified_field}[method](
        np.zeros(2), goal, grown, ApfParams())
    np.testing.assert_allclose(command.field.total, expected.total)


def test_at_the_goal_the_robot_comes_to_rest_and_stays_there():
    c = controller(drive=DRIVE)
    # Driving at speed, then put right on the goal: the wheels brake within their
    # acceleration limit and reach exactly zero.
    c.update(np.zeros(2), 0.0, np.array([5.0, 0.0]), percept(), DT)
    moving = settle(c, (0.0, 0.0), 0.0, (5.0, 0.0), steps=50)
    assert moving.wheels.left > 10.0
    previous = moving.wheels
    for _ in range(100):
        command = c.update(np.array([5.0, 0.0]), 0.0, np.array([5.0, 0.0]), percept(), DT)
        assert abs(command.wheels.left - previous.left) <= DRIVE.max_wheel_accel * DT + 1e-9
        previous = command.wheels
    assert command.twist == (0.0, 0.0)
    assert command.wheels == (0.0, 0.0)


@pytest.mark.parametrize("distance", [0.15, 0.05])
def test_within_the_goal_tolerance_the_speed_is_at_most_the_approach_gain_times_distance(distance):
    c = controller()
    command = settle(c, (5.0 - distance, 0.0), 0.0, (5.0, 0.0), steps=5)
    assert 0.0 < command.twist.v <= HeadingParams().approach_gain * distance + 1e-12


def test_reset_forgets_the_previous_command():
    c = controller(drive=DRIVE)
    settle(c, (0.0, 0.0), 0.0, (5.0, 0.0), steps=30)
    c.reset()
    command = c.update(np.zeros(2), 0.0, np.array([5.0, 0.0]), percept(), DT)
    # From rest, one period of acceleration is all a wheel can gain.
    assert command.wheels.left == pytest.approx(DRIVE.max_wheel_accel * DT)


def test_reach_is_the_influence_distance_plus_the_radius():
    assert controller().reach == pytest.approx(ApfParams().rho0 + 0.2)


def test_unknown_field_lists_the_known_ones():
    with pytest.raises(ParameterError, match="unknown method 'potential'; known: classic, "
                                             "modified"):
        field_method("potential")
    with pytest.raises(ParameterError, match="known: classic, modified"):
        Controller("escape", ApfParams(), DRIVE, 0.2)  # a method, but not a field
    assert field_method("classic") is FIELDS["classic"]


# steer over a batch: every robot is steered as if alone.

RUNS = 4
RNG = np.random.default_rng(3)
POSITION = RNG.uniform(-2, 2, size=(RUNS, 2))
YAW = RNG.uniform(-math.pi, math.pi, RUNS)
_AIM = YAW + np.array([0.2, -0.3, 0.0, 0.5])  # forces near each heading, so robots drive
FORCE = np.stack([np.cos(_AIM), np.sin(_AIM)], axis=1)
FORCE[2] = 0.0  # one robot with no force
GOAL = POSITION + RNG.uniform(-3, 3, size=(RUNS, 2))
HEADINGS = [HeadingParams(), HeadingParams(cruise_speed=0.3), HeadingParams(max_yaw_rate=1.0),
            HeadingParams(approach_gain=0.2)]
DRIVES = [DRIVE, DiffDrive(0.05, 0.3, 8.0, 40.0), DiffDrive(0.04, 0.25, 20.0, 10.0),
          DiffDrive(0.05, 0.3, 20.0, 5.0)]
SAFETIES = [SafetyParams(), SafetyParams(), SafetyParams(safety=0), SafetyParams()]
PREVIOUS = np.array([[5.0, 6.0], [-12.0, 10.0], [14.0, -3.0], [0.0, 1.0]])  # robot 1 over its top
# Robots 0, 1 and 3 brake for obstacles ahead, robot 2 has none; the safety layer acts on
# robot 3 (and is off for robot 2).
OWNER = np.array([0, 0, 1, 3, 3], dtype=np.intp)


def _ahead(run: np.ndarray, forward: list[float], left: list[float]) -> np.ndarray:
    c, s = np.cos(YAW[run]), np.sin(YAW[run])
    f, lt = np.array(forward), np.array(left)
    return POSITION[run] + np.stack([c * f - s * lt, s * f + c * lt], axis=1)


GROWN = _ahead(OWNER, [0.15, 0.0, 0.08, 0.3, -0.2], [0.0, -0.25, 0.0, 0.05, 0.0])
KNOWN_OWNER = np.array([0, 1, 3, 3], dtype=np.intp)
KNOWN = _ahead(KNOWN_OWNER, [0.45, 0.5, 0.4, -0.35], [0.0, 0.5, 0.1, 0.0])


@pytest.mark.parametrize("outline", [Outline.circle(0.2), Outline(0.25, 0.15, True)],
                         ids=["circle", "rectangle"])
def test_steer_over_a_batch_equals_steer_robot_by_robot(outline):
    batch = steer(FORCE, POSITION, YAW, GOAL, GROWN, OWNER, stack(HEADINGS), stack(DRIVES),
                  outline, PREVIOUS, DT, KNOWN, KNOWN_OWNER, stack(SAFETIES))
    for i in range(RUNS):
        mine, known = OWNER == i, KNOWN_OWNER == i
        alone = steer(FORCE[i:i + 1], POSITION[i:i + 1], YAW[i:i + 1], GOAL[i:i + 1],
                      GROWN[mine], np.zeros(mine.sum(), dtype=np.intp),
                      stack_one(HEADINGS[i]), stack_one(DRIVES[i]), outline,
                      PREVIOUS[i:i + 1], DT, KNOWN[known],
                      np.zeros(known.sum(), dtype=np.intp), stack_one(SAFETIES[i]))
        for got, want in zip(batch, alone, strict=True):
            np.testing.assert_allclose(got[i], want[0], rtol=1e-12, atol=1e-12)


def test_steer_holds_each_robot_to_its_own_wheel_limits():
    _, _, wheels = steer(FORCE, POSITION, YAW, GOAL, GROWN[:0], OWNER[:0], stack(HEADINGS),
                         stack(DRIVES), Outline.circle(0.2), PREVIOUS, DT)
    top = np.array([d.max_wheel_speed for d in DRIVES])
    step = np.array([d.max_wheel_accel for d in DRIVES]) * DT
    # Each wheel changes by at most one period's acceleration, and is within the top speed
    # unless it was above it (robot 1, top 8 rad/s) and is still braking down to it.
    assert np.all(np.abs(wheels - PREVIOUS) <= step[:, None] + 1e-9)
    assert np.all(np.abs(wheels) <= np.maximum(top[:, None], np.abs(PREVIOUS) - step[:, None])
                  + 1e-9)
    assert np.abs(PREVIOUS[1]).max() > top[1]  # the case is exercised
    # Robot 2 has no force: its wheels brake toward zero by at most one step.
    np.testing.assert_allclose(np.abs(wheels[2]),
                               np.maximum(np.abs(PREVIOUS[2]) - step[2], 0.0))


def test_steer_saturates_at_the_top_speed_keeping_the_curvature():
    # Already at speed, asked for far more: both wheels scaled by one factor to the limit.
    heading = HeadingParams(cruise_speed=5.0, max_yaw_rate=2.0)
    force = np.array([[math.cos(0.3), math.sin(0.3)]])
    goal = np.array([[100.0, 30.0]])
    v, omega, wheels = steer(force, np.zeros((1, 2)), np.zeros(1), goal, np.zeros((0, 2)),
                             np.zeros(0, dtype=np.intp), stack_one(heading),
                             stack_one(FREE_DRIVE), Outline.circle(0.2),
                             np.array([[19.0, 19.0]]), DT)
    assert np.max(np.abs(wheels)) == pytest.approx(FREE_DRIVE.max_wheel_speed)
    wanted = np.array([v[0] - 0.15 * omega[0], v[0] + 0.15 * omega[0]]) / 0.05
    assert wheels[0, 0] / wheels[0, 1] == pytest.approx(wanted[0] / wanted[1])
