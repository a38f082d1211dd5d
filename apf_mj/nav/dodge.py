"""Getting out of a mover's way: the twist that keeps the robot clearest of the movers' ways.

The safety layer (:mod:`apf_mj.nav.safety`) makes a robot stop short of a way a mover is about
to cross, and a robot that stands still when it is hit is not at fault. But a mover that does
not turn aside for the robot (a scripted cylinder) hits a robot that stands in its way, and the
run is lost. So where standing still would let a tracked mover come within the robot's reach
over the horizon (:func:`threat`), the robot dodges (:func:`dodge_twist`): of a fan of twists,
each held over the horizon from the robot's speed now at its acceleration, it takes the one
whose motion keeps clearest of every mover's constant-velocity way and of the points it knows,
the goal breaking ties. It stands, rather than drive, where no twist does clearly better than
standing: a collision it could not dodge is then not its fault.
"""

from __future__ import annotations

import numpy as np

SPEEDS = (-1.0, -0.5, 0.0, 0.5, 1.0)
"""The fan's forward speeds, as fractions of the top speed [-]."""
TURNS = (-1.0, -0.5, 0.0, 0.5, 1.0)
"""Its yaw rates, as fractions of the largest [-]."""
SAMPLES = 20
"""Times checked over the horizon."""
ENOUGH = 0.3
"""Clearance of the movers' ways beyond which more counts no more [m]."""
BETTER = 0.05
"""How much clearer than standing still a motion must keep to be taken [m]."""
ROOM = 0.05
"""Least clearance a motion must keep of every point the robot knows [m]."""


def clearances(position: np.ndarray, centres: np.ndarray, velocities: np.ndarray,
               radii: np.ndarray, body: float, horizon: float) -> np.ndarray:
    """The least clearance [m] of a robot that stands, from each mover's way over ``horizon``.

    Args:
        position: The robot's centre (2,) [m].
        centres: The movers' centres (M, 2) [m].
        velocities: Their velocities (M, 2) [m/s].
        radii: Their radii (M,) [m].
        body: The robot's radius [m].
        horizon: How far ahead the movers go on [s].

    Returns:
        Each mover's least clearance (M,) [m]: distance between the two discs' edges.
    """
    t = np.linspace(0.0, horizon, SAMPLES + 1)
    rel = centres[:, None, :] + velocities[:, None, :] * t[None, :, None] - position
    return np.hypot(rel[..., 0], rel[..., 1]).min(axis=1) - radii - body


def threat(position: np.ndarray, centres: np.ndarray, velocities: np.ndarray,
           radii: np.ndarray, body: float, horizon: float, slowest: float) -> bool:
    """Whether a mover faster than ``slowest`` [m/s] would reach a robot standing here.

    Reach means coming within :data:`ENOUGH` of its edge over ``horizon`` [s]; the other
    arguments are :func:`clearances`'.
    """
    if horizon <= 0 or not len(radii):
        return False
    fast = np.hypot(velocities[:, 0], velocities[:, 1]) >= slowest
    if not fast.any():
        return False
    gaps = clearances(position, centres[fast], velocities[fast], radii[fast], body,
                      horizon)
    return bool(gaps.min() < ENOUGH)


def dodge_twist(position: np.ndarray, yaw: float, goal: np.ndarray, speed: float,
                centres: np.ndarray, velocities: np.ndarray, radii: np.ndarray,
                known: np.ndarray, body: float, top_speed: float, top_turn: float,
                accel: float, horizon: float) -> tuple[float, float]:
    """The twist (v [m/s], omega [rad/s]) whose motion keeps clearest of the movers' ways.

    Each twist of the fan (:data:`SPEEDS` x :data:`TURNS`) is held over ``horizon``, its speed
    reached from ``speed`` at ``accel``. Its score is its least clearance of the movers' ways
    (up to :data:`ENOUGH`), less where its first half comes within :data:`ROOM` of a point
    the robot knows, with a little for closing on the goal. Standing still wins unless a
    twist keeps :data:`BETTER` clearer.

    Args:
        position: The robot's centre (2,) [m].
        yaw: Its heading [rad].
        goal: The goal (2,) [m].
        speed: Its forward speed now [m/s].
        centres: The movers' centres (M, 2) [m].
        velocities: Their velocities (M, 2) [m/s].
        radii: Their radii (M,) [m].
        known: The static points the robot knows (K, 2) [m].
        body: The robot's radius [m].
        top_speed: Its top forward speed [m/s].
        top_turn: Its largest yaw rate [rad/s].
        accel: The forward acceleration it counts on [m/s^2].
        horizon: How far ahead to look [s].
    """
    v = np.repeat(np.array(SPEEDS) * top_speed, len(TURNS))
    w = np.tile(np.array(TURNS) * top_turn, len(SPEEDS))
    t = np.linspace(0.0, horizon, SAMPLES + 1)
    dt = t[1] - t[0]
    # Speed ramps from now to each twist's at accel; the heading turns at the twist's rate.
    ramp = np.clip(speed + np.sign(v[:, None] - speed) * accel * t[None, :],
                   np.minimum(speed, v)[:, None], np.maximum(speed, v)[:, None])
    heading = yaw + w[:, None] * t[None, :]
    step = np.zeros((len(v), len(t), 2))
    step[:, 1:, 0] = np.cumsum(ramp[:, :-1] * np.cos(heading[:, :-1]) * dt, axis=1)
    step[:, 1:, 1] = np.cumsum(ramp[:, :-1] * np.sin(heading[:, :-1]) * dt, axis=1)
    path = position + step  # (C, S, 2)
    ways = centres[:, None, :] + velocities[:, None, :] * t[None, :, None]  # (M, S, 2)
    gap = np.hypot(path[:, None, :, 0] - ways[None, :, :, 0],
                   path[:, None, :, 1] - ways[None, :, :, 1]) - radii[None, :, None] - body
    score = np.minimum(gap.min(axis=(1, 2)), ENOUGH)
    if len(known):
        half = path[:, : SAMPLES // 2 + 1, :]
        near = np.hypot(half[:, :, None, 0] - known[None, None, :, 0],
                        half[:, :, None, 1] - known[None, None, :, 1]).min(axis=(1, 2))
        score = np.where(near - body < ROOM, score - 1.0, score)
    closing = np.hypot(*(goal - position)) - np.hypot(*(goal - path[:, -1, :]).T)
    best = int(np.argmax(score + 0.01 * closing))
    stand = int(np.flatnonzero((v == 0.0) & (w == 0.0))[0])
    if score[best] < score[stand] + BETTER:
        return 0.0, 0.0
    return float(v[best]), float(w[best])
