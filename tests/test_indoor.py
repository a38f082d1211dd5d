import math

import numpy as np
import pytest

from apf_mj.errors import InputError, ParameterError
from apf_mj.model import indoor_suite
from apf_mj.model.floorplan import floor_plan, shortest_path_length
from apf_mj.model.indoor import IndoorParams, generate, world_xml, write_world
from apf_mj.model.layouts import LAYOUTS
from apf_mj.model.resources import builtin_worlds, default_robot, models_dir, suite_worlds
from apf_mj.model.world import load_scenario

SMALL = 14.0


@pytest.fixture(scope="module")
def small_worlds():
    return {name: generate(7, IndoorParams(layout=name, size=SMALL)) for name in LAYOUTS}


@pytest.fixture(scope="module")
def jackal_radius():
    robot = models_dir() / "jackal" / "jackal.xml"
    return load_scenario(models_dir() / "worlds" / "empty.xml", robot).robot.radius


def _free_path(path, radius):
    scenario = load_scenario(path, default_robot())
    half = 0.5 * max(abs(o.pos[:2]).max() for o in scenario.obstacles) + 1.0
    occupied, origin = floor_plan(scenario.obstacles, np.array([-2 * half, -2 * half]),
                                  np.array([2 * half, 2 * half]), 0.05, [0.2])
    return scenario, shortest_path_length(occupied, origin, 0.05, scenario.start.xy,
                                          scenario.goal, radius)


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_a_world_loads_with_the_robot_and_has_a_free_path_for_the_jackal(tmp_path, layout,
                                                                          small_worlds,
                                                                          jackal_radius):
    world = small_worlds[layout]
    path = tmp_path / f"{layout}.xml"
    path.write_text(world_xml(world))
    assert world.params.clearance >= jackal_radius
    scenario, length = _free_path(path, jackal_radius)
    assert math.isfinite(length) and length >= world.params.shortest
    assert length == pytest.approx(world.length, abs=0.2)
    assert scenario.start.xy == pytest.approx(world.start[:2])
    assert scenario.goal == pytest.approx(world.goal)


def test_the_same_seed_gives_the_same_world_and_other_seeds_differ():
    params = IndoorParams(layout="rooms", size=SMALL)
    first, again = world_xml(generate(3, params)), world_xml(generate(3, params))
    assert first == again
    others = {world_xml(generate(s, params)) for s in (4, 5)}
    assert first not in others and len(others) == 2
    office = world_xml(generate(3, IndoorParams(layout="office", size=SMALL)))
    assert office != first


@pytest.mark.parametrize("layout", ["rooms", "office"])
def test_doors_have_their_stated_width_and_are_clear(layout, small_worlds):
    plan = small_worlds[layout].plan
    assert len(plan.doors) >= 3
    for door in plan.doors:
        assert 0.8 <= door.width <= 1.2
        lo, hi = door.centre - 0.5 * door.width, door.centre + 0.5 * door.width
        jambs = 0
        for b in plan.blocks:
            across = (b.x0, b.x1) if door.vertical else (b.y0, b.y1)
            along = (b.y0, b.y1) if door.vertical else (b.x0, b.x1)
            if not (across[0] < door.line < across[1]):
                continue
            assert along[1] <= lo + 1e-6 or along[0] >= hi - 1e-6, (door, b)
            jambs += math.isclose(along[1], lo, abs_tol=1e-6) + math.isclose(along[0], hi,
                                                                              abs_tol=1e-6)
        assert jambs == 2, door


def test_every_layout_fits_in_40_m_and_has_thin_walls():
    for layout in LAYOUTS:
        world = generate(11, IndoorParams(layout=layout, size=40.0))
        edges = np.array([[b.x0, b.y0, b.x1, b.y1] for b in world.plan.blocks])
        assert edges.min() >= -20.0 - 1e-6 and edges.max() <= 20.0 + 1e-6, layout
        assert min(b.thickness for b in world.plan.blocks) <= 0.2, layout
        assert world.length >= 15.0, layout
        assert math.hypot(world.goal[0] - world.start[0], world.goal[1] - world.start[1]) > 3.0


