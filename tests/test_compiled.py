"""The compiled kernels agree with their NumPy references, case by case and over whole runs."""

from __future__ import annotations

import inspect
import math

import mujoco
import numpy as np
import pytest

from apf_mj.model.resources import builtin_worlds, default_robot, robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav import compiled, jit
from apf_mj.nav import safety as safety_module
from apf_mj.nav.controller import steer
from apf_mj.nav.drive import DiffDrive, HeadingParams, limit_wheels
from apf_mj.nav.escape import EscapeController
from apf_mj.nav.fields import ApfParams, classic_forces, modified_forces
from apf_mj.nav.mapping import OccupancyGrid
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.nav.perception import (
    GroupingParams,
    Outline,
    group_scans,
    grow,
    hit_points,
    nearest_per_scan_group,
)
from apf_mj.nav.safety import SafetyParams
from apf_mj.nav.stacking import stack
from apf_mj.sim.loop import RunConfig, run
from apf_mj.sim.sensing import RangefinderPerception

SEEDS = range(40)
OUTLINES = [Outline.circle(0.2), Outline(0.3, 0.2, True)]


def _both(function, *args):
    """``function(*args)`` compiled and as NumPy, both."""
    assert compiled.enabled()
    fast = function(*args)
    with compiled.numpy_only():
        reference = function(*args)
    return fast, reference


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
def test_grouping_and_nearest_points_are_the_references(seed, n, free):
    rng = np.random.default_rng(seed)
    ranges, points = _scans(rng, 3, n, free)
    params = GroupingParams(gap_factor=rng.uniform(0.5, 4.0), min_gap=rng.uniform(0.01, 0.4))
    for circular in (True, False):
        labels, reference = _both(group_scans, ranges, points, 2 * math.pi / max(n, 1),
                                  circular, params)
        np.testing.assert_array_equal(labels, reference)
        assert labels.dtype == reference.dtype
        for got, want in zip(*_both(nearest_per_scan_group, ranges, labels), strict=True):
            np.testing.assert_array_equal(got, want)


def test_a_wall_seen_all_round_is_one_obstacle_either_way():
    n = 36
    ranges = np.full((1, n), 2.0)
    bearings = np.arange(n) * 2 * math.pi / n
    points = (2.0 * np.c_[np.cos(bearings), np.sin(bearings)])[None]
    labels, reference = _both(group_scans, ranges, points, 2 * math.pi / n, True,
                              GroupingParams())
    np.testing.assert_array_equal(labels, reference)
    assert set(labels[0]) == {0}


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("outline", OUTLINES)
@pytest.mark.parametrize("m", [0, 1, 13])
def test_growing_is_the_reference(seed, outline, m):
    rng = np.random.default_rng(seed)
    points = rng.normal(0, 1.0, (m, 2))
    position = rng.normal(0, 1.0, 2)
    if m:
        points[0] = position  # a point on the centre stays there
    yaw = rng.uniform(-4, 4)
    _close(*_both(grow, points, position, yaw, outline))
    # One robot per point, as a batch grows them.
    _close(*_both(grow, points, rng.normal(0, 1.0, (m, 2)), rng.uniform(-4, 4, m), outline))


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


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(("runs", "per_run"), [(1, 0), (1, 1), (1, 12), (4, 6)])
@pytest.mark.parametrize("kernel", [classic_forces, modified_forces])
@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # n < 1 at the goal: NaN in both
def test_fields_are_the_references(seed, runs, per_run, kernel):
    case = _field_case(np.random.default_rng(seed), runs, per_run)
    fast, reference = _both(kernel, *case)
    _close(fast.attractive, reference.attractive)
    _close(fast.repulsive, reference.repulsive)


def test_a_robot_on_its_goal_feels_no_pull_either_way():
    q = np.zeros((1, 2))
    points, owner = np.array([[0.3, 0.0]]), np.zeros(1, dtype=np.intp)
    for kernel in (classic_forces, modified_forces):
        fast, reference = _both(kernel, q, q, points, owner, stack([ApfParams()]))
        assert np.all(fast.attractive == 0.0)
        _close(fast.repulsive, reference.repulsive)


def _drive() -> DiffDrive:
    return DiffDrive(wheel_radius=0.05, track_width=0.3, max_wheel_speed=12.0,
                     max_wheel_accel=40.0)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("outline", OUTLINES)
