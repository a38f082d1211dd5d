import math

import numpy as np
import pytest

from apf_mj.nav.perception import Outline, group_rays, grow, hit_points, nearest_per_group

N = 36
SPACING = 2 * math.pi / N
BEARINGS = np.arange(N) * SPACING
DIRECTIONS = np.c_[np.cos(BEARINGS), np.sin(BEARINGS)]
ORIGINS = np.zeros((N, 2))


def scan(distance_of):
    """Cast every ray against a set of segments/circles given as a function of bearing."""
    ranges = np.array([distance_of(b) for b in BEARINGS], dtype=float)
    return ranges, hit_points(ORIGINS, DIRECTIONS, ranges)


def wall_at_x(x, half_width):
    """A wall x = const, |y| <= half_width."""

    def distance(bearing):
        c = math.cos(bearing)
        if c <= 1e-9:
            return math.inf
        r = x / c
        return r if abs(r * math.sin(bearing)) <= half_width else math.inf

    return distance


def post(cx, cy, radius):
    def distance(bearing):
        d = np.array([math.cos(bearing), math.sin(bearing)])
        b = d @ np.array([cx, cy])
        disc = b * b - (cx * cx + cy * cy - radius * radius)
        if disc < 0:
            return math.inf
        for r in (b - math.sqrt(disc), b + math.sqrt(disc)):
            if r > 0:
                return r
        return math.inf

    return distance


def combine(*shapes):
    return lambda bearing: min(s(bearing) for s in shapes)


def test_hit_points_are_nan_where_free():
    points = hit_points(ORIGINS[:2], DIRECTIONS[:2], np.array([2.0, np.inf]))
    np.testing.assert_allclose(points[0], [2.0, 0.0])
    assert np.all(np.isnan(points[1]))


def test_one_wall_seen_by_many_rays_is_one_obstacle():
    ranges, points = scan(wall_at_x(1.0, 2.0))
    labels = group_rays(ranges, points, SPACING, circular=True)
    assert np.isfinite(ranges).sum() >= 10
    assert set(labels[np.isfinite(ranges)]) == {0}
    nearest = nearest_per_group(ranges, labels)
    assert len(nearest) == 1
    np.testing.assert_allclose(points[nearest[0]], [1.0, 0.0], atol=1e-9)


def test_two_posts_are_two_obstacles_each_through_its_nearest_point():
    ranges, points = scan(combine(post(1.5, 0.8, 0.3), post(-1.0, -1.2, 0.2)))
    labels = group_rays(ranges, points, SPACING, circular=True)
    assert labels.max() == 1
    nearest = points[nearest_per_group(ranges, labels)]
    assert len(nearest) == 2
    centres = [np.array([1.5, 0.8]), np.array([-1.0, -1.2])]
    for centre, radius in zip(centres, (0.3, 0.2), strict=True):
        closest = min(nearest, key=lambda p, c=centre: np.linalg.norm(p - c))
        assert np.linalg.norm(closest - centre) == pytest.approx(radius, abs=1e-6)


def test_a_gap_in_a_wall_splits_it():
    whole = wall_at_x(1.0, 3.0)

    def with_gap(bearing):
        r = whole(bearing)
        return math.inf if math.isfinite(r) and 0.2 < r * math.sin(bearing) < 0.9 else r

    ranges, points = scan(with_gap)
    labels = group_rays(ranges, points, SPACING, circular=True)
    assert labels.max() == 1


def test_close_hits_join_even_across_a_range_step():
    # A post in front of a wall, touching it in bearing: two obstacles, not one.
    ranges, points = scan(combine(wall_at_x(3.0, 3.0), post(1.0, 0.0, 0.2)))
    labels = group_rays(ranges, points, SPACING, circular=True)
    front = labels[0]
    assert front >= 0 and labels[0] != labels[N // 8]


def test_a_ring_wraps_around_but_a_fan_does_not():
    ranges, points = scan(wall_at_x(1.0, 2.0))  # rays 0 and 35 both see the wall
    ring = group_rays(ranges, points, SPACING, circular=True)
    fan = group_rays(ranges, points, SPACING, circular=False)
    assert ring[0] == ring[-1]
    assert fan[0] != fan[-1]


def test_nothing_in_sight_gives_no_obstacles():
    ranges = np.full(N, np.inf)
    labels = group_rays(ranges, hit_points(ORIGINS, DIRECTIONS, ranges), SPACING, True)
    assert np.all(labels == -1)
    assert len(nearest_per_group(ranges, labels)) == 0


def test_every_ray_on_one_obstacle_is_one_group():
    ranges, points = scan(post(0.0, 0.0, 1.0))  # the robot inside a round room
    labels = group_rays(ranges, points, SPACING, circular=True)
    assert np.all(labels == 0)


def test_growing_by_a_circle_moves_points_toward_the_robot_by_its_radius():
    q = np.array([1.0, 1.0])
    points = np.array([[2.0, 1.0], [1.0, 1.1]])
    grown = grow(points, q, 0.7, Outline.circle(0.2))
    np.testing.assert_allclose(grown[0], [1.8, 1.0])
    # A point inside the radius keeps its bearing, just off the centre.
    assert grown[1][1] > 1.0 and np.linalg.norm(grown[1] - q) == pytest.approx(1e-3)


def test_rectangle_outline_clearance_counts_the_corners():
    box = Outline(0.25, 0.2, True)
    offsets = np.array([[0.5, 0.0], [0.0, -0.5], [0.35, 0.3], [0.1, 0.1]])
    np.testing.assert_allclose(box.clearance(offsets, 0.0),
                               [0.25, 0.3, np.hypot(0.1, 0.1), 0.0])
    # Turned by 90 degrees, the long side faces y.
    np.testing.assert_allclose(box.clearance(np.array([[0.0, 0.5]]), np.pi / 2), [0.25])
    position = np.array([1.0, 2.0])
    grown = grow(position + offsets[:3], position, 0.0, box)
    np.testing.assert_allclose(np.linalg.norm(grown - position, axis=1),
                               box.clearance(offsets[:3], 0.0))
    circle = Outline.circle(0.2)  # a circle ignores the heading
    np.testing.assert_allclose(grow(np.array([[1.5, 2.0]]), position, 0.3, circle),
                               [[1.3, 2.0]])
