"""How the escape backs out of a stall: over ground seen, else turning to look, else stopping.

A robot that stalls while escaping recovers for a while (``recover_time``). It backs out only
over ground its scan has seen (:func:`~apf_mj.nav.grid_walks.seen_behind`): a robot whose rays
do not look back, such as the Jackal's 270° fan, has not seen what lies behind it (beyond
where its own outline has been), and the
safety layer cannot guard against what nobody has seen. Where the way back has not been seen,
it turns in place, under the safety layer, which brings the blind sector's ground into sight:
once the robot has turned by more than half the blind sector, what lies behind it was in view
before. Where the way back is shut by what is known (a rectangle wedged at a corner), it creeps
ahead where that is free. Where nothing is open, it stops.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mj.nav import grid_walks
from apf_mj.nav.controller import SteerSettings
from apf_mj.nav.drive import HeadingParams
from apf_mj.nav.mapping import OccupancyGrid
from apf_mj.nav.perception import Outline
from apf_mj.nav.safety import safe_candidates

BACK_REACH = 0.3
"""How far behind the outline :func:`~apf_mj.nav.grid_walks.seen_behind` looks [m]: as far as
a recovery backs (``recover_speed`` x ``recover_time``, 0.3 m by default)."""

BACK_CLEAR = 0.06
"""How far behind the outline the ground must have been seen for the robot to back on [m]:
more than it backs in a few updates and brakes in."""

TRAIL_STEP = 0.05
"""The robot's own trail keeps a pose each time it has moved this far [m]: ground its outline
covered is ground it has seen."""

TRAIL_POSES = 60
"""Poses the trail keeps, the latest: 3 m of it at :data:`TRAIL_STEP`."""

TURN_RATE = 1.0
"""The yaw rate of a turn made to look behind [rad/s], at most the robot's own."""

LOOK_TIME = 3.0
"""Longest a recovery turns to look behind before it backs out [s]: the turn's time does not
count against ``recover_time``. At :data:`TURN_RATE`, a turn of about 170°."""


class Trail:
    """The robot's latest poses, one each :data:`TRAIL_STEP`: ground its outline has been on."""

    def __init__(self) -> None:
        """No pose yet."""
        self._poses: list[tuple[float, float, float]] = []

    def add(self, position: np.ndarray, yaw: float) -> None:
        """Keep the pose ``position`` (2,) [m], ``yaw`` [rad] if it is far enough on."""
        poses = self._poses
        if not poses or math.hypot(position[0] - poses[-1][0],
                                   position[1] - poses[-1][1]) >= TRAIL_STEP:
            poses.append((float(position[0]), float(position[1]), float(yaw)))
            del poses[:-TRAIL_POSES]

    def array(self) -> np.ndarray:
        """The poses (K, 3): x, y [m], yaw [rad]."""
        return np.array(self._poses, dtype=float).reshape(-1, 3)

    def passed(self, point: np.ndarray, within: float, now: np.ndarray) -> bool:
        """Whether the robot was within ``within`` [m] of ``point`` (2,) [m] and left it.

        Whether a pose lies that near ``point`` and farther than ``within`` from where the
        robot is ``now`` (2,) [m]: a point the robot stands on it has not yet passed.
        """
        return any(math.hypot(x - point[0], y - point[1]) <= within
                   and math.hypot(x - now[0], y - now[1]) > within for x, y, _ in self._poses)


def side_of(goal: np.ndarray, position: np.ndarray, yaw: float) -> float:
    """The way to turn toward ``goal`` (2,) [m] from ``position`` and ``yaw``: 1 left, -1 right."""
    bearing = math.atan2(goal[1] - position[1], goal[0] - position[0]) - yaw
    return 1.0 if math.sin(bearing) >= 0 else -1.0


def behind_seen(grid: OccupancyGrid | None, position: np.ndarray, yaw: float, outline: Outline,
                trail: Trail) -> bool:
    """Whether the robot has seen, or been on, :data:`BACK_CLEAR` of the ground behind it.

    No map yet (the first update) counts as seen: the robot has not moved.
    """
    if grid is None:
        return True
    return grid_walks.seen_behind(
        grid.arrays, float(position[0]), float(position[1]), math.cos(yaw), math.sin(yaw),
        outline.half_length, outline.half_width, outline.rectangle, BACK_REACH,
        trail.array()) >= BACK_CLEAR


