"""The escape's recovery: it backs only over ground seen, turns to look, and stops boxed in."""

from __future__ import annotations

import numpy as np

from apf_mj.model.resources import robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav import grid_walks, recovery
from apf_mj.nav.drive import DiffDrive
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.escape_params import EscapeParams
from apf_mj.nav.fields import ApfParams
from apf_mj.nav.grid_cells import HIT
from apf_mj.nav.mapping import OccupancyGrid
from apf_mj.nav.methods import controller_for
from apf_mj.nav.perception import Outline
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run

NO_TRAIL = np.zeros((0, 3))


def _grid() -> OccupancyGrid:
    return OccupancyGrid(0.1, 0.25, np.array([-3.0, -3.0]), np.array([3.0, 3.0]))


def _behind(grid: OccupancyGrid, trail: np.ndarray = NO_TRAIL) -> float:
    """How far behind a 0.46 x 0.42 m rectangle at the origin, facing +x, has been seen."""
    return grid_walks.seen_behind(grid.arrays, 0.0, 0.0, 1.0, 0.0, 0.23, 0.21, True, 0.3, trail)


def _mark(grid: OccupancyGrid, x0: float, x1: float, value: int) -> None:
    """Set the evidence of the cells from x0 to x1 [m] across y in [-0.3, 0.3] m."""
    i0, i1 = (int(np.floor((x + 3.0) / 0.1)) for x in (x0, x1))
    grid.evidence[i0:i1 + 1, 27:33] = value


def test_ground_never_seen_behind_the_robot_is_not_seen():
    assert _behind(_grid()) == 0.0


def test_ground_seen_free_behind_the_robot_is_seen_as_far_as_it_was():
    grid = _grid()
    _mark(grid, -0.6, -0.1, -1)
    assert _behind(grid) == 0.3
    grid = _grid()
    _mark(grid, -0.4, -0.1, -1)
    assert 0.05 <= _behind(grid) < 0.2


def test_a_wall_seen_behind_ends_the_walk_as_seen():
    grid = _grid()
    _mark(grid, -0.3, -0.1, -1)
    _mark(grid, -0.4, -0.31, HIT)  # a wall, and nothing seen beyond it
    assert _behind(grid) == 0.3


def test_ground_the_robot_has_been_on_counts_as_seen():
    trail = np.array([[-0.3, 0.0, 0.0], [-0.15, 0.0, 0.0]])
    assert _behind(_grid(), trail) >= recovery.BACK_CLEAR
    assert _behind(_grid(), np.array([[-0.3, 0.5, 0.0]])) == 0.0  # beside, not behind


def test_a_trail_keeps_a_pose_each_step_and_only_the_latest():
    trail = recovery.Trail()
    for k in range(500):
        trail.add(np.array([0.01 * k, 0.0]), 0.0)
    poses = trail.array()
    assert len(poses) == recovery.TRAIL_POSES
    assert np.all(np.diff(poses[:, 0]) >= recovery.TRAIL_STEP - 1e-9)
    assert poses[-1, 0] > 4.9


def test_recoveries_are_counted_by_place():
    places = recovery.Places()
    assert [places.count(np.array([0.0, 0.0])) for _ in range(3)] == [1, 2, 3]
    assert places.count(np.array([0.1, 0.1])) == 4
    assert places.count(np.array([1.0, 0.0])) == 1
    places.clear()
    assert places.count(np.array([0.0, 0.0])) == 1


def _pinned_disc() -> tuple[EscapeController, np.ndarray, np.ndarray]:
    """A 0.4 m disc facing +x at the origin, 6 mm from a jamb ahead on its left and from a
    disc of 0.1 m a little behind it on the left: backing and creeping both come nearer."""
    controller = EscapeController("escape", ApfParams(), DiffDrive(0.05, 0.31, 20.0, 40.0), 0.2)
    ahead = np.array([0.08, 0.19]) * (0.206 / np.hypot(0.08, 0.19))
    behind = np.array([-0.06, 0.30]) * (0.306 / np.hypot(0.06, 0.30))
    return controller, np.array([ahead, behind]), np.array([0.0, 0.1])


