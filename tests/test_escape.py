"""The escape method: its switch into and out of the escape, and the traps it gets out of."""

from __future__ import annotations

import numpy as np
import pytest

from apf_mj.errors import ParameterError
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.drive import DiffDrive
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.escape_params import EscapeParams
from apf_mj.nav.escape_plan import WayGrowth
from apf_mj.nav.fields import ApfParams
from apf_mj.nav.methods import Settings, controller_for, make_controller
from apf_mj.nav.perception import Outline, Percept
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run

DRIVE = DiffDrive(0.05, 0.31, 20.0, 40.0)


def percept(points, hits=None):
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    hits = points if hits is None else np.asarray(hits, dtype=float)
    return Percept(points, np.zeros(0), np.zeros(0, dtype=int), hits)


def test_balanced_field_switches_to_escape_and_heads_around():
    # A wall straight ahead across the line to the goal, the robot pinned in front of it; the
    # field first, as with field_first = 1.
    controller = EscapeController("escape", ApfParams(), DRIVE, 0.2,
                                  escape=EscapeParams(detour_range=0.0, field_first=1))
    wall = np.array([[1.0, y] for y in np.linspace(-2, 2, 41)])
    goal = np.array([5.0, 0.0])
    position = np.array([0.4, 0.0])
    seen = percept([[1.0, 0.0]], hits=wall)
    modes = [controller.update(position, 0.0, goal, seen, 0.02).mode for _ in range(400)]
    assert modes[0] == "field"
    assert "escape" in modes
    assert controller.reason in ("no progress", "balanced forces", "oscillation")
    command = controller.update(position, 0.0, goal, seen, 0.02)
    assert command.mode == "escape"
    # The carrot lies to a side of the wall, not through it.
    assert abs(command.field.attractive[1]) > abs(command.field.attractive[0])


def test_obstacle_ahead_on_the_map_starts_an_escape_before_the_stall():
    controller = EscapeController("escape", ApfParams(), DRIVE, 0.2,
                                  escape=EscapeParams(detour_range=2.0, field_first=1))
    wall = np.array([[1.5, y] for y in np.linspace(-2, 2, 41)])
    command = controller.update(np.zeros(2), 0.0, np.array([5.0, 0.0]), percept(wall), 0.02)
    assert command.mode == "escape" and controller.reason == "obstacle ahead on the map"


def test_open_space_stays_in_field_mode_and_matches_modified():
    field_first = Settings().with_values({"field_first": 1})
    escape = make_controller("escape", DRIVE, 0.2, settings=field_first)
    modified = make_controller("modified", DRIVE, 0.2)
    position, goal = np.array([0.0, 0.0]), np.array([6.0, 1.0])
    post = percept([[2.0, 2.0]])
    for _ in range(50):
        a = escape.update(position, 0.1, goal, post, 0.02)
        b = modified.update(position, 0.1, goal, post, 0.02)
    assert a.mode == "field"
    np.testing.assert_allclose(a.field.total, b.field.total)
    assert a.wheels == b.wheels


def test_escape_params_are_checked():
    with pytest.raises(ParameterError, match="lookahead"):
        EscapeParams(lookahead=0.0)
    with pytest.raises(ParameterError, match="straightness"):
        EscapeParams(straightness=0.5)


class _Modes:
    """An observer that keeps each update's mode."""

    def __init__(self) -> None:
        self.seen: list[str] = []

    def on_start(self, *args):
        pass

    def on_step(self, info):
        self.seen.append(info.command.mode)

    def on_end(self, outcome):
        pass


def drive(world, method):
    scenario = load_scenario(builtin_worlds()[world], default_robot())
    controller = make_controller(method, scenario.robot.drive, scenario.robot.radius)
    modes = _Modes()
    return run(scenario, controller, RunConfig(), [modes]), modes.seen


def test_escape_gets_out_of_the_u_trap_where_modified_stalls():
    modified, _ = drive("u_trap", "modified")
    escape, modes = drive("u_trap", "escape")
    assert modified.status == "stuck"
    assert escape.status == "reached"
    assert escape.min_clearance > 0.05
    assert "escape" in modes and modes[-1] in ("field", "escape")


def test_escape_passes_the_narrow_gap():
    outcome, _ = drive("narrow_gap", "escape")
    assert outcome.status == "reached" and outcome.min_clearance > 0.02


