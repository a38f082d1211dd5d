"""Each ray's hit averaged over its last scans, and the discs the known points stand for."""

from __future__ import annotations

import numpy as np
import pytest

from apf_mj.nav.perception import Outline, Percept
from apf_mj.nav.ray_filter import GATE, RayFilter, noisy_discs, wall_points_under
from apf_mj.nav.roughness import NoiseBand
from apf_mj.nav.wall_fill import wall_discs, wall_points

SIGMA, BAND = 0.02, 0.05
BEARINGS = np.linspace(-1.0, 1.0, 41)


def _wall_hits(rng: np.random.Generator, origin: np.ndarray, sigma: float) -> np.ndarray:
    """Noisy hits (41, 2) [m] of a wall at x = 1 from ``origin``, each off along its ray."""
    ranges = (1.0 - origin[0]) / np.cos(BEARINGS) + rng.normal(0.0, sigma, len(BEARINGS))
    return origin + ranges[:, None] * np.stack([np.cos(BEARINGS), np.sin(BEARINGS)], axis=1)


def test_a_still_robot_gets_hits_nearer_the_wall_and_narrower_discs():
    rng, rays, origin = np.random.default_rng(5), RayFilter(depth=10), np.zeros(2)
    raw_errors, mean_errors = [], []
    for k in range(60):
        hits = _wall_hits(rng, origin, SIGMA)
        rays.take(hits)
        if k < 9:
            continue
        steady, discs, marks = rays.steady(origin, SIGMA, BAND)
        np.testing.assert_array_equal(marks, steady)  # a mean with a narrower disc: both
        raw_errors.append((hits[:, 0] - 1.0) / np.cos(BEARINGS))  # along each ray
        mean_errors.append((steady[:, 0] - 1.0) / np.cos(BEARINGS))
        # Ten readings of one spot, none across the ray: a disc of the band over sqrt(10)
        # for (nearly) every ray; the gate leaves out one now and then.
        assert np.all(discs <= BAND) and np.median(discs) == pytest.approx(BAND / np.sqrt(10))
    raw, mean = np.std(raw_errors), np.std(mean_errors)
    assert raw == pytest.approx(SIGMA, rel=0.1)
    assert mean < 0.45 * raw
    # The discs cover the error as the band covers a raw hit's (2.5 standard deviations):
    # about as few averaged hits lie beyond the wall by more than their disc.
    beyond_raw = np.mean(np.array(raw_errors) > BAND)
    beyond_mean = np.mean(np.array(mean_errors) > BAND / np.sqrt(10))
    assert beyond_raw < 0.015 and beyond_mean < 0.015


def test_an_edge_through_a_ray_and_a_ray_that_hit_nothing_keep_the_raw_hit():
    rays, origin = RayFilter(depth=4), np.zeros(2)
    hits = _wall_hits(np.random.default_rng(1), origin, 0.0)
    for _ in range(3):
        rays.take(hits)
    now = hits.copy()
    now[3] *= 0.5  # a box came into ray 3: its old hits are far off
    now[7] = np.nan  # ray 7 read nothing
    rays.take(now)
    steady, discs, marks = rays.steady(origin, SIGMA, BAND)
    np.testing.assert_array_equal(steady[3], now[3])
    np.testing.assert_array_equal(marks[3], now[3])  # nothing to average with
    assert discs[3] == BAND and discs[7] == BAND and np.isnan(steady[7]).all()
    assert discs[0] == pytest.approx(BAND / 2.0)  # an unchanged ray: four readings
    # Past the gate only: a hit moved by just more than GATE sigma is left out.
    rays.take(now + np.array([GATE * SIGMA * 1.01, 0.0]))
    assert rays.steady(origin, SIGMA, BAND)[1][0] == BAND


def test_hits_spread_across_the_ray_widen_the_disc_to_the_band():
    rays = RayFilter(depth=6)
    hits = _wall_hits(np.random.default_rng(2), np.zeros(2), 0.0)
    for k in range(6):  # the robot slides 0.01 m sideways per scan: the hits move along the wall
        rays.take(hits + np.array([0.0, 0.01 * k]))
    steady, discs, marks = rays.steady(np.array([0.0, 0.05]), SIGMA, BAND)
    # 0.05 m across every ray: no mean's disc beats the band, the hits stay as they are;
    # the map still takes the means, on the wall.
    np.testing.assert_array_equal(steady, hits + np.array([0.0, 0.05]))
    assert np.all(discs == BAND)
    np.testing.assert_allclose(marks[:, 0], 1.0)
    assert np.all(marks[:, 1] < steady[:, 1])


def test_exact_scans_pass_through_unchanged():
    rays, noise = RayFilter(), NoiseBand()
    hits = _wall_hits(np.random.default_rng(3), np.zeros(2), 0.0)
    seen = Percept(hits[:1], np.hypot(hits[:, 0], hits[:, 1]), np.zeros(41, dtype=int), hits)
    for _ in range(5):
        noise.update(seen.ranges, np.zeros(2), 0.0)
        out, discs, marks = rays.scan(seen, np.zeros(2), noise)
        assert out is seen and len(discs) == 0 and marks is seen.hits
    assert noise.band == 0.0


