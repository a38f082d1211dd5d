"""What a robot blind behind keeps clear of: the cells of its map that reach past its rays."""

import math

import numpy as np

from apf_mj.nav.grid_walks import known_points
from apf_mj.nav.mapping import OccupancyGrid
from apf_mj.nav.perception import View

JACKAL = View(0.12, 0.0, 0.75 * math.pi)
"""A 270-degree fan 0.12 m ahead of the robot's centre, as the Jackal's laser."""
SLACK = 0.05


def _slack_of(point: list[float], view: View, hit: bool) -> float:
    """The radius the safety layer gives the mapped point of ``point``'s cell.

    The robot stands at the origin facing +x; ``hit``: this scan hit the cell again.
    """
    grid = OccupancyGrid(0.1, 0.2, np.array([-2.0, -2.0]), np.array([2.0, 2.0]))
    at = np.array([point])
    grid.mark(at)
    hits = at if hit else np.zeros((0, 2))
    points, slack = known_points(grid.arrays, 0.0, 0.0, 1.2, 1.0, 0.0, hits, SLACK, view)
    assert len(points) == len(hits) + 1
    return float(slack[-1])


def test_a_mapped_cell_that_reaches_behind_the_fan_is_a_disc_though_hit_again():
    # people_office_1013, with a harder brake: the Jackal turned in place beside the end of
    # a wall. The scan hit the wall's face in the cell at the edge of its laser's fan, so
    # the cell's point was taken as exact, and the wall's end, 0.064 m on in the same cell
    # but behind the fan, was known to nothing: the rear corner swung into it.
    edge = [-0.11, 0.23]  # 135 degrees from the laser: the fan's edge
    assert _slack_of(edge, JACKAL, hit=True) == SLACK
    assert _slack_of(edge, JACKAL, hit=False) == SLACK
    # A ring sees all round: a cell it hit again is exact, one it did not is a disc.
    assert _slack_of(edge, View(), hit=True) == 0.0
    assert _slack_of(edge, View(), hit=False) == SLACK


def test_a_cell_wholly_in_sight_stays_exact_where_hit():
    side = [-0.05, 0.6]  # behind the centre, but 106 degrees from the laser
    assert _slack_of(side, JACKAL, hit=True) == 0.0
    assert _slack_of(side, JACKAL, hit=False) == SLACK
    ahead = [0.5, 0.2]  # ahead of the heading: the rays see it again before it matters
    assert _slack_of(ahead, JACKAL, hit=False) == 0.0


def test_the_view_of_a_fan_is_its_widest_ray():
    bearings = np.linspace(-0.75 * math.pi, 0.75 * math.pi, 73)
    assert View.of_rays([0.12, 0.0, 0.28], bearings, circular=False) == JACKAL
    assert View.of_rays([0.0, 0.0], bearings, circular=True).half_angle == math.pi
    assert View.of_rays([0.0, 0.0], None, circular=False).half_angle == math.pi


def test_each_robot_s_controller_knows_where_its_rays_look():
    from apf_mj.model.resources import builtin_worlds, robot_path
    from apf_mj.model.world import load_scenario
    from apf_mj.nav.methods import controller_for

    for robot, half_angle in (("jackal", 0.75 * math.pi), ("diffbot", math.pi)):
        scenario = load_scenario(builtin_worlds()["empty"], robot_path(robot))
        view = controller_for(scenario.robot, "escape").field_of_view
        assert view.half_angle == half_angle
        assert math.isclose(view.origin_x, float(scenario.robot.ray_origin[0]))
    assert JACKAL.origin_x == 0.12  # the Jackal's laser site, as its file has it