def test_planning_from_the_start_follows_the_map_not_the_field():
    from apf_mj.nav.escape_params import EscapeParams

    controller = EscapeController("escape", ApfParams(), DRIVE, 0.2,
                                  escape=EscapeParams(field_first=0))
    wall = np.array([[1.5, y] for y in np.linspace(-2, 2, 41)])
    command = controller.update(np.zeros(2), 0.0, np.array([5.0, 0.0]), percept(wall), 0.02)
    assert command.mode == "escape" and controller.reason == "planning"
    assert controller.plans == 1
    # The pull leads round an end of the wall, not into it.
    pull = command.field.attractive
    assert abs(pull[1]) > 0.3 and command.field.repulsive.tolist() == [0.0, 0.0]


def test_through_a_door_between_two_rooms_with_the_lidar(write_world, models):
    # Two 4 x 4 m rooms; the wall between them has a 0.9 m door off the straight line.
    walls = "".join(
        f'<geom name="w{i}" type="box" pos="{x} {y} 0.25" size="{sx} {sy} 0.25"/>'
        for i, (x, y, sx, sy) in enumerate([
            (0, 2.05, 4.1, 0.05), (0, -2.05, 4.1, 0.05), (-4.05, 0, 0.05, 2.0),
            (4.05, 0, 0.05, 2.0), (0, -0.6, 0.05, 1.4), (0, 1.85, 0.05, 0.15)]))
    world = write_world(walls, start='<site name="start" pos="-2 -1 0"/>',
                        goal='<site name="goal" pos="2 -1 0"/>')
    scenario = load_scenario(world, models / "diffbot" / "diffbot_lidar.xml")
    settings = Settings().with_values({"field_first": 0, "margin": 0.05})
    controller = controller_for(scenario.robot, "escape", settings)
    outcome = run(scenario, controller, RunConfig(time_limit=60.0))
    assert outcome.status == "reached" and outcome.min_clearance > 0.0
    assert outcome.path_length > 5.0  # by the door near the top, 4 m straight


def test_a_recovery_plans_again_with_the_way_closed_though_the_map_did_not_change():
    # A wall across the way, the same scan every update: the map stops changing, so only the
    # recovery can make the next plan, and that plan must lead round the closed spot.
    controller = EscapeController("escape", ApfParams(), DRIVE, 0.2,
                                  escape=EscapeParams(field_first=0))
    wall = percept(np.array([[1.5, y] for y in np.linspace(-2, 2, 41)]))
    goal = np.array([5.0, 0.0])
    for _ in range(60):
        controller.update(np.zeros(2), 0.0, goal, wall, 0.02)
    plans = controller.plans
    for _ in range(100):  # two periods more: the map as it was, so no plan
        controller.update(np.zeros(2), 0.0, goal, wall, 0.02)
    assert controller.plans == plans
    carrot = controller._carrot_at.copy()
    controller._start_recovery(np.zeros(2))
    controller._recover_until = controller._align_until = -np.inf  # straight back to the plan
    controller.update(np.zeros(2), 0.0, goal, wall, 0.02)
    assert controller.plans == plans + 1
    assert np.linalg.norm(controller._carrot_at - carrot) > 0.05  # a way round the closed spot


def test_a_gap_wider_than_the_robot_is_never_guessed_shut():
    from apf_mj.nav.escape_params import EscapeParams

    controller = EscapeController("escape", ApfParams(), DRIVE, 0.2,
                                  escape=EscapeParams(field_first=0))
    # Four hits of one obstacle: two 0.3 m apart, then a 1 m gap (a door), then 0.3 m again.
    hits = np.array([[2.0, -0.95], [2.0, -0.65], [2.0, 0.35], [2.0, 0.65]])
    seen = Percept(hits[:1], np.hypot(hits[:, 0], hits[:, 1]), np.zeros(4, dtype=int), hits)
    controller.update(np.zeros(2), 0.0, np.array([5.0, 0.0]), seen, 0.02)
    grid = controller.grid
    assert grid.occupied[grid.cell([2.0, -0.8])]  # between hits nearer than the robot is wide
    assert not grid.occupied[grid.cell([2.0, -0.15])]  # the door stays open


