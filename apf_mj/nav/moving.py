"""The methods among movers: the tracker's movers handed to the field, the safety layer, the map.

With ``track=1`` (:class:`~apf_mj.nav.tracking.TrackParams`) a method's controller is one of
these. Each update it first takes the scan into its :class:`~apf_mj.nav.tracking.Tracker`,
then acts as the plain method does, with four additions, each with a switch of its own:

- the field: the movers' velocity-aware repulsion (:mod:`apf_mj.nav.moving_field`,
  ``eta_move``) on top of the static field, where the method follows a field;
- the safety layer: each mover also stands where it will be over ``predict_horizon`` at
  constant velocity (:func:`~apf_mj.nav.safety.predicted_discs`), so the robot stops or turns
  short of a way a mover is about to cross;
- getting out of the way (``dodge_horizon``): where standing still would let a mover reach
  the robot, it takes the twist that keeps clearest of the movers' ways
  (:mod:`apf_mj.nav.dodge`), under the safety layer of the static points;
- escape's map (``map_movers``): the hits of movers are never marked, and the cells a mover
  left behind before it was known to move are forgotten; and (``map_clear``) any occupied
  cell whose surface point a ray has seen through is forgotten, for what the tracker missed;
  and (``map_forget``) where the map shows no way, the blobs of cells small enough to be a
  person are forgotten (:mod:`apf_mj.nav.map_forget`).

With ``track=0`` (the default) the plain controllers are built, and nothing here runs.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from apf_mj.nav import escape_step, map_forget, recovery
from apf_mj.nav.controller import Command, Controller, field_method
from apf_mj.nav.dodge import ENOUGH, Reach, dodge_twist, threat, wide_dodge
from apf_mj.nav.drive import Twist, WheelSpeeds, wheel_speeds
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.fields import Field
from apf_mj.nav.keep_clear import keep_clear
from apf_mj.nav.moving_field import moving_repulsion
from apf_mj.nav.perception import Percept, grow
from apf_mj.nav.safety import (
    known_points_of,
    predicted_discs,
    safe_candidates,
    safe_twists,
    safe_wheels,
)
from apf_mj.nav.track_params import RayLayout, TrackParams
from apf_mj.nav.tracking import Movers, Tracker, no_movers

TRAIL = 100
"""Centres kept per track, one a scan, for the cells a mover left behind [-]."""

BOXED_WAIT = 5.0
"""How long a robot boxed in among movers waits before it plans again [s]."""

CLEAR_BEYOND, CLEAR_WIDTH = 0.3, 0.03
"""A ray that passes within CLEAR_WIDTH of a cell's surface point and ends CLEAR_BEYOND past
it clears the cell (``map_clear``) [m]."""


class MoverSight:
    """One robot's tracker and what it gives the method each update."""

    def __init__(self, params: TrackParams, rays: RayLayout) -> None:
        """Track with ``params`` the scans of ``rays``."""
        self.params = params
        self.tracker = Tracker(params, rays.bearings, rays.spacing, rays.circular)
        self.reset()

    def reset(self) -> None:
        """No tracks, no movers."""
        self.tracker.reset()
        self.movers = no_movers()
        self.ever = False
        """Whether the tracker has reported a mover since the start."""
        self.trails: dict[int, list[np.ndarray]] = {}
        self.cleared: set[int] = set()
        self.extra, self.extra_slack = np.zeros((0, 2)), np.zeros(0)

    def see(self, position: np.ndarray, yaw: float, percept: Percept, dt: float) -> Movers:
        """Take this update's scan; the movers, and the known points the safety layer adds."""
        movers = self.tracker.update(position, yaw, percept.hits, percept.ranges, dt)
        self.movers = movers
        self.ever = self.ever or bool(len(movers.radii))
        state = self.tracker.state
        alive = {int(state.ident[t]): state.centre[t].copy() for t in np.flatnonzero(state.alive)}
        self.trails = {k: (self.trails.get(k, []) + [c])[-TRAIL:] for k, c in alive.items()}
        points, slack = predicted_discs(movers.centres, movers.velocities, movers.radii,
                                        float(self.params.predict_horizon),
                                        float(self.params.track_speed))
        self.extra, self.extra_slack = points, slack
        return movers

    def force(self, position: np.ndarray, yaw: float, speed: float, body: float
              ) -> np.ndarray:
        """The movers' repulsion on the robot moving at ``speed`` [m/s] along ``yaw`` (2,)."""
        p, movers = self.params, self.movers
        if not p.eta_move or not len(movers.radii):
            return np.zeros(2)
        fx, fy = moving_repulsion(float(position[0]), float(position[1]),
                                  speed * math.cos(yaw), speed * math.sin(yaw), float(body),
                                  movers.centres, movers.velocities, movers.radii,
                                  float(p.eta_move), float(p.rho0_move), float(p.move_accel),
                                  float(p.track_speed))
        return np.array([fx, fy])

    def static(self, percept: Percept) -> Percept:
        """``percept`` without the movers' hits: what a map of the static world takes."""
        rays = self.movers.rays
        if not self.params.map_movers or len(rays) != len(percept.hits) or not rays.any():
            return percept
        hits, labels, ranges = percept.hits.copy(), percept.labels.copy(), percept.ranges.copy()
        hits[rays], labels[rays], ranges[rays] = np.nan, -1, np.inf
        return Percept(percept.points, ranges, labels, hits)

    def ways(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The movers' ways not yet cleared: segments' starts, ends (K, 2) [m], radii (K,) [m].

        Each segment's radius is its mover's reported radius.

        A new mover's whole trail since it was first seen (up to :data:`TRAIL` scans), then
        its last step at each update. A mover's way is cleared only once its trail reaches
        farther than its radius from where the trail starts: a static thing taken for a mover
        (a wall's end seen at a slant) stays about one spot, and its cells stay on the map.
        """
        starts, ends, reach = [], [], []
        for ident, radius in zip(self.movers.idents.tolist(), self.movers.radii.tolist(),
                                 strict=True):
            trail = self.trails.get(int(ident), [])
            if not trail or math.hypot(*(trail[-1] - trail[0])) <= radius:
                continue  # not gone anywhere yet
            if ident not in self.cleared:
                self.cleared.add(ident)
                pairs = list(zip(trail[:-1], trail[1:], strict=True)) or [(trail[0], trail[0])]
            else:
                pairs = [(trail[-2], trail[-1])] if len(trail) > 1 else []
            for a, b in pairs:
                starts.append(a)
                ends.append(b)
                reach.append(radius)
        return np.array(starts).reshape(-1, 2), np.array(ends).reshape(-1, 2), np.array(reach)


def _speed(controller: Controller) -> float:
    """The forward speed of the controller's last wheel command [m/s]."""
    left, right = controller.wheels
    return 0.5 * controller.drive.wheel_radius * (left + right)


def _with_extra(known: np.ndarray, slack: np.ndarray | None, sight: MoverSight
                ) -> tuple[np.ndarray, np.ndarray | None]:
    """``known`` points and their radii with the movers' predicted discs."""
    if not len(sight.extra):
        return known, slack
    known = np.ascontiguousarray(known, dtype=float).reshape(-1, 2)
    radii = np.zeros(len(known)) if slack is None else np.asarray(slack, dtype=float)
    return np.concatenate((known, sight.extra)), np.concatenate((radii, sight.extra_slack))


def open_cruise(cruise: float, top: float, fraction: float, nearest: float,
                reach: float) -> float:
    """The speed to cruise at [m/s] among movers, ``nearest`` [m] from the nearest static point.

    Where nothing static lies within ``reach`` [m], ``fraction`` of the top speed ``top``
    [m/s], if that is faster than ``cruise`` [m/s]: on open ground the time spent among the
    movers is what costs, and the rest of the top speed is left for dodging. Else ``cruise``.
    """
    return max(cruise, fraction * top) if nearest > reach else cruise


@dataclass
class TrackedController(Controller):
    """A field controller that tracks movers (:mod:`apf_mj.nav.moving`).

    Attributes:
        tracking: The tracker's settings and what the method does with its movers.
        rays: The rays the scans come from; without their bearings, every confirmed track
            is a mover.
    """

    tracking: TrackParams = field(default_factory=lambda: TrackParams(track=1))
    rays: RayLayout = field(default_factory=RayLayout)

    def __post_init__(self) -> None:
        """Check the parts; start from rest, with no tracks."""
        self._check_parts()  # before the sight takes them
        self.sight = MoverSight(self.tracking, self.rays)
        self._dodging = False
        super().__post_init__()

    def reset(self) -> None:
        """Rest, and no tracks."""
        super().reset()
        self.sight.reset()
        self._dodging = False

    def update(self, position: np.ndarray, yaw: float, goal: np.ndarray, percept: Percept,
               dt: float) -> Command:
        """As :meth:`Controller.update`, the movers tracked and acted on."""
        self.sight.see(position, yaw, percept, dt)
        dodged = self._dodge(position, yaw, goal, percept, dt)
        if dodged is not None:
            return dodged
        assert self.outline is not None  # Controller.__post_init__ sets it
        grown = grow(percept.points, position, yaw, self.outline)
        forces = field_method(self.method).field(position, goal, grown, self.params)
        return self._steer(forces, "field", grown, position, yaw, goal, percept, dt)

    def _steer(self, forces: Field, mode: str, grown: np.ndarray, position: np.ndarray,
               yaw: float, goal: np.ndarray, percept: Percept, dt: float) -> Command:
        push = self.sight.force(position, yaw, _speed(self), self.radius)
        forces = Field(forces.attractive, forces.repulsive + push)
        return super()._steer(forces, mode, grown, position, yaw, goal, percept, dt)

    def _known(self, position: np.ndarray, yaw: float, percept: Percept
               ) -> tuple[np.ndarray, np.ndarray | None]:
        known, slack = super()._known(position, yaw, percept)
        return _with_extra(known, slack, self.sight)

    def _dodge(self, position: np.ndarray, yaw: float, goal: np.ndarray, percept: Percept,
               dt: float) -> Command | None:
        """The command that gets out of a mover's way (``dodge``), or None where none comes.

        The twist is :func:`~apf_mj.nav.dodge.dodge_twist`'s, scored against the static
        points the method knows; the safety layer then keeps it clear of those and of this
        scan's hits (the movers' own too), not of the movers' predicted ways.
        """
        p, movers = self.tracking, self.sight.movers
        # Once dodging, the dodge ends only when the movers leave the robot standing here
        # ``dodge_release`` clear, and scores clearances up to that (hysteresis).
        enough = max(ENOUGH, float(p.dodge_release)) if self._dodging else ENOUGH
        self._dodging = threat(position, movers.centres, movers.velocities, movers.radii,
                               self.radius, float(p.dodge_horizon), float(p.track_speed),
                               enough)
        if not self._dodging:
            return None
        static, _ = super()._known(position, yaw, self.sight.static(percept))
        drive, heading = self.drive, self._heading
        accel = self.safety.safety_brake * drive.max_wheel_accel * drive.wheel_radius
        known = np.ascontiguousarray(static, dtype=float).reshape(-1, 2)
        if p.dodge_fan:
            reach = self._reach()
            v, omega = wide_dodge(position, yaw, goal, self._wheels, movers.centres,
                                  movers.velocities, movers.radii, known, self.radius, reach,
                                  float(p.dodge_horizon), float(p.dodge_spread), enough)
        else:
            v, omega = dodge_twist(position, yaw, goal, _speed(self), movers.centres,
                                   movers.velocities, movers.radii, known, self.radius,
                                   heading.cruise_speed, heading.max_yaw_rate, accel,
                                   float(p.dodge_horizon))
        return self._safe_command(v, omega, position, yaw, percept, dt, "dodge")

    def _reach(self) -> Reach:
        """What the robot's wheels can do, for the dodge's and keep-clear's motions."""
        drive = self.drive
        return Reach(drive.wheel_radius, 0.5 * drive.track_width, drive.max_wheel_speed,
                     drive.max_wheel_accel, self._heading.max_yaw_rate, self.rays.circular)

    def _safe_command(self, v: float, omega: float, position: np.ndarray, yaw: float,
                      percept: Percept, dt: float, mode: str) -> Command:
        """The command of twist (``v`` [m/s], ``omega`` [rad/s]) under the safety layer.

        The layer keeps it clear of the static points the method knows and of this scan's
        hits (the movers' own too), not of the movers' predicted ways.
        """
        settings = self._settings
        points, radii = known_points_of(*super()._known(position, yaw, percept))
        owner = np.zeros(len(points), dtype=np.intp)
        here = np.ascontiguousarray(position, dtype=float).reshape(1, 2)
        yaws, previous = np.array([float(yaw)]), np.array([self._wheels], dtype=float)
        sv, somega = safe_twists(np.array([v]), np.array([omega]), here, yaws, points, owner,
                                 radii, settings.outline, settings.drive, settings.safety,
                                 float(dt))
        wheels = wheel_speeds(sv, somega, previous, float(dt), settings.drive)
        wheels = safe_wheels(wheels, previous, here, yaws, points, owner, radii,
                             settings.outline, settings.drive, settings.safety, float(dt))
        self._wheels = WheelSpeeds(float(wheels[0, 0]), float(wheels[0, 1]))
        none = np.zeros(2)
        return Command(Field(none, none), Twist(float(sv[0]), float(somega[0])), self._wheels,
                       np.zeros((0, 2)), mode)

    def _keep_clear(self, command: Command, position: np.ndarray, yaw: float, aim: np.ndarray,
                    percept: Percept, previous: WheelSpeeds, dt: float) -> Command:
        """``command``, or where its motion comes near a mover's way, one that keeps clear.

        The other motion is :func:`~apf_mj.nav.keep_clear.keep_clear`'s, toward ``aim``
        (2,) [m], followed from the wheel command before this update's, ``previous``, and
        also where standing still would let a mover reach the robot (:func:`threat`); the
        safety layer then keeps it as :meth:`_safe_command` does. Its mode is ``clear``, or
        ``dodge`` where no motion keeps clear.
        """
        p, movers = self.tracking, self.sight.movers
        if not p.clear_horizon or not len(movers.radii):
            return command
        fast = np.hypot(movers.velocities[:, 0], movers.velocities[:, 1]) >= p.track_speed
        if not fast.any():
            return command
        threatened = threat(position, movers.centres, movers.velocities, movers.radii,
                            self.radius, float(p.dodge_horizon), float(p.track_speed))
        static, _ = super()._known(position, yaw, self.sight.static(percept))
        known = np.ascontiguousarray(static, dtype=float).reshape(-1, 2)
        points, radii = known_points_of(*super()._known(position, yaw, percept))
        settings = self._settings

        def safe(v: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return safe_candidates(v, omega, position, np.full(len(v), float(yaw)), points,
                                   radii, settings, dt)

        assert self.outline is not None  # Controller.__post_init__ sets it
        other = keep_clear(position, yaw, aim, previous, command.twist, movers.centres[fast],
                           movers.velocities[fast], movers.radii[fast], known, self.outline,
                           self._reach(), float(p.clear_horizon), float(p.clear_spread),
                           float(p.clear_margin), safe, threatened)
        if other is None:
            return command
        self._wheels = previous
        return self._safe_command(other[0], other[1], position, yaw, percept, dt, other[2])


@dataclass
class TrackedEscape(TrackedController, EscapeController):
    """``escape`` that tracks movers; attributes as :class:`TrackedController`'s.

    Its tracks, their push on the field and their discs for the safety layer are
    :class:`TrackedController`'s; its update is ``escape``'s, on the static world's hits.
    """

    def update(self, position: np.ndarray, yaw: float, goal: np.ndarray, percept: Percept,
               dt: float) -> Command:
        """As :meth:`EscapeController.update`; the map takes only the static world's hits.

        The movers' own hits reach the safety layer with their predicted discs.
        """
        sight = self.sight
        movers = sight.see(position, yaw, percept, dt)
        self._visit(movers)
        self._unbox()
        static = sight.static(percept)
        if static is not percept:
            moving = percept.hits[movers.rays]
            sight.extra = np.concatenate((moving, sight.extra))
            sight.extra_slack = np.concatenate((np.zeros(len(moving)), sight.extra_slack))
        self._clear_ways()
        if self.grid is not None and self.tracking.map_clear and sight.ever:
            # Only once a mover has been seen: a static world's map stays the plain one.
            self.grid.clear_seen(position, percept.hits, CLEAR_BEYOND, CLEAR_WIDTH,
                                 bool(self.tracking.map_through))
        if self.tracking.clear_horizon:
            return self._clear_update(position, yaw, goal, percept, static, dt)
        dodged = self._dodge(position, yaw, goal, percept, dt)
        if dodged is not None or (self.mode == recovery.BOXED and sight.ever):
            # The map still takes the scan (a boxed robot waits for the movers to go), and
            # the time goes on.
            self._trail.add(position, yaw)
            self._time += dt
            self._ensure_grid(position, goal)
            self._map(static, position)
        if dodged is not None:
            self._last_omega = dodged.twist.omega
            return dodged
        if self.mode == recovery.BOXED and sight.ever:
            return self._recovering(0.0, 0.0, position, yaw,
                                    *known_points_of(*self._known(position, yaw, static)), dt,
                                    recovery.BOXED)
        self._cruise(position, yaw, static)
        # escape's update, not TrackedController's field update, which comes first in the MRO
        return EscapeController.update(self, position, yaw, goal, static, dt)

    def _cruise(self, position: np.ndarray, yaw: float, static: Percept) -> None:
        """Cruise at :func:`open_cruise`'s speed for the static points the robot knows now."""
        p = self.tracking
        if not p.open_speed:
            return
        nearest = 0.0  # until a mover is seen, as in a static world
        if self.sight.ever:
            known, _ = EscapeController._known(self, position, yaw, static)
            known = np.ascontiguousarray(known, dtype=float).reshape(-1, 2)
            nearest = float(np.hypot(*(known - position).T).min()) if len(known) else math.inf
        top = self.drive.max_speed
        wanted = min(open_cruise(self.heading.cruise_speed, top, p.open_speed, nearest,
                                 p.open_range), top)  # as capped() caps it
        if wanted != self._heading.cruise_speed:
            self._heading = dataclasses.replace(self.heading, cruise_speed=wanted).capped(top)
            self._settings = self._steering()
            self.field_settings = self._code, self._apf, self._settings

    def _clear_ways(self) -> None:
        """Forget the cells along the movers' ways (``map_movers``), within ``map_way_own``'s reach.

        Each mover's own radius with ``map_way_own``; else the widest mover's and a cell.
        """
        movers, grid = self.sight.movers, self.grid
        if grid is None or not self.tracking.map_movers or not len(movers.radii):
            return
        starts, ends, reach = self.sight.ways()
        widest = float(movers.radii.max()) + grid.resolution
        grid.clear_along(starts, ends, reach if self.tracking.map_way_own else widest)

    def _clear_update(self, position: np.ndarray, yaw: float, goal: np.ndarray,
                      percept: Percept, static: Percept, dt: float) -> Command:
        """``escape``'s command (or the boxed robot's wait), kept clear of the movers' ways.

        With ``clear_horizon`` the dodge is :meth:`_keep_clear`'s, and ``escape`` plans and
        maps on through it.
        """
        previous = self._wheels
        if self.mode == recovery.BOXED and self.sight.ever:
            self._trail.add(position, yaw)
            self._time += dt
            self._ensure_grid(position, goal)
            self._map(static, position)
            command = self._recovering(
                0.0, 0.0, position, yaw, *known_points_of(*self._known(position, yaw, static)),
                dt, recovery.BOXED)
        else:
            command = EscapeController.update(self, position, yaw, goal, static, dt)
        aim = goal if self._carrot_at is None else self._carrot_at
        kept = self._keep_clear(command, position, yaw, aim, percept, previous, dt)
        if kept is not command:
            self._last_omega = kept.twist.omega
        return kept

    def reset(self) -> None:
        """Rest, no tracks, an empty map, not boxed in."""
        super().reset()
        self._boxed_at: float | None = None
        self._blobs_at = -math.inf
        # Where movers were reported: one (x [m], y [m], reach [m]) per square of
        # VISIT_STEP, keyed by the square.
        self._visits: dict[tuple[int, int], tuple[float, float, float]] = {}

    def _visit(self, movers: Movers) -> None:
        """Remember where ``movers`` are, each square's place with the widest reach."""
        if not self.tracking.map_visited:
            return
        step, most = map_forget.VISIT_STEP, map_forget.VISIT_REACH
        for (x, y), radius in zip(movers.centres.tolist(), movers.radii.tolist(), strict=True):
            key = (math.floor(x / step), math.floor(y / step))
            reach = min(float(radius), most)
            if reach > self._visits.get(key, (0.0, 0.0, -1.0))[2]:
                self._visits[key] = (x, y, reach)

    def _forget_guesses(self) -> None:
        """As escape's, where the map shows no way; among movers, the small blobs first.

        First: the walls guessed between a sparse scan's hits join them into one blob, which
        is not small.
        """
        self._forget_blobs()
        super()._forget_guesses()

    def _forget_blobs(self) -> None:
        """Forget the blobs of cells small enough to be a person (``map_forget``).

        With ``map_visited``, also the cells where movers were reported
        (:func:`~apf_mj.nav.map_forget.visited_cells`).

        Only once a mover has been seen, and at most once each
        :data:`~apf_mj.nav.map_forget.BLOB_PERIOD`: a static world's map stays the plain one.
        """
        grid = self.grid
        if (grid is None or not self.tracking.map_forget or not self.sight.ever
                or self._time - self._blobs_at < map_forget.BLOB_PERIOD):
            return
        self._blobs_at = self._time
        cells = map_forget.small_blobs(grid.occupied,
                                       int(round(map_forget.BLOB_SIZE / grid.resolution)))
        if self._visits:
            places = np.array(list(self._visits.values()), dtype=float).reshape(-1, 3)
            visited = map_forget.visited_cells(
                grid.occupied, grid.surface, float(grid.origin[0]), float(grid.origin[1]),
                float(grid.resolution), np.ascontiguousarray(places[:, :2]),
                np.ascontiguousarray(places[:, 2]))
            cells = np.unique(np.concatenate((cells, visited)), axis=0)
        if len(cells):
            grid.forget(cells)
            self._planned_at = -math.inf

    def _unbox(self) -> None:
        """Among movers, a robot boxed in waits :data:`BOXED_WAIT`, then plans again.

        Where a mover has been seen, what boxed the robot in may have been movers standing
        in its way, or cells they left in the map that the rays have not yet seen through
        again. It forgets its plan, the ways it closed and the places it recovered at. In a
        world where no mover has been seen, boxed in stays boxed in, as for plain ``escape``.
        """
        if self.mode != recovery.BOXED or not self.sight.ever:
            self._boxed_at = None
            return
        if self._boxed_at is None:
            self._boxed_at = self._time
        elif self._time - self._boxed_at >= BOXED_WAIT:
            self._forget_plan()
            self._forget_blobs()
            self.mode, self.reason, self._boxed_at = "field", "waited for the movers", None

    def _sight(self) -> escape_step.Sight:
        return super()._sight()._replace(extra=self.sight.extra,
                                         extra_slack=self.sight.extra_slack)
