"""The occupancy grid: evidence, growth, the navigation function, and walks on it."""

import math

import numpy as np
import pytest
from conftest import mapped_grid
from oracles import grid as oracle

from apf_mj.errors import ParameterError
from apf_mj.nav import escape_plan, grid_cells, grid_scan, jit
from apf_mj.nav.drive import DiffDrive
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.escape_params import EscapeParams
from apf_mj.nav.fields import ApfParams
from apf_mj.nav.mapping import OccupancyGrid
from apf_mj.nav.perception import Percept

SEEDS = range(40)


def u_shape():
    """A U open toward -x: bottom at x = 1, arms at y = +-1.5 from x = -1 to 1."""
    bottom = [[1.0, y] for y in np.linspace(-1.5, 1.5, 31)]
    arms = [[x, s * 1.5] for x in np.linspace(-1, 1, 21) for s in (-1, 1)]
    return np.array(bottom + arms)


def grid():
    return OccupancyGrid(0.1, 0.3, np.array([-5.0, -5.0]), np.array([5.0, 5.0]))


def test_marking_occupies_and_inflates():
    g = grid()
    assert g.mark(np.array([[0.05, 0.05], [np.nan, np.nan]])) == 1
    assert g.occupied[g.cell([0.05, 0.05])]
    assert g.blocked[g.cell([0.3, 0.05])] and not g.blocked[g.cell([0.5, 0.05])]
    assert g.mark(np.array([[0.06, 0.04]])) == 0  # same cell again


def test_grid_grows_to_fit_far_hits_and_keeps_old_ones():
    g = grid()
    g.mark(np.array([[1.0, 1.0]]))
    g.mark(np.array([[9.0, -8.0]]))
    assert g.shape[0] > 100 and g.shape[1] > 100
    assert g.occupied[g.cell([1.0, 1.0])] and g.occupied[g.cell([9.0, -8.0])]


def test_segments_make_solid_walls():
    g = grid()
    g.mark_segments(np.array([[0.0, -1.0]]), np.array([[0.0, 1.0]]))
    column = g.occupied[g.cell([0.0, 0.0])[0], g.cell([0, -1])[1]:g.cell([0, 1])[1] + 1]
    assert column.all()


def test_navigation_leads_out_of_a_u_trap():
    g = grid()
    g.mark(u_shape())
    goal = np.array([4.0, 0.0])
    nav = g.navigation(goal)
    inside = np.array([0.0, 0.0])
    straight = np.linalg.norm(goal - inside)
    carrot, remaining = g.descend(nav, inside, 1.0)
    assert remaining > straight + 2.0  # the way goes around an arm
    assert carrot[0] < inside[0]  # first, back out of the U
    # Descending step after step reaches the goal: no local minimum on the way.
    here = inside
    for _ in range(40):
        here, left = g.descend(nav, here, 1.0)
        if left == 0.0:
            break
    assert np.linalg.norm(here - goal) < 0.2


def test_comfort_keeps_the_way_off_obstacles():
    g = grid()
    g.mark(np.array([[0.0, y] for y in np.linspace(-0.6, 3.0, 37)]))  # a wall to pass below
    start, goal = np.array([-2.0, 0.0]), np.array([2.0, 0.0])

    def lowest_point(comfort):
        nav = g.navigation(goal, comfort)
        here, ys = start, []
        for _ in range(30):
            here, left = g.descend(nav, here, 0.5)
            ys.append(here[1])
            if left == 0.0:
                break
        return min(ys)

    assert lowest_point(0.8) < lowest_point(0.0) - 0.1


def test_goal_next_to_an_obstacle_stays_reachable():
    g = grid()
    g.mark(np.array([[2.2, y] for y in np.linspace(-1, 1, 21)]))
    nav = g.navigation(np.array([2.0, 0.0]))  # 0.2 m from the wall, inside the inflation
    assert np.isfinite(g.descend(nav, np.array([-2.0, 0.0]), 1.0)[1])


def test_walled_in_goal_has_no_way():
    g = grid()
    ring = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 200)])
    g.mark(ring)
    nav = g.navigation(np.array([0.0, 0.0]))
    assert g.descend(nav, np.array([3.0, 0.0]), 1.0) is None


def test_bad_grid_settings():
    with pytest.raises(ParameterError, match="resolution"):
        OccupancyGrid(0.0, 0.3, np.zeros(2), np.ones(2))