@pytest.mark.parametrize(("runs", "per_run"), [(1, 0), (1, 1), (1, 20), (3, 8)])
@pytest.mark.parametrize("safety", [False, True])
def test_steering_is_the_reference(seed, outline, runs, per_run, safety):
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
    extra = (grown, owner, stack([SafetyParams()] * runs)) if safety else ()
    fast, reference = _both(steer, force, position, yaw, goal, grown, owner, heading, drive,
                            outline, previous, 0.02, *extra)
    for a, b in zip(fast, reference, strict=True):
        _close(a, b)


@pytest.mark.parametrize("seed", SEEDS)
def test_wheel_limits_are_the_reference(seed):
    rng = np.random.default_rng(seed)
    wanted, previous = rng.normal(0, 15, (5, 2)), rng.normal(0, 10, (5, 2))
    _close(*_both(limit_wheels, wanted, previous, 0.02, stack([_drive()] * 5)))


def test_a_scan_read_from_mujoco_is_the_reference():
    scenario = load_scenario(builtin_worlds()["clutter"], default_robot())
    perception = RangefinderPerception(scenario.robot)
    data = scenario.make_data()
    mujoco.mj_forward(scenario.model, data)
    fast, reference = _both(perception.sense, data)
    assert np.isfinite(fast.ranges).any() and not np.isfinite(fast.ranges).all()
    for a, b in zip(fast, reference, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("world", "robot", "method"), [
    ("clutter", "diffbot", "modified"), ("gnron", "diffbot", "classic"),
    ("clutter", "jackal", "modified"), ("indoor_office", "diffbot", "escape")])
def test_a_run_ends_the_same_way(world, robot, method):
    def once():
        scenario = load_scenario(builtin_worlds()[world], robot_path(robot))
        return run(scenario, controller_for(scenario.robot, method), RunConfig(time_limit=15))

    fast, reference = _both(once)
    assert fast.status == reference.status
    assert fast.iterations == reference.iterations
    assert fast.path_length == pytest.approx(reference.path_length, rel=1e-6)


@pytest.mark.parametrize("seed", range(200))
@pytest.mark.parametrize("outline", OUTLINES)
def test_the_safety_layer_is_the_reference(seed, outline):
    rng = np.random.default_rng(seed)
    runs = int(rng.integers(1, 4))
    v = rng.uniform(-0.6, 0.8, runs) * (rng.random(runs) < 0.9)
    omega = rng.uniform(-2.5, 2.5, runs) * (rng.random(runs) < 0.8)
    position, yaw = rng.normal(0, 1, (runs, 2)), rng.uniform(-4, 4, runs)
    owner = np.sort(rng.integers(0, runs, int(rng.integers(0, 40)))).astype(np.intp)
    # Points around each robot, some within its margin, some touching its outline.
    points = position[owner] + rng.uniform(-0.7, 0.7, (len(owner), 2))
    params = stack([SafetyParams(safety=int(rng.random() < 0.9)) for _ in range(runs)])
    drive = stack([_drive()] * runs)
    # Half the time the points are discs (remembered points of the map).
    slack = rng.uniform(0.0, 0.08, len(owner)) if seed % 2 else None
    fast = compiled.safe_twists_of(v, omega, position, yaw, points, owner, outline, drive,
                                   params, 0.02, safety_module.SAMPLES, slack)
    with compiled.numpy_only():
        reference = safety_module.safe_twists(v, omega, position, yaw, points, owner, outline,
                                              drive, params, 0.02, slack)
    for a, b in zip(fast, reference, strict=True):
        _close(a, b)
    # The final check of a wheel command: its own motion, else braking along the last one.
    wheels, previous = rng.normal(0, 8, (runs, 2)), rng.normal(0, 8, (runs, 2))
    previous[0] = 0.0 if rng.random() < 0.2 else previous[0]
    with compiled.numpy_only():
        reference_wheels = safety_module.safe_wheels(wheels, previous, position, yaw, points,
                                                     owner, outline, drive, params, 0.02, slack)
    _close(compiled.safe_wheels_of(wheels, previous, position, yaw, points, owner, outline,
                                   drive, params, 0.02, safety_module.SAMPLES, slack),
           reference_wheels)


def _mapped_grid(rng: np.random.Generator, comfort: float = 0.4):
    """A grid with random walls and posts seen, and its navigation function to a free goal."""
    grid = OccupancyGrid(0.1, 0.25, np.array([-4.0, -4.0]), np.array([4.0, 4.0]), comfort)
    walls = []
    for _ in range(rng.integers(2, 6)):
        start = rng.uniform(-4, 4, 2)
        end = start + rng.normal(0, 2.5, 2)
        walls.append(start + np.linspace(0, 1, 60)[:, None] * (end - start))
    grid.mark(np.concatenate(walls + [rng.uniform(-4, 4, (rng.integers(0, 30), 2))]))
    free = np.flatnonzero(~grid.blocked.ravel())
    goal = grid.centre(np.unravel_index(rng.choice(free), grid.shape))
    return grid, np.ma.filled(grid.navigation(goal), np.inf)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("method", ["classic", "modified"])
