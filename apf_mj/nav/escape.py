"""The ``escape`` method: the modified field, a stuck detector, and a map-guided way out.

Pure NumPy (with scikit-fmm for the navigation function). While the robot makes progress it
follows the paper's modified field toward the goal. Every range hit also goes into an
occupancy grid. When the stuck detector fires (no progress, balanced forces or oscillation),
the controller switches to ``escape``: the straight-line attraction toward the goal is replaced
by attraction toward a carrot a little way down the grid's navigation function (the geodesic
distance to the goal around everything seen so far), while the repulsion stays the field's.
The navigation function has no local minimum but the goal, so the carrot leads around U-shapes,
canyons and clusters. It leaves the escape, Bug2-style, once the robot is closer to the goal than
where it got stuck and the map shows the way ahead as straight.

While escaping, obstacles repel only within ``escape_rho0`` (smaller than the planning margin):
the path already keeps the margin, and a repulsion reaching farther than the path's clearance
would fight the path at every corner it rounds.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.nav.controller import Controller, FieldFunction
from apf_mj.nav.fields import Field, modified_field
from apf_mj.nav.mapping import OccupancyGrid
from apf_mj.nav.params import check_numbers
from apf_mj.nav.perception import Percept, grow
from apf_mj.nav.progress import StuckDetector


@dataclass(frozen=True)
class EscapeParams:
    """Settings of the escape method.

    Attributes:
        resolution: Occupancy-grid cell size [m].
        margin: Obstacles are grown by the robot radius plus this for planning [m].
        escape_rho0: Influence distance of the repulsion while escaping [m].
        lookahead: How far down the navigation function the carrot sits [m].
        replan_period: Time between navigation-function updates while escaping [s].
        stuck_window: Window of the stuck detector [s].
        stuck_progress: Goal-distance improvement per window that counts as progress [m].
        leave_margin: Leave the escape once this much closer to the goal than where it began [m].
        straightness: ...and the mapped way to the goal is at most this times the straight
            distance [-].
        map_margin: The grid first covers the start and goal with this much room around [m].
        comfort: The map's way keeps up to this much extra distance from obstacles where there
            is room [m]; 0 takes the shortest way.
        detour_range: Also escape, before getting stuck, when the map shows an obstacle on the
            straight line to the goal within this distance [m]; 0 waits for the detector.
    """

    resolution: float = 0.1
    margin: float = 0.15
    escape_rho0: float = 0.1
    lookahead: float = 1.0
    replan_period: float = 1.0
    stuck_window: float = 5.0
    stuck_progress: float = 0.3
    leave_margin: float = 0.5
    straightness: float = 1.1
    map_margin: float = 5.0
    comfort: float = 0.5
    detour_range: float = 2.0

    def __post_init__(self) -> None:
        check_numbers(self, non_negative=("comfort", "detour_range"))
        if self.straightness < 1.0:
            raise ParameterError(f"parameter straightness must be >= 1, got {self.straightness}")


@dataclass
class EscapeController(Controller):
    """The modified field with a stuck detector and a map-guided escape.

    Attributes:
        escape: Settings of the escape.
    """

    escape: EscapeParams = field(default_factory=EscapeParams)

    def __post_init__(self) -> None:
        """Start in ``field`` mode with an empty map."""
        super().__post_init__()
        self._escape_params = dataclasses.replace(self.params, rho0=self.escape.escape_rho0)
        self.reset()

    def _resolve_field(self) -> FieldFunction:
        return modified_field

    def reset(self) -> None:
        """Rest, an empty map, and the field mode."""
        super().reset()
        self.grid: OccupancyGrid | None = None
        self.mode = "field"
        self.reason = ""
        self._time = 0.0
        self._detector = StuckDetector(self.escape.stuck_window, self.escape.stuck_progress)
        self._stuck_distance = math.inf
        self._navigation: np.ma.MaskedArray | None = None
        self._planned_at = -math.inf
        self._planned_version = -1
        self._last_omega = 0.0

    def _forces(self, position: np.ndarray, yaw: float, goal: np.ndarray, grown: np.ndarray,
                percept: Percept, dt: float) -> tuple[Field, str, np.ndarray]:
        self._time += dt
        esc = self.escape
        if self.grid is None:
            corners = np.array([position, goal])
            self.grid = OccupancyGrid(esc.resolution, self.radius + esc.margin,
                                      corners.min(axis=0) - esc.map_margin,
                                      corners.max(axis=0) + esc.map_margin)
        self._map(percept)
        distance = float(np.linalg.norm(goal - position))
        if self.mode == "field":
            forces = modified_field(position, goal, grown, self.params)
            reason = self._detector.update(self._time, distance,
                                           float(np.linalg.norm(forces.total)), self._last_omega)
            if reason is None and esc.detour_range > 0 and self._blocked_ahead(position, goal):
                reason = "obstacle ahead on the map"
            if reason is None:
                return forces, "field", grown
            self.mode, self.reason = "escape", reason
            self._stuck_distance = distance
            self._planned_at = -math.inf
        carrot, remaining = self._carrot(position, goal)
        if carrot is None:
            # The map shows no way: fall back to the field and try the detector again.
            self.mode, self.reason = "field", "no way on the map"
            self._detector.reset(self._time)
            return modified_field(position, goal, grown, self.params), "field", grown
        if (distance < self._stuck_distance - esc.leave_margin
                and remaining <= esc.straightness * distance + esc.resolution
                and not (esc.detour_range > 0 and self._blocked_ahead(position, goal))):
            self.mode, self.reason = "field", "way ahead is clear"
            self._detector.reset(self._time)
            return modified_field(position, goal, grown, self.params), "field", grown
        # Repel from what the map remembers around the robot, blind spots included.
        remembered = self.grid.nearest_occupied(position, self.radius + esc.escape_rho0 + 0.5)
        grown = grow(remembered, position, yaw, self.outline)
        return modified_field(position, carrot, grown, self._escape_params), "escape", grown

    def update(self, position: np.ndarray, yaw: float, goal: np.ndarray, percept: Percept,
               dt: float):
        """As :meth:`Controller.update`, remembering the yaw rate for the stuck detector."""
        command = super().update(position, yaw, goal, percept, dt)
        self._last_omega = command.twist.omega
        return command

    def _map(self, percept: Percept) -> None:
        hits = percept.hits
        if len(percept.labels) == len(hits) and len(hits) > 1:
            nxt = np.roll(np.arange(len(hits)), -1)
            # Rays with one label >= 0 both hit, so both points are finite.
            same = (percept.labels >= 0) & (percept.labels == percept.labels[nxt])
            self.grid.mark_segments(hits[same], hits[nxt][same])
        self.grid.mark(hits)

    def _blocked_ahead(self, position: np.ndarray, goal: np.ndarray) -> bool:
        """Whether a blocked cell lies on the straight line to the goal within range."""
        grid = self.grid
        to_goal = goal - position
        distance = float(np.linalg.norm(to_goal))
        reach = min(distance, self.escape.detour_range)
        if reach <= 0:
            return False
        steps = np.arange(0.0, reach, 0.5 * grid.resolution)
        points = position + np.outer(steps / distance, to_goal)
        cells = np.floor((points - grid.origin) / grid.resolution).astype(int)
        inside = np.all((cells >= 0) & (cells < np.array(grid.shape)), axis=1)
        cells = cells[inside]
        start = grid.cell(position)
        if 0 <= start[0] < grid.shape[0] and 0 <= start[1] < grid.shape[1] \
                and grid.blocked[start]:
            return False  # already inside a margin: the field's repulsion handles it
        return bool(grid.blocked[cells[:, 0], cells[:, 1]].any())

    def _carrot(self, position: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray | None, float]:
        grid = self.grid
        due = self._time - self._planned_at >= self.escape.replan_period
        if self._navigation is None or (due and grid.version != self._planned_version) \
                or self._navigation.shape != grid.shape:
            grid.fit(np.asarray(position).reshape(1, 2), self.escape.map_margin)
            self._navigation = grid.navigation(goal, self.escape.comfort)
            self._planned_at, self._planned_version = self._time, grid.version
        found = grid.descend(self._navigation, position, self.escape.lookahead)
        if found is None or not math.isfinite(found[1]):
            return None, math.inf
        carrot, remaining = found
        if float(np.linalg.norm(goal - position)) <= self.escape.lookahead:
            carrot = goal
        return carrot, remaining
