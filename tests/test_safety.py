"""The safety layer: the robot stops short of what it senses, whatever its method commands."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from apf_mj.errors import ParameterError
from apf_mj.model.resources import default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.controller import Controller
from apf_mj.nav.drive import DiffDrive, HeadingParams
from apf_mj.nav.fields import ApfParams, Field
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.nav.perception import Outline
from apf_mj.nav.safety import SafetyParams
from apf_mj.nav.safety import safe_twists as twists_kernel
from apf_mj.nav.safety import safe_wheels as wheels_kernel
from apf_mj.nav.stacking import stack, stack_one
from apf_mj.nav.wall_fill import FILL, wall_points
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run


def safe_twists(v, omega, position, yaw, points, owner, outline, drive, params, dt, slack=None):
    """The safety layer's twist kernel with its points' radii last, 0 if not given."""
    radii = np.zeros(len(points)) if slack is None else np.asarray(slack, dtype=float)
    return twists_kernel(np.asarray(v, dtype=float), np.asarray(omega, dtype=float),
                         np.asarray(position, dtype=float), np.asarray(yaw, dtype=float),
                         np.asarray(points, dtype=float).reshape(-1, 2), owner, radii, outline,
                         drive, params, dt)


def safe_wheels(wheels, previous, position, yaw, points, owner, outline, drive, params, dt,
                slack=None):
    """The safety layer's wheel kernel with its points' radii last, 0 if not given."""
    radii = np.zeros(len(points)) if slack is None else np.asarray(slack, dtype=float)
    return wheels_kernel(wheels, previous, position, yaw,
                         np.asarray(points, dtype=float).reshape(-1, 2), owner, radii, outline,
                         drive, params, dt)


DRIVE = DiffDrive(0.05, 0.31, 20.0, 40.0)
CIRCLE = Outline.circle(0.2)
BOX = Outline(0.25, 0.2, True)
DT = 0.02


def _safe(v, omega, points, outline=CIRCLE, params=None, position=(0.0, 0.0), yaw=0.0,
          slack=None):
    params = params or SafetyParams()
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    sv, so = safe_twists(np.array([v], float), np.array([omega], float),
                         np.array([position], float), np.array([yaw], float), points,
                         np.zeros(len(points), dtype=np.intp), outline, stack_one(DRIVE),
                         stack_one(params), DT, slack)
    return float(sv[0]), float(so[0])


def _stopping_distance(v):
    params = SafetyParams()
    decel = params.safety_brake * DRIVE.max_wheel_accel * DRIVE.wheel_radius
    return v * DT + v * v / (2 * decel)


def test_nothing_near_leaves_the_command_alone():
    assert _safe(1.0, 0.5, [[5.0, 0.0], [0.0, -4.0]]) == (1.0, 0.5)
    assert _safe(1.0, 0.5, np.zeros((0, 2))) == (1.0, 0.5)


def test_speed_toward_a_point_is_what_can_stop_short_of_it():
    for gap in (0.05, 0.1, 0.2, 0.4):
        v, omega = _safe(1.0, 0.0, [[0.2 + gap, 0.0]])
        assert 0.0 <= v < 1.0 and omega == 0.0
        # The scaled command's stopping motion fits in the gap, less the margin ...
        assert _stopping_distance(v) <= gap - SafetyParams().safety_margin + 0.01
    # ... and the nearer the point, the slower.
    speeds = [_safe(1.0, 0.0, [[0.2 + gap, 0.0]])[0] for gap in (0.05, 0.1, 0.2, 0.4)]
    assert speeds == sorted(speeds) and speeds[0] == 0.0


def test_backing_away_and_passing_by_are_free():
    wall_ahead = [[0.25, y] for y in np.linspace(-1, 1, 21)]
    assert _safe(-0.5, 0.0, wall_ahead) == (-0.5, 0.0)
    wall_beside = [[x, 0.23] for x in np.linspace(-2, 2, 41)]
    assert _safe(0.8, 0.0, wall_beside) == (0.8, 0.0)  # parallel, the gap does not shrink


def test_a_blocked_circle_turns_in_place():
    v, omega = _safe(0.8, 1.5, [[0.22, 0.0]])
    assert v == 0.0 and omega == pytest.approx(1.5)


def test_a_rectangle_does_not_swing_its_corner_into_a_wall():
    # A wall just off the box's front-left corner: turning left swings the corner into it.
    wall = [[x, 0.26] for x in np.linspace(-1, 1, 41)]
    v, omega = _safe(0.0, 2.0, wall, outline=BOX)
    assert omega < 2.0
    assert _safe(0.0, 2.0, wall, outline=CIRCLE) == (0.0, 2.0)


def test_a_point_with_slack_is_kept_off_as_a_disc():
    # 0.1 m ahead of the circle: a point lets it creep on, a disc of 0.08 m around it does not.
    point = [[0.3, 0.0]]
    assert _safe(0.3, 0.0, point)[0] > 0.0
    assert _safe(0.3, 0.0, point, slack=np.array([0.08]))[0] == 0.0
    assert _safe(0.3, 0.0, point, slack=np.array([0.0])) == _safe(0.3, 0.0, point)
    # Backing away from the disc stays free.
    assert _safe(-0.3, 0.0, point, slack=np.array([0.08])) == (-0.3, 0.0)


def test_a_wedged_rectangle_creeps_on_until_it_can_turn():
    # A post just off the box's rear-left corner: turning right swings the corner into it,
    # ahead is open, so the layer offers a straight creep instead of standing still.
    post = [[-0.27, 0.23]]
    v, omega = _safe(0.0, -2.0, post, outline=BOX)
    assert omega == 0.0 and v == pytest.approx(SafetyParams().safety_creep)
    # Without the creep it can only crawl round, a fraction of the turn it wants.
    v, omega = _safe(0.0, -2.0, post, outline=BOX, params=SafetyParams(safety_creep=0.0))
    assert v == 0.0 and -2.0 * SafetyParams().safety_crawl < omega <= 0.0
    # Where ahead is shut too, it stands.
    shut = [*post, [0.27, 0.0]]
    assert _safe(0.0, -2.0, shut, outline=BOX) == (0.0, 0.0)


def test_the_layer_can_be_switched_off_and_checks_its_settings():
    assert _safe(1.0, 0.0, [[0.21, 0.0]], params=SafetyParams(safety=0)) == (1.0, 0.0)
    with pytest.raises(ParameterError, match="safety must be 0 or 1"):
        SafetyParams(safety=2)
    with pytest.raises(ParameterError, match="safety_brake"):
        SafetyParams(safety_brake=1.5)


def test_many_runs_at_once_are_each_run_alone():
    rng = np.random.default_rng(1)
    runs = 6
    v, omega = rng.uniform(-1, 1, runs), rng.uniform(-2, 2, runs)
    position, yaw = rng.uniform(-1, 1, (runs, 2)), rng.uniform(-3, 3, runs)
    points = rng.uniform(-1.5, 1.5, (60, 2))
    owner = rng.integers(0, runs, 60)
    params = [SafetyParams(safety_margin=m) for m in rng.uniform(0.02, 0.08, runs)]
    bv, bo = safe_twists(v, omega, position, yaw, points, owner, BOX,
                         stack([DRIVE] * runs), stack(params), DT)
    for j in range(runs):
        alone = _safe(v[j], omega[j], points[owner == j], BOX, params[j], position[j], yaw[j])
        assert (bv[j], bo[j]) == alone


@dataclass
class Reckless(Controller):
    """Drives at full speed straight at its goal and ignores every obstacle."""

    def update(self, position, yaw, goal, percept, dt):
        return self._steer(Field(goal - position, np.zeros(2)), "field", np.zeros((0, 2)),
                           position, yaw, goal, percept, dt)


def _reckless_run(world, safety: int):
    scenario = load_scenario(world, default_robot())
    robot = scenario.robot
    heading = HeadingParams(cruise_speed=robot.drive.max_speed, approach_gain=10.0)
    controller = Reckless("modified", ApfParams(), robot.drive, robot.radius, heading,
                          robot.outline, SafetyParams(safety=safety))
    return run(scenario, controller, RunConfig(time_limit=6.0))


@pytest.mark.parametrize("body, goal", [
    ('<geom name="wall" type="box" pos="2.5 0 0.25" size="0.1 2 0.25"/>', "4 0 0"),
    ('<geom name="left" type="box" pos="2.5 1 0.25" size="0.1 1.5 0.25" euler="0 0 0.785"/>'
     '<geom name="right" type="box" pos="2.5 -1 0.25" size="0.1 1.5 0.25" euler="0 0 -0.785"/>',
     "4 0 0"),
], ids=["wall", "corner"])
def test_full_speed_at_a_wall_or_into_a_corner_stops_without_contact(write_world, body, goal):
    world = write_world(body, goal=f'<site name="goal" pos="{goal}"/>')
    unsafe = _reckless_run(world, safety=0)
    assert unsafe.status == "collision"  # the test drives into the wall unless stopped
    outcome = _reckless_run(world, safety=1)
    assert outcome.status in ("timeout", "stuck")
    assert outcome.min_clearance > 0.0
    assert outcome.path_length > 1.0  # it got there at speed, and then stopped


@pytest.mark.parametrize("method", ["classic", "modified", "escape"])
def test_every_method_runs_under_the_layer(method):
    scenario = load_scenario(default_robot().parent.parent / "worlds" / "u_trap.xml",
                             default_robot())
    controller = controller_for(scenario.robot, method, Settings())
    assert controller.safety == SafetyParams()


def test_the_wheel_check_brakes_along_the_arc_when_the_limited_command_is_not_free():
    previous = np.array([[16.0, 16.0]])  # 0.8 m/s straight ahead
    wall = np.array([[0.3, y] for y in np.linspace(-1, 1, 41)])
    owner = np.zeros(len(wall), dtype=np.intp)
    # A command bending left, which the wheel limits leave fast: not free; brake straight.
    wheels = safe_wheels(np.array([[15.2, 16.8]]), previous, np.zeros((1, 2)), np.zeros(1),
                         wall, owner, CIRCLE, stack_one(DRIVE), stack_one(SafetyParams()), DT)
    step = DRIVE.max_wheel_accel * DT
    np.testing.assert_allclose(wheels, [[16.0 - step, 16.0 - step]])
    # With the wall far away the command stands.
    far = wall + [5.0, 0.0]
    kept = safe_wheels(np.array([[15.2, 16.8]]), previous, np.zeros((1, 2)), np.zeros(1), far,
                       owner, CIRCLE, stack_one(DRIVE), stack_one(SafetyParams()), DT)
    np.testing.assert_allclose(kept, [[15.2, 16.8]])


def _deepest_corner(v, omega, yaw, wall_y, params):
    """How far past ``y = wall_y`` [m] any corner of BOX goes on its stopping motion [m]."""
    decel = params.safety_brake * DRIVE.max_wheel_accel * DRIVE.wheel_radius
    spin_decel = decel / (0.5 * DRIVE.track_width)
    lasting = DT + 0.5 * max(abs(v) / decel, abs(omega) / spin_decel)
    corners = np.array([[sx * BOX.half_length, sy * BOX.half_width]
                        for sx in (-1, 1) for sy in (-1, 1)])
    deepest = -np.inf
    for u in np.linspace(0.0, 1.0, 401):  # far finer than the layer's poses
        s, th = v * lasting * u, omega * lasting * u
        if abs(th) < 1e-9:
            dx, dy = s, 0.0
        else:
            dx, dy = s * np.sin(th) / th, s * (1 - np.cos(th)) / th
        heading = yaw + th
        cy = dx * np.sin(yaw) + dy * np.cos(yaw)
        world_y = cy + corners[:, 0] * np.sin(heading) + corners[:, 1] * np.cos(heading)
        deepest = max(deepest, float(world_y.max()) - wall_y)
    return deepest


@pytest.mark.parametrize("spacing", [0.1, 0.2])
def test_a_rectangles_corner_does_not_slip_between_two_hits_on_a_wall(spacing):
    # A wall seen as ray hits ``spacing`` apart, the box driving at it corner first. The
    # corner kept the floor from every hit could still reach between two of them; with the
    # points between the hits it stays near the floor off the straight line between them,
    # wherever the hits fall.
    params = SafetyParams()
    yaw = np.pi / 4  # the front-left corner points straight at the wall
    top = BOX.half_length * np.sin(yaw) + BOX.half_width * np.cos(yaw)
    wall_y = top + 0.15
    worst_bare, worst = -np.inf, -np.inf
    for phase in np.linspace(0.0, spacing, 11, endpoint=False):
        xs = np.arange(-1.0, 1.5, spacing) + phase
        hits = np.column_stack([xs, np.full(len(xs), wall_y)])
        hits = np.insert(hits, 3, np.nan, axis=0)  # a ray that hit nothing, far from here
        for v, omega in ((0.8, 0.0), (0.6, 1.0), (0.6, -1.0)):
            bare = _safe(v, omega, hits[np.isfinite(hits[:, 0])], outline=BOX, params=params,
                         yaw=yaw)
            worst_bare = max(worst_bare, _deepest_corner(*bare, yaw, wall_y, params))
            kept = _safe(v, omega, wall_points(hits, BOX), outline=BOX, params=params, yaw=yaw)
            worst = max(worst, _deepest_corner(*kept, yaw, wall_y, params))
    assert worst_bare > -params.safety_floor  # hits alone let the corner in that close
    floor = params.safety_floor
    assert worst <= -np.sqrt(floor**2 - FILL**2 / 4) + 1e-3


def test_wall_points_fill_only_between_neighbouring_hits_on_one_surface():
    hits = np.array([[1.0, 0.0], [1.0, 0.1], [np.nan, np.nan], [1.0, 0.5], [1.0, 1.5]])
    points = wall_points(hits, BOX)
    finite = hits[np.isfinite(hits[:, 0])]
    np.testing.assert_array_equal(points[:4], finite)  # the hits first, in order
    filled = points[4:]  # then the line between the first two only, FILL apart at most
    assert len(filled) == int(np.ceil(0.1 / FILL)) - 1
    np.testing.assert_allclose(filled[:, 0], 1.0)
    steps = np.diff(np.concatenate([[0.0], filled[:, 1], [0.1]]))
    assert np.all(steps <= FILL + 1e-12) and np.all(steps > 0)
    # A circle's side is round: its hits are the points.
    np.testing.assert_array_equal(wall_points(hits, CIRCLE), finite)


@pytest.mark.parametrize("method", ["classic", "escape"])
def test_a_rectangles_controller_shows_the_layer_the_filled_wall(write_world, method):
    # What every method shows the layer: for the Jackal, the line between two hits of a wall.
    from apf_mj.model.resources import shipped_robots
    from apf_mj.nav.perception import Percept

    scenario = load_scenario(write_world(), shipped_robots()["jackal"])
    controller = controller_for(scenario.robot, method, Settings())
    hits = np.column_stack([np.full(9, 1.0), np.linspace(-0.4, 0.4, 9)])
    hits[4] = np.nan
    percept = Percept(np.zeros((0, 2)), np.zeros(9), np.zeros(9, int), hits)
    points, _ = controller._known(np.zeros(2), 0.0, percept)
    np.testing.assert_array_equal(points, wall_points(hits, controller.outline))
    assert len(points) > 8


def test_with_noisy_readings_one_near_reading_does_not_open_the_way_for_others():
    # A rectangle 0.03 m from a wall ahead. Two readings lie inside its outline (noise, or a
    # disc of slack over it): one far from the wall, one of the wall's own surface. Neither
    # counts as the nearest of the wall's surface, exact or with a band: with a band every
    # reading may come no nearer than the nearest and the band, or than itself; exact, no
    # nearer than the nearest reading outside the outline. So the wall stays where the margin
    # keeps it. (Exact, the reading inside once let the wall come to the outline.)
    wall = [[0.25 + 0.03, y] for y in np.linspace(-0.1, 0.1, 11)]
    stray = [[0.0, 0.1], [0.24, 0.0]]
    exact = _safe(0.3, 0.0, wall + stray, outline=BOX)
    banded = _safe(0.3, 0.0, wall + stray, outline=BOX, params=SafetyParams(safety_band=0.05))
    assert exact[0] == 0.0
    assert banded[0] == 0.0
    assert _safe(0.3, 0.0, wall + stray[:1], outline=BOX)[0] == 0.0
    # Away from the wall is free either way, and with no stray reading the band changes
    # nothing for a robot kept off the wall by the margin.
    assert _safe(-0.3, 0.0, wall + stray, outline=BOX,
                 params=SafetyParams(safety_band=0.05)) == (-0.3, 0.0)
    far = [[0.25 + 0.5, y] for y in np.linspace(-0.2, 0.2, 21)]
    assert _safe(0.3, 0.0, far, outline=BOX, params=SafetyParams(safety_band=0.05)) == \
        _safe(0.3, 0.0, far, outline=BOX)


def test_a_disc_over_the_outline_behind_lets_no_wall_ahead_come_nearer():
    # The Jackal in people_rooms_0020: a mover's predicted disc overlapped its back while a
    # wall's end lay 0.03 m ahead of its front corner. The nearest point of all set how near
    # anything might come, so it drove the corner into the wall. Now only the nearest of the
    # wall's own points does: the wall ahead stays where the margin keeps it.
    wall = [[0.25 + 0.03, y] for y in np.linspace(-0.2, 0.2, 21)]
    for radius in (0.64, 0.66):  # 0.01 m off the back, and 0.01 m over it
        slack = np.concatenate((np.zeros(len(wall)), [radius]))
        assert _safe(0.3, 0.0, wall + [[-0.9, 0.0]], outline=BOX, slack=slack)[0] == 0.0
        # The disc alone stops nothing ahead.
        assert _safe(0.3, 0.0, [[-0.9, 0.0]], outline=BOX, slack=[radius]) == (0.3, 0.0)


def test_a_rectangle_still_slides_along_a_wall_within_the_margin():
    # Driving along a wall 0.03 m to its side, the wall's points ahead come as near as the
    # one it is beside: the motion is free.
    wall = [[x, 0.2 + 0.03] for x in np.linspace(-0.6, 1.2, 91)]
    assert _safe(0.3, 0.0, wall, outline=BOX) == (0.3, 0.0)


def test_with_a_band_a_disc_over_the_outline_gets_no_nearer():
    # A disc of slack that overlaps the circle behind it: backing into it is refused, and
    # the wall ahead may come no nearer than the band allows.
    disc, radius = [[-0.22, 0.0]], np.array([0.05])
    banded = SafetyParams(safety_band=0.05)
    assert _safe(-0.2, 0.0, disc, slack=radius, params=banded)[0] == 0.0
    assert _safe(0.2, 0.0, disc, slack=radius, params=banded) == (0.2, 0.0)
    with pytest.raises(ParameterError):
        SafetyParams(safety_band=-0.01)


def test_a_reading_inside_a_rectangle_is_not_carried_deeper():
    # The Jackal in a ragged maze with noisy readings: a reading lay inside its outline near
    # a front corner, and every motion that kept it inside passed, since the clearance was 0
    # anywhere inside. Turning on the spot, the corner went into the wall. Inside, the
    # clearance is now minus the depth, so a motion may not carry the outline deeper over it.
    banded = SafetyParams(safety_band=0.05)
    ahead = [[0.22, 0.0]]  # 0.03 m inside the front side
    for params in (SafetyParams(), banded):
        assert _safe(0.3, 0.0, ahead, outline=BOX, params=params)[0] == 0.0
        assert _safe(-0.3, 0.0, ahead, outline=BOX, params=params) == (-0.3, 0.0)
    # 0.015 m inside the right side, 0.02 m inside the front: turning right carries the
    # right side deeper over it, turning left carries it out.
    corner = [[0.23, -0.185]]
    assert _safe(0.0, -0.5, corner, outline=BOX, params=banded)[1] == 0.0
    assert _safe(0.0, 0.5, corner, outline=BOX, params=banded) == (0.0, 0.5)


def _free_fraction_oracle(px, py, owner, runs, s_need, th_need, safety, outline, slack):
    """The free share of each run's motion with every sample checked: the layer's rule, plain."""
    import math

    from apf_mj.nav.safety import SAMPLES, SURFACE

    half_length, half_width, rectangle = outline

    def clearance(x, y, c, s):
        if not rectangle:
            return math.hypot(x, y) - half_length
        u = abs(c * x + s * y) - half_length
        w = abs(-s * x + c * y) - half_width
        if u <= 0.0 and w <= 0.0:
            return max(u, w)  # inside: minus the depth to the nearest side
        return math.hypot(max(u, 0.0), max(w, 0.0))

    # No point of the outline moves farther than the arc and the corner's turn.
    radius = math.hypot(half_length, half_width) if rectangle else half_length
    now = [clearance(px[i], py[i], 1.0, 0.0) - slack[i] for i in range(len(px))]
    free = [1.0] * runs
    for i, b in enumerate(owner):
        row = safety[b]
        floor, margin, band = (float(row[f]) for f in ("safety_floor", "safety_margin",
                                                        "safety_band"))
        # The nearest of the point's own surface: its run's points whose discs lie within
        # SURFACE and the motion's reach of its own, the others over the outline left out
        # (with a band, the point itself too where it is over the outline).
        reach = SURFACE + abs(s_need[b]) + radius * abs(th_need[b])
        surface = [now[j] for j in range(len(px)) if owner[j] == b
                   and math.hypot(px[j] - px[i], py[j] - py[i]) - slack[i] - slack[j] <= reach
                   and (now[j] > 0.0 or (j == i and band <= 0.0))]
        nearest = min(surface, default=math.inf)
        bar = nearest if band <= 0.0 else min(now[i], nearest + band)
        first = SAMPLES
        for k in range(SAMPLES):
            u = (k + 1) / SAMPLES
            s, th = s_need[b] * u, th_need[b] * u
            if abs(th) < 1e-6:
                sinc, cosc = 1.0 - th * th / 6.0, th / 2.0
            else:
                sinc, cosc = math.sin(th) / th, (1.0 - math.cos(th)) / th
            later = clearance(px[i] - s * sinc, py[i] - s * cosc, math.cos(th),
                              math.sin(th)) - slack[i]
            if ((later < floor and later < bar)
                    or (later < margin and later < bar - 1e-3)):
                first = k
                break
        free[b] = min(free[b], first / SAMPLES)
    return free


@pytest.mark.parametrize("outline", [CIRCLE, BOX], ids=["circle", "rectangle"])
def test_the_free_share_of_a_motion_is_every_samples_verdict(outline):
    # The kernel skips the samples a point cannot reach yet; its answer is the full check's.
    from apf_mj.nav.safety import _free_fraction

    rng = np.random.default_rng(7)
    for case in range(300):
        runs = int(rng.integers(1, 4))
        count = int(rng.integers(1, 40))
        px, py = rng.uniform(-1.5, 1.5, count), rng.uniform(-1.5, 1.5, count)
        owner = rng.integers(0, runs, count).astype(np.intp)
        s_need = rng.uniform(-1.2, 1.2, runs) * (rng.random(runs) < 0.9)
        th_need = rng.uniform(-2.0, 2.0, runs) * (rng.random(runs) < 0.7)
        slack = rng.uniform(0.0, 0.3, count) * (rng.random(count) < 0.5)
        band = 0.03 if case % 3 == 0 else 0.0
        safety = stack([SafetyParams(safety_band=band)] * runs)
        got = _free_fraction(px, py, owner, runs, s_need, th_need, safety, outline, slack)
        want = _free_fraction_oracle(px, py, owner, runs, s_need, th_need, safety, outline,
                                     slack)
        assert got.tolist() == want, case
