"""Random worlds: reproducible from their seed, with a free path from start to goal."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from apf_mj.errors import InputError, ParameterError
from apf_mj.model.floorplan import floor_plan, shortest_path_length
from apf_mj.model.generators import (
    HEIGHT,
    MAX_DENSITY,
    RESOLUTION,
    RandomWorldParams,
    check_seed,
    generate,
    world_xml,
    write_world,
)

SMALL = RandomWorldParams(size=10.0, density=0.2)


def test_the_same_seed_writes_the_same_file(tmp_path):
    a, b, c = tmp_path / "a.xml", tmp_path / "b.xml", tmp_path / "c.xml"
    length_a = write_world(a, 5, SMALL)
    length_b = write_world(b, 5, SMALL)
    write_world(c, 6, SMALL)
    assert a.read_bytes() == b.read_bytes()
    assert length_a == length_b
    assert a.read_text() != c.read_text()
    assert 'model="random_5"' in a.read_text()


def test_a_free_path_exists_for_the_clearance_disc():
    obstacles, length = generate(5, SMALL)
    start, goal = np.array(SMALL.start[:2]), np.array(SMALL.goal)
    assert length >= np.linalg.norm(goal - start) - 2 * RESOLUTION
    # Recomputed from the obstacles with the world's edge as a wall: the same finite length.
    half = 0.5 * SMALL.size
    occupied, origin = floor_plan(obstacles, np.array([-half, -half]), np.array([half, half]),
                                  RESOLUTION, [HEIGHT])
    occupied[[0, -1], :] = True
    occupied[:, [0, -1]] = True
    again = shortest_path_length(occupied, origin, RESOLUTION, start, goal, SMALL.clearance)
    assert again == pytest.approx(length)
    # The obstacles are really in the way: the straight line is blocked at this density.
    assert length > np.linalg.norm(goal - start) + 0.1


def test_obstacles_cover_the_density_and_keep_clear_of_start_and_goal():
    obstacles, _ = generate(2, SMALL)
    covered = sum(4 * o.size[0] * o.size[1] if o.kind == "box" else math.pi * o.size[0] ** 2
                  for o in obstacles)
    assert covered >= SMALL.density * SMALL.size ** 2
    assert {o.kind for o in obstacles} == {"box", "cylinder"}
    for o in obstacles:
        reach = math.hypot(o.size[0], o.size[1]) if o.kind == "box" else o.size[0]
        assert SMALL.min_size <= o.size[0] <= SMALL.max_size
        for point in (SMALL.start[:2], SMALL.goal):
            assert math.dist(o.pos[:2], point) >= SMALL.keep_clear + reach


def test_the_world_compiles_with_its_obstacles_and_sites():
    obstacles, length = generate(3, SMALL)
    text = world_xml(3, SMALL, obstacles, length)
    model = mujoco.MjModel.from_xml_string(text)
    assert model.ngeom == len(obstacles) + 1  # and the floor
    np.testing.assert_allclose(model.site("start").pos[:2], SMALL.start[:2])
    np.testing.assert_allclose(model.site("goal").pos[:2], SMALL.goal)
    first = obstacles[0]
    np.testing.assert_allclose(model.geom(first.name).pos[:2], first.pos[:2], atol=1e-3)
    assert f"a free path of {length:.2f} m exists" in text


def test_start_and_goal_face_each_other_across_the_world():
    p = RandomWorldParams(size=20.0)
    assert p.start == (-8.0, -8.0, math.pi / 4)
    assert p.goal == (8.0, 8.0)


def test_no_free_path_is_an_input_error_saying_what_to_change():
    crowded = RandomWorldParams(size=6.0, density=MAX_DENSITY, clearance=1.5, attempts=2)
    with pytest.raises(InputError, match="no layout at obstacle density 0.4 has a free path for "
                                         "a disc of radius 1.5 m in 2 draws from seed 0; lower "
                                         "the density or the clearance"):
        generate(0, crowded)


def test_long_drawing_says_how_far_it_has_got_where_stderr_is_a_log(monkeypatch, capsys):
    # Each reading of the clock 20 s on: every draw is long (a 100 m world takes seconds).
    clock = iter(range(0, 10_000, 20))
    monkeypatch.setattr("apf_mj.model.generators.monotonic", lambda: float(next(clock)))
    crowded = RandomWorldParams(size=6.0, density=MAX_DENSITY, clearance=1.5, attempts=4)
    with pytest.raises(InputError):
        generate(0, crowded)
    lines = capsys.readouterr().err.splitlines()
    said = [line for line in lines if "layouts of seed 0 had no free path" in line]
    assert said and said[0].startswith("apf-mj: 1 of up to 4 layouts")
    # A quick draw says nothing.
    monkeypatch.setattr("apf_mj.model.generators.monotonic", lambda: 0.0)
    generate(0, SMALL)
    assert "layouts" not in capsys.readouterr().err


def test_write_world_refuses_an_existing_file_before_generating(tmp_path):
    path = tmp_path / "w.xml"
    path.write_text("keep me")
    with pytest.raises(InputError, match="exists"):
        write_world(path, 1, SMALL)
    assert path.read_text() == "keep me"
    write_world(path, 1, SMALL, overwrite=True)
    assert path.read_text().startswith('<mujoco model="random_1">')


@pytest.mark.parametrize("values, parameter, message", [
    ({"size": 5.0}, "size", "world size must be from 6 to 100 m (a floor plan of at most "
                            "4,000,000 cells), got 5"),
    ({"size": math.nan}, "size", "world size must be from 6 to 100 m"),
    ({"density": 0.41}, "density", "obstacle density must be from 0 to 0.4, got 0.41"),
    ({"density": -0.1}, "density", "obstacle density must be from 0 to 0.4, got -0.1"),
    ({"clearance": 0.0}, "clearance", "clearance must be above 0 and below 2 m (the start's "
                                      "distance to the edge of the world), got 0"),
    ({"clearance": 2.0}, "clearance", "clearance must be above 0 and below 2 m"),
    ({"min_size": 0.7}, None, "obstacle sizes must satisfy 0 < min_size <= max_size"),
    ({"min_size": 0.0}, None, "obstacle sizes must satisfy 0 < min_size <= max_size"),
])
def test_params_are_checked_with_a_message_naming_the_setting(values, parameter, message):
    with pytest.raises(ParameterError) as caught:
        RandomWorldParams(**values)
    assert str(caught.value).startswith(message)
    assert caught.value.parameter == parameter


def test_the_density_bounds_themselves_are_allowed():
    assert RandomWorldParams(density=0.0).density == 0.0
    assert RandomWorldParams(density=MAX_DENSITY, size=6.0).density == MAX_DENSITY
    obstacles, length = generate(1, RandomWorldParams(size=6.0, density=0.0))
    assert obstacles == [] and length == pytest.approx(math.dist((-1, -1), (1, 1)), abs=0.1)


@pytest.mark.parametrize("values", [{"max_size": math.inf}, {"keep_clear": math.nan},
                                    {"keep_clear": -1.0}, {"attempts": 0}])
def test_every_setting_is_checked(values):
    with pytest.raises(ParameterError):
        RandomWorldParams(**values)


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_a_seed_must_be_a_whole_number_from_zero(seed):
    with pytest.raises(ParameterError, match="seed must be a whole number >= 0") as caught:
        check_seed(seed)
    assert caught.value.parameter == "seed"
    with pytest.raises(ParameterError):
        generate(seed, SMALL)


def test_numpy_seeds_are_whole_numbers():
    check_seed(np.int64(4))
    assert generate(np.int64(4), SMALL)[1] == generate(4, SMALL)[1]
