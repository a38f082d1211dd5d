"""The methods among movers: the map forgets them, the safety layer yields to them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from oracles.scans import cast, ring

from apf_mj.nav.drive import DiffDrive
from apf_mj.nav.map_forget import small_blobs
from apf_mj.nav.methods import Settings, make_controller
from apf_mj.nav.moving import TrackedController, TrackedEscape, open_cruise
from apf_mj.nav.perception import Percept, group_rays, nearest_per_group
from apf_mj.nav.tracking import Movers, RayLayout, TrackParams

DRIVE = DiffDrive(0.05, 0.31, 20.0, 40.0)
DT = 0.02


def _percept(position, yaw, bearings, discs=(), walls=()):
    ranges, hits = cast(position, yaw, bearings, discs=discs, walls=walls)
    labels = group_rays(ranges, hits, 2 * math.pi / len(bearings), True)
    return Percept(hits[nearest_per_group(ranges, labels)], ranges, labels, hits)


def _settings(**track):
    return dataclasses.replace(Settings(), track=TrackParams(track=1, **track)) if track \
        is not None else Settings()


def _controller(method, rays, **track):
    settings = Settings() if track.pop("off", False) else dataclasses.replace(
        Settings(), track=TrackParams(track=1, **track))
    return make_controller(method, DRIVE, 0.2, settings=settings,
                           rays=RayLayout(ring(rays), 2 * math.pi / rays, True))


def _drive(controller, bearings, disc_at, steps, start=(0.0, 0.0), goal=(6.0, 0.0),
           walls=(), radius=0.25, move=True):
    """Close the loop kinematically on synthetic scans of a disc at ``disc_at(t)``.

    Returns the robot's speed when the disc first touched its outline (None if it never
    did) [m/s], and where the robot ended.
    """
    x, y, yaw = *start, 0.0
    touched = None
    for k in range(steps):
        t = k * DT
        disc = (*disc_at(t), radius)
        percept = _percept((x, y), yaw, bearings, discs=[disc], walls=walls)
        command = controller.update(np.array([x, y]), yaw, np.array(goal), percept, DT)
        v, omega = command.twist if move else (0.0, 0.0)
        if touched is None and math.hypot(disc[0] - x, disc[1] - y) < radius + 0.2:
            touched = abs(v)
        x += v * math.cos(yaw) * DT
        y += v * math.sin(yaw) * DT
        yaw += omega * DT
    return touched, (x, y)


def test_track_on_builds_the_tracking_controllers_and_off_the_plain_ones():
    assert type(_controller("modified", 36)) is TrackedController
    assert type(_controller("escape", 36)) is TrackedEscape
    assert type(_controller("modified", 36, off=True)).__name__ == "Controller"


@pytest.mark.parametrize("method", ["classic", "modified", "escape"])
def test_with_nothing_moving_tracking_changes_no_command(method):
    # The robot drives past posts and along a wall: nothing moves, so nothing acts.
    bearings = ring(36)
    walls = [(-2, -1.5, 8, -1.5)]
    posts = [(2.0, 0.9, 0.2), (4.0, -0.8, 0.3), (3.0, 0.3, 0.1)]
    plain, tracked = _controller(method, 36, off=True), _controller(method, 36)
    x, y, yaw = 0.0, 0.0, 0.0
    for _ in range(300):
        ranges, hits = cast((x, y), yaw, bearings, discs=posts, walls=walls)
        labels = group_rays(ranges, hits, 2 * math.pi / 36, True)
        percept = Percept(hits[nearest_per_group(ranges, labels)], ranges, labels, hits)
        a = plain.update(np.array([x, y]), yaw, np.array([6.0, 0.0]), percept, DT)
        b = tracked.update(np.array([x, y]), yaw, np.array([6.0, 0.0]), percept, DT)
        assert a.wheels == b.wheels and a.mode == b.mode
        assert len(tracked.sight.movers.radii) == 0
        v, omega = a.twist
        x, y, yaw = x + v * math.cos(yaw) * DT, y + v * math.sin(yaw) * DT, yaw + omega * DT
    assert x > 2.0  # it did drive
    if method == "escape":  # and its map is the plain one: map_clear waits for a mover
        assert np.array_equal(plain.grid.occupied, tracked.grid.occupied)
        assert np.array_equal(plain.grid.surface, tracked.grid.surface, equal_nan=True)


@pytest.mark.parametrize("rays", [36, 360])
def test_the_map_forgets_a_passer_by(rays):
    # A standing robot watches a person cross 2 m ahead; the plain map keeps some of the
    # way as a wall, the tracking one none of it.
    bearings = ring(rays)
    cells = {}
    for name, controller in (("plain", _controller("escape", rays, off=True)),
                             ("tracked", _controller("escape", rays))):
        _drive(controller, bearings, lambda t: (-2.0 + t, 2.0), 250, move=False)
        grid = controller.grid
        assert grid is not None
        occupied = grid.surface[grid.occupied]
        on_way = (np.abs(occupied[:, 1] - 2.0) < 0.5) & (np.abs(occupied[:, 0]) < 1.2)
        cells[name] = int(on_way.sum())
    assert cells["plain"] > 0
    assert cells["tracked"] == 0


def test_the_map_forgets_what_a_ray_sees_through_and_keeps_the_walls():
    # The tracker's mask off: only rays through a cell's surface point clear it.
    bearings = ring(360)
    wall = [(-6.0, 4.5, 6.0, 4.5)]
    counts = {}
    for name, controller in (("plain", _controller("escape", 360, off=True)),
                             ("clearing", _controller("escape", 360, map_movers=0))):
        _drive(controller, bearings, lambda t: (-2.0 + t, 2.0), 250, move=False, walls=wall)
        grid = controller.grid
        surface = grid.surface[grid.occupied]
        counts[name] = (
            int(((np.abs(surface[:, 1] - 2.0) < 0.5) & (np.abs(surface[:, 0]) < 1.2)).sum()),
            int((np.abs(surface[:, 1] - 4.5) < 0.1).sum()))
    assert counts["plain"][0] > 50
    assert counts["clearing"][0] <= 0.1 * counts["plain"][0]
    assert counts["clearing"][1] >= counts["plain"][1] - 2  # the wall stays


CROSSINGS = {"modified": 1.2, "escape": 2.0}
"""Where a person crossing at 1 m/s from the robot's right meets each method's way [m]."""


@pytest.mark.parametrize("method", CROSSINGS)
def test_the_safety_layer_stands_still_before_a_crossing_it_predicts(method):
    bearings = ring(360)
    line = CROSSINGS[method]

    def way(t):
        return line, -3.0 - (line - 1.2) * 1.25 + t

    blind, _ = _drive(_controller(method, 360, eta_move=0.0, predict_horizon=0.0,
                                  dodge_horizon=0.0), bearings, way, 400)
    seeing, end = _drive(_controller(method, 360, eta_move=0.0, dodge_horizon=0.0), bearings,
                         way, 400)
    # Blind to where the person goes, the robot is still driving when they meet: at fault.
    assert blind is not None and blind > 0.3
    # Predicting it, the robot stands still by then, or they never meet.
    assert seeing is None or seeing < 0.02
    assert end[0] > line + 0.5  # and it goes on once the person has passed


@pytest.mark.parametrize("method", ["modified", "escape"])
def test_a_robot_in_a_movers_way_gets_out_of_it(method):
    # A cylinder walks at 0.8 m/s along x = 1 m, through where the robot stands waiting
    # behind a wall of posts for its goal; standing, it is hit, dodging it is not.
    bearings = ring(360)

    def way(t):
        return 1.0, -4.0 + 0.8 * t

    kept = {}
    for name, horizon in (("standing", 0.0), ("dodging", 2.0)):
        controller = _controller(method, 360, eta_move=0.0, dodge_horizon=horizon)
        x, y, yaw, touched = 1.0, 0.0, 0.5 * math.pi, False
        modes = set()
        for k in range(500):
            centre = way(k * DT)
            percept = _percept((x, y), yaw, bearings, discs=[(*centre, 0.5)])
            command = controller.update(np.array([x, y]), yaw, np.array([1.0, 0.0]), percept,
                                        DT)
            modes.add(command.mode)
            v, omega = command.twist
            x, y = x + v * math.cos(yaw) * DT, y + v * math.sin(yaw) * DT
            yaw += omega * DT
            touched = touched or math.hypot(centre[0] - x, centre[1] - y) < 0.5 + 0.2
        kept[name] = touched, modes
    assert kept["standing"][0] and "dodge" not in kept["standing"][1]
    assert not kept["dodging"][0] and "dodge" in kept["dodging"][1]


def test_among_movers_a_robot_boxed_in_waits_then_plans_again():
    bearings = ring(36)
    posts = [(3.0, 0.0, 0.3)]
    ends = {}
    for name, ever in (("static", False), ("movers", True)):
        controller = _controller("escape", 36)
        controller.update(np.zeros(2), 0.0, np.array([6.0, 0.0]),
                          _percept((0.0, 0.0), 0.0, bearings, discs=posts), DT)
        controller.mode = "boxed in"
        modes = []
        for _ in range(400):  # 8 s
            controller.sight.ever = controller.sight.ever or ever
            command = controller.update(np.zeros(2), 0.0, np.array([6.0, 0.0]),
                                        _percept((0.0, 0.0), 0.0, bearings, discs=posts), DT)
            modes.append(command.mode)
        ends[name] = modes
    assert set(ends["static"]) == {"boxed in"}
    waited = ends["movers"].index(next(m for m in ends["movers"] if m != "boxed in"))
    assert 240 <= waited <= 260  # BOXED_WAIT, 5 s


class _Watcher:
    """Keeps the movers the controller saw at each update."""

    def __init__(self):
        self.seen = []

    def on_start(self, scenario, controller, config):
        self.controller = controller

    def on_step(self, info):
        self.seen.append((info.time, self.controller.sight.movers))

    def on_end(self, outcome):
        pass


def test_in_mujoco_the_lidar_tracks_a_walking_cylinder(tmp_path, models):
    from apf_mj.model.world import load_scenario
    from apf_mj.nav.methods import controller_for
    from apf_mj.sim.config import RunConfig
    from apf_mj.sim.loop import run

    # A cylinder walks along x = 3 m from y = -2 m at 1 m/s (docs/worlds.md's format).
    path = tmp_path / "walker.xml"
    path.write_text("""<mujoco model="walker">
  <custom>
    <text name="apf_mj:mover:walker" data="motion=path speeds=1.0 mode=loop points=3,-2;3,6"/>
  </custom>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.05"/>
    <site name="start" pos="0 0 0"/>
    <site name="goal" pos="-3 0 0"/>
    <body name="walker" mocap="true" pos="3 -2 0.51">
      <geom name="walker" type="cylinder" size="0.25 0.5"/>
    </body>
  </worldbody>
