"""Movers' motion, as pure maths: scripted paths and curves, the social force, their text."""

from __future__ import annotations

import numpy as np
import pytest

from apf_mj.errors import ModelError
from apf_mj.movers.crowd import Crowd
from apf_mj.movers.paths import Scripted, catmull_rom
from apf_mj.movers.social import Pedestrians, Robots, Walls
from apf_mj.movers.spec import MoverSpec, parse


def test_a_bounce_path_goes_there_and_back_at_its_speed():
    spec = MoverSpec("m", "path", ((0.0, 0.0), (4.0, 0.0)), (2.0,), "bounce")
    script = Scripted([spec])
    for t, x, vx in ((0.5, 1.0, 2.0), (2.5, 3.0, -2.0), (4.5, 1.0, 2.0)):
        pos, vel = script.at(t)
        assert pos[0] == pytest.approx([x, 0.0])
        assert vel[0] == pytest.approx([vx, 0.0])


def test_a_loop_path_runs_each_segment_at_its_own_speed():
    square = ((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0))
    script = Scripted([MoverSpec("m", "path", square, (1.0, 2.0, 1.0, 2.0), "loop")])
    pos, vel = script.at(2.5)  # 2 s along the first side, 0.5 s up the second at 2 m/s
    assert pos[0] == pytest.approx([2.0, 1.0])
    assert np.linalg.norm(vel[0]) == pytest.approx(2.0)
    assert script.at(6.0)[0][0] == pytest.approx([0.0, 0.0])  # the period: 2 + 1 + 2 + 1


def test_a_curve_is_closed_smooth_and_through_its_points():
    points = np.array([[0.0, 0.0], [3.0, 1.0], [2.0, 4.0], [-1.0, 2.0]])
    curve = catmull_rom(points, 16)
    assert curve[::16] == pytest.approx(points)
    steps = np.diff(np.vstack([curve, curve[:1]]), axis=0)
    turn = np.abs(np.angle(np.exp(1j * np.diff(np.arctan2(steps[:, 1], steps[:, 0])))))
    assert turn.max() < 0.5  # no corner: at most 0.5 rad between samples
    script = Scripted([MoverSpec("m", "curve", tuple(map(tuple, points)), (1.5,))])
    speeds = [np.linalg.norm(script.at(t)[1][0]) for t in np.linspace(0, 20, 37)]
    assert speeds == pytest.approx([1.5] * len(speeds))


def test_the_text_reads_back_and_bad_text_is_refused():
    spec = MoverSpec("p", "person", ((1.0, 2.0), (3.0, -1.5)), (1.2,), "bounce")
    assert parse("p", spec.text()) == spec
    with pytest.raises(ModelError, match="motion"):
        parse("p", "motion=fly")
    with pytest.raises(ModelError, match="points"):
        parse("p", "motion=path speeds=1 points=1,2;3")
    with pytest.raises(ModelError, match="speed"):
        parse("p", "motion=path speeds=9 points=0,0;1,1")
    with pytest.raises(ModelError, match="1 speed or 2"):
        parse("p", "motion=path mode=bounce speeds=1,1,1 points=0,0;1,1;2,2")


FAR = Robots.one(np.array([50.0, 50.0]), 0.2)
"""A robot out of everyone's way."""


def walkers(specs, starts, walls=None):
    return Pedestrians(specs, np.array(starts, dtype=float), np.full(len(specs), 0.25),
                       walls or Walls.none())


def test_a_pedestrian_walks_its_route_at_about_its_speed():
    crowd = walkers([MoverSpec("p", "person", ((5.0, 0.0), (5.0, 5.0)), (1.0,), "loop")],
                    [[0.0, 0.0]])
    far = [(10.0, 10.0)]
    for _ in range(120):  # 6 s
        crowd.step(0.05, Robots.one(np.array(far[0]), 0.2))
    # 5 m to the first point, then up towards the second.
    assert crowd.position[0, 0] == pytest.approx(5.0, abs=0.3)
    assert 0.2 < crowd.position[0, 1] < 1.5
    assert np.linalg.norm(crowd.velocity[0]) <= 1.3 + 1e-9


