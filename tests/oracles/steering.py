"""Steering array at a time: the NumPy form of the drive's and the controller's kernels.

:func:`steer` here is :func:`apf_mj.nav.controller.steer` with separate arguments, built from
this module's twists and wheel limits and :mod:`oracles.safety`'s safety layer.
"""

import math
from typing import Any

import numpy as np

from apf_mj.nav.perception import Outline
from oracles.safety import safe_twists, safe_wheels

Stack = Any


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
    peak = np.maximum(np.abs(wanted[:, 0]), np.abs(wanted[:, 1]))
    top = drive["max_wheel_speed"]
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(peak > top, top / peak, 1.0)
    step = (drive["max_wheel_accel"] * dt)[:, None]
    return np.minimum(np.maximum(wanted * scale[:, None], previous - step), previous + step)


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
    omega = np.minimum(np.maximum(params["heading_gain"] * error, -params["max_yaw_rate"]),
                       params["max_yaw_rate"])
    alignment = np.maximum(0.0, np.cos(error)) ** params["align_exponent"]
    v = np.minimum(params["cruise_speed"], params["approach_gain"] * goal_distance) * alignment
    still = (fx == 0.0) & (fy == 0.0)
    return np.where(still, 0.0, v), np.where(still, 0.0, omega)


def stopping_speeds(clearance_ahead: np.ndarray, deceleration: np.ndarray | float,
                    margin: np.ndarray | float) -> np.ndarray:
    """:func:`stopping_speed` elementwise [m/s]; ``inf`` clearance gives ``inf``."""
    room = clearance_ahead - margin
    return np.sqrt(2.0 * deceleration * np.maximum(room, 0.0))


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
    half = 0.5 * drive["track_width"] * omega
    wanted = np.empty((len(v), 2))
    wanted[:, 0] = (v - half) / drive["wheel_radius"]
    wanted[:, 1] = (v + half) / drive["wheel_radius"]
    return limit_wheels(wanted, previous, dt, drive)


def twists(force: np.ndarray, position: np.ndarray, yaw: np.ndarray, goal: np.ndarray,
           grown: np.ndarray, owner: np.ndarray, heading: Stack, drive: Stack,
           outline: Outline) -> tuple[np.ndarray, np.ndarray]:
    """The twists of :func:`steer` before the safety layer: forward speeds, yaw rates (B,).

    Arguments as there.
    """
    to_goal = goal - position
    v, omega = forces_to_twists(force, yaw, np.hypot(to_goal[:, 0], to_goal[:, 1]), heading)
    if len(grown):
        runs = len(position)
        offsets = grown - position[owner]
        clearances = np.hypot(offsets[:, 0], offsets[:, 1])
        bearing = np.arctan2(offsets[:, 1], offsets[:, 0]) - yaw[owner]
        off_heading = np.abs((bearing + math.pi) % (2.0 * math.pi) - math.pi)
        ahead = off_heading <= heading["ahead_angle"][owner]
        deceleration = heading["brake_fraction"] * drive["max_wheel_accel"] * drive["wheel_radius"]
        nearest_ahead = _per_run_min(owner[ahead], clearances[ahead], runs)
        v = np.where(v > 0, np.minimum(v, stopping_speeds(nearest_ahead, deceleration,
                                                          heading["stop_margin"])), v)
        if outline.rectangle:
            nearest = _per_run_min(owner, clearances, runs)
            corner = math.hypot(outline.half_length, outline.half_width)
            swing = stopping_speeds(nearest, deceleration, heading["stop_margin"]) / corner
            omega = np.where(omega != 0.0, np.copysign(
                np.minimum(np.abs(omega), np.maximum(swing, heading["min_turn"])), omega), omega)
    return v, omega
