"""The kernels agree with their NumPy oracles (tests/oracles/), case by case, and escape's
update in one call over whole runs."""

from __future__ import annotations

import inspect
import math

import mujoco
import numpy as np
import pytest
from conftest import mapped_grid
from oracles import fields as fields_oracle
from oracles import grid as grid_oracle
from oracles import perception as perception_oracle
from oracles import safety as safety_oracle
from oracles import steering as steering_oracle

from apf_mj.model.resources import builtin_worlds, default_robot, robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav import escape_plan, escape_step, jit
from apf_mj.nav.controller import KnownPoints, SteerSettings, steer
from apf_mj.nav.drive import DiffDrive, HeadingParams, limit_wheels
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.fields import ApfParams, classic_forces, modified_forces
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.nav.perception import (
    GroupingParams,
    Outline,
    group_scans,
    grow,
    hit_points,
    label_scans,
    nearest_per_scan_group,
)
from apf_mj.nav.safety import SafetyParams, safe_twists, safe_wheels
from apf_mj.nav.stacking import stack
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run
from apf_mj.sim.sensing import RangefinderPerception

SEEDS = range(40)
OUTLINES = [Outline.circle(0.2), Outline(0.3, 0.2, True)]


def _close(fast, reference) -> None:
    for a, b in zip(np.atleast_1d(fast), np.atleast_1d(reference), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def _scans(rng: np.random.Generator, runs: int, n: int, free: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Ranges (runs, n) of a ring of rays in piecewise-smooth worlds, and their hit points."""
    bearings = np.arange(n) * 2 * math.pi / max(n, 1)
    directions = np.c_[np.cos(bearings), np.sin(bearings)]
    ranges = np.empty((runs, n))
    for b in range(runs):
        # Runs of similar range (one obstacle each) with jumps and gaps between them.
        r = rng.uniform(0.2, 4.0)
        for i in range(n):
            r = rng.uniform(0.2, 4.0) if rng.random() < 0.15 else r
            ranges[b, i] = r + rng.normal(0, 0.02)
        ranges[b, rng.random(n) < free] = np.inf
    origins = rng.normal(0, 1, (runs, 1, 2)) * np.ones((1, n, 1))
    points = np.stack([hit_points(origins[b], directions, ranges[b]) for b in range(runs)])
    return ranges, points.reshape(runs, n, 2)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("n", [0, 1, 2, 7, 36, 360])
@pytest.mark.parametrize("free", [0.0, 0.3, 1.0])
def test_grouping_and_nearest_points_are_the_oracle_s(seed, n, free):
    rng = np.random.default_rng(seed)
    ranges, points = _scans(rng, 3, n, free)
    params = GroupingParams(gap_factor=rng.uniform(0.5, 4.0), min_gap=rng.uniform(0.01, 0.4))
    for circular in (True, False):
        spacing = 2 * math.pi / max(n, 1)
        labels, scan_of, ray_of = label_scans(ranges, points, spacing, circular,
                                              params.gap_factor, params.min_gap)
        reference = perception_oracle.group_scans(ranges, points, spacing, circular, params)
        np.testing.assert_array_equal(labels, reference)
        assert labels.dtype == reference.dtype
        want = perception_oracle.nearest_per_scan_group(ranges, reference)
        for got, expected in zip((scan_of, ray_of), want, strict=True):
            np.testing.assert_array_equal(got, expected)
        for got, expected in zip(nearest_per_scan_group(ranges, labels), want, strict=True):
            np.testing.assert_array_equal(got, expected)


def test_a_wall_seen_all_round_is_one_obstacle():
    n = 36
    ranges = np.full((1, n), 2.0)
    bearings = np.arange(n) * 2 * math.pi / n
    points = (2.0 * np.c_[np.cos(bearings), np.sin(bearings)])[None]
    labels = group_scans(ranges, points, 2 * math.pi / n, True, GroupingParams())
    np.testing.assert_array_equal(labels, perception_oracle.group_scans(
        ranges, points, 2 * math.pi / n, True, GroupingParams()))
    assert set(labels[0]) == {0}


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("outline", OUTLINES)
@pytest.mark.parametrize("m", [0, 1, 13])
def test_growing_is_the_oracle_s(seed, outline, m):
    rng = np.random.default_rng(seed)
    points = rng.normal(0, 1.0, (m, 2))
    position = rng.normal(0, 1.0, 2)
    if m:
        points[0] = position  # a point on the centre stays there
    yaw = rng.uniform(-4, 4)
    _close(grow(points, position, yaw, outline),
           perception_oracle.grow(points, position, yaw, outline))
    # One robot per point, as a batch grows them.
    centres, yaws = rng.normal(0, 1.0, (m, 2)), rng.uniform(-4, 4, m)
    _close(grow(points, centres, yaws, outline),
           perception_oracle.grow(points, centres, yaws, outline))


def _field_case(rng: np.random.Generator, runs: int, per_run: int):
    q = rng.normal(0, 2, (runs, 2))
    goal = q + rng.normal(0, 2, (runs, 2))
    goal[0] = q[0] if rng.random() < 0.3 else goal[0]  # a robot at its goal
    owner = np.sort(rng.integers(0, runs, runs * per_run)).astype(np.intp)
    points = q[owner] + rng.normal(0, 0.5, (len(owner), 2))
    if len(owner):
        points[0] = goal[owner[0]]  # a point at the goal
        points[-1] = q[owner[-1]] + 1e-5  # a point on the robot
    params = stack([ApfParams(k=rng.uniform(0.1, 1), d=rng.uniform(0.5, 4),
                              eta=rng.uniform(0.5, 3), rho0=rng.uniform(0.2, 1.5),
                              d_obstacle=rng.uniform(0, 1), d_goal=rng.uniform(0, 2),
                              n=rng.choice([0.5, 1.0, 2.0, 3.0])) for _ in range(runs)])
    return q, goal, points, owner, params


FIELD_KERNELS = [(classic_forces, fields_oracle.classic_forces),
                 (modified_forces, fields_oracle.modified_forces)]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("runs", "per_run"), [(1, 0), (1, 1), (1, 12), (4, 6)])
@pytest.mark.parametrize(("kernel", "oracle"), FIELD_KERNELS)
@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # n < 1 at the goal: NaN in both
def test_fields_are_the_oracle_s(seed, runs, per_run, kernel, oracle):
    case = _field_case(np.random.default_rng(seed), runs, per_run)
    attractive, repulsive = kernel(*case)
    reference = oracle(*case)
    _close(attractive, reference.attractive)
    _close(repulsive, reference.repulsive)


def test_a_robot_on_its_goal_feels_no_pull():
    q = np.zeros((1, 2))
    points, owner = np.array([[0.3, 0.0]]), np.zeros(1, dtype=np.intp)
    for kernel, oracle in FIELD_KERNELS:
        attractive, repulsive = kernel(q, q, points, owner, stack([ApfParams()]))
        assert np.all(attractive == 0.0)
        _close(repulsive, oracle(q, q, points, owner, stack([ApfParams()])).repulsive)


def _drive() -> DiffDrive:
    return DiffDrive(wheel_radius=0.05, track_width=0.3, max_wheel_speed=12.0,
                     max_wheel_accel=40.0)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("outline", OUTLINES)
@pytest.mark.parametrize(("runs", "per_run"), [(1, 0), (1, 1), (1, 20), (3, 8)])
@pytest.mark.parametrize("safety", [False, True])
def test_steering_is_the_oracle_s(seed, outline, runs, per_run, safety):
    rng = np.random.default_rng(seed)
    position = rng.normal(0, 1, (runs, 2))
    force = rng.normal(0, 1, (runs, 2))
    force[0] = 0.0 if rng.random() < 0.2 else force[0]  # no force: no motion
    yaw = rng.uniform(-4, 4, runs)
    goal = position + rng.normal(0, 1, (runs, 2))
    owner = np.sort(rng.integers(0, runs, runs * per_run)).astype(np.intp)
    grown = position[owner] + rng.normal(0, 0.8, (len(owner), 2))
    heading = stack([HeadingParams(align_exponent=rng.choice([1.0, 2.0, 3.0]))] * runs)
    drive = stack([_drive()] * runs)
    previous = rng.normal(0, 5, (runs, 2))
    layer = stack([SafetyParams(safety=int(safety))] * runs)
    extra = (grown, owner, layer) if safety else ()
    reference = steering_oracle.steer(force, position, yaw, goal, grown, owner, heading, drive,
                                      outline, previous, 0.02, *extra)
    fast = steer(force, position, yaw, goal, grown, owner,
                 KnownPoints(grown, owner, np.zeros(len(grown))), previous, 0.02,
                 SteerSettings(heading, drive, layer, outline))
    for a, b in zip(fast, reference, strict=True):
        _close(a, b)


@pytest.mark.parametrize("seed", SEEDS)
def test_wheel_limits_are_the_oracle_s(seed):
    rng = np.random.default_rng(seed)
    wanted, previous = rng.normal(0, 15, (5, 2)), rng.normal(0, 10, (5, 2))
    drive = stack([_drive()] * 5)
    _close(limit_wheels(wanted, previous, 0.02, drive),
           steering_oracle.limit_wheels(wanted, previous, 0.02, drive))


def test_a_scan_read_from_mujoco_is_the_rays_own():
    scenario = load_scenario(builtin_worlds()["clutter"], default_robot())
    robot = scenario.robot
    perception = RangefinderPerception(robot)
    data = scenario.make_data()
    mujoco.mj_forward(scenario.model, data)
    ranges, points = perception.scan(data)
    # Each ray along its site's z axis, in the plane; -1 or the cutoff: nothing hit.
    raw = data.sensordata[robot.ray_adr]
    expected = np.where((raw < 0) | (raw >= robot.ray_cutoff), np.inf, raw)
    directions = data.site_xmat[robot.ray_sites][:, [2, 5]]
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    np.testing.assert_array_equal(ranges, expected)
    _close(points[np.isfinite(ranges)], (data.site_xpos[robot.ray_sites, :2]
                                         + directions * ranges[:, None])[np.isfinite(ranges)])
    assert np.isnan(points[~np.isfinite(ranges)]).all()
    assert np.isfinite(ranges).any() and not np.isfinite(ranges).all()
    percept = perception.sense(data)
    labels = perception_oracle.group_scans(ranges[None], points[None], robot.ray_spacing,
                                           robot.ray_circular, GroupingParams())[0]
    np.testing.assert_array_equal(percept.labels, labels)


@pytest.mark.parametrize("seed", range(200))
@pytest.mark.parametrize("outline", OUTLINES)
def test_the_safety_layer_is_the_oracle_s(seed, outline):
    rng = np.random.default_rng(seed)
    runs = int(rng.integers(1, 4))
    v = rng.uniform(-0.6, 0.8, runs) * (rng.random(runs) < 0.9)
    omega = rng.uniform(-2.5, 2.5, runs) * (rng.random(runs) < 0.8)
    position, yaw = rng.normal(0, 1, (runs, 2)), rng.uniform(-4, 4, runs)
    owner = np.sort(rng.integers(0, runs, int(rng.integers(0, 40)))).astype(np.intp)
    # Points around each robot, some within its margin, some touching its outline.
    points = position[owner] + rng.uniform(-0.7, 0.7, (len(owner), 2))
    # A third of the runs read noisily: a band on the nearest.
    params = stack([SafetyParams(safety=int(rng.random() < 0.9),
                                 safety_band=float(rng.choice([0.0, 0.0, 0.05])))
                    for _ in range(runs)])
    drive = stack([_drive()] * runs)
    # Half the time the points are discs (remembered points of the map).
    slack = rng.uniform(0.0, 0.08, len(owner)) if seed % 2 else None
    radii = np.zeros(len(owner)) if slack is None else slack
    fast = safe_twists(v, omega, position, yaw, points, owner, radii, outline, drive, params,
                       0.02)
    reference = safety_oracle.safe_twists(v, omega, position, yaw, points, owner, outline,
                                          drive, params, 0.02, slack)
    for a, b in zip(fast, reference, strict=True):
        _close(a, b)
    # The final check of a wheel command: its own motion, else braking along the last one.
    wheels, previous = rng.normal(0, 8, (runs, 2)), rng.normal(0, 8, (runs, 2))
    previous[0] = 0.0 if rng.random() < 0.2 else previous[0]
    reference_wheels = safety_oracle.safe_wheels(wheels, previous, position, yaw, points,
                                                 owner, outline, drive, params, 0.02, slack)
    _close(safe_wheels(wheels, previous, position, yaw, points, owner, radii, outline, drive,
                       params, 0.02), reference_wheels)


def test_a_retuned_controller_steers_with_its_new_settings():
    from apf_mj.nav.controller import Controller

    controller = Controller("modified", ApfParams(), _drive(), 0.2)
    before = controller._settings
    controller.retune({"eta": "2.5", "safety_margin": "0.06", "cruise_speed": "0.3"})
    after = controller._settings
    assert controller.params.eta == 2.5
    assert after.safety["safety_margin"][0] == 0.06 != before.safety["safety_margin"][0]
    assert after.heading["cruise_speed"][0] == 0.3 and after.drive is before.drive
    assert controller._apf["eta"][0] == 2.5


def _oracle_carrot(grid, values, position, goal, lookahead, radius, straightness=1.1,
                   gap_reach=0.0, hits=None):
    """escape's carrot from the NumPy walk, lines and gaps (tests/oracles/grid.py)."""
    found = grid_oracle.way(grid, values, position, lookahead)
    if found is None or not math.isfinite(found[1]):
        return None, math.inf
    way, remaining = found
    pick = min(len(way) - 1, 3)
    for band in (1, 0):
        seen = np.flatnonzero(grid_oracle.clear_line(grid, position, way, radius, band))
        if len(seen) and seen[-1] > 0:
            pick = seen[-1]
            break
    carrot = way[pick]
    hits = np.zeros((0, 2)) if hits is None else hits
    at, middle = grid_oracle.tightest_gap(grid, way, gap_reach, hits) if gap_reach > 0 \
        else (-1, None)
    if middle is not None:
        near = np.hypot(*(middle - position)) <= gap_reach
        carrot = middle if at <= pick and not near else carrot + middle - way[at]
    distance = float(np.linalg.norm(goal - position))
    if distance <= lookahead and remaining <= straightness * distance + grid.resolution:
        carrot = goal
    return list(carrot), remaining


@pytest.mark.parametrize("seed", SEEDS)
def test_escape_s_carrot_is_the_oracle_walk_and_lines(seed):
    rng = np.random.default_rng(seed)
    grid, values = mapped_grid(rng, comfort=0.4 if seed % 2 else 0.0)
    found = 0
    for _ in range(15):
        position, goal = rng.uniform(-4.2, 4.2, 2), rng.uniform(-4, 4, 2)
        escape = EscapeController("escape", ApfParams(), _drive(), 0.2)
        escape.grid, escape._navigation = grid, values
        # Planned just now, for this very map: no plan is made again.
        escape._planned_at = escape._time = 1.0
        escape._planned_version = grid.version
        carrot, remaining = escape._carrot(position, goal)
        expected = _oracle_carrot(grid, values, position, goal, escape.escape.lookahead,
                                  escape.radius, gap_reach=escape._gap_reach())
        assert (carrot is None, remaining) == (expected[0] is None, expected[1])
        if carrot is not None:  # a gap's middle: the same sums in another order
            assert carrot.tolist() == pytest.approx(expected[0], abs=1e-9)
        assert (escape._carrot_at is None) == (carrot is None)
        found += carrot is not None
    assert found > 0


def test_the_carrot_is_a_near_goal_only_where_nothing_stands_between():
    # A post between the robot and a goal 0.7 m away: the way leads round it, and so does
    # the carrot; without the post, the carrot is the goal.
    carrots = []
    for post in (True, False):
        escape = EscapeController("escape", ApfParams(), _drive(), 0.2)
        position, goal = np.array([0.0, 0.0]), np.array([0.7, 0.0])
        grid = escape._ensure_grid(position, goal)
        if post:
            grid.take_scan(position, np.zeros((0, 2)), 0.2, np.array([[0.35, 0.0]]), None, 0.4)
        escape._time = 1.0
        carrot, remaining = escape._carrot(position, goal)
        assert carrot is not None
        carrots.append((carrot.tolist(), remaining))
    (round_post, longer), (straight, direct) = carrots
    assert straight == goal.tolist() and direct <= 1.1 * 0.7 + grid.resolution
    assert longer > 1.1 * 0.7 + grid.resolution and abs(round_post[1]) > 0.2


def test_escape_s_carrot_after_a_plan_that_grew_the_map():
    # The old plan shows no way from a robot near the map's edge: the carrot plans again,
    # which grows the map (new arrays, a new origin), and looks again on the grown map.
    escape = EscapeController("escape", ApfParams(), _drive(), 0.2)
    position, goal = np.array([0.0, 0.0]), np.array([3.0, 0.0])
    grid = escape._ensure_grid(position, goal)
    wall = np.array([[1.0, y] for y in np.arange(-1.0, 1.01, 0.05)])
    grid.take_scan(position, np.zeros((0, 2)), 0.2, wall, None, 0.4)
    escape._navigation = np.full(grid.shape, np.inf)
    escape._time, escape._planned_at, escape._planned_version = 1.0, 0.5, grid.version
    before = grid.origin.copy()
    here = np.array([-4.5, 0.3])
    carrot, remaining = escape._carrot(here, goal)
    assert escape.plans == 1 and not np.array_equal(grid.origin, before)
    assert carrot is not None and math.isfinite(remaining)
    assert (carrot.tolist(), remaining) == _oracle_carrot(
        escape.grid, escape._navigation, here, goal, escape.escape.lookahead, escape.radius)


@pytest.mark.parametrize(("world", "robot", "values", "seen"), [
    ("indoor_office", "diffbot", {}, {escape_step.TICK_DONE, escape_step.TICK_MAPPED}),
    ("u_trap", "jackal", {}, {escape_step.TICK_DONE, escape_step.TICK_MAPPED}),
    # The grid grows under the robot: the call leaves the scan to NumPy.
    ("indoor_apartment", "diffbot", {}, {escape_step.TICK_GROW}),
    # Impatient recoveries: the robot backs out, turns, and follows its plan again. (Within
    # 1 s of the start nothing behind the Jackal's fan has been seen, so each recovery there
    # turns to look rather than back; a 2 s window lets it get under way first. With unknown
    # space dearer than the open, the default, it never stalls there: here it is as the open.)
    ("narrow_gap", "jackal", {"recover_window": 2.0, "recover_motion": 0.4,
                              "unknown_weight": 0.0}, {"recover"}),
    # Plans that show no way: the call finds no carrot, and Python plans again or forgets.
    ("u_trap", "jackal", {}, {"no way"}),
])
def test_an_escape_run_follows_its_plan_in_one_call_and_leaves_it_where_it_must(
        world, robot, values, seen, monkeypatch):
    # The update in one call where it follows its plan; the grid's growth, plans that show
    # no way and recoveries taken in Python, each seen.
    class Commands:
        def __init__(self, controller: EscapeController) -> None:
            self.seen: list[tuple] = []
            self.controller = controller

        def on_start(self, *args) -> None:
            pass

        def on_step(self, info) -> None:
            command = info.command
            self.seen.append((command.mode, tuple(command.wheels), tuple(command.twist),
                              command.field.attractive.tolist(), command.obstacles.tolist()))
            if "no way" not in seen:
                return
            controller, k = self.controller, len(self.seen)
            if k in (300, 600) and controller._navigation is not None:  # the plan goes blind
                blind = np.full(controller._navigation.shape, np.inf)
                blind.flags.writeable = False
                controller._navigation = blind
            if k == 450:  # and for a while every plan finds no way
                escape_plan.march = lambda grid, *_: np.full(grid.shape, np.inf)
            if k == 500:
                escape_plan.march = marching

        def on_end(self, outcome) -> None:
            self.outcome = outcome

    marching = escape_plan.march
    monkeypatch.setattr(escape_plan, "march", marching)  # put back after the run in any case
    answers: list[int | str] = []
    jit.compile_all()  # the kernel itself, not its stand-in that compiles them
    tick = escape_step.escape_tick
    plan_at = list(inspect.signature(tick.py_func).parameters).index("values")

    def counted(*args):
        answer = tick(*args)
        answers.append(int(answer[0]))
        if np.isinf(args[plan_at]).all() and answer[0] == escape_step.TICK_MAPPED:
            answers.append("no way")  # the plan it was given showed none
        return answer

    runs = []
    monkeypatch.setattr(escape_step, "_bound_tick", [counted])  # what escape_step.tick calls
    scenario = load_scenario(builtin_worlds()[world], robot_path(robot))
    controller = controller_for(scenario.robot, "escape", Settings().with_values(values))
    probe = Commands(controller)
    outcome = run(scenario, controller, RunConfig(time_limit=25), [probe])
    runs.append((outcome.status, outcome.iterations, outcome.path_length, probe.seen,
                 controller.plans))
    # Most updates that follow the plan in one call.
    assert answers.count(escape_step.TICK_DONE) > 0.75 * outcome.iterations
    assert {"escape"} <= {mode for mode, *_ in runs[0][3]}
    assert seen <= set(answers) | {mode for mode, *_ in runs[0][3]}