def test_pedestrians_meeting_head_on_pass_without_touching():
    specs = [MoverSpec("a", "person", ((6.0, 0.0),), (1.2,)),
             MoverSpec("b", "person", ((0.0, 0.0),), (1.2,))]
    crowd = walkers(specs, [[0.0, 0.0], [6.0, 0.05]])
    least = np.inf
    for _ in range(200):
        crowd.step(0.05, FAR)
        least = min(least, float(np.linalg.norm(crowd.position[0] - crowd.position[1])))
    assert least > 0.5  # two bodies of 0.25 m never overlapped
    assert crowd.position[0, 0] > 5.0 and crowd.position[1, 0] < 1.0  # and both got by


def test_a_pedestrian_keeps_off_a_wall_and_out_of_the_robots_way():
    wall = Walls(np.array([[3.0, 0.6]]), np.array([[3.0, 0.1]]), np.array([[1.0, 0.0]]),
                 np.zeros((0, 2)), np.zeros(0))
    crowd = walkers([MoverSpec("p", "person", ((6.0, 0.0),), (1.0,))], [[0.0, 0.0]], wall)
    robot = np.array([3.0, -0.1])  # standing on the way, just below the wall's side
    gaps = []
    for _ in range(160):
        crowd.step(0.05, Robots.one(robot, 0.2))
        gaps.append(float(np.linalg.norm(crowd.position[0] - robot)) - 0.45)
        assert crowd.position[0, 1] < 0.5 - 0.25 + 0.05  # never into the wall's face
    assert min(gaps) > 0.0  # walked round the robot, not through it


def test_a_crowd_orders_its_movers_as_given_and_heads_each_along_its_velocity():
    specs = [MoverSpec("still"), MoverSpec("m", "path", ((0.0, 0.0), (0.0, 3.0)), (1.0,),
                                           "bounce")]
    crowd = Crowd(specs, np.array([[5.0, 5.0], [0.0, 0.0]]), np.array([0.3, 0.0]),
                  np.array([0.5, 0.5]))
    crowd.advance(1.0, Robots.one(np.zeros(2), 0.2))
    assert crowd.position == pytest.approx(np.array([[5.0, 5.0], [0.0, 1.0]]))
    assert crowd.yaw == pytest.approx([0.3, np.pi / 2])


def test_people_jammed_in_a_narrow_corridor_turn_back_and_keep_walking():
    # Faces at y = +-0.35: 0.7 m clear, too narrow for two bodies of 0.25 m to pass.
    walls = Walls(np.array([[4.0, 0.45], [4.0, -0.45]]), np.array([[6.0, 0.1], [6.0, 0.1]]),
                  np.array([[1.0, 0.0], [1.0, 0.0]]), np.zeros((0, 2)), np.zeros(0))
    specs = [MoverSpec("a", "person", ((0.0, 0.0), (8.0, 0.0)), (1.0,), "bounce"),
             MoverSpec("b", "person", ((8.0, 0.0), (0.0, 0.0)), (1.0,), "bounce")]
    crowd = walkers(specs, [[0.0, 0.0], [8.0, 0.02]], walls)
    track = []
    for _ in range(600):  # 30 s
        crowd.step(0.05, FAR)
        track.append(crowd.position.copy())
    track = np.array(track)
    late = np.linalg.norm(np.diff(track[-200:], axis=0), axis=2).sum(axis=0)
    assert (late > 3.0).all()  # neither stands in the jam for the last 10 s
    assert np.linalg.norm(track[:, 0] - track[:, 1], axis=1).min() > 0.3


def test_every_robot_pushes_the_pedestrians_not_only_the_first():
    spec = MoverSpec("p", "person", ((6.0, 0.0),), (1.0,))
    blocker = np.array([3.0, 0.0])  # on the person's line
    alone, among = walkers([spec], [[0.0, 0.0]]), walkers([spec], [[0.0, 0.0]])
    two = Robots(np.array([[50.0, 50.0], blocker]), np.zeros((2, 2)), np.array([0.2, 0.2]))
    swerve = []
    for _ in range(80):  # 4 s
        alone.step(0.05, FAR)
        among.step(0.05, two)
        swerve.append(abs(among.position[0, 1]))
    assert abs(alone.position[0, 1]) < 0.05  # nothing in the way: straight on
    assert max(swerve) > 0.3  # the second robot stood in the way: round it
    assert among.forces(two) == pytest.approx(among.forces(Robots(
        two.position[::-1], two.velocity, two.radius[::-1])))  # the order does not matter