</mujoco>""")
    scenario = load_scenario(path, models / "diffbot" / "diffbot_lidar.xml")
    controller = controller_for(scenario.robot, "modified",
                                Settings().with_values({"track": 1}))
    watcher = _Watcher()
    run(scenario, controller, RunConfig(time_limit=3.0), observers=[watcher])
    late = [(-2.0 + t, m) for t, m in watcher.seen if 1.5 <= t <= 3.0]
    assert all(len(m.radii) == 1 for _, m in late)
    errors = [np.hypot(*(m.velocities[0] - (0.0, 1.0))) for _, m in late]
    assert np.median(errors) < 0.1
    assert all(abs(m.centres[0, 1] - y) < 0.25 for y, m in late)


def test_a_movers_way_is_cleared_only_once_it_has_gone_somewhere():
    from apf_mj.nav.moving import MoverSight
    from apf_mj.nav.tracking import Movers

    sight = MoverSight(TrackParams(track=1), RayLayout())

    def report(ident, centre, radius=0.25):
        sight.movers = Movers(np.array([centre]), np.zeros((1, 2)), np.array([radius]),
                              np.array([ident]), np.zeros(0, dtype=bool))
        sight.trails.setdefault(ident, []).append(np.array(centre, dtype=float))
        starts, ends, reach = sight.ways()
        assert np.all(reach == radius) and len(reach) == len(starts)
        return starts, ends

    # A wall's end taken for a mover jitters about one spot: its cells stay on the map.
    for k in range(30):
        starts, ends = report(1, (0.02 * math.cos(k), 0.02 * math.sin(k)))
        assert len(starts) == len(ends) == 0
    # A person walking off: once farther than its radius (at 0.3 m), its whole way is
    # cleared, then each step.
    cleared = [report(2, (5.0 + 0.1 * k, 0.0)) for k in range(6)]
    assert [len(starts) for starts, _ in cleared] == [0, 0, 0, 3, 1, 1]
    assert cleared[3][0][0] == pytest.approx([5.0, 0.0])
    assert cleared[5][1][0] == pytest.approx([5.5, 0.0])


def test_a_person_beside_a_wall_leaves_the_wall_on_the_map():
    from apf_mj.nav.tracking import Movers

    bearings = ring(36)
    wall = [(-1.0, 1.5, 6.0, 1.5)]
    kept = {}
    for own in (1, 0):
        controller = _controller("escape", 36, map_way_own=own)
        controller.update(np.zeros(2), 0.0, np.array([6.0, 0.0]),
                          _percept((0.0, 0.0), 0.0, bearings, walls=wall), DT)
        grid, sight = controller.grid, controller.sight
        face = grid.occupied & (np.abs(grid.surface[..., 1] - 1.5) < 0.1)
        near = face & (np.abs(grid.surface[..., 0] - 2.0) < 0.6)
        assert near.sum() >= 2  # the wall's cells by where the person walks
        # A person (0.3 m) walks along the wall, their centre 0.35 m from its face, while a
        # cylinder of 0.6 m crosses far off.
        sight.movers = Movers(np.array([[2.0, 1.15], [3.0, -4.0]]), np.zeros((2, 2)),
                              np.array([0.3, 0.6]), np.array([1, 2]), np.zeros(36, dtype=bool))
        sight.trails = {1: [np.array([1.5 + 0.1 * k, 1.15]) for k in range(11)],
                        2: [np.array([3.0, -4.0 + 0.1 * k]) for k in range(11)]}
        controller._clear_ways()
        kept[own] = int((grid.occupied & near).sum())
    assert kept[1] == int(near.sum())  # its own reach stops short of the wall
    assert kept[0] < kept[1]  # the cylinder's reach and a cell, along the person's way


def test_where_the_map_shows_no_way_among_movers_it_forgets_small_blobs():
    bearings = ring(36)
    wall = [(-1.0, 1.5, 6.0, 1.5)]
    kept = {}
    for name, ever in (("static", False), ("movers", True), ("off", True)):
        controller = _controller("escape", 36, map_forget=0) if name == "off" else \
            _controller("escape", 36)
        controller.update(np.zeros(2), 0.0, np.array([6.0, 0.0]),
                          _percept((0.0, 0.0), 0.0, bearings, walls=wall), DT)
        grid = controller.grid
        blob = np.array([[3.05 + 0.1 * i, 0.05 + 0.1 * j] for i in range(3) for j in range(3)])
        grid.mark(blob)
        grid.mark(blob)  # seen twice: evidence beyond a hit's, as a person standing leaves
        controller.sight.ever = ever
        controller._time = 10.0
        controller._forget_guesses()
        occupied = grid.surface[grid.occupied]
        kept[name] = (int((np.abs(occupied[:, 1] - 0.15) < 0.2).sum()),
                      int((np.abs(occupied[:, 1] - 1.5) < 0.1).sum()))
        assert grid.blocked[grid.cell(np.array([3.15, -0.05]))] == (kept[name][0] > 0)
    assert kept["static"][0] == kept["off"][0] == 9
    assert kept["movers"][0] == 0
    # The wall stays, joined by the walls guessed between its hits, but for lone hits at its
    # ends, farther apart than a guess spans: those are small blobs too.
    assert kept["static"][1] > 10
    assert kept["movers"][1] >= kept["static"][1] - 3


def test_where_the_map_shows_no_way_it_forgets_the_cells_where_movers_were():
    # A person seen beside a door's jamb left cells joined to the jamb's: no small blob.
    # Where the tracker once reported a mover there, map_visited forgets them; the rest of
    # the wall, which no mover came near, stays.
    bearings = ring(36)
    wall = [(-1.0, 1.5, 6.0, 1.5)]
    kept = {}
    for name in ("visited", "off"):
        controller = _controller("escape", 36, map_visited=0 if name == "off" else 1)
        controller.update(np.zeros(2), 0.0, np.array([6.0, 0.0]),
                          _percept((0.0, 0.0), 0.0, bearings, walls=wall), DT)
        grid = controller.grid
        person = np.array([[3.05 + 0.1 * i, 1.25 + 0.1 * j] for i in range(3) for j in range(3)])
        jamb = np.array([[3.15, 1.55 + 0.1 * j] for j in range(8)])
        for _ in range(2):  # seen twice: evidence beyond a hit's
            grid.mark(person)
            grid.mark(jamb)
        blobs = {tuple(c) for c in small_blobs(grid.occupied, 6).tolist()}
        assert grid.cell(person[4]) not in blobs  # joined to the jamb: no small blob
        controller._visit(Movers(np.array([[3.15, 1.3]]), np.zeros((1, 2)), np.array([0.3]),
                                 np.array([7]), np.zeros(36, dtype=bool)))
        controller.sight.ever = True
        controller._time = 10.0
        controller._forget_guesses()
        surface = grid.surface[grid.occupied]
        far = (np.abs(surface[:, 1] - 1.5) < 0.1) & (np.abs(surface[:, 0] - 3.15) > 0.35)
        kept[name] = (sum(bool(grid.occupied[grid.cell(p)]) for p in person),
                      sum(bool(grid.occupied[grid.cell(p)]) for p in jamb[4:]), int(far.sum()))
    assert kept["off"][0] == 9 and kept["visited"][0] == 0
    assert kept["off"][1] == kept["visited"][1] == 4  # the jamb beyond the person's reach
    assert kept["visited"][2] == kept["off"][2] > 5  # the wall beyond it


def test_with_clear_horizon_escape_keeps_clear_of_a_crossing_ahead_of_time():
    # A 0.5 m cylinder at 1.2 m/s crosses the robot's way at 60 degrees, 3 m ahead, as the
    # robot gets there. With clear_horizon, escape's own motion is checked and replaced
    # before standing still is threatened; the robot keeps clear and goes on.
    bearings = ring(360)
    speed, angle, meet = 1.2, math.radians(60.0), 3.0 / 0.6
    vx, vy = speed * math.cos(angle), speed * math.sin(angle)
    kept = {}
    for horizon in (0.0, 2.0):
        controller = _controller("escape", 360, clear_horizon=horizon)
        x, y, yaw, least, modes = 0.0, 0.0, 0.0, math.inf, set()
        for k in range(400):
            t = k * DT
            centre = (3.0 + vx * (t - meet), vy * (t - meet))
            percept = _percept((x, y), yaw, bearings, discs=[(*centre, 0.5)])
            command = controller.update(np.array([x, y]), yaw, np.array([8.0, 0.0]), percept,
                                        DT)
            modes.add(command.mode)
            least = min(least, math.hypot(centre[0] - x, centre[1] - y) - 0.5 - 0.2)
            v, omega = command.twist
            x, y = x + v * math.cos(yaw) * DT, y + v * math.sin(yaw) * DT
            yaw += omega * DT
        kept[horizon] = least, modes, x
    assert "clear" not in kept[0.0][1]
    least, modes, x = kept[2.0]
    assert "clear" in modes and least > 0.1 and x > 3.5


def test_a_mover_lost_in_the_blind_arc_stays_in_the_safety_layers_prediction():
    # A Jackal-like laser (270 degrees) on a standing robot facing +x; a 0.5 m cylinder
    # walks at 1.5 m/s along x = -1.2 m, behind it, from y = 3 m to y = -3 m.
    bearings = np.linspace(-0.75 * math.pi, 0.75 * math.pi, 271)
    rays = RayLayout(bearings, math.radians(1.0), False)
    predicted = {}
    for hold in (0.0, 2.0):
        settings = dataclasses.replace(Settings(), track=TrackParams(track=1, track_hold=hold))
        controller = make_controller("escape", DRIVE, 0.2, settings=settings, rays=rays)
        nearest = []
        for k in range(200):
            at = np.array([-1.2, 3.0 - 1.5 * k * DT])
            ranges, hits = cast((0.0, 0.0), 0.0, bearings, discs=[(*at, 0.5)])
            labels = group_rays(ranges, hits, math.radians(1.0), False)
            percept = Percept(hits[nearest_per_group(ranges, labels)], ranges, labels, hits)
            controller.update(np.zeros(2), 0.0, np.array([6.0, 0.0]), percept, DT)
            extra = controller.sight.extra
            if abs(at[1]) < 0.7:  # behind, the cylinder's near edge deep in the blind arc
                nearest.append(np.hypot(*(extra - at).T).min() if len(extra) else math.inf)
        predicted[hold] = np.array(nearest)
    assert len(predicted[0.0]) > 20
    # Lost, it is gone from the prediction; held, its predicted disc is where it is.
    assert np.isinf(predicted[0.0]).all()
    assert (predicted[2.0] < 0.3).all()


def test_open_cruise_speeds_up_only_where_nothing_static_is_near():
    assert open_cruise(0.6, 2.0, 0.6, math.inf, 2.0) == pytest.approx(1.2)
    assert open_cruise(0.6, 2.0, 0.6, 1.5, 2.0) == 0.6  # a wall 1.5 m off
    assert open_cruise(0.6, 1.0, 0.6, math.inf, 2.0) == 0.6  # the diffbot: as before
    assert open_cruise(0.6, 2.0, 0.0, math.inf, 2.0) == 0.6  # off


def _fastest(walls, open_speed=0.6, steps=250):
    """The fastest forward command of escape on a 2 m/s drive, a mover crossing far ahead."""
    drive = DiffDrive(0.1, 0.4, 20.0, 40.0)
    settings = dataclasses.replace(Settings(), track=TrackParams(track=1,
                                                                 open_speed=open_speed))
    controller = make_controller("escape", drive, 0.2, settings=settings,
                                 rays=RayLayout(ring(360), 2 * math.pi / 360, True))
    bearings = ring(360)
    x, y, yaw, fastest = 0.0, 0.0, 0.0, 0.0
    for k in range(steps):
        disc = (8.0, -6.0 + 1.0 * k * DT, 0.5)  # crosses 8 m ahead, never near
        percept = _percept((x, y), yaw, bearings, discs=[disc], walls=walls)
        v, omega = controller.update(np.array([x, y]), yaw, np.array([20.0, 0.0]), percept,
                                     DT).twist
        fastest = max(fastest, v)
        x, y, yaw = x + v * math.cos(yaw) * DT, y + v * math.sin(yaw) * DT, yaw + omega * DT
    return fastest


def test_among_movers_escape_cruises_faster_on_open_ground_only():
    assert _fastest(()) > 1.0  # 0.6 of 2 m/s, once the mover is seen
    assert _fastest((), open_speed=0.0) <= 0.6 + 1e-9
    # A wall along the way 1 m to the side: the cruise speed.
    assert _fastest(((-5.0, 1.0, 30.0, 1.0),)) <= 0.6 + 1e-9