def align_twist(position: np.ndarray, yaw: float, carrot: np.ndarray, points: np.ndarray,
                radii: np.ndarray, settings: SteerSettings, heading: HeadingParams, dt: float,
                aligned: float) -> tuple[float, float]:
    """The turn in place toward ``carrot`` (2,) [m] after backing out, checked by the layer.

    (0, 0) once within ``aligned`` [rad] of it, or where the layer leaves less than a
    twentieth of the turn; else the twist (v [m/s], omega [rad/s]) the layer leaves.
    """
    error = (math.atan2(carrot[1] - position[1], carrot[0] - position[0]) - yaw
             + math.pi) % (2.0 * math.pi) - math.pi
    wanted = min(max(heading.heading_gain * error, -heading.max_yaw_rate), heading.max_yaw_rate)
    v, omega = safe_candidates(np.zeros(1), np.array([wanted]), position, np.array([yaw]),
                               points, radii, settings, dt)
    if abs(error) <= aligned or abs(omega[0]) < 0.05 * abs(wanted):
        return 0.0, 0.0
    return float(v[0]), float(omega[0])


def back_out_twist(position: np.ndarray, yaw: float, points: np.ndarray, radii: np.ndarray,
                   settings: SteerSettings, dt: float, speed: float, behind_seen: bool,
                   turn: float, keep: float = 0.0) -> tuple[float, float]:
    """The recovery's twist (v [m/s], omega [rad/s]) for one update, checked by the layer.

    Args:
        position: The robot's position (2,) [m].
        yaw: Its heading [rad].
        points: The known points (K, 2) [m] the safety layer keeps clear of.
        radii: Their radii (K,) [m] (discs of uncertain points).
        settings: The robot's steering settings (outline, drive, safety).
        dt: The control period [s].
        speed: The speed to back out or creep ahead at [m/s].
        behind_seen: Whether the ground the robot would back over has been seen.
        turn: The signed yaw rate of a turn to look behind [rad/s].
        keep: The way the recovery last went straight: -1 backing, 1 creeping ahead, 0 not
            yet. It goes on that way while the layer leaves :data:`PINNED` of it, so that
            it does not swap ways each update in a slot a little longer than the robot.

    Returns:
        Backing, if the ground behind has been seen and the layer leaves at least half of
        it (else creeping ahead, if it leaves more of that); pinned so that the layer leaves
        less than :data:`PINNED` of either, turning in place where it leaves half of that, to
        the side from which backing is the freer (see :func:`_pinned_turn`). If not seen,
        turning in place either way, the ``turn`` side first, or creeping ahead, whichever
        the layer leaves at least half of; else the candidate it leaves most of, or a stop if
        it leaves none.
    """
    turns = ((0.0, turn), (0.0, -turn))
    if behind_seen:
        # Backing and creeping, turning either way, and backing once turned either way.
        asks = np.array([(-speed, 0.0), (speed, 0.0), *turns, (-speed, 0.0), (-speed, 0.0)])
        yaws = np.array([yaw] * 4 + [yaw + PINNED_LOOK * np.sign(turn), yaw
                                    - PINNED_LOOK * np.sign(turn)])
    else:
        asks = np.array([*turns, (speed, 0.0)])
        yaws = np.full(len(asks), yaw)
    v, omega = safe_candidates(asks[:, 0], asks[:, 1], position, yaws, points, radii,
                               settings, dt)
    if behind_seen:
        pick = 0 if abs(v[0]) >= 0.5 * speed or abs(v[0]) >= abs(v[1]) else 1
        if keep != 0.0 and abs(v[0 if keep < 0 else 1]) >= PINNED * speed:
            pick = 0 if keep < 0 else 1
        if abs(v[pick]) < PINNED * speed:
            pick = _pinned_turn(omega[2:4] / turn, v[4:6] / speed, pick)
        return float(v[pick]), float(omega[pick])
    left = np.array([abs(omega[0]) / abs(turn), abs(omega[1]) / abs(turn), abs(v[2]) / speed])
    enough = np.flatnonzero(left >= 0.5)
    pick = int(enough[0]) if len(enough) else int(np.argmax(left))
    if left[pick] <= 0.0:
        return 0.0, 0.0
    return float(v[pick]), float(omega[pick])


