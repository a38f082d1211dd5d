"""Generated moving worlds: DynaBARN-like, scattered with movers, indoor with people."""

from __future__ import annotations

import math

import numpy as np
import pytest

from apf_mj.cli import main
from apf_mj.model import generators, indoor
from apf_mj.model.moving_worlds import (
    MoverParams,
    dynabarn,
    indoor_with_people,
    scattered_with_movers,
)
from apf_mj.model.resources import default_robot, suite_names
from apf_mj.model.world import first_containing, load_scenario
from apf_mj.movers.paths import Scripted


def load(tmp_path, text, name="w.xml"):
    path = tmp_path / name
    path.write_text(text)
    return load_scenario(path, default_robot())


@pytest.mark.parametrize(("compact", "start", "goal", "box"), [
    (False, (11.0, 0.0), (-9.0, 0.0), ((-10.0, -10.0), (10.0, 10.0))),
    (True, (-2.25, 3.0), (-2.25, 13.0), ((-6.25, 4.5), (1.75, 11.5))),
])
def test_a_dynabarn_world_has_two_to_five_posts_of_half_a_metre_and_is_seeded(
        tmp_path, compact, start, goal, box):
    text, count = dynabarn(3, compact)
    assert dynabarn(3, compact)[0] == text and dynabarn(4, compact)[0] != text
    assert dynabarn(3, not compact)[0] != text
    scenario = load(tmp_path, text)
    assert 2 <= count <= 5 and len(scenario.movers) == count and not scenario.obstacles
    assert scenario.start.xy == pytest.approx(start)
    assert scenario.goal == pytest.approx(goal)
    lower, upper = np.array(box)
    for mover in scenario.movers:
        assert mover.kind == "cylinder" and mover.radius == pytest.approx(0.5)
        assert mover.spec.motion == "curve" and max(mover.spec.speeds) <= 1.5
        assert math.dist(mover.start[:2], scenario.start.xy) >= 2.0
        points = np.array(mover.spec.points)
        assert (points >= lower).all() and (points <= upper).all()
        where, _ = Scripted([mover.spec]).at(0.0)  # the body stands where its curve starts
        assert where[0] == pytest.approx(mover.start[:2], abs=1e-3)


def test_movers_leave_a_worlds_static_part_as_it_was(tmp_path):
    params = generators.RandomWorldParams(size=10.0, density=0.05)
    obstacles, length = generators.generate(2, params)
    plain = generators.world_xml(2, params, obstacles, length)
    text, _ = scattered_with_movers(2, params, MoverParams(3, (0.5, 1.0)))
    static = load(tmp_path, plain, "plain.xml")
    moving = load(tmp_path, text, "moving.xml")
    assert [(o.name, tuple(o.pos)) for o in moving.obstacles] == [
        (o.name, tuple(o.pos)) for o in static.obstacles]
    assert len(moving.movers) == 3
    assert all(0.5 <= v <= 1.0 for m in moving.movers for v in m.spec.speeds)


def test_people_walk_between_rooms_on_routes_clear_of_the_walls(tmp_path):
    params = indoor.IndoorParams(layout="rooms", size=12.0)
    text, _ = indoor_with_people(5, params, MoverParams(4))
    scenario = load(tmp_path, text)
    assert 1 <= len(scenario.movers) <= 4
    for person in scenario.movers:
        assert person.person and person.kind == "capsule"
        route = np.array([person.start[:2], *person.spec.points])
        samples = np.concatenate([np.linspace(a, b, 10) for a, b in zip(route, route[1:],
                                                                           strict=False)])
        ring = [samples + 0.25 * np.array([math.cos(t), math.sin(t)])
                for t in np.linspace(0, 2 * math.pi, 8, endpoint=False)]
        points = np.concatenate([samples, *ring])
        assert first_containing(scenario.obstacles, np.c_[points, np.full(len(points), 0.2)]
                                ) is None


def test_the_command_line_writes_moving_worlds_and_names_a_bad_speed(tmp_path, capsys):
    assert main(["world", "dynabarn", "--seed", "1", "-o", str(tmp_path / "d.xml")]) == 0
    assert "moving cylinders" in capsys.readouterr().out
    assert main(["world", "dynabarn", "--seed", "1", "--compact", "-o",
                 str(tmp_path / "c.xml")]) == 0
    assert load_scenario(tmp_path / "c.xml", default_robot()).goal == pytest.approx(
        [-2.25, 13.0])
    out = tmp_path / "r.xml"
    assert main(["world", "random", "--size", "10", "--movers", "2", "--mover-speed", "1",
                 "-o", str(out)]) == 0
    assert len(load_scenario(out, default_robot()).movers) == 2
    assert main(["world", "random", "--movers", "2", "--mover-speed", "3-1",
                 "-o", str(tmp_path / "x.xml")]) == 2
    assert "--mover-speed" in capsys.readouterr().err
    assert {"dynabarn", "dynabarn-tuning", "dynamic", "dynamic-tuning", "people",
            "people-tuning"} <= set(suite_names())


def test_the_report_counts_fault_apart_and_scores_as_barn_does():
    from apf_mj.bench.moving_report import barn_style_score, moving_markdown

    base = {"method": "m", "start": [0.0, 0.0, 0.0], "goal": [10.0, 0.0],
            "min_mover_distance": 0.3, "path_ratio": None}
    runs = [dict(base, status="reached", reached=True, sim_time=20.0, path_ratio=1.1),
            dict(base, status="collision", reached=False, sim_time=5.0, at_fault=True),
            dict(base, status="collision", reached=False, sim_time=6.0, at_fault=False,
                 min_person_distance=0.0, time_near_person=1.5)]
    assert barn_style_score(runs[0]) == pytest.approx(5.0 / 20.0)  # T_opt 5 s, T in 10-40
    assert barn_style_score(dict(runs[0], sim_time=3.0)) == pytest.approx(0.5)
    assert barn_style_score(runs[1]) == 0.0
    (row,) = [line for line in moving_markdown(runs, ["m"]) if line.startswith("| m |")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2:5] == ["1/3 (33.3 %)", "1 (33.3 %)", "1"]
    assert cells[6:] == ["0.00", "1.50", "1.10", "0.083"]


def test_a_run_tracks_by_default_where_the_world_moves_and_not_where_it_stands(tmp_path,
                                                                              capsys):
    import json

    moving = tmp_path / "moving.xml"
    moving.write_text(dynabarn(3)[0])
    static = tmp_path / "static.xml"
    params = generators.RandomWorldParams(size=10.0, density=0.05)
    static.write_text(generators.world_xml(2, params, *generators.generate(2, params)))
    chosen = {}
    for name, world, extra in [("moving", moving, []), ("static", static, []),
                               ("moving, off", moving, ["--set", "track=0"]),
                               ("static, on", static, ["--set", "track=1"])]:
        code = main(["run", "--world", str(world), "--method", "escape", "--time-limit", "0.1",
                     "--no-record", "--json", *extra])
        record = json.loads(capsys.readouterr().out)
        assert code == 1 and record["status"] == "timeout", name
        chosen[name] = record["settings"]["track"]
    assert chosen == {"moving": 1, "static": 0, "moving, off": 0, "static, on": 1}
