import math

import numpy as np
import pytest

from apf_mj.bench.scoring import (
    diagnose,
    heading_change_per_metre,
    score_ratio,
    yaw_rate_reversals,
)
from apf_mj.model.floorplan import floor_plan, shortest_path_length
from apf_mj.model.generators import RandomWorldParams, _obstacle


def test_shortest_path_in_the_open_is_the_straight_line():
    occupied = np.zeros((200, 200), dtype=bool)
    origin = np.array([-5.0, -5.0])
    length = shortest_path_length(occupied, origin, 0.05, np.array([-3.0, -2.0]),
                                  np.array([3.0, 2.0]), 0.2)
    assert length == pytest.approx(math.hypot(6, 4), abs=0.08)


def test_shortest_path_goes_around_a_wall_grown_by_the_radius():
    wall = _obstacle(0, "box", 0.0, 0.0, 0.1, 2.0, 0.0)  # 0.2 x 4 m wall across the line
    occupied, origin = floor_plan([wall], np.array([-5.0, -5.0]), np.array([5.0, 5.0]), 0.05,
                                  [0.5])
    radius = 0.3
    length = shortest_path_length(occupied, origin, 0.05, np.array([-3.0, 0.0]),
                                  np.array([3.0, 0.0]), radius)
    # Round the wall's end a radius away from it: two legs to (+-0.1, 2.3) and across.
    expected = 2 * math.hypot(2.9, 2.0 + radius) + 0.2
    assert expected - 0.15 < length < expected + 0.3


def test_no_path_is_infinite():
    walls = [_obstacle(0, "box", 0.0, 0.0, 0.1, 5.0, 0.0)]
    occupied, origin = floor_plan(walls, np.array([-5.0, -4.0]), np.array([5.0, 4.0]), 0.05,
                                  [0.5])
    assert math.isinf(shortest_path_length(occupied, origin, 0.05, np.array([-3.0, 0.0]),
                                           np.array([3.0, 0.0]), 0.2))


def test_floor_plan_of_a_rotated_box_and_a_cylinder():
    box = _obstacle(0, "box", 1.0, 1.0, 0.5, 0.1, math.pi / 4)
    post = _obstacle(1, "cylinder", -1.0, 0.0, 0.3, 0.0, 0.0)
    occupied, origin = floor_plan([box, post], np.array([-2.0, -2.0]), np.array([2.0, 2.0]),
                                  0.02, [0.5])
    area = occupied.sum() * 0.02**2
    assert area == pytest.approx(4 * 0.5 * 0.1 + math.pi * 0.3**2, rel=0.05)

    def at(x, y):
        i, j = np.floor((np.array([x, y]) - origin) / 0.02).astype(int)
        return occupied[i, j]

    assert at(1.3, 1.3) and not at(1.3, 0.7)  # along the box's diagonal, not across it
    assert at(-1.0, 0.25) and not at(-1.0, 0.35)


def test_path_ratio_counts_the_goal_tolerance():
    assert score_ratio(10.0, 10.15, 0.15) == pytest.approx(1.0)
    assert score_ratio(10.0, math.inf) is None


def test_oscillation_measures():
    yaws = np.r_[np.zeros(10), np.full(10, 0.5), np.zeros(10)]
    assert heading_change_per_metre(yaws, 2.0) == pytest.approx(0.5)
    assert yaw_rate_reversals(np.array([1.0, 0.5, -0.5, -1.0, 0.1, 0.9, -0.3])) == 3
    times = np.arange(0, 20, 0.02)
    still = np.zeros((len(times), 2))
    assert diagnose(times, still, np.zeros(len(times))) == "local minimum"
    swinging = np.where((np.arange(len(times)) // 25) % 2, 1.0, -1.0)
    assert diagnose(times, still, swinging) == "oscillation"
    drifting = np.c_[0.05 * times, np.zeros(len(times))]
    assert diagnose(times, drifting, np.zeros(len(times))) == "wandering"


def test_random_world_params_are_checked():
    from apf_mj.errors import ParameterError

    with pytest.raises(ParameterError, match="density must be from 0 to 0.4"):
        RandomWorldParams(density=0.9)
    with pytest.raises(ParameterError, match="world size must be from 6 to 100 m"):
        RandomWorldParams(size=2.0)