def test_rays_carve_free_space_and_open_a_guessed_wall():
    g = grid()
    # A wall guessed across a doorway between two hits ...
    g.mark_segments(np.array([[2.0, -1.0]]), np.array([[2.0, 1.0]]))
    assert g.blocked[g.cell([2.0, 0.0])]
    # ... opens when rays pass through it to hits beyond.
    ends = np.array([[4.0, y] for y in np.linspace(-0.5, 0.5, 11)])
    g.mark(ends)
    assert g.carve(np.zeros(2), ends, 0.2) > 0
    assert not g.occupied[g.cell([2.0, 0.0])] and not g.blocked[g.cell([2.0, 0.0])]
    assert g.occupied[g.cell([4.0, 0.0])]  # the hits stay


def test_a_grazing_ray_never_opens_a_hit():
    g = grid()
    g.mark(np.array([[1.05, 0.05]]))
    for _ in range(5):
        g.carve(np.zeros(2), np.array([[3.0, 0.15]]), 0.2)  # passes through the hit's cell
    assert g.occupied[g.cell([1.05, 0.05])]
    # A cell carved free is not guessed occupied again.
    g.mark_segments(np.array([[0.5, -0.5]]), np.array([[0.5, 0.5]]))
    assert not g.occupied[g.cell([0.55, 0.05])]


def test_comfort_bands_slow_travel_near_walls():
    g = OccupancyGrid(0.1, 0.3, np.array([-5.0, -5.0]), np.array([5.0, 5.0]), comfort=0.4)
    g.mark_segments(np.array([[0.0, 0.0]]), np.array([[0.0, 0.0]]))  # a guess, not a hit
    speed = g.speed()
    assert speed[g.cell([0.45, 0.0])] == 0.25  # within inflation + comfort / 2
    assert speed[g.cell([0.65, 0.0])] == 0.5  # within inflation + comfort
    assert speed[g.cell([0.85, 0.0])] == 1.0
    # Unmarking undoes the bands exactly.
    g.carve(np.array([-2.0, 0.05]), np.array([[2.0, 0.05]]), 0.2)
    g.carve(np.array([-2.0, 0.05]), np.array([[2.0, 0.05]]), 0.2)
    g.carve(np.array([-2.0, 0.05]), np.array([[2.0, 0.05]]), 0.2)
    assert not g.blocked.any() and (g.speed() == 1.0).all()


@pytest.mark.parametrize("reference", [False, True])
def test_a_robot_in_a_walls_margin_goes_on_from_its_own_side(reference):
    # A box room walled all round at x = +-1, y = +-1 (the goal outside, to the east). The
    # robot stands inside, 0.12 m from the east wall, in its margin: its cell is blocked
    # and the room is cut off from the goal. The way must not begin outside, through the
    # wall (the first free cell there is 0.5 m away); there is no way. With a door in the
    # wall, the way leaves by the door. The grid's own, and the reference's map and way.
    def walled(door: bool) -> OccupancyGrid:
        g = oracle.Grid(0.1, 0.3, np.array([-5.0, -5.0]), np.array([5.0, 5.0])) \
            if reference else grid()
        side = np.linspace(-1.0, 1.0, 41)
        east = side if not door else side[np.abs(side) > 0.6]
        g.mark(np.concatenate([np.c_[np.full(41, -1.0), side], np.c_[side, np.full(41, 1.0)],
                               np.c_[side, np.full(41, -1.0)], np.c_[np.full(len(east), 1.0),
                                                                      east]]))
        return g

    def way(g: OccupancyGrid, values: np.ndarray) -> tuple[np.ndarray, float] | None:
        return oracle.way(g, values, robot, 1.0) if reference else g.way(values, robot, 1.0)

    robot, goal = np.array([0.88, 0.0]), np.array([3.0, 0.0])
    shut = walled(door=False)
    values = np.ma.filled(shut.navigation(goal), np.inf)
    assert shut.blocked[shut.cell(robot)] and np.isfinite(values[shut.cell([1.5, 0.0])])
    assert way(shut, values) is None
    open_ = walled(door=True)
    found = way(open_, np.ma.filled(open_.navigation(goal), np.inf))
    assert found is not None and found[0][-1][0] > 1.0  # out through the door