def test_maze_corridors_are_one_to_two_metres_wide(small_worlds):
    plan = small_worlds["maze"].plan
    pitch = np.diff(np.unique(plan.anchors[:, 0])).mean()
    inner = [b.thickness for b in plan.blocks if b.thickness < 0.25]
    assert inner and 0.1 - 1e-6 <= min(inner) and max(inner) <= 0.2 + 1e-6
    assert 1.0 <= pitch - max(inner) and pitch - min(inner) <= 2.0


@pytest.mark.parametrize("changes, message", [
    ({"layout": "castle"}, "layout 'castle' is not known"),
    ({"size": 50.0}, "size must be from 8 to 40 m"),
    ({"clearance": 0.45}, "clearance must be above 0 and below 0.4 m"),
    ({"min_path": 30.0, "max_path": 20.0}, "max_path must be above min_path"),
])
def test_parameters_are_checked_in_library_terms(changes, message):
    with pytest.raises(ParameterError, match=message) as raised:
        IndoorParams(**changes)
    assert "--" not in str(raised.value)


def test_an_impossible_request_is_an_input_error(tmp_path):
    params = IndoorParams(layout="hall", size=8.0, min_path=60.0, max_path=70.0, attempts=2)
    with pytest.raises(InputError, match="no layout in 2 draws"):
        write_world(tmp_path / "hall.xml", 0, params)
    assert list(tmp_path.iterdir()) == []


def test_the_suite_seeds_are_held_out_and_cover_every_layout_and_size():
    held_out, tuning = indoor_suite.SEEDS["indoor"], indoor_suite.SEEDS["indoor-tuning"]
    assert len(held_out) >= 100 and not set(held_out) & set(tuning)
    recipes = [indoor_suite.recipe(s) for s in held_out]
    assert {r.layout for r in recipes} == set(LAYOUTS)
    assert max(r.size for r in recipes) == 40.0
    for layout in LAYOUTS:
        assert len({r.size for r in recipes if r.layout == layout}) == len(indoor_suite.SIZES)


def test_the_suite_is_made_once_and_remade_where_changed(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(indoor_suite.SEEDS, "indoor", range(0, 2))
    files = suite_worlds("indoor")
    assert [f.name for f in files] == ["rooms_0000.xml", "office_0001.xml"]
    assert files[0].parent == tmp_path / "logs" / "suites" / f"indoor-v{indoor_suite.VERSION}"
    stamps = [f.stat().st_mtime_ns for f in files]
    files[1].write_text(files[1].read_text().replace("office_0001", "edited"))
    again = suite_worlds("indoor")
    assert again == files and files[0].stat().st_mtime_ns == stamps[0]
    assert "edited" not in files[1].read_text()
    assert world_xml(generate(1, indoor_suite.recipe(1))) == files[1].read_text()


def test_the_hand_made_indoor_worlds_have_a_free_path_for_the_jackal(jackal_radius):
    shipped = suite_worlds("indoor-shipped")
    assert len(shipped) >= 3 and all(p.parent == models_dir() / "worlds" for p in shipped)
    assert set(shipped) <= set(builtin_worlds().values())
    for path in shipped:
        _, length = _free_path(path, jackal_radius)
        assert math.isfinite(length) and length >= 8.0, path.name


def test_the_command_writes_the_world_of_a_layout_and_seed(tmp_path, capsys):
    from apf_mj.cli import main

    out = tmp_path / "maze.xml"
    assert main(["world", "random", "--layout", "maze", "--size", "10", "--seed", "4",
                 "-o", str(out)]) == 0
    assert out.read_text() == world_xml(generate(4, IndoorParams(layout="maze", size=10.0)))
    assert "layout maze" in capsys.readouterr().out
    assert main(["world", "random", "--layout", "hall", "--size", "60", "-o",
                 str(tmp_path / "big.xml")]) == 2
    assert "--size: indoor world size must be from 8 to 40 m" in capsys.readouterr().err
    assert not (tmp_path / "big.xml").exists()