def _back_out(controller, points, radii, turn):
    return recovery.back_out_twist(np.zeros(2), 0.0, points, radii, controller._settings, 0.02,
                                   0.2, True, turn)


def test_a_pinned_robot_turns_in_place_to_the_side_it_can_back_out_from():
    # Backing would bring the disc behind nearer, creeping the jamb ahead: once the layer
    # left next to nothing of either, the robot stood still for the whole recovery, four
    # times at one door (map_office_0605, diffbot, with noise). A disc turns freely; turned
    # to its left the disc behind lies abeam, and backing is free.
    controller, points, radii = _pinned_disc()
    for turn in (1.0, -1.0):  # the left side either way, whichever side the goal is on
        v, omega = _back_out(controller, points, radii, turn)
        assert v == 0.0 and omega > 0.5
    v, omega = _back_out(controller, points[:1], radii[:1], -1.0)  # nothing behind: it backs
    assert v < -0.1 and omega == 0.0


def test_a_recovery_goes_on_the_way_it_went_while_the_layer_leaves_enough_of_it():
    # A slot a little longer than the robot: backing leaves 0.07 m/s, creeping 0.08 m/s. The
    # freer way was taken each update, so the robot backed, then crept, then backed, and got
    # nowhere for the whole recovery, four times at one place (random_1352, Jackal). Having
    # backed, it backs on while the layer leaves a quarter of the speed; having crept, it
    # creeps on.
    controller = EscapeController("escape", ApfParams(), DiffDrive(0.05, 0.31, 20.0, 40.0),
                                  0.2)

    def back_out(behind, ahead, keep):
        points = np.array([[-(0.2 + behind), 0.0], [0.2 + ahead, 0.0]])
        return recovery.back_out_twist(np.zeros(2), 0.0, points, np.zeros(2),
                                       controller._settings, 0.02, 0.2, True, 1.0, keep)

    fresh = back_out(0.044, 0.045, 0.0)
    assert fresh[0] > 0.05 and fresh[1] == 0.0  # the freer way first: ahead
    backing = back_out(0.044, 0.045, -1.0)
    assert -0.1 < backing[0] < -0.05 and backing[1] == 0.0
    assert back_out(0.044, 0.045, 1.0) == fresh
    # Less than a quarter of the speed left behind: the freer way again.
    assert back_out(0.042, 0.045, -1.0) == back_out(0.042, 0.045, 0.0)
    assert back_out(0.042, 0.045, 0.0)[0] > 0.05


def _jackal_between_posts(write_world):
    """A Jackal facing a post 0.42 m ahead in a lattice of posts 1.1 m apart, the goal behind
    it; the post behind it is 0.3 m from its back, where its laser does not look."""
    off = -1.65
    posts = "".join(
        f'<geom name="post_{i}_{j}" type="cylinder" pos="{off + 1.1 * i:.2f} {off + 1.1 * j:.2f}'
        f' 0.5" size="0.15 0.5"/>' for i in range(4) for j in range(4))
    walls = "".join(
        f'<geom name="wall_{k}" type="box" pos="{x} {y} 0.5" size="{sx} {sy} 0.5"/>'
        for k, (x, y, sx, sy) in enumerate(((0, 2.6, 2.6, 0.05), (0, -2.6, 2.6, 0.05),
                                            (2.6, 0, 0.05, 2.6), (-2.6, 0, 0.05, 2.6))))
    world = write_world(posts + walls,
                        start='<site name="start" pos="-0.551 0.97 0" euler="0 0 -89.9"/>',
                        goal='<site name="goal" pos="-0.55 0.02 0"/>')
    return load_scenario(world, robot_path("jackal"))


class _Modes:
    def on_start(self, *args):
        self.modes: list[str] = []

    def on_step(self, info):
        if not self.modes or self.modes[-1] != info.command.mode:
            self.modes.append(info.command.mode)

    def on_end(self, outcome):
        pass