def test_a_walled_in_goal_has_no_way_to_it():
    # Hits in every cell round the goal's: the march reaches nothing but the goal itself, and
    # the navigation function is masked everywhere, the goal too (nothing leads there).
    g = OccupancyGrid(0.1, 0.3, np.array([-5.0, -5.0]), np.array([5.0, 5.0]), 0.3)
    goal = np.array([0.05, 0.05])
    ring = goal + 0.1 * np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if i or j])
    g.mark(ring)
    assert np.ma.getmaskarray(g.navigation(goal)).all()
    open_ = OccupancyGrid(0.1, 0.3, np.array([-5.0, -5.0]), np.array([5.0, 5.0]), 0.3)
    values = open_.navigation(goal)
    assert values[open_.cell(goal)] == 0.0 and np.isfinite(values[open_.cell([2.05, 0.05])])
    assert np.isinf(g.travel_costs(goal)).all()  # the unmasked form: inf everywhere


def test_travel_costs_need_the_comfort_bands_and_stop_beyond_a_point():
    plain = OccupancyGrid(0.1, 0.3, np.array([-5.0, -5.0]), np.array([5.0, 5.0]))
    with pytest.raises(ParameterError, match="comfort bands"):
        plain.travel_costs(np.zeros(2))
    g = OccupancyGrid(0.1, 0.3, np.array([-5.0, -5.0]), np.array([5.0, 5.0]), 0.3)
    g.mark(np.c_[np.linspace(-2.0, 2.0, 81), np.full(81, 1.0)])
    goal, robot = np.array([0.05, 3.05]), np.array([0.05, -2.95])
    whole = g.travel_costs(goal)
    near = g.travel_costs(goal, near=(robot, 0.5), room=1.0)
    i, j = g.cell(robot)
    least = whole[i - 5:i + 6, j - 5:j + 6].min()
    below = whole <= least  # the whole march's costs up to the window's, then the way there
    np.testing.assert_array_equal(near[below], whole[below])
    assert np.isinf(near[whole > least + 1.0]).all() and near[i, j] == whole[i, j]
    for keep in (-1.0, math.inf):
        with pytest.raises(ParameterError, match="keep must be finite"):
            g.travel_costs(goal, near=(robot, 0.5), room=1.0, keep=keep)
    # As dear as the robot's cells, but over 2 m off its way to the goal: left out.
    ci, cj = np.indices(whole.shape)
    off = ((whole > least) & (whole <= least + 1.0)
           & (np.hypot(ci - i, cj - j) * g.resolution > 2.0))
    assert off.sum() > 50 and np.isinf(near[off]).all()
    np.testing.assert_array_equal(np.ma.filled(g.navigation(goal), np.inf), whole)


@pytest.mark.parametrize("seed", range(3))
def test_the_speeds_are_the_references(seed):
    rng = np.random.default_rng(seed)
    g = OccupancyGrid(0.1, 0.2, np.array([-3.0, -3.0]), np.array([3.0, 3.0]), 0.4)
    g.mark(rng.uniform(-2.5, 2.5, (30, 2)))
    fast = g.speed()
    np.testing.assert_array_equal(fast, oracle.speed(g))
    assert set(np.unique(fast)) == {0.25, 0.5, 1.0}


@pytest.mark.parametrize("seed", range(6))
def test_the_planning_mask_is_the_references(seed):
    # Hits about the goal too, so that the goal's disc keeps some occupied cells closed, and a
    # goal near the edge, which the grid grows to hold first.
    rng = np.random.default_rng(seed)
    g = OccupancyGrid(0.1, 0.25, np.array([-3.0, -3.0]), np.array([3.0, 3.0]), 0.4)
    goal = np.array([0.3, 0.2]) if seed % 2 else np.array([-2.9, 2.95])
    g.mark(np.vstack([rng.uniform(-2.5, 2.5, (30, 2)), goal + rng.uniform(-0.3, 0.3, (4, 2))]))
    mask, cell = g._planning_mask(goal)
    reference_mask, reference_cell = oracle.planning_mask(g, goal)
    assert cell == reference_cell and not mask[cell]
    np.testing.assert_array_equal(mask, reference_mask)
    assert (mask != g.blocked).any()  # the goal's disc opened blocked cells


def test_a_march_stopped_short_of_the_goals_neighbours_is_not_a_walled_in_goal():
    g = OccupancyGrid(0.1, 0.3, np.array([-5.0, -5.0]), np.array([5.0, 5.0]), 0.3)
    goal = np.array([0.05, 0.05])
    for costs in (g.travel_costs(goal, narrow=0.05), g.travel_costs(goal, near=(goal, 0.0))):
        assert costs[g.cell(goal)] == 0.0  # the goal is open, however short the march
    with pytest.raises(ParameterError, match="reach must be finite"):
        g.travel_costs(goal, near=(goal, np.nan))
    with pytest.raises(ParameterError, match="the point must be"):
        g.travel_costs(goal, near=(np.zeros(3), 0.5))