def test_remembered_points_behind_are_discs_to_the_safety_layer():
    controller = EscapeController("escape", ApfParams(), DRIVE, 0.2)
    behind, ahead = [-0.6, 0.3], [0.6, 0.3]
    goal = np.array([5.0, 0.0])
    controller.update(np.zeros(2), 0.0, goal, percept([behind, ahead]), 0.02)
    # Seen again now: points, no slack; not seen again: the one behind becomes a disc.
    known, slack = controller._known(np.zeros(2), 0.0, percept([behind, ahead]))
    assert slack is not None and np.all(slack == 0.0)
    known, slack = controller._known(np.zeros(2), 0.0, percept(np.zeros((0, 2))))
    assert slack is not None
    by_point = {tuple(np.round(p, 6)): r for p, r in zip(known, slack, strict=True)}
    assert by_point[tuple(behind)] == controller.escape.map_slack
    assert by_point[tuple(ahead)] == 0.0


def test_plans_march_only_as_far_as_the_robot_needs_and_change_nothing(monkeypatch):
    from apf_mj.nav import escape_plan, marching

    def drive_office():
        scenario = load_scenario(builtin_worlds()["indoor_office"], default_robot())
        controller = controller_for(scenario.robot, "escape")
        anew, taken = [], []
        march = marching.march

        def spy(*args):
            cost = march(*args)
            prior, below = args[-2:]
            kept = int(np.count_nonzero(prior < below)) if below > 0 else 0
            anew.append(int(np.count_nonzero(np.isfinite(cost))) - kept)
            taken.append(kept)
            return cost

        monkeypatch.setattr(marching, "march", spy)
        outcome = run(scenario, controller, RunConfig(time_limit=30.0))
        monkeypatch.undo()
        return outcome, anew, taken

    narrowed, anew, taken = drive_office()
    # Every plan marched whole, from nothing.
    monkeypatch.setattr(escape_plan, "PLAN_ROOM", 1e9)
    monkeypatch.setattr(marching.Marcher, "_prior", lambda self, *args: (np.zeros((0, 0)), 0.0))
    whole, all_anew, none_taken = drive_office()
    # The same run, cell for cell of the way, with fewer cells marched anew.
    assert narrowed.status == whole.status and narrowed.iterations == whole.iterations
    assert narrowed.path_length == whole.path_length
    assert len(anew) == len(all_anew) > 3 and sum(none_taken) == 0
    assert sum(taken[1:]) > 0 and sum(anew) < 0.7 * sum(all_anew)


def test_a_plan_reaches_the_robot_when_the_cheapest_cell_near_it_lies_across_a_wall():
    from apf_mj.nav import escape_plan
    from apf_mj.nav.escape_params import PLAN_NEAR, PLAN_ROOM
    from apf_mj.nav.mapping import OccupancyGrid
    from apf_mj.nav.marching import Marcher

    grid = OccupancyGrid(0.1, 0.15, np.array([-6.0, -6.0]), np.array([6.0, 6.0]), 0.5)
    grid.mark(np.c_[np.full(101, 0.05), np.linspace(-5.0, 5.0, 101)])  # a thin wall, 10 m
    goal, robot = np.array([0.5, 0.05]), np.array([-0.25, 0.05])
    here = grid.cell(robot)
    windowed = grid.travel_costs(goal, near=(robot, PLAN_NEAR), room=PLAN_ROOM)
    assert not grid.blocked[here] and np.isinf(windowed[here])  # the window alone falls short
    cost = escape_plan.march(grid, robot, goal, Marcher())
    assert np.isfinite(cost[here]) and grid.way(cost, robot, 1.5) is not None
    np.testing.assert_array_equal(cost, grid.travel_costs(goal))  # the whole march's costs


def _posts(spacing: float = 1.1, radius: float = 0.05, count: int = 4) -> str:
    """A lattice of thin posts, ``spacing`` [m] apart, in a walled 5 m arena."""
    off = -0.5 * (count - 1) * spacing
    posts = [f'<geom name="post_{i}_{j}" type="cylinder" pos="{off + i * spacing:.3f} '
             f'{off + j * spacing:.3f} 0.5" size="{radius} 0.5"/>'
             for i in range(count) for j in range(count)]
    walls = [f'<geom name="wall_{k}" type="box" pos="{x} {y} 0.5" size="{sx} {sy} 0.5"/>'
             for k, (x, y, sx, sy) in enumerate(((0, 2.6, 2.6, 0.05), (0, -2.6, 2.6, 0.05),
                                                 (2.6, 0, 0.05, 2.6), (-2.6, 0, 0.05, 2.6)))]
    return "\n".join(posts + walls)