def test_wall_discs_follow_the_points_between_hits():
    hits = np.array([[1.0, 0.0], [1.0, 0.1], [np.nan, np.nan], [1.0, 0.3], [1.0, 0.35]])
    slack = np.array([0.01, 0.03, 0.05, 0.02, 0.04])
    box = Outline(0.25, 0.2, True)
    points, radii = wall_discs(hits, slack, box)
    np.testing.assert_array_equal(points, wall_points(hits, box))
    assert len(points) == len(radii) == 4 + 4 + 2
    np.testing.assert_array_equal(radii[:4], [0.01, 0.03, 0.02, 0.04])
    np.testing.assert_array_equal(radii[4:], [0.03] * 4 + [0.04] * 2)
    circle = Outline.circle(0.2)
    points, radii = wall_discs(hits, slack, circle)
    np.testing.assert_array_equal(points, wall_points(hits, circle))
    np.testing.assert_array_equal(radii, [0.01, 0.03, 0.02, 0.04])


def test_a_mapped_point_that_is_a_hit_keeps_the_hits_disc_and_others_get_the_band():
    hits = np.array([[1.0, 0.0], [1.0, 0.5]])
    circle = Outline.circle(0.2)
    points = np.vstack([hits, [[1.0, 0.5], [2.0, 2.0]]])  # two hits, then two mapped
    slack = np.array([0.0, 0.0, 0.0, 0.05])
    walls, own = wall_points_under(hits, np.array([0.01, 0.02]), circle, BAND)
    np.testing.assert_array_equal(walls, wall_points(hits, circle))
    discs = noisy_discs(points, slack, hits, own, BAND)
    np.testing.assert_array_equal(discs, [0.01, 0.02, 0.0, 0.05 + BAND])
    walls, none = wall_points_under(hits, np.zeros(0), circle, BAND)
    np.testing.assert_array_equal(walls, wall_points(hits, circle))
    np.testing.assert_array_equal(noisy_discs(points, slack, hits, none, BAND), slack + BAND)
    assert wall_points_under(hits, np.array([0.01, 0.02]), circle, 0.0)[1] is None
    assert noisy_discs(points, slack, hits, own, 0.0) is slack


def test_a_mean_of_hits_spread_across_its_ray_is_a_disc_of_that_spread_to_the_plan():
    # Standing still, a ray's hits lie along it: its mean is off by the noise only, which the
    # band's rule covers; no bias. Drifting sideways, the hits spread across the ray, and at a
    # convex corner their mean lies inside it: the bias is three times that spread.
    rays = RayFilter(depth=6)
    hits = _wall_hits(np.random.default_rng(4), np.zeros(2), SIGMA)
    for _ in range(6):
        rays.take(hits)
    rays.steady(np.zeros(2), SIGMA, BAND)
    np.testing.assert_allclose(rays.bias, 0.0, atol=1e-12)
    rays = RayFilter(depth=6)
    for k in range(6):
        rays.take(hits + np.array([0.0, 0.0005 * k]))
    steady, discs, _ = rays.steady(np.array([0.0, 0.0025]), SIGMA, BAND)
    averaged = discs < BAND
    assert averaged.all()
    np.testing.assert_allclose(rays.bias, discs - BAND / np.sqrt(6), atol=1e-12)
    assert np.all(rays.bias > 0.0)


def _plan_speed(bias: np.ndarray) -> float:
    """The speed escape's plan-following kernel leaves a box 0.06 m short of a wall ahead."""
    from apf_mj.nav import escape_step
    from apf_mj.nav.controller import SteerSettings
    from apf_mj.nav.drive import DiffDrive, HeadingParams
    from apf_mj.nav.escape_params import WALL_SECTORS
    from apf_mj.nav.mapping import OccupancyGrid
    from apf_mj.nav.safety import SafetyParams
    from apf_mj.nav.stacking import stack_one

    box = Outline(0.25, 0.2, True)
    drive = DiffDrive(0.05, 0.31, 20.0, 40.0)
    settings = SteerSettings(stack_one(HeadingParams()), stack_one(drive),
                             stack_one(SafetyParams(safety_band=BAND)), box)
    grid = OccupancyGrid(0.1, 0.2, np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    wall = np.array([[0.25 + 0.06, y] for y in np.linspace(-0.3, 0.3, 31)])
    _, _, v, _, _, _ = escape_step.escape_steer(
        settings, grid.arrays, np.zeros((1, 2)), np.zeros(1), np.array([2.0, 0.0]),
        np.array([[2.0, 0.0]]), wall, np.ascontiguousarray(bias, dtype=float),
        escape_step.Sight(1.2, WALL_SECTORS, 1.0, 0.1), np.array([[8.0, 8.0]]), 0.02)
    return float(v[0])


def test_following_its_plan_the_layer_keeps_the_outline_off_a_biased_mean():
    # Means of hits round a convex corner lie inside it (map_maze_1374, the Jackal under
    # noise, its corner beside a block its rays straddled: the layer held the clearance it
    # knew at its floor while the block came 0.006-0.02 m nearer). Each mean is a disc of its
    # bias to the plan-following update; a raw hit, or none given, a point.
    assert _plan_speed(np.full(31, 0.05)) == 0.0  # the disc reaches within the floor
    assert _plan_speed(np.zeros(31)) > 0.0
    assert _plan_speed(np.zeros(0)) == _plan_speed(np.zeros(31))
