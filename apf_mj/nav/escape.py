"""The ``escape`` method: the modified field, a map of the rays, and a planner that follows it.

Every scan goes into an occupancy grid (:mod:`apf_mj.nav.mapping`). The robot follows the
modified field (``field``) while the map shows nothing ahead (with ``field_first``), else the
way down the map's navigation function (``escape``), marched by :mod:`apf_mj.nav.marching` and
planned again as the map changes; stalled, it backs out (``recover``) and closes the way it
tried. Its update while it follows a plan is one kernel call (:mod:`apf_mj.nav.escape_step`).
docs/methods.md tells the whole method and why.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from apf_mj.nav import escape_plan, escape_step, grid_walks, recovery
from apf_mj.nav.controller import Command, Controller
from apf_mj.nav.drive import Twist, WheelSpeeds, limit_wheels
from apf_mj.nav.escape_params import WALL_SECTORS, EscapeParams
from apf_mj.nav.fields import FIELDS, Field, FieldKind, modified_field
from apf_mj.nav.gaps import gap_reach
from apf_mj.nav.mapping import OccupancyGrid, wall_labels
from apf_mj.nav.marching import Marcher
from apf_mj.nav.perception import Percept, grow
from apf_mj.nav.progress import MotionMonitor, StuckDetector
from apf_mj.nav.ray_filter import RayFilter, noisy_discs, wall_points_under
from apf_mj.nav.safety import known_points_of, safe_wheels
from apf_mj.nav.unknown import unknown_cost


@dataclass
class EscapeController(Controller):
    """The modified field with a map of the rays and a planner on it.

    Attributes:
        escape: Settings of the escape.

    After a run, ``plans`` counts the plans made and ``plan_seconds`` the wall time they took;
    ``unknown_changes`` counts the plans that came with a new cost of unknown space
    (:func:`~apf_mj.nav.unknown.unknown_cost`), each marched from nothing.
    """

    escape: EscapeParams = field(default_factory=EscapeParams)

    def __post_init__(self) -> None:
        """Start in ``field`` mode with an empty map."""
        super().__post_init__()
        self._escape_params = dataclasses.replace(self.params, rho0=self.escape.escape_rho0)
        self.reset()

    def _resolve_field(self) -> FieldKind:
        return FIELDS["modified"]

    def retune(self, values: Mapping[str, str | float]) -> None:
        """As :meth:`Controller.retune`; the escape's own field follows the new gains."""
        super().retune(values)
        self._escape_params = dataclasses.replace(self.params, rho0=self.escape.escape_rho0)

    def reset(self) -> None:
        """Rest, an empty map, and the field mode."""
        super().reset()
        self.grid: OccupancyGrid | None = None
        self.mode, self.reason, self.plans, self.plan_seconds = "field", "", 0, 0.0
        self._unknown: float | None = None  # the cost of unknown space of the last plan [-]
        self.unknown_changes = 0
        self._tick, self._time, self._last_omega = 0, 0.0, 0.0
        self._recover_until = self._align_until = -math.inf
        self._turn_side, self._looking, self._straight = 0.0, 0.0, 0.0
        self._trail = recovery.Trail()
        self._rays, self._discs, self._marks = RayFilter(), np.zeros(0), np.zeros((0, 2))
        self._forget_plan()

    def new_goal(self, goal: np.ndarray) -> None:
        """Keep the map, drop the plan and the stuck detectors: plan anew for ``goal`` [m]."""
        if self.grid is not None:
            self.grid.fit(np.asarray(goal, dtype=float).reshape(1, 2), self.escape.map_margin)
        self.mode, self.reason = "field", ""
        self._forget_plan()

    def _forget_plan(self) -> None:
        """No plan, no closed ways, and the stuck detectors from the start."""
        self._detector = StuckDetector(self.escape.stuck_window, self.escape.stuck_progress)
        self._motion = MotionMonitor(self.escape.recover_window, self.escape.recover_motion)
        self._stuck_distance = math.inf
        self._navigation: np.ndarray | None = None  # inf where unreachable; once per plan
        self._marcher = Marcher()
        self._planned_at, self._planned_version = -math.inf, -1
        self._carrot_at: np.ndarray | None = None
        self._closed: list[tuple[np.ndarray, float, float]] = []  # spot, until [s], reach [m]
        self._places = recovery.Places()
        self._stalled = False  # whether a recovery began since: plans are strict from then
        self._no_ways = 0  # plans in a row that found no way
        self._growth = escape_plan.WayGrowth(
            0.0 if self.rectangular else self.escape.narrow_growth, self.escape.narrow_extra)

    # --- the map ---------------------------------------------------------------------------

    def _ensure_grid(self, position: np.ndarray, goal: np.ndarray) -> OccupancyGrid:
        if self.grid is None:
            esc, corners = self.escape, np.array([position, goal])
            self.grid = OccupancyGrid(esc.resolution, self.radius + esc.margin,
                                      corners.min(axis=0) - esc.map_margin,
                                      corners.max(axis=0) + esc.map_margin, esc.comfort)
        return self.grid

    def _map(self, percept: Percept, position: np.ndarray) -> None:
        grid, hits = self.grid, self._marks
        assert grid is not None  # the map exists by now
        self._tick, every = self._carving(percept)
        carved = hits[self._tick % every::every] if every else hits[:0]
        # A gap wider than the robot is never guessed shut (it might be a door at a slant).
        grid.take_scan(position, carved, 2.0 * grid.resolution, hits,
                       percept.labels if self.escape.guess_walls else None, 2.0 * self.radius,
                       self._sigma())

    def _sigma(self) -> float:  # the noise the map clears after (noise_clear), 0 if exact [m]
        return self._noise.sigma if self._band > 0 and self.escape.noise_clear else 0.0

    def _carving(self, percept: Percept) -> tuple[int, int]:
        """The count of scans with this one, and every how many of its rays it carves (0: none).

        Each scan of rays carves every ``carve``-th ray, from a ray one further on each time.
        """
        stride, hits = self.escape.carve, percept.hits
        if stride and len(percept.ranges) == len(hits) and len(hits):
            return self._tick + 1, stride
        return self._tick, 0

    def _known(self, position: np.ndarray, yaw: float, percept: Percept
               ) -> tuple[np.ndarray, np.ndarray | None]:
        """The ray hits now and the mapped points near; remembered points behind are discs.

        The map keeps one point per cell, so a wall's corner can lie up to half a cell beyond
        the points that stand for it. Ahead, the rays see it again before the robot gets
        there; behind (where a fan may be blind, and where a turning rectangle swings its
        corners), a mapped point this scan did not hit again stands for a disc of
        ``map_slack``. Under noise, discs of the band (:func:`~.ray_filter.noisy_discs`).
        """
        grid, band = self.grid, self.band_safety.safety_band  # noisy readings: discs
        hits, own = wall_points_under(percept.hits, self._discs, self.outline, band)
        if grid is None:
            return hits, (np.full(len(hits), band) if band else None)
        points, slack = grid_walks.known_points(
            grid.arrays, float(position[0]), float(position[1]), float(self.escape.map_reach),
            math.cos(yaw), math.sin(yaw), np.ascontiguousarray(hits), float(self.escape.map_slack),
            self.field_of_view)
        return points, noisy_discs(points, slack, percept.hits, own, band)

    # --- one update ------------------------------------------------------------------------

    def update(self, position: np.ndarray, yaw: float, goal: np.ndarray, percept: Percept,
               dt: float) -> Command:
        """As :meth:`Controller.update`; while recovering, back out under the safety layer."""
        self._trail.add(position, yaw)
        self._sense_noise(percept, position, yaw)
        percept, self._discs, self._marks = self._rays.scan(percept, position, self._noise)
        if self.mode == recovery.BOXED:  # it stays stopped: the run's stuck ending ends it
            self._time += dt
            return self._recovering(0.0, 0.0, position, yaw,
                                    *known_points_of(*self._known(position, yaw, percept)), dt,
                                    recovery.BOXED)
        if self._time + dt < self._recover_until:
            return self._back_out(position, yaw, goal, percept, dt)
        if self._time + dt < self._align_until:
            return self._align(position, yaw, goal, percept, dt)
        command = self._follow(position, yaw, goal, percept, dt)
        self._last_omega = command.twist.omega
        return command

    def _back_out(self, position: np.ndarray, yaw: float, goal: np.ndarray, percept: Percept,
                  dt: float) -> Command:
        self._time += dt
        self._ensure_grid(position, goal)
        self._map(percept, position)
        points, radii = known_points_of(*self._known(position, yaw, percept))
        assert self.outline is not None  # Controller.__post_init__ sets it
        seen = recovery.behind_seen(self.grid, position, yaw, self.outline, self._trail)
        self._turn_side = self._turn_side or recovery.side_of(goal, position, yaw)
        turn = self._turn_side * min(recovery.TURN_RATE, self._heading.max_yaw_rate)
        if not seen and self._looking < recovery.LOOK_TIME:  # the turn to look is extra time
            self._looking, self._recover_until = self._looking + dt, self._recover_until + dt
        v, omega = recovery.back_out_twist(position, yaw, points, radii, self._settings, dt,
                                           self.escape.recover_speed, seen, turn,
                                           self._straight)
        if omega == 0.0 and v != 0.0:
            self._straight = math.copysign(1.0, v)
        if omega * turn < 0:  # that way is shut: turn the other way from now on
            self._turn_side = -self._turn_side
        return self._recovering(v, omega, position, yaw, points, radii, dt)

    def _align(self, position: np.ndarray, yaw: float, goal: np.ndarray, percept: Percept,
               dt: float) -> Command:
        """Turn in place toward the way after backing out, until aligned or the turn is shut."""
        self._time += dt
        self._ensure_grid(position, goal)
        self._map(percept, position)
        carrot, _ = self._carrot(position, goal)
        points, radii = known_points_of(*self._known(position, yaw, percept))
        if carrot is None:  # no way on the map: nothing to turn toward
            self._align_until = -math.inf
            return self._recovering(0.0, 0.0, position, yaw, points, radii, dt)
        v, omega = recovery.align_twist(position, yaw, carrot, points, radii, self._settings,
                                        self._heading, dt, self.escape.recover_align)
        if v == omega == 0.0:  # aligned, or the turn is shut: drive on from the next update
            self._align_until = -math.inf
        return self._recovering(v, omega, position, yaw, points, radii, dt)

    def _recovering(self, v: float, omega: float, position: np.ndarray, yaw: float,
                    points: np.ndarray, radii: np.ndarray, dt: float,
                    mode: str = "recover") -> Command:
        """The twist ``v`` [m/s], ``omega`` [rad/s] kept clear of discs ``points``, ``radii``."""
        half = 0.5 * self.drive.track_width * omega
        wanted = np.array([[(v - half) / self.drive.wheel_radius,
                            (v + half) / self.drive.wheel_radius]])
        previous = np.array([self._wheels], dtype=float)
        settings = self._settings
        wheels = safe_wheels(limit_wheels(wanted, previous, float(dt), settings.drive), previous,
                             np.ascontiguousarray(position, dtype=float).reshape(1, 2),
                             np.array([yaw]), points, np.zeros(len(points), dtype=np.intp),
                             radii, settings.outline, settings.drive, settings.safety, float(dt))
        self._wheels = WheelSpeeds(float(wheels[0, 0]), float(wheels[0, 1]))
        self._last_omega = omega
        none = np.zeros(2)
        return Command(Field(none, none), Twist(v, omega), self._wheels, np.zeros((0, 2)), mode)

    def _choose(self, position: np.ndarray, goal: np.ndarray,
                grown: Callable[[], np.ndarray], percept: Percept, dt: float
                ) -> Field | np.ndarray:
        """Map the scan, choose the mode, plan: the field to follow, or the point to pull to.

        Returns the modified field over the ``grown`` obstacle points (asked for only when
        needed) when the robot follows the field; else the point [m] the escape pulls toward.
        """
        self._time += dt
        self._ensure_grid(position, goal)
        self._map(percept, position)
        return self._choose_mapped(position, goal, grown)

    def _choose_mapped(self, position: np.ndarray, goal: np.ndarray,
                       grown: Callable[[], np.ndarray]) -> Field | np.ndarray:
        """:meth:`_choose` once the update's time is counted and its scan is in the map."""
        esc = self.escape
        gx, gy = float(goal[0]) - float(position[0]), float(goal[1]) - float(position[1])
        distance = math.sqrt(gx * gx + gy * gy)  # np.linalg.norm's value, without its cost
        if self.mode in ("field", "recover") and not esc.field_first:
            self._start_escape("planning", distance, position)
        if self.mode == "recover":
            self._start_escape("recovered", distance, position)
        if self.mode == "field":
            forces = modified_field(position, goal, grown(), self.params)
            reason = self._detector.update(self._time, distance,
                                           float(np.linalg.norm(forces.total)), self._last_omega)
            if reason is None and esc.detour_range > 0 and self._blocked_ahead(position, goal):
                reason = "obstacle ahead on the map"
            if reason is None:
                return forces
            self._start_escape(reason, distance, position)
        carrot, remaining = self._carrot(position, goal)
        if carrot is None:
            if not esc.field_first:
                # The map shows no way: forget its guesses and what was closed, and go on.
                self._forget_guesses()
                return position
            self.mode, self.reason = "field", "no way on the map"
            self._detector.reset(self._time)
            return modified_field(position, goal, grown(), self.params)
        if (esc.field_first and distance < self._stuck_distance - esc.leave_margin
                and remaining <= esc.straightness * distance + esc.resolution
                and not (esc.detour_range > 0 and self._blocked_ahead(position, goal))):
            self.mode, self.reason = "field", "way ahead is clear"
            self._detector.reset(self._time)
            return modified_field(position, goal, grown(), self.params)
        if self._motion.update(self._time, float(position[0]), float(position[1])):
            self._start_recovery(position)
        return carrot

    def _follow(self, position: np.ndarray, yaw: float, goal: np.ndarray,
                      percept: Percept, dt: float) -> Command:
        """The update outside a recovery, in as few kernel calls as it allows.

        Following a plan, in one (:meth:`_tick_update`) unless a plan is due. Else the mode
        and the plan as :meth:`_choose` chooses them; then, following the field, the grown
        points' field through :meth:`Controller._steer`, or, following the plan,
        :func:`~apf_mj.nav.escape_step.escape_steer` pulls toward the carrot, brakes for the
        mapped walls near, and steers clear of what :meth:`_known` gives, in one call.
        """
        outline = self.outline
        assert outline is not None  # Controller.__post_init__ sets it
        mapped = False
        if self._on_the_way():
            command, mapped = self._tick_update(position, yaw, goal, percept, dt)
            if command is not None:
                return command
        grown: list[np.ndarray] = []

        def grown_now() -> np.ndarray:
            if not grown:
                grown.append(grow(percept.points, position, yaw, outline))
            return grown[0]

        chosen = self._choose_mapped(position, goal, grown_now) if mapped else \
            self._choose(position, goal, grown_now, percept, dt)
        if isinstance(chosen, Field):
            return self._steer(chosen, "field", grown_now(), position, yaw, goal, percept, dt)
        grid = self.grid
        assert grid is not None  # _choose made it
        ax, ay, v, omega, wheels, walls = escape_step.escape_steer(
            self._settings, grid.arrays,
            np.ascontiguousarray(position, dtype=float).reshape(1, 2), np.array([yaw]),
            np.ascontiguousarray(chosen, dtype=float), np.ascontiguousarray(goal).reshape(1, 2),
            np.ascontiguousarray(percept.hits, dtype=float).reshape(-1, 2),
            np.ascontiguousarray(self._rays.bias, dtype=float), self._sight(),
            np.array([self._wheels], dtype=float), float(dt))
        self._wheels = WheelSpeeds(float(wheels[0, 0]), float(wheels[0, 1]))
        return Command(Field(np.array([ax, ay]), np.zeros(2)),
                       Twist(float(v[0]), float(omega[0])), self._wheels, walls, "escape")

    def _sight(self) -> escape_step.Sight:
        """What the steering takes of the map around the robot."""
        return escape_step.Sight(float(self.radius + 1.0), WALL_SECTORS,
                                 float(self.escape.map_reach), float(self.escape.map_slack),
                                 field_of_view=self.field_of_view)

    def _on_the_way(self) -> bool:
        """Whether this update may run in one :func:`~apf_mj.nav.escape_step.escape_tick` call.

        While following a plan made for the grid as it is, with nothing to decide but whether
        to plan again (not ``field_first``, which may leave the plan for the field).
        """
        navigation, grid = self._navigation, self.grid
        return (self.mode == "escape" and not self.escape.field_first and grid is not None
                and navigation is not None and navigation.shape == grid.shape)

    def _tick_update(self, position: np.ndarray, yaw: float, goal: np.ndarray,
                     percept: Percept, dt: float) -> tuple[Command | None, bool]:
        """The update following the plan in one call; what is left of it to Python.

        The command when the call did it all; else None, and whether the scan is in the map
        (the update's time counted): a plan is due or the plan shows no way, and
        :meth:`_choose_mapped` goes on from there. Nothing is done when the grid must grow for
        the scan first (:meth:`~apf_mj.nav.mapping.OccupancyGrid.take_scan` does that).
        """
        grid, esc = self.grid, self.escape
        assert grid is not None and self._navigation is not None  # as _on_the_way asks
        hits = percept.hits
        tick, every = self._carving(percept)
        labels, guess = wall_labels(hits, percept.labels if esc.guess_walls else None)
        now = self._time + dt
        x, y = float(position[0]), float(position[1])
        left, right = self._wheels
        answer, changes, cx, cy, ax, ay, v, omega, left, right, walls = escape_step.tick(
            grid.arrays,
            escape_step.Scan(np.ascontiguousarray(hits, dtype=float).reshape(-1, 2), labels,
                             guess, tick % every if every else 0, every, 2.0 * self.radius,
                             np.ascontiguousarray(self._marks, dtype=float).reshape(-1, 2),
                             self._sigma(), np.ascontiguousarray(self._rays.bias, dtype=float)),
            self._navigation,
            escape_step.Replan(grid.version - self._planned_version, now - self._planned_at,
                               float(esc.replan_period), float(esc.min_replan),
                               float(esc.check_ahead), float(esc.lookahead),
                               float(esc.straightness), self._gap_reach()),
            self._settings, self._sight(),
            escape_step.Motion(x, y, float(yaw), float(goal[0]), float(goal[1]), float(left),
                               float(right), float(self.radius), float(dt)))
        if answer == escape_step.TICK_GROW:
            return None, False
        self._tick, self._time = tick, now
        grid.version += changes
        if answer == escape_step.TICK_MAPPED:
            return None, True
        self._carrot_at = np.array([cx, cy])
        if self._motion.update(now, x, y):
            self._start_recovery(position)
        self._wheels = WheelSpeeds(left, right)
        return Command(Field(np.array([ax, ay]), np.zeros(2)), Twist(v, omega), self._wheels,
                       walls, "escape"), False

    def _start_escape(self, reason: str, distance: float, position: np.ndarray) -> None:
        self.mode, self.reason = "escape", reason
        self._stuck_distance = distance
        self._planned_at = -math.inf
        self._motion = MotionMonitor(self.escape.recover_window, self.escape.recover_motion)
        self._motion.update(self._time, float(position[0]), float(position[1]))

    def _start_recovery(self, position: np.ndarray) -> None:
        """Back out, and close the way the plan was leading for a while.

        The first recovery at a place closes a cell of the way; each later one there closes
        the cells within the robot's radius of it, a door as wide as the robot and more. After
        :data:`~apf_mj.nav.recovery.MOST_AT_ONE_PLACE` recoveries at one place, the next
        closes the way for good, and one more stops the robot there, boxed in. A rectangle
        that turns toward the way after backing out closes nothing at its first recovery
        where its way led back over its own trail (:func:`~apf_mj.nav.recovery.closing`).
        """
        esc = self.escape
        count = self._places.count(position)
        if count > recovery.MOST_AT_ONE_PLACE + 1:
            self.mode, self.reason = recovery.BOXED, f"{count - 1} recoveries at this place"
            return
        self.mode, self.reason = "recover", "no motion while escaping"
        self._stalled = True
        self._turn_side, self._looking, self._straight = 0.0, 0.0, 0.0
        self._recover_until = self._time + esc.recover_time
        turns = self.rectangular and esc.recover_align > 0
        self._align_until = self._recover_until + esc.recover_time if turns else -math.inf
        closing = recovery.closing(position, self._carrot_at, count, self.radius,
                                   self._trail if turns else None, esc.resolution)
        if closing is not None:
            spot, lasting, reach = closing
            self._closed.append((spot, math.inf if lasting else self._time + 30.0, reach))
        # The plan is out of date whether or not the map changed since: a robot stuck where
        # it sees nothing new would otherwise follow the same plan into the same spot.
        self._planned_at, self._planned_version = -math.inf, -1

    def _forget_guesses(self) -> None:
        """The map shows no way: forget its guesses and closed ways, else narrow it.

        The first answer "no way" forgets the guessed walls and the closed ways. A second in a
        row, or a first with nothing to forget, narrows the map by half a cell, once: the
        scan in between guesses again the walls it sees (a robot that stands in view of a wall
        always has guesses to forget), so waiting for none would wait for ever.
        """
        assert self.grid is not None  # the map exists by now
        self._no_ways += 1
        forgot = self.grid.forget_guesses() > 0 or bool(self._closed)
        if self._no_ways > 1 or not forgot:
            self._narrow()  # nothing else left: try the gaps the cells shut
        self._closed.clear()
        self._planned_at = -math.inf

    def _narrow(self) -> None:
        """Grow the map's cells by half a cell less, once; then plan anew."""
        grid, squeeze = self.grid, self.radius + self.escape.margin - 0.5 * self.escape.resolution
        if grid is not None and grid.inflation > squeeze >= 0:
            grid.narrow(squeeze)
            self._marcher, self._planned_at = Marcher(), -math.inf

    # --- the plan --------------------------------------------------------------------------

    def _blocked_ahead(self, position: np.ndarray, goal: np.ndarray) -> bool:
        """Whether a blocked cell lies on the straight line to the goal within range."""
        assert self.grid is not None  # the map exists by now
        return self.grid.blocked_on_line(position, goal, self.escape.detour_range)

    def _plan(self, position: np.ndarray, goal: np.ndarray) -> None:
        started = time.perf_counter()
        grid = self.grid
        assert grid is not None  # the map exists by now
        grid.fit(np.asarray(position).reshape(1, 2), self.escape.map_margin)
        self._closed = [spot for spot in self._closed if spot[1] > self._time]
        unknown = unknown_cost(grid.arrays, self.escape.unknown_weight, self._unknown)
        self.unknown_changes += self._unknown is not None and unknown != self._unknown
        self._unknown = unknown
        self._navigation = escape_plan.plan(
            grid, position, goal, [(spot, reach) for spot, _, reach in self._closed],
            self._marcher, unknown, self._stalled)
        self.plans += 1
        self.plan_seconds += time.perf_counter() - started
        self._planned_at, self._planned_version = self._time, grid.version

    def _carrot(self, position: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray | None, float]:
        grid, esc = self.grid, self.escape
        assert grid is not None  # the map exists by now
        since = self._time - self._planned_at
        if self._navigation is None or self._navigation.shape != grid.shape or (
                since >= esc.replan_period and grid.version != self._planned_version) or (
                since >= esc.min_replan and grid.version != self._planned_version
                and escape_plan.way_blocked(grid, self._navigation, position, esc.check_ahead)):
            self._plan(position, goal)
        assert self._navigation is not None  # planned just above if there was none

        def find() -> tuple[bool, float, float, float]:
            # The grid as it is now: a plan may have grown it (new arrays, a new origin).
            assert grid is not None and self._navigation is not None  # as _carrot asks
            return escape_step.carrot(
                grid.arrays, self._navigation, float(position[0]), float(position[1]),
                float(goal[0]), float(goal[1]), float(esc.lookahead), float(self.radius),
                float(esc.straightness), self._gap_reach(),
                np.ascontiguousarray(self._marks, dtype=float).reshape(-1, 2))

        found, cx, cy, remaining = find()
        if not found and self._time > self._planned_at:
            self._plan(position, goal)
            found, cx, cy, remaining = find()
        if not found:
            self._carrot_at = None
            return None, math.inf
        self._no_ways = 0
        self._carrot_at = np.array([cx, cy])
        if self._growth.grew(float(remaining)):
            self._narrow()  # the gaps the cells shut may be the way on
        return self._carrot_at, float(remaining)

    def _gap_reach(self) -> float:
        """:func:`~apf_mj.nav.gaps.gap_reach` for this robot and its map [m]."""
        return gap_reach(self.escape.centre_gaps, self.radius, self.escape.resolution,
                         self.rectangular)