@pytest.mark.parametrize("outline", OUTLINES)
def test_a_fused_field_update_is_the_kernels_one_by_one(seed, method, outline):
    # The whole update of a plain field controller in one compiled call gives what the
    # kernels called one at a time give, bit for bit, update after update.
    from apf_mj.nav.controller import Controller
    from apf_mj.nav.perception import Percept

    rng = np.random.default_rng(seed)
    params = ApfParams(eta=float(rng.uniform(0.5, 3.0)), rho0=float(rng.uniform(0.5, 2.0)))
    safety = SafetyParams(safety=int(rng.integers(0, 2)))
    fused, single = (Controller(method, params, _drive(), 0.2, outline=outline, safety=safety)
                     for _ in range(2))
    assert fused._fused is not None
    single._fused = None  # the kernels one by one
    position, yaw, goal = rng.normal(0, 1, 2), float(rng.uniform(-4, 4)), rng.normal(0, 3, 2)
    moving = 0
    for _ in range(30):
        hits = position + rng.normal(0, 1.2, (36, 2))
        hits[rng.random(36) < 0.3] = np.nan
        percept = Percept(hits[np.isfinite(hits[:, 0])][::3], np.zeros(0), np.zeros(0, int),
                          hits)
        a = fused.update(position, yaw, goal, percept, 0.02)
        b = single.update(position, yaw, goal, percept, 0.02)
        np.testing.assert_array_equal(a.field.attractive, b.field.attractive)
        np.testing.assert_array_equal(a.field.repulsive, b.field.repulsive)
        assert a.twist == b.twist and a.wheels == b.wheels and a.mode == b.mode
        np.testing.assert_array_equal(a.obstacles, b.obstacles)
        position = position + 0.02 * np.array([math.cos(yaw), math.sin(yaw)]) * a.twist.v
        yaw += 0.02 * a.twist.omega
        moving += a.wheels != (0.0, 0.0)
    assert moving > 5  # the robot went somewhere


def test_a_retuned_field_controller_is_fused_with_its_new_settings():
    from apf_mj.nav.controller import Controller

    controller = Controller("modified", ApfParams(), _drive(), 0.2)
    before = controller._packed.copy()
    controller.retune({"eta": "2.5", "safety_margin": "0.06"})
    changed = [name for name, a, b in zip(compiled._PACKED, before, controller._packed,
                                          strict=True) if a != b]
    assert changed == ["eta", "safety_margin"]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("outline", OUTLINES)