def test_a_grid_grows_as_np_pad_would_pad_it():
    from apf_mj.nav.mapping import _grown

    rng = np.random.default_rng(5)
    for cells in (rng.integers(-3, 9, (4, 6)).astype(np.int8), rng.random((4, 6, 2)),
                  rng.random((4, 6)) > 0.5):
        grown = _grown(cells, (9, 8), (3, 1))
        pad = ((3, 2), (1, 1)) + ((0, 0),) * (cells.ndim - 2)
        np.testing.assert_array_equal(grown, np.pad(cells, pad))
        assert grown.dtype == cells.dtype


def _drive() -> DiffDrive:
    return DiffDrive(wheel_radius=0.05, track_width=0.3, max_wheel_speed=12.0,
                     max_wheel_accel=40.0)


@pytest.mark.parametrize("seed", SEEDS)
def test_walks_on_the_grid_are_the_references(seed):
    rng = np.random.default_rng(seed)
    grid, values = mapped_grid(rng)
    assert np.isfinite(values).any() and not np.isfinite(values).all()
    walked = 0
    for start in rng.uniform(-4.5, 4.5, (20, 2)):  # some off the grid, some in walls
        length = float(rng.uniform(0.0, 6.0))
        fast, reference = grid.way(values, start, length), oracle.way(grid, values, start, length)
        assert (fast is None) == (reference is None)
        if fast is not None:
            np.testing.assert_array_equal(fast[0], reference[0])
            assert fast[1] == reference[1]
            walked += len(fast[0])
        ends = start + rng.normal(0, 2.0, (int(rng.integers(1, 12)), 2))
        skip, band = float(rng.uniform(0, 0.5)), int(rng.integers(0, 3))
        np.testing.assert_array_equal(grid.clear_line(start, ends, skip, band),
                                      oracle.clear_line(grid, start, ends, skip, band))
    assert walked > 20  # the walks went somewhere


def test_checking_the_way_ahead_is_the_reference():
    answers = []
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        grid, values = mapped_grid(rng)
        ahead = EscapeParams().check_ahead
        for start in rng.uniform(-4.5, 4.5, (10, 2)):
            inside = grid.origin + 2.0, grid.origin + np.array(grid.shape) * grid.resolution - 2.0
            grid.mark(rng.uniform(*inside, (3, 2)))  # newly blocked cells, some on the way
            assert grid.shape == values.shape
            answers.append((escape_plan.way_blocked(grid, values, start, ahead),
                            oracle.way_blocked(grid, values, start, ahead)))
    assert all(fast == reference for fast, reference in answers)
    assert 0.05 < np.mean([fast for fast, _ in answers]) < 0.95  # both answers, often


def _build_map(seed: int, kind: type[OccupancyGrid] = OccupancyGrid) -> OccupancyGrid:
    """A map built from random scans from random places, some beyond the grid's first edge."""
    rng = np.random.default_rng(seed)
    grid = kind(0.1, 0.25, np.array([-3.0, -3.0]), np.array([3.0, 3.0]), 0.4)
    for _ in range(12):
        origin = rng.uniform(-3, 3, 2)
        ends = origin + rng.normal(0, 2.5, (36, 2))
        ends[rng.random(36) < 0.1] = np.nan  # rays that hit nothing
        grid.carve(origin, ends, 0.2)
        grid.mark(ends)
        starts, stops = ends[:-1:3], ends[1::3]
        both = np.isfinite(starts).all(axis=1) & np.isfinite(stops).all(axis=1)
        grid.mark_segments(starts[both], stops[both])
    return grid


def _same_grid(fast: OccupancyGrid, reference: OccupancyGrid) -> None:
    """Two grids are the same, cell for cell: origin, evidence, surface points, counts."""
    np.testing.assert_array_equal(fast.origin, reference.origin)
    for name in ("evidence", "occupied", "surface"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(reference, name))
    for a, b in zip(fast._counts, reference._counts, strict=True):
        np.testing.assert_array_equal(a, b)
    assert fast.version == reference.version