def test_a_near_goal_behind_a_post_is_reached_round_it(write_world):
    # The goal 0.95 m away with a post on the straight line: within the carrot's lookahead,
    # but the way round the post is four times as long. Taking the goal itself as the carrot
    # drove the robot into the post, out again and back for ever (15 recoveries in 120 s).
    world = write_world(_posts(), start='<site name="start" pos="0.967 0.881 0" '
                        'euler="0 0 -2.471"/>', goal='<site name="goal" pos="0.225 0.287 0"/>')
    scenario = load_scenario(world, default_robot())
    modes = _Modes()
    outcome = run(scenario, controller_for(scenario.robot, "escape"),
                  RunConfig(time_limit=30.0), [modes])
    assert outcome.status == "reached", outcome.detail
    assert outcome.sim_time < 10.0 and "recover" not in modes.seen


def _room_with_door(half_gap):
    """A room x in [-2, 0], y in [-2, 2], its wall at x = 0 open for ``|y| <= half_gap`` [m]."""
    s = np.arange(-2.0, 2.0001, 0.05)
    return np.array([[0.0, y] for y in s if abs(y) > half_gap]
                    + [[x, side * 2.0] for x in s if x <= 0 for side in (-1, 1)]
                    + [[-2.0, y] for y in s])


def _before_the_door():
    """A 0.4 m robot's escape in a room whose door is 0.44 m wide, mapped from inside.

    Returns the controller, its grid (at the full inflation, 0.2 m), the start and the goal.
    """
    controller = EscapeController("escape", ApfParams(), DRIVE, 0.2)
    room, start, goal = _room_with_door(0.22), np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    controller.update(start, 0.0, goal, percept(room), 0.02)
    grid = controller.grid
    assert grid is not None and grid.inflation == pytest.approx(0.2)
    return controller, grid, start, goal


def test_with_no_way_and_nothing_else_to_forget_the_map_narrows_once():
    # Hits 0.5 m apart across the door of a 0.4 m robot: grown by 0.2 m on cells of 0.1 m,
    # no cell across it is free. Guesses and closed ways go first; then the map narrows by
    # half a cell, once.
    controller, grid, start, goal = _before_the_door()
    assert grid.navigation(goal).mask[grid.cell(start)]
    controller._closed.append((start, 0.5, 0.0))
    controller._forget_guesses()  # a closed way was forgotten: that is something to try
    assert grid.inflation == pytest.approx(0.2) and not controller._closed
    controller._forget_guesses()
    assert grid.inflation == pytest.approx(0.15)
    assert not grid.navigation(goal).mask[grid.cell(start)]
    controller._forget_guesses()
    assert grid.inflation == pytest.approx(0.15)


def test_a_second_no_way_in_a_row_narrows_though_each_scan_guesses_again():
    # A robot that stands in view of sparse hits guesses walls between them at every scan:
    # there is always a guess to forget. The first answer "no way" forgets them; the second
    # in a row narrows the map all the same. A way found in between starts the count again.
    controller, grid, start, goal = _before_the_door()
    guessed = np.array([[-1.5, 1.0], [-1.5, 1.1]])  # what the next scan guesses again
    assert grid.guess(guessed) > 0
    controller._forget_guesses()
    assert grid.inflation == pytest.approx(0.2)
    carrot, _ = controller._carrot(start, np.array([-1.0, 1.0]))  # a way inside the room
    assert carrot is not None
    assert grid.guess(guessed) > 0
    controller._forget_guesses()
    assert grid.inflation == pytest.approx(0.2)  # the first no way since the way found
    assert grid.guess(guessed) > 0
    controller._forget_guesses()
    assert grid.inflation == pytest.approx(0.15)
    assert not grid.navigation(goal).mask[grid.cell(start)]