def test_steering_in_one_call_is_steer_kernel_by_kernel(seed, outline):
    # What Controller.update steers with, in one compiled call, against steer(), which calls
    # the twist, safety layer and wheel kernels one by one: the same numbers, bit for bit.
    from apf_mj.nav.drive import HeadingParams as Heading

    rng = np.random.default_rng(seed)
    heading, drive = Heading().capped(_drive().max_speed), _drive()
    safety = SafetyParams(safety=int(rng.integers(0, 2)))
    packed = compiled.pack_field_settings(ApfParams(), heading, drive, safety, outline)
    position, goal = rng.normal(0, 1, (1, 2)), rng.normal(0, 3, (1, 2))
    yaw, force = rng.uniform(-4, 4, 1), rng.normal(0, 2, (1, 2))
    grown = position + rng.normal(0, 1.0, (int(rng.integers(0, 8)), 2))
    known = position + rng.normal(0, 0.8, (int(rng.integers(0, 30)), 2))
    slack = np.where(rng.random(len(known)) < 0.3, 0.05, 0.0)
    previous = rng.normal(0, 5, (1, 2))
    one = compiled.steer_update(packed, force, position, yaw, goal, grown, known, slack,
                                previous, 0.02, safety_module.SAMPLES)
    by_kernel = steer(force, position, yaw, goal, grown, np.zeros(len(grown), dtype=np.intp),
                      stack([heading]), stack([drive]), outline, previous, 0.02, known,
                      np.zeros(len(known), dtype=np.intp), stack([safety]), slack)
    for a, b in zip(one, by_kernel, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("seed", SEEDS)
def test_escape_s_carrot_in_one_call_is_the_walk_and_lines_one_by_one(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    grid, values = _mapped_grid(rng, comfort=0.4 if seed % 2 else 0.0)
    found = 0
    for _ in range(15):
        position, goal = rng.uniform(-4.2, 4.2, 2), rng.uniform(-4, 4, 2)
        answers = []
        for fuse in (True, False):
            monkeypatch.setattr(EscapeController, "fuse", fuse)
            escape = EscapeController("escape", ApfParams(), _drive(), 0.2)
            escape.grid, escape._navigation = grid, values
            # Planned just now, for this very map: no plan is made again.
            escape._planned_at = escape._time = 1.0
            escape._planned_version = grid.version
            carrot, remaining = escape._carrot(position, goal)
            answers.append((None if carrot is None else carrot.tolist(), remaining,
                            None if escape._carrot_at is None else escape._carrot_at.tolist()))
        assert answers[0] == answers[1]
        found += answers[0][0] is not None
    assert found > 0


@pytest.mark.parametrize(("world", "robot", "values", "seen"), [
    ("indoor_office", "diffbot", {}, {compiled.TICK_DONE, compiled.TICK_MAPPED}),
    ("u_trap", "jackal", {}, {compiled.TICK_DONE, compiled.TICK_MAPPED}),
    # The grid grows under the robot: the call leaves the scan to NumPy.
    ("indoor_apartment", "diffbot", {}, {compiled.TICK_GROW}),
    # Impatient recoveries: the robot backs out, turns, and follows its plan again.
    ("narrow_gap", "jackal", {"recover_window": 1.0, "recover_motion": 0.4}, {"recover"}),
    # Plans that show no way: the call finds no carrot, and Python plans again or forgets.
    ("u_trap", "jackal", {}, {"no way"}),
])
def test_an_escape_run_is_the_same_with_its_update_fused(world, robot, values, seen,
                                                         monkeypatch):
    # Every command of the run, bit for bit, and its end: the update in one call where it
    # follows its plan, else the fused carrot and steering, against the kernels called one by
    # one.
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
                controller._march = lambda grid, *_: np.full(grid.shape, np.inf)
            if k == 500:
                del controller._march

        def on_end(self, outcome) -> None:
            self.outcome = outcome

    answers: list[int | str] = []
    jit.compile_all()  # the kernel itself, not its stand-in that compiles them
    tick = compiled.escape_tick
    plan_at = list(inspect.signature(tick.py_func).parameters).index("values")

    def counted(*args):
        answer = tick(*args)
        answers.append(int(answer[0]))
        if np.isinf(args[plan_at]).all() and answer[0] == compiled.TICK_MAPPED:
            answers.append("no way")  # the plan it was given showed none
        return answer

    runs = []
    for fuse in (True, False):
        monkeypatch.setattr(EscapeController, "fuse", fuse)
        monkeypatch.setattr(compiled, "escape_tick", counted)
        scenario = load_scenario(builtin_worlds()[world], robot_path(robot))
        controller = controller_for(scenario.robot, "escape", Settings().with_values(values))
        probe = Commands(controller)
        outcome = run(scenario, controller, RunConfig(time_limit=25), [probe])
        runs.append((outcome.status, outcome.iterations, outcome.path_length, probe.seen,
                     controller.plans))
        if fuse:  # most updates in one call; none of them without fusing
            assert answers.count(compiled.TICK_DONE) > 0.75 * outcome.iterations
            fused_answers = len(answers)
    assert len(answers) == fused_answers
    assert runs[0] == runs[1]
    assert {"escape"} <= {mode for mode, *_ in runs[0][3]}
    assert seen <= set(answers) | {mode for mode, *_ in runs[0][3]}


def test_escape_s_carrot_after_a_plan_that_grew_the_map_is_the_reference(monkeypatch):
    # The old plan shows no way from a robot near the map's edge: the carrot plans again,
    # which grows the map (new arrays, a new origin), and looks again on the grown map.
    answers = []
    for fuse in (False, True):
        monkeypatch.setattr(EscapeController, "fuse", fuse)
        escape = EscapeController("escape", ApfParams(), _drive(), 0.2)
        position, goal = np.array([0.0, 0.0]), np.array([3.0, 0.0])
        grid = escape._ensure_grid(position, goal)
        wall = np.array([[1.0, y] for y in np.arange(-1.0, 1.01, 0.05)])
        grid.take_scan(position, np.zeros((0, 2)), 0.2, wall, None, 0.4)
        escape._navigation = np.full(grid.shape, np.inf)
        escape._time, escape._planned_at, escape._planned_version = 1.0, 0.5, grid.version
        before = grid.origin.copy()
        carrot, remaining = escape._carrot(np.array([-4.5, 0.3]), goal)
        assert escape.plans == 1 and not np.array_equal(grid.origin, before)
        answers.append((carrot.tolist(), remaining))
    assert answers[0] == answers[1]