@pytest.mark.parametrize("seed", SEEDS)
def test_a_map_built_from_rays_is_the_reference(seed):
    fast, reference = _build_map(seed), _build_map(seed, oracle.Grid)
    _same_grid(fast, reference)
    assert fast.occupied.any() and (fast.evidence < 0).any()  # walls and carved space
    assert min(fast.shape) > 60  # the grid grew past its first 6 x 6 m


def _scans_into_a_map(seed: int, kind: type[OccupancyGrid] = OccupancyGrid) -> OccupancyGrid:
    """A map fed whole scans as escape feeds it: some rays carved, labels, guessed walls."""
    rng = np.random.default_rng(seed)
    grid = kind(0.1, 0.25, np.array([-3.0, -3.0]), np.array([3.0, 3.0]), 0.4)
    for tick in range(25):
        origin = rng.uniform(-3, 3, 2)
        hits = origin + rng.normal(0, 2.0, (36, 2))
        labels = np.repeat(np.arange(12), 3)
        free = rng.random(36) < 0.2
        hits[free], labels[free] = np.nan, -1
        hits[3:6] = hits[3] + np.linspace(0, 1, 3)[:, None] * rng.normal(0, 0.3, 2)  # a wall
        carved = hits[tick % 3::3] if rng.random() < 0.8 else hits[:0]
        grid.take_scan(origin, carved, 0.2, hits, labels if rng.random() < 0.8 else None, 0.5)
    return grid


def _scans_into_a_growing_map(seed: int, kind: type[OccupancyGrid] = OccupancyGrid
                              ) -> OccupancyGrid:
    """Scans that fit the map, which grows between them."""
    rng = np.random.default_rng(seed)
    grid = kind(0.1, 0.25, np.array([-6.0, -6.0]), np.array([6.0, 6.0]), 0.4)
    for tick in range(24):
        origin = rng.uniform(-2, 2, 2)
        hits = origin + rng.normal(0, 0.8, (36, 2))
        labels = np.repeat(np.arange(12), 3)
        carved = hits[tick % 3::3]
        grid.take_scan(origin, carved, 0.2, hits, labels, 0.5)
        if tick in (7, 15):  # the map grows (new arrays, a new origin) between two scans
            grid.fit(np.array([[-7.0 - tick / 4, 7.0]]), 1.0)
    return grid


@pytest.mark.parametrize("seed", SEEDS[:4])
def test_a_scan_into_a_map_that_grew_is_the_reference(seed, monkeypatch):
    calls = []
    jit.compile_all()  # the kernels themselves, not their stand-ins that compile them
    kernel = grid_scan.scan_into_map
    monkeypatch.setattr(grid_scan, "scan_into_map",
                        lambda *args: calls.append(kernel(*args)) or calls[-1])
    fast = _scans_into_a_growing_map(seed)
    _same_grid(fast, _scans_into_a_growing_map(seed, oracle.Grid))
    assert fast.origin[0] < -8.0 and len(calls) == 24 and min(calls) >= 0  # all in one call


@pytest.mark.parametrize("seed", SEEDS)
def test_a_scan_into_the_map_is_the_reference(seed):
    fast, reference = _scans_into_a_map(seed), _scans_into_a_map(seed, oracle.Grid)
    _same_grid(fast, reference)
    assert fast.occupied.any() and (fast.evidence < 0).any() and (fast.evidence == 1).any()


def test_distinct_cells_are_found_as_the_counter_runs_over():
    rng = np.random.default_rng(3)
    cells = rng.integers(0, 6, (200, 2))
    expected = list(dict.fromkeys((cells[:, 0] * 6 + cells[:, 1]).tolist()))
    stamp = np.zeros(37, dtype=np.int32)
    stamp[-1] = 2**31 - 4  # three calls before the counter would run over
    for _ in range(6):
        assert grid_cells.distinct(cells, 6, stamp).tolist() == expected
        assert grid_cells.distinct(cells[:50], 6, stamp).tolist() == \
            list(dict.fromkeys((cells[:50, 0] * 6 + cells[:50, 1]).tolist()))
    assert 0 < stamp[-1] < 100  # it started afresh