def test_noisy_ranges_make_every_known_point_a_disc():
    rng = np.random.default_rng(3)
    bearings = np.linspace(-2.3, 2.3, 73)
    wall = np.stack([np.full(73, 1.0), np.linspace(-1.0, 1.0, 73)], axis=1)
    for sigma, banded in ((0.0, False), (0.02, True)):
        controller = EscapeController("escape", ApfParams(), DRIVE, 0.2)
        for _ in range(40):
            ranges = 1.5 / np.maximum(np.cos(bearings), 0.3) + rng.normal(0.0, sigma, 73)
            seen = Percept(wall, ranges, np.zeros(0, dtype=int), wall)
            controller.update(np.zeros(2), 0.0, np.array([5.0, 0.0]), seen, 0.02)
        known, slack = controller._known(np.zeros(2), 0.0, seen)
        band = controller.band_safety.safety_band
        assert (band >= 2.0 * 0.02) == banded and (band == 0.0) != banded
        assert slack is not None and len(slack) == len(known)
        if not banded:
            assert np.all(slack == 0.0)  # exact readings: the points ahead are points
            continue
        # The hits stood still for 40 scans: each the mean of the last ten, a disc of
        # band / sqrt(10) round it (the circle's hits are its points).
        np.testing.assert_allclose(slack[:73], band / np.sqrt(10))
        # A mapped point that is one of the hits is that hit; every other one is a disc of
        # the band at least.
        mapped = known[73:]
        hit = (mapped[:, None, :] == wall[None]).all(axis=2).any(axis=1)
        assert hit.any() and (~hit).any()
        assert np.all(slack[73:][hit] == 0.0) and np.all(slack[73:][~hit] >= band)


def test_the_cost_of_unknown_space_seldom_changes_over_a_run():
    # Each new cost marches the next plan from nothing. Rounded to 0.05, as first built, it
    # changed in 15 of this run's 34 plans.
    scenario = load_scenario(builtin_worlds()["indoor_maze"], default_robot())
    controller = controller_for(scenario.robot, "escape")
    outcome = run(scenario, controller, RunConfig(time_limit=60.0))
    assert outcome.status == "reached" and controller.plans > 20
    assert controller.unknown_changes <= 2
    assert controller._unknown is not None and controller._unknown > 1.0  # and it was dearer


def test_a_second_stall_at_one_place_closes_the_door_not_a_cell():
    # In map_office_0605 the closed cell lay in a door of 0.5 m beside the one cell the map
    # left open there: each plan led the robot back into the door a cell aside, four times.
    from apf_mj.nav import escape_plan
    from apf_mj.nav.mapping import OccupancyGrid
    from apf_mj.nav.marching import Marcher

    def grid_with_door():  # a room with a door of 0.7 m, 0.2 m of it open to the plan
        grid = OccupancyGrid(0.1, 0.2, np.array([-3.0, -3.0]), np.array([3.0, 3.0]), 0.5)
        grid.mark(_room_with_door(0.35))
        return grid

    robot, goal, spot = np.array([-1.0, 0.05]), np.array([1.0, 0.05]), np.array([0.0, 0.2])

    def reached(closed):
        grid = grid_with_door()
        cost = escape_plan.plan(grid, robot, goal, closed, Marcher(), 1.0)
        return bool(np.isfinite(cost[grid.cell(robot)]))

    assert reached([]) and reached([(spot, 0.0)])  # a cell closed: the door still open
    assert not reached([(spot, 0.2)])  # the cells within the robot's radius: shut
    assert len(escape_plan.closed_cells(grid_with_door(), spot, 0.0)) == 1

    controller = EscapeController("escape", ApfParams(), DRIVE, 0.2)
    controller._carrot_at = np.array([1.0, 0.0])
    for at in ([0.0, 0.0], [0.1, 0.0], [1.0, 1.0]):  # twice at one place, then elsewhere
        controller._start_recovery(np.array(at))
    assert [reach for _, _, reach in controller._closed] == [0.0, 0.2, 0.0]



@pytest.mark.parametrize("reach, resolution", [(0.2, 0.1), (0.2078, 0.1), (0.3, 0.05),
                                                (0.35, 0.07), (0.25, 0.05), (0.04, 0.1)])
def test_a_closed_spot_shuts_the_disc_a_wall_cell_blocks(reach, resolution):
    # The cells a recovery closes with the robot's radius are those a wall's cell blocks at
    # that inflation, also where reach / resolution rounds to just below a whole number
    # (0.35 / 0.07 = 4.999999999999999): one disc, written once.
    from apf_mj.nav import escape_plan
    from apf_mj.nav.mapping import OccupancyGrid

    grid = OccupancyGrid(resolution, reach, np.array([-1.0, -1.0]), np.array([1.0, 1.0]))
    spot = np.array([0.5 * resolution, 0.5 * resolution])  # a cell's centre
    grid.mark(spot.reshape(1, 2))
    blocked = {(int(i), int(j)) for i, j in np.argwhere(grid.blocked)}
    closed = escape_plan.closed_cells(grid, spot, reach)
    assert set(closed) == blocked and len(closed) == len(blocked)
    assert grid.cell(spot) in blocked

