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

from typing import NamedTuple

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
           radii: np.ndarray, body: float, horizon: float, slowest: float,
           enough: float = ENOUGH) -> bool:
    """Whether a mover faster than ``slowest`` [m/s] would reach a robot standing here.

    Reach means coming within ``enough`` [m] of its edge over ``horizon`` [s]; the other
    arguments are :func:`clearances`'.
    """
    if horizon <= 0 or not len(radii):
        return False
    fast = np.hypot(velocities[:, 0], velocities[:, 1]) >= slowest
    if not fast.any():
        return False
    gaps = clearances(position, centres[fast], velocities[fast], radii[fast], body,
                      horizon)
    return bool(gaps.min() < enough)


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
    return _best_motion(v, w, path, ways, radii[:, None], known, body, position, goal, 1.0)


def _best_motion(v: np.ndarray, w: np.ndarray, path: np.ndarray, ways: np.ndarray,
                 grown: np.ndarray, known: np.ndarray, body: float, position: np.ndarray,
                 goal: np.ndarray, wall: float, enough: float = ENOUGH
                 ) -> tuple[float, float]:
    """The twist of the motion that keeps clearest of the movers' ways; (0, 0) to stand.

    Motion ``c`` commands ``v[c]`` [m/s] and ``w[c]`` [rad/s] now and follows ``path[c]``
    (C, S, 2) [m] from the robot's centre at ``position`` (2,) [m]; the movers follow
    ``ways`` (M, S, 2) [m] with discs of ``grown`` [m] (M, S, or M, 1 for the same all along).
    A motion's score is its least clearance of the ways (up to ``enough`` [m]), less ``wall``
    where its first half comes within :data:`ROOM` of a ``known`` point (K, 2) [m], with a
    little for closing on the ``goal`` (2,) [m]. Standing still wins unless a motion keeps
    :data:`BETTER` clearer.
    """
    gap = np.hypot(path[:, None, :, 0] - ways[None, :, :, 0],
                   path[:, None, :, 1] - ways[None, :, :, 1]) - grown[None] - body
    score = np.minimum(gap.min(axis=(1, 2)), enough)
    if len(known):
        half = path[:, : SAMPLES // 2 + 1, :]
        near = np.hypot(half[:, :, None, 0] - known[None, None, :, 0],
                        half[:, :, None, 1] - known[None, None, :, 1]).min(axis=(1, 2))
        score = np.where(near - body < ROOM, score - wall, score)
    closing = np.hypot(*(goal - position)) - np.hypot(*(goal - path[:, -1, :]).T)
    best = int(np.argmax(score + 0.01 * closing))
    stand = int(np.flatnonzero((v == 0.0) & (w == 0.0))[0])
    if score[best] < score[stand] + BETTER:
        return 0.0, 0.0
    return float(v[best]), float(w[best])


HEADINGS = (-0.75 * np.pi, -0.5 * np.pi, -0.25 * np.pi, 0.25 * np.pi, 0.5 * np.pi,
            0.75 * np.pi)
"""The wide fan's headings to turn to, from the heading now [rad]."""


WALL = 10.0
"""What the wide fan's motion loses that comes within :data:`ROOM` of a known point [m]."""


class Reach(NamedTuple):
    """What the robot can do in a dodge: its wheels' limits, as the drive clips its commands.

    Attributes:
        wheel_radius: Its wheels' radius [m].
        half_track: Half the distance between its wheels [m].
        top_wheel: Its wheels' top speed [rad/s].
        wheel_accel: Their largest acceleration [rad/s^2].
        top_turn: Its largest commanded yaw rate [rad/s].
        sees_behind: Whether its rays close a ring; a robot whose rays leave a blind arc
            behind it (the Jackal's 270 degree laser) never backs up in a dodge, since it
            would drive into space it has not seen free.
    """

    wheel_radius: float
    half_track: float
    top_wheel: float
    wheel_accel: float
    top_turn: float
    sees_behind: bool = True


def fan(reach: Reach) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The wide fan: each motion's speed [m/s], yaw rate [rad/s] and heading to turn to [rad].

    Twists held (:data:`SPEEDS` x :data:`TURNS`, heading NaN), at the wheels' top speed, not
    the cruise speed; then, for each of :data:`HEADINGS` (from the heading now), a turn
    toward it at the top yaw rate while the speed goes to full ahead or full reverse, the
    heading then held.
    """
    top = reach.top_wheel * reach.wheel_radius
    v = np.repeat(np.array(SPEEDS) * top, len(TURNS))
    w = np.tile(np.array(TURNS) * reach.top_turn, len(SPEEDS))
    turn_v = np.repeat(np.array([-top, top]), len(HEADINGS))
    turn_to = np.tile(np.array(HEADINGS), 2)
    return (np.concatenate((v, turn_v)), np.concatenate((w, np.sign(turn_to) * reach.top_turn)),
            np.concatenate((np.full(len(v), np.nan), turn_to)))


def fan_paths(position: np.ndarray, yaw: float, wheels: tuple[float, float], reach: Reach,
              horizon: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each motion of :func:`fan`, followed as the drive would: its twist now and its path.

    At each of :data:`SAMPLES` steps over ``horizon`` [s] the motion's twist (a turning one's
    yaw rate falling to what reaches its heading within the step) becomes wheel speeds,
    scaled to the top wheel speed and stepped from the last at the wheels' acceleration, from
    ``wheels`` (left, right) [rad/s] now.

    Returns:
        The twists' speeds (C,) [m/s] and yaw rates (C,) [rad/s], and the paths (C, S + 1, 2)
        [m] of the robot's centre from ``position`` (2,) [m] at heading ``yaw`` [rad].
    """
    v, first, path, _ = follow(position, yaw, wheels, reach, horizon, *fan(reach))
    return v, first, path


def follow(position: np.ndarray, yaw: float, wheels: tuple[float, float], reach: Reach,
           horizon: float, v: np.ndarray, w: np.ndarray, turn_to: np.ndarray,
           samples: int = SAMPLES) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Motions followed as the drive would, as :func:`fan_paths` follows the fan's.

    Motion ``c`` holds speed ``v[c]`` [m/s] and, where ``turn_to[c]`` is NaN, yaw rate
    ``w[c]`` [rad/s]; elsewhere it turns at the top yaw rate to ``turn_to[c]`` [rad] from
    the heading now, then holds that heading. ``samples`` steps span the horizon.

    Returns:
        The twists' speeds (C,) [m/s] and yaw rates now (C,) [rad/s], the paths (C, S + 1, 2)
        [m] of the robot's centre and its headings along them (C, S + 1) [rad].
    """
    dt = horizon / samples
    r, half = reach.wheel_radius, reach.half_track
    left = np.full(len(v), float(wheels[0]))
    right = np.full(len(v), float(wheels[1]))
    target = yaw + np.nan_to_num(turn_to)
    turning = ~np.isnan(turn_to)
    heading = np.full(len(v), float(yaw))
    path = np.empty((len(v), samples + 1, 2))
    headings = np.empty((len(v), samples + 1))
    path[:, 0, :] = position
    headings[:, 0] = heading
    for k in range(samples):
        rate = np.where(turning, np.clip((target - heading) / dt, -reach.top_turn,
                                         reach.top_turn), w)
        want_l, want_r = (v - half * rate) / r, (v + half * rate) / r
        peak = np.maximum(np.abs(want_l), np.abs(want_r))
        scale = np.where(peak > reach.top_wheel, reach.top_wheel / np.maximum(peak, 1e-9), 1.0)
        step = reach.wheel_accel * dt
        left = np.clip(want_l * scale, left - step, left + step)
        right = np.clip(want_r * scale, right - step, right + step)
        speed, turn = 0.5 * r * (left + right), 0.5 * r * (right - left) / half
        mid = heading + 0.5 * turn * dt
        path[:, k + 1, 0] = path[:, k, 0] + speed * np.cos(mid) * dt
        path[:, k + 1, 1] = path[:, k, 1] + speed * np.sin(mid) * dt
        heading = heading + turn * dt
        headings[:, k + 1] = heading
    return v, first_rates(w, turn_to, reach, dt), path, headings


def first_rates(w: np.ndarray, turn_to: np.ndarray, reach: Reach, dt: float) -> np.ndarray:
    """The yaw rates [rad/s] motions of :func:`follow` command first, over a step of ``dt``."""
    turning = ~np.isnan(turn_to)
    return np.where(turning, np.clip(np.nan_to_num(turn_to) / dt, -reach.top_turn,
                                     reach.top_turn), w)


def wide_dodge(position: np.ndarray, yaw: float, goal: np.ndarray,
               wheels: tuple[float, float], centres: np.ndarray, velocities: np.ndarray,
               radii: np.ndarray, known: np.ndarray, body: float, reach: Reach,
               horizon: float, spread: float, enough: float = ENOUGH) -> tuple[float, float]:
    """As :func:`dodge_twist`, over the wide fan (:func:`fan_paths`) at the wheels' limits.

    Each mover's disc grows by ``spread`` [m/s] times how far ahead it is predicted, for the
    turns a constant velocity does not foresee. A motion that comes within :data:`ROOM` of a
    known point loses :data:`WALL`: more than any mover's way can cost. The other arguments are
    :func:`dodge_twist`'s; ``wheels`` (left, right) [rad/s] is the last wheel command, and
    clearances count up to ``enough`` [m].

    Returns:
        The twist (v [m/s], omega [rad/s]) to command now; (0, 0) to stand.
    """
    v, w, path = fan_paths(position, yaw, wheels, reach, horizon)
    if not reach.sees_behind:  # ahead or turning in place only
        ahead = v >= 0.0
        v, w, path = v[ahead], w[ahead], path[ahead]
    t = np.linspace(0.0, horizon, SAMPLES + 1)
    ways = centres[:, None, :] + velocities[:, None, :] * t[None, :, None]  # (M, S, 2)
    return _best_motion(v, w, path, ways, radii[:, None] + spread * t[None, :], known, body,
                        position, goal, WALL, enough)