@pytest.mark.parametrize("seed", SEEDS)
def test_what_escape_reads_from_its_map_is_the_reference(seed):
    rng = np.random.default_rng(seed)
    grid = _scans_into_a_map(seed)
    escape = EscapeController("escape", ApfParams(), _drive(), 0.2)
    escape.grid = grid
    found = 0
    for _ in range(10):
        position = rng.uniform(-3, 3, 2)
        reach = float(rng.uniform(0.5, 4.0))
        sectors = int(rng.integers(4, 33))
        fast = grid.nearest_occupied(position, reach, sectors)
        np.testing.assert_array_equal(fast, oracle.nearest_occupied(grid, position, reach, sectors))
        hits = position + rng.normal(0, 1.5, (36, 2))
        hits[rng.random(36) < 0.3] = np.nan
        percept = Percept(np.zeros((0, 2)), np.zeros(36), np.zeros(36, int), hits)
        yaw = float(rng.uniform(-4, 4))
        points, slack = escape._known(position, yaw, percept)
        ref_points, ref_slack = oracle.known_points(grid, position, yaw,
                                                    hits[np.isfinite(hits[:, 0])],
                                                    escape.escape.map_reach,
                                                    escape.escape.map_slack)
        np.testing.assert_array_equal(points, ref_points)
        np.testing.assert_array_equal(slack, ref_slack)
        found += len(fast) + int((slack > 0).sum())
    assert found > 0


def _room_with_door(g, half_gap):
    """A room x in [-2, 0], y in [-2, 2], its wall at x = 0 open for ``|y| <= half_gap`` [m]."""
    s = np.arange(-2.0, 2.0001, 0.05)
    g.mark(np.array([[0.0, y] for y in s if abs(y) > half_gap]
                    + [[x, side * 2.0] for x in s if x <= 0 for side in (-1, 1)]
                    + [[-2.0, y] for y in s]))


def test_a_narrowed_grid_opens_a_gap_the_cells_shut_and_keeps_what_it_saw():
    def made(inflation):
        return OccupancyGrid(0.1, inflation, np.array([-3.0, -3.0]), np.array([3.0, 3.0]),
                             comfort=0.3)

    g = made(0.31)
    _room_with_door(g, 0.3)  # a door 0.6 m wide between hits: 0.31 m of inflation shuts it
    start, goal = np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    assert g.navigation(goal).mask[g.cell(start)]
    evidence, version = g.evidence.copy(), g.version
    g.narrow(0.26)
    assert not g.navigation(goal).mask[g.cell(start)]
    assert np.array_equal(g.evidence, evidence) and g.version > version
    # The same as a grid made at the narrower inflation from the same hits.
    fresh = made(0.26)
    _room_with_door(fresh, 0.3)
    assert np.array_equal(g.blocked, fresh.blocked)
    assert all(np.array_equal(g.band_counts(b), fresh.band_counts(b)) for b in (1, 2))
    with pytest.raises(ParameterError):
        g.narrow(0.26)
    with pytest.raises(ParameterError):
        g.narrow(-0.1)


def _inflation_recounted(g):
    """Each cell's count of occupied cells within the inflation, counted afresh."""
    arrays, occupied = g.arrays, g.occupied
    ni, nj = occupied.shape
    counts = np.zeros((ni, nj), dtype=int)
    for di, dj in arrays.disc:
        i0, i1, j0, j1 = max(0, di), min(ni, ni + di), max(0, dj), min(nj, nj + dj)
        counts[i0:i1, j0:j1] += occupied[i0 - di:i1 - di, j0 - dj:j1 - dj]
    return counts


def test_clearing_a_way_that_crosses_itself_keeps_the_counts():
    g = OccupancyGrid(0.1, 0.3, np.array([-5.0, -5.0]), np.array([5.0, 5.0]), comfort=0.4)
    wall = np.array([[1.05, y] for y in np.linspace(-0.95, 0.95, 20)])
    g.mark(wall)
    g.mark(np.array([[0.05, 0.05], [0.15, 0.05]]))  # where a mover stood about
    # A mover's trail of many short steps about one spot: each cell lies near many of them.
    trail = np.array([[0.1 + 0.02 * math.cos(a), 0.05 + 0.02 * math.sin(a)]
                      for a in np.linspace(0.0, 6.0, 30)])
    assert g.clear_along(trail[:-1], trail[1:], 0.3) == 2
    assert not g.occupied[g.cell([0.05, 0.05])]
    assert np.array_equal(g.arrays.inflated, _inflation_recounted(g))
    g.mark(np.array([[0.05, 0.05]]))  # seen again: the cell blocks its neighbours as before
    assert np.array_equal(g.arrays.inflated, _inflation_recounted(g))
    assert g.blocked[g.cell([0.3, 0.05])]
    assert g.blocked[g.cell([0.85, 0.0])]  # the wall's own margin is whole