PINNED = 0.25
"""A robot whose layer leaves less than this fraction of its backing and of its creeping is
pinned (a jamb ahead, a wall behind) [-]: backing or creeping that slowly gets nowhere."""

PINNED_LOOK = 0.3
"""How far a pinned robot looks round to either side for a heading it can back out from [rad]."""


def _pinned_turn(turned: np.ndarray, backed: np.ndarray, linear: int) -> int:
    """The candidate a pinned robot takes: a turn in place, or ``linear`` if none is free.

    ``turned`` (2,) is the fraction of the turn the layer leaves each way (the ``turn`` side
    first), ``backed`` (2,) that of backing once turned :data:`PINNED_LOOK` that way. The turn
    is taken where the layer leaves at least half of it; of two, the one after which backing
    is the freer, the ``turn`` side on a tie (a disc backs alike either way).

    Returns:
        The index of the candidate: 2 or 3 for a turn, else ``linear``.
    """
    free = [k for k in range(2) if abs(turned[k]) >= 0.5]
    if not free:
        return linear
    best = max(free, key=lambda k: (abs(backed[k]), -k))
    return 2 + best


CLOSE_AHEAD = 0.6
"""How far toward the carrot a recovery closes the way [m] (at the carrot, if nearer)."""


def closing(position: np.ndarray, carrot: np.ndarray | None, count: int, radius: float,
            trail: Trail | None, cell: float) -> tuple[np.ndarray, bool, float] | None:
    """What a recovery closes: the spot (2,) [m], whether for good, and its reach [m].

    The spot lies :data:`CLOSE_AHEAD` toward the ``carrot`` (2,) [m] from ``position``. The
    ``count``-th recovery at this place closes it for good once more than
    :data:`MOST_AT_ONE_PLACE` came before; from the second on, the cells within ``radius`` of
    it [m] (a door the robot cannot pass, not one cell of it), else its cell alone. None where
    there is no carrot, or, given the ``trail`` of a robot that turns toward the way after
    backing out (a rectangle), at its first recovery where the spot lies within a ``cell``
    [m] of a pose of the trail a cell or more from ``position``: the robot's centre was
    there a moment ago, so the way there is open, and what stalled it was a turn its corners
    could not make (the turn after backing out frees it). Closing that spot would send it the
    long way round, away from a door it has just come through (``map_rooms_0920``).
    """
    if carrot is None:
        return None
    ahead = carrot - position
    length = float(np.linalg.norm(ahead))
    spot = position + ahead * min(1.0, CLOSE_AHEAD / length) if length > 0 else position
    if count == 1 and trail is not None and trail.passed(spot, cell, position):
        return None
    return spot, count > MOST_AT_ONE_PLACE, radius if count > 1 else 0.0


PLACE = 0.3
"""Recoveries that start within this of each other are at one place [m]."""

MOST_AT_ONE_PLACE = 3
"""Most recoveries of one kind at one place: the next closes the way there for good, and one
after that stops the robot, boxed in."""


BOXED = "boxed in"
"""The mode of a robot stopped after too many recoveries at one place."""


class Places:
    """Where the recoveries of a run started, and how many at each place."""

    def __init__(self) -> None:
        """No recovery yet."""
        self._spots: list[list[float]] = []

    def clear(self) -> None:
        """Forget every place (a new run, or a new goal)."""
        self._spots.clear()

    def count(self, position: np.ndarray) -> int:
        """Count a recovery starting at ``position`` (2,) [m]; how many started there so far."""
        x, y = float(position[0]), float(position[1])
        for spot in self._spots:
            if (spot[0] - x) ** 2 + (spot[1] - y) ** 2 <= PLACE * PLACE:
                spot[2] += 1
                return int(spot[2])
        self._spots.append([x, y, 1.0])
        return 1