def test_a_jackal_never_backs_into_a_post_it_has_not_seen(write_world):
    # Its 270-degree laser does not see the post 0.3 m behind its back. Backing out of the
    # stall blind drove it into that post at 7.5 s.
    scenario = _jackal_between_posts(write_world)
    modes = _Modes()
    outcome = run(scenario, controller_for(scenario.robot, "escape"),
                  RunConfig(time_limit=40.0), [modes])
    assert outcome.status != "collision", outcome.detail
    assert outcome.min_clearance > 0.0
    assert "recover" in modes.modes


def test_a_robot_boxed_in_stops_after_three_recoveries_at_one_place_and_says_so(write_world):
    scenario = _jackal_between_posts(write_world)
    modes = _Modes()
    outcome = run(scenario, controller_for(scenario.robot, "escape"),
                  RunConfig(time_limit=120.0, stuck_window=20.0), [modes])
    if outcome.status == "reached":  # found a way round: then nothing was boxed in
        return
    assert outcome.status == "stuck", outcome.detail
    assert recovery.BOXED in outcome.detail
    assert outcome.detail.endswith("recoveries at this place)"), outcome.detail
    assert modes.modes.count("recover") <= recovery.MOST_AT_ONE_PLACE + 1


def _trail_through(*points: tuple[float, float]) -> recovery.Trail:
    trail = recovery.Trail()
    for x, y in points:
        trail.add(np.array([x, y]), 0.0)
    return trail


def test_a_recovery_closes_the_way_ahead_and_wider_when_it_stalls_there_again():
    position, carrot = np.zeros(2), np.array([1.0, 0.0])
    spot, lasting, reach = recovery.closing(position, carrot, 1, 0.2, None, 0.1)
    assert np.allclose(spot, [recovery.CLOSE_AHEAD, 0.0]) and not lasting and reach == 0.0
    spot, lasting, reach = recovery.closing(position, np.array([0.2, 0.0]), 2, 0.2, None, 0.1)
    assert np.allclose(spot, [0.2, 0.0]) and not lasting and reach == 0.2  # the carrot, nearer
    assert recovery.closing(position, carrot, recovery.MOST_AT_ONE_PLACE + 1, 0.2, None,
                            0.1)[1]
    assert recovery.closing(position, None, 1, 0.2, None, 0.1) is None


def test_a_turning_robot_keeps_open_at_first_the_way_back_over_its_own_trail():
    # It came through a door at (0.6, 0) to the origin and stalled turning back toward it.
    position, back = np.zeros(2), np.array([1.0, 0.0])
    trail = _trail_through((1.0, 0.0), (0.8, 0.0), (0.6, 0.0), (0.4, 0.0), (0.2, 0.0),
                           (0.0, 0.0))
    assert recovery.closing(position, back, 1, 0.2, trail, 0.1) is None
    assert recovery.closing(position, back, 2, 0.2, trail, 0.1)[2] == 0.2  # again: closed
    ahead = np.array([-1.0, 0.0])  # where it has not been
    assert recovery.closing(position, ahead, 1, 0.2, trail, 0.1) is not None
    # A carrot at its feet: the pose it stands on is no pose it has passed.
    assert recovery.closing(position, np.array([0.05, 0.0]), 1, 0.2,
                            _trail_through((-0.6, 0.0), (0.0, 0.0)), 0.1) is not None
    assert not trail.passed(np.array([0.0, 0.5]), 0.1, position)


def test_only_a_rectangle_that_turns_after_backing_keeps_its_trail_open():
    drive = DiffDrive(0.05, 0.31, 20.0, 40.0)
    rectangle = EscapeController("escape", ApfParams(), drive, 0.21,
                                 outline=Outline(0.23, 0.21, True))
    disc = EscapeController("escape", ApfParams(), drive, 0.2)
    stiff = EscapeController("escape", ApfParams(), drive, 0.21,
                             outline=Outline(0.23, 0.21, True),
                             escape=EscapeParams(recover_align=0.0))
    for controller, closed in ((rectangle, 0), (disc, 1), (stiff, 1)):
        for x in np.arange(1.0, -0.01, -0.05):
            controller._trail.add(np.array([x, 0.0]), np.pi)
        controller._carrot_at = np.array([1.0, 0.0])
        controller._start_recovery(np.zeros(2))
        assert len(controller._closed) == closed
