"""Hostile input, round eighteen: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import dataclasses

import pytest

import apf_mj
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.nav.drive import DiffDrive
from apf_mj.nav.methods import Settings, controller_for, make_controller

DRIVE = DiffDrive(0.05, 0.3, 20.0, 40.0)


@pytest.fixture(scope="module")
def case():
    """The empty world with the diffbot at its start."""
    return apf_mj.load_scenario(builtin_worlds()["empty"], default_robot())


def _refused(call, said: str) -> None:
    with pytest.raises(apf_mj.ParameterError) as raised:
        call()
    assert said in str(raised.value) and "\n" not in str(raised.value)


# Before each: AttributeError or TypeError from inside the controller, naming no argument;
# a NaN, zero or negative radius built a controller that steered on NaN.
@pytest.mark.parametrize(("arguments", "said"), [
    ((3, DRIVE, 0.2), "a method is a name, not int 3"),
    ((None, DRIVE, 0.2), "a method is a name, not NoneType"),
    (("modified", "diffbot", 0.2), "drive must be a DiffDrive, not str"),
    (("modified", DRIVE, "0.2"), "radius must be a finite number > 0 [m], got '0.2'"),
    (("modified", DRIVE, float("nan")), "radius must be a finite number > 0 [m], got nan"),
    (("modified", DRIVE, 0.0), "radius must be a finite number > 0 [m], got 0.0"),
    (("modified", DRIVE, 0.2, -0.1), "half_width must be a finite number > 0 [m], got -0.1"),
    (("modified", DRIVE, 0.2, None, {"eta": 1.0}), "settings must be Settings or None, not dict"),
    (("modified", DRIVE, 0.2, None, None, "circle"), "outline must be Outline or None, not str"),
    (("modified", DRIVE, 0.2, None, Settings().with_values({"track": 1}), None, [0.0]),
     "rays must be RayLayout or None, not list"),
])
def test_make_controller_names_the_argument_of_the_wrong_kind(arguments, said):
    _refused(lambda: make_controller(*arguments), said)


def test_make_controller_still_takes_its_defaults():
    assert make_controller("modified", DRIVE, 0.2).method == "modified"


@pytest.mark.parametrize(("robot", "method", "settings", "said"), [
    ("diffbot", "modified", None, "robot must be a Robot (a scenario's .robot), not str: it has "
                                  "no drive, radius, half_width, outline, max_yaw_rate"),
    (None, "modified", None, "not NoneType"),
    ("case", 5, None, "a method is a name, not int 5"),
    ("case", "escape", {"eta": 1.0}, "settings must be Settings or None, not dict"),
    # An empty mapping was falsy, and quietly the defaults.
    ("case", "escape", {}, "settings must be Settings or None, not dict"),
])
def test_controller_for_names_the_argument_of_the_wrong_kind(case, robot, method, settings,
                                                             said):
    body = case.robot if robot == "case" else robot
    _refused(lambda: controller_for(body, method, settings), said)


@pytest.mark.parametrize(("group", "value", "kind"), [
    ("apf", {"eta": 1.0}, "dict"),
    ("track", 1, "int"),
    ("safety", None, "NoneType"),
])
def test_settings_refuses_a_group_of_another_kind_as_it_is_built(group, value, kind):
    # Before: built, and a TypeError (unhashable type: 'dict') or "must be called with a
    # dataclass" from make_controller or controller_for; only apf_mj.simulate checked it.
    expected = type(getattr(Settings(), group)).__name__
    _refused(lambda: Settings(**{group: value}), f"Settings.{group} must be {expected}, not {kind}")
    _refused(lambda: dataclasses.replace(Settings(), **{group: value}), f"Settings.{group}")


@pytest.mark.parametrize("given", [["eta"], "eta", frozenset({1})])
def test_settings_given_is_a_frozenset_of_names(given):
    # Before: a str or list built, and the next with_values failed with a TypeError.
    _refused(lambda: Settings(given=given), "Settings.given must be a frozenset of setting names")


def test_a_random_world_that_cannot_be_built_is_given_up_after_ten_layouts(tmp_path, capsys,
                                                                           monkeypatch):
    from apf_mj.cli.main import main
    from apf_mj.model import generators

    # Before: all 200 layouts of a 40 m world were drawn, some 4 minutes, before the error;
    # none of them had a free path even for a disc of half the radius asked.
    drawn = []
    draw = generators._draw
    monkeypatch.setattr(generators, "_draw", lambda *args: drawn.append(1) or draw(*args))
    out = tmp_path / "w.xml"
    assert main(["world", "random", "--size", "40", "--density", "0.4", "--clearance", "1.9",
                 "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "gave up on a free path for a disc of radius 1.9 m at obstacle density 0.4: none of " \
           "the first 10 layouts from seed 0 had one even for a disc of radius 0.95 m" in err
    assert len(drawn) == generators.HOPELESS_DRAWS and not out.exists()


def test_a_random_world_found_after_the_first_ten_layouts_is_built_as_before(tmp_path):
    from apf_mj.model import generators

    # Seed 7 at density 0.4 has its free path on the 28th layout; its first ten came near.
    params = generators.RandomWorldParams(density=0.4)
    obstacles, length = generators.generate(7, params)
    assert round(length, 2) == 27.51 and len(obstacles) > 0


@pytest.mark.parametrize(("options", "said"), [
    # Before: 200 cylinders of 0.25-0.5 m on the 4 x 4 m a 6 m world's movers run through.
    (["--size", "6", "--movers", "200"], "200 movers do not fit a 6 m world: its 16 m2 of floor "
                                         "hold at most 13, whose discs of 0.25-0.5 m radius"),
    (["--size", "6", "--movers", "14"], "hold at most 13"),
    # Before: 200 people in an 8 m maze.
    (["--layout", "maze", "--size", "8", "--movers", "200"],
     "200 movers do not fit this 8 m maze: its 51 m2 of floor hold at most 103, whose discs of "
     "0.25 m radius cover 0.4 of it"),
])
def test_movers_that_do_not_fit_the_floor_are_refused(tmp_path, capsys, options, said):
    from apf_mj.cli.main import main

    out = tmp_path / "w.xml"
    assert main(["world", "random", *options, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert said in err and len(err.strip().splitlines()) == 1 and not out.exists()


def test_as_many_movers_as_fit_still_build(tmp_path, capsys):
    from apf_mj.cli.main import main

    out = tmp_path / "w.xml"
    assert main(["world", "random", "--size", "6", "--movers", "13", "-o", str(out)]) == 0
    assert out.read_text().count('"apf_mj:mover:') == 13


@pytest.mark.parametrize(("count", "said"), [(0, "0 chunks"), (1, "1 chunk"), (2, "2 chunks"),
                                             (None, "an unknown number of chunks")])
def test_a_count_is_said_in_words(count, said):
    from apf_mj.errors import counted

    assert counted(count, "chunk") == said


def test_info_and_recover_of_one_chunk_say_it_in_the_singular(tmp_path, capsys):
    from apf_mj.cli.main import main
    from apf_mj.record.reader import salvage

    # Before: "TORN: salvaged 1 complete chunks (the file ends in a cut record or before its
    # summary (torn))" and "2 messages on 1 topics".
    whole = tmp_path / "whole.mcap"
    main(["run", "--world", "empty", "--time-limit", "0.5", "--out", str(whole)])  # a timeout
    assert whole.exists()
    capsys.readouterr()
    data = whole.read_bytes()
    torn = tmp_path / "torn.mcap"
    for cut in range(64, len(data)):  # the shortest cut that keeps one chunk
        torn.write_bytes(data[:cut])
        if salvage(torn).chunks == 1:
            break
    assert main(["info", str(torn)]) == 0
    out = capsys.readouterr().out
    assert "TORN: salvaged 1 complete chunk; the file ends in a cut record" in out
    assert main(["recover", str(torn), str(tmp_path / "back.mcap")]) == 0
    assert "salvaged 1 complete chunk)" in capsys.readouterr().out


_RING = '''      <replicate count="36" euler="0 0 0.17453292519943295" sep="_">
        <site name="ray" class="ray" pos="0 0 0.15" zaxis="1 0 0"/>
      </replicate>
'''


def _diffbot_with(tmp_path, change) -> str:
    """The shipped diffbot, its text changed by ``change``, written in ``tmp_path``."""
    text = default_robot().read_text()
    assert _RING in text
    robot = tmp_path / "robot.xml"
    robot.write_text(change(text))
    return str(robot)


@pytest.mark.parametrize(("change", "said"), [
    # Before: each ran, on a scan of the floor (rays down) or of nothing (up), or of rays
    # that swept round the wheel as it turned: stuck or a timeout, with no word of why.
    (lambda t: t.replace('zaxis="1 0 0"/>\n      </replicate>', 'zaxis="0 0 -1"/>\n'
                         '      </replicate>'),
     "robot rangefinder 'ray_00' points 90 degrees below level, more than the 5 degrees"),
    (lambda t: t.replace('<rangefinder name="ray" site="ray" cutoff="5"/>',
                         '<rangefinder name="ray" site="ray" cutoff="5"/>'
                         '<rangefinder name="up" site="laser"/>'),
     "robot rangefinder 'up' points 90 degrees above level"),
    (lambda t: t.replace(_RING, "").replace(
        '<geom name="left_wheel" class="wheel"/>',
        '<geom name="left_wheel" class="wheel"/>' + _RING),
     "robot rangefinder 'ray_00' is on body 'left_wheel', which moves on its joint"),
])
def test_rays_that_do_not_lie_level_on_the_chassis_are_refused(tmp_path, capsys, change,
                                                               said):
    from apf_mj.cli.main import main

    robot = _diffbot_with(tmp_path, change)
    assert main(["run", "--world", "empty", "--robot", robot, "--time-limit", "0.1",
                 "--no-record"]) == 2
    err = capsys.readouterr().err
    assert said in err and len(err.strip().splitlines()) == 1


def test_rays_tilted_a_little_or_on_a_fixed_body_still_load(tmp_path):
    from apf_mj.model.world import load_scenario

    # 3 degrees down, on a body welded to the chassis (no joint).
    tilted = _diffbot_with(tmp_path, lambda t: t.replace(_RING, "").replace(
        '<site name="laser"', '<body name="mast_top" pos="0 0 0.15">'
        + _RING.replace('pos="0 0 0.15" zaxis="1 0 0"', 'pos="0 0 0" zaxis="1 0 -0.0524"')
        + '</body><site name="laser"'))
    case = load_scenario(builtin_worlds()["empty"], tilted)
    assert case.robot.ray_count == 36


@pytest.mark.parametrize(("name", "meant"), [
    # Before: "unknown parameter 'apf.eta' (did you mean 'safety'?)"; 'apf/eta' none at all.
    ("apf.eta", "eta"), ("apf/eta", "eta"), ("foo.eta", "eta"),
    ("heading:cruise_speed", "cruise_speed"),
])
def test_a_setting_with_a_group_before_it_is_meant_as_the_name_alone(tmp_path, capsys, name,
                                                                     meant):
    from apf_mj.cli.main import main

    assert main(["run", "--world", "empty", "--set", f"{name}=1.5", "--no-record"]) == 2
    err = capsys.readouterr().err
    assert f"unknown parameter {name!r} (parameters are named without a group: did you mean " \
           f"{meant!r}?)" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(apf_mj.ParameterError, match="named without a group"):
        Settings().with_values({name: 1.5}, text=False)


def test_a_setting_in_another_case_is_still_suggested():
    with pytest.raises(apf_mj.ParameterError, match=r"'ETA' \(did you mean 'eta'\?\)"):
        Settings().with_values({"ETA": 1.5})


def test_a_count_of_boxes_is_said_as_boxes():
    from apf_mj.errors import counted

    assert counted(1, "wall box") == "1 wall box" and counted(3, "wall box") == "3 wall boxes"


def test_one_world_of_a_count_and_one_wall_box_are_said_in_the_singular(tmp_path, capsys):
    from apf_mj.cli.main import main

    # Before: "1 worlds, seeds 0..0" and "1 wall boxes from ...".
    assert main(["world", "random", "--count", "1", "--size", "6", "-o",
                 str(tmp_path / "one")]) == 0
    assert "one: 1 world, seed 0, density 0.1" in capsys.readouterr().out
    image = tmp_path / "m.pgm"
    cells = bytearray(b"\xfe" * 40 * 40)
    cells[20 * 40:20 * 40 + 20] = b"\x00" * 20  # one wall, half across
    image.write_bytes(b"P5\n40 40\n255\n" + bytes(cells))
    source = tmp_path / "m.yaml"
    source.write_text("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                      "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    assert main(["world", "import-map", str(source), "-o", str(tmp_path / "m.xml"),
                 "--start", "0.5,0.5,0", "--goal", "1.5,1.5"]) == 0
    assert ": 1 wall box from " in capsys.readouterr().out


def test_a_grid_setting_with_a_group_before_it_is_meant_as_the_name_alone(tmp_path, capsys):
    from apf_mj.cli.main import main

    # Before: "--grid 'apf.eta=1': unknown parameter 'apf.eta'; did you mean 'safety'?".
    assert main(["sweep", "--suite", "basic", "--grid", "apf.eta=1,2", "--jobs", "1",
                 "--out", str(tmp_path / "s")]) == 2
    assert "unknown parameter 'apf.eta'; parameters are named without a group: did you mean " \
           "'eta'?" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_run_bench_of_no_methods_says_none_were_given():
    # Before: "methods: unknown none given; known: ...".
    with pytest.raises(apf_mj.ParameterError) as raised:
        apf_mj.run_bench(["empty"], [])
    assert str(raised.value).startswith("methods: none given; known: classic, modified")
    with pytest.raises(apf_mj.ParameterError, match="methods: unknown 'foo'; known: "):
        apf_mj.run_bench(["empty"], ["foo"])


def test_an_unnamed_geom_is_named_once_by_its_number(tmp_path, capsys):
    from apf_mj.cli.main import main

    # Before: "geom geom 1 (unnamed) has size 1e+30 1 1".
    text = builtin_worlds()["empty"].read_text().replace(
        "</worldbody>", '<geom type="box" pos="2 2 0.25" size="1e30 1 1"/></worldbody>')
    world = tmp_path / "w.xml"
    world.write_text(text)
    assert main(["run", "--world", str(world), "--no-record"]) == 2
    err = capsys.readouterr().err
    assert ": geom 1 (unnamed) has size 1e+30 1 1: every value must be finite" in err


@pytest.mark.parametrize(("call", "said"), [
    # Before: TypeError (must be real number, not str) from math.isfinite, naming nothing.
    (lambda g, i, m: g.RandomWorldParams(size="20"), "random world size must be a number"),
    (lambda g, i, m: g.RandomWorldParams(min_size="a"), "random world min_size must be a number"),
    (lambda g, i, m: i.IndoorParams(clearance="a"), "indoor world clearance must be a number"),
    (lambda g, i, m: i.IndoorParams(layout=["rooms"]), "layout ['rooms'] is not known"),
    (lambda g, i, m: i.IndoorParams(attempts=1.5), "indoor world attempts must be a whole number"),
    # Before: ValueError (too many values to unpack).
    (lambda g, i, m: m.MoverParams(2, "1-2"), "mover speeds must be two numbers (LO, HI)"),
    (lambda g, i, m: m.MoverParams(2, ("a", 1)), "a mover speed must be a number, got 'a'"),
    # Before: AttributeError ('dict' object has no attribute 'start'), or an AssertionError.
    (lambda g, i, m: g.generate(0, {"size": 10}), "params must be RandomWorldParams, not dict"),
    (lambda g, i, m: i.generate(0, g.RandomWorldParams()), "params must be IndoorParams, not "
                                                            "RandomWorldParams"),
    (lambda g, i, m: m.scattered_with_movers(0, None, m.MoverParams(1)),
     "params must be RandomWorldParams, not NoneType"),
    (lambda g, i, m: m.scattered_with_movers(0, g.RandomWorldParams(size=6), 3),
     "movers must be MoverParams, not int"),
    # Before: ValueError (Unknown format code 'd' / expected non-negative integer).
    (lambda g, i, m: m.dynabarn("1"), "seed must be a whole number >= 0, got '1'"),
    (lambda g, i, m: m.dynabarn(-1), "seed must be a whole number >= 0, got -1"),
    (lambda g, i, m: i.generate("1", i.IndoorParams()), "seed must be a whole number >= 0"),
    # Before: TypeError (expected str, bytes or os.PathLike object, not int).
    (lambda g, i, m: g.write_world(3, 0, g.RandomWorldParams(size=6)),
     "world file must be str or PathLike, not int"),
])
def test_the_world_generators_name_an_argument_of_the_wrong_kind(call, said):
    from apf_mj.model import generators, indoor, moving_worlds

    _refused(lambda: call(generators, indoor, moving_worlds), said)


# Built directly, a controller took parts of any kind: TypeError or AttributeError from inside
# (a dict for its field's gains, a name for its drive, a number for its safety layer), or a
# radius of '0.2' or NaN that it steered on.
@pytest.mark.parametrize(("kind", "parts", "extra", "said"), [
    ("field", ("modified", {}, DRIVE, 0.2), {}, "params must be ApfParams, not dict"),
    ("field", ("modified", "APF", "diff", 0.2), {}, "drive must be DiffDrive, not str"),
    ("field", ("modified", "apf", DRIVE, 0.2), {}, "params must be ApfParams, not str"),
    ("field", ("modified", "APF", DRIVE, "0.2"), {}, "radius must be a finite number > 0"),
    ("field", ("modified", "APF", DRIVE, float("nan")), {}, "got nan"),
    ("field", ("modified", "APF", DRIVE, 0.2), {"safety": 3}, "safety must be SafetyParams"),
    ("field", ("modified", "APF", DRIVE, 0.2), {"heading": {}}, "heading must be HeadingParams"),
    ("field", ("modified", "APF", DRIVE, 0.2), {"outline": (0.2, 0.2)}, "outline must be Outline"),
    ("field", ("modified", "APF", DRIVE, 0.2), {"yaw_limit": 0.0}, "yaw_limit must be a number"),
    ("escape", ("escape", "APF", DRIVE, 0.2), {"escape": {}}, "escape must be EscapeParams"),
    ("tracked", ("modified", "APF", DRIVE, 0.2), {"tracking": 1}, "tracking must be TrackParams"),
])
def test_a_controller_built_directly_names_the_part_of_the_wrong_kind(kind, parts, extra, said):
    from apf_mj.nav.controller import Controller
    from apf_mj.nav.escape import EscapeController
    from apf_mj.nav.fields import ApfParams
    from apf_mj.nav.moving import TrackedController

    cls = {"field": Controller, "escape": EscapeController, "tracked": TrackedController}[kind]
    method, params, drive, radius = parts
    params = ApfParams() if params == "APF" else params
    _refused(lambda: cls(method, params, drive, radius, **extra), said)
    assert cls(method, ApfParams(), DRIVE, 0.2).radius == 0.2  # the parts it takes