def test_once_stalled_a_robot_the_map_boxes_in_gets_no_way_past_a_shut_door():
    # The room's only door, 0.44 m, is shut by the cells grown by 0.2 m: the march reaches
    # nothing in the room. The way then started at the nearest reached cell in sight, past
    # the door, and led the robot into it (map_office_0605 with noise: four times, boxed in).
    from apf_mj.nav import escape_plan
    from apf_mj.nav.mapping import OccupancyGrid
    from apf_mj.nav.marching import Marcher

    goal = np.array([1.5, 0.0])
    for robot in (np.array([-0.6, 0.0]), np.array([-0.15, 0.0])):  # open; in the margin
        grid = OccupancyGrid(0.1, 0.2, np.array([-3.0, -3.0]), np.array([3.0, 3.0]), 0.5)
        grid.mark(_room_with_door(0.22))
        loose = escape_plan.plan(grid, robot, goal, [], Marcher(), 1.0)
        assert escape_plan.boxed_in(grid, robot, loose)
        way = grid.way(loose, robot, 1.0)
        assert way is not None and way[0][0, 0] > 0.0  # its first cell past the door
        strict = escape_plan.plan(grid, robot, goal, [], Marcher(), 1.0, strict=True)
        assert grid.way(strict, robot, 1.0) is None
    grid = OccupancyGrid(0.1, 0.2, np.array([-3.0, -3.0]), np.array([3.0, 3.0]), 0.5)
    grid.mark(_room_with_door(0.35))  # a door the cells leave open: the way stays
    robot = np.array([-0.6, 0.0])
    strict = escape_plan.plan(grid, robot, goal, [], Marcher(), 1.0, strict=True)
    assert not escape_plan.boxed_in(grid, robot, strict)
    assert grid.way(strict, robot, 1.0) is not None


def test_the_way_grows_past_the_least_only_by_both_its_factor_and_its_extra():
    growth = WayGrowth(1.5, 10.0)
    assert not growth.grew(30.0) and growth.least == 30.0
    assert not growth.grew(44.0)  # 1.47 times the least
    assert not growth.grew(20.0) and growth.least == 20.0
    assert not growth.grew(29.5)  # 1.48 times
    assert not WayGrowth(1.5, 20.0, least=20.0).grew(35.0)  # ...but not by the extra
    assert WayGrowth(1.5, 10.0, least=20.0).grew(35.0)
    assert not WayGrowth(0.0, 0.0, least=1.0).grew(1e6)  # a factor of 0 never


def test_a_way_grown_long_narrows_a_round_robots_map_once():
    # A way to the goal far longer than the least seen: the gaps the cells shut may be the way
    # on, so a round robot's map narrows by half a cell, as with no way left.
    controller, grid, start, _ = _before_the_door()
    inside = np.array([-1.0, 1.2])  # a goal within the room: a way of about 1.2 m
    controller._growth = WayGrowth(1.5, 0.5, least=0.3)
    carrot, way = controller._carrot(start, inside)
    assert carrot is not None and way > 0.3 * 1.5 + 0.5
    assert grid.inflation == pytest.approx(0.15)
    controller._carrot(start, inside)
    assert grid.inflation == pytest.approx(0.15)  # once


def test_a_rectangles_map_does_not_narrow_as_its_way_grows():
    # The Jackal was boxed in at the gaps a narrowed map opened on the tuning worlds; off by
    # default for every robot.
    asked = EscapeParams(narrow_growth=1.5)
    disc = EscapeController("escape", ApfParams(), DRIVE, 0.2, escape=asked)
    box = EscapeController("escape", ApfParams(), DRIVE, 0.25, escape=asked,
                           outline=Outline(0.25, 0.2, rectangle=True))
    assert disc._growth.factor == 1.5 and box._growth.factor == 0.0
    assert EscapeController("escape", ApfParams(), DRIVE, 0.2)._growth.factor == 0.0
