"""Hostile input, round thirteen: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import one_error

from apf_mj.cli import main
from apf_mj.errors import ParameterError
from apf_mj.model.resources import builtin_worlds, default_robot, robot_path
from apf_mj.model.sdf import read_sdf
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import Settings
from apf_mj.nav.noise import NoiseParams

_MAP = ("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: {negate}\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def _import_map(tmp_path: Path, pixels: str, negate: int = 0) -> list[str]:
    """``world import-map`` of a 3 x 3 text PGM whose first pixel is ``pixels``."""
    (tmp_path / "m.pgm").write_text(f"P2\n3 3\n255\n{pixels} " + "254 " * 8 + "\n")
    (tmp_path / "m.yaml").write_text(_MAP.format(negate=negate))
    return ["world", "import-map", str(tmp_path / "m.yaml"), "-o", str(tmp_path / "w.xml"),
            "--start", "0.15,0.15,0", "--goal", "0.25,0.25", "--clearance", "0.01"]


@pytest.mark.parametrize("pixel", ["-1", "1.5", "nan", "inf", "-inf"])
@pytest.mark.parametrize("negate", [0, 1])
def test_a_text_pgm_pixel_that_is_no_whole_number_in_range_is_refused(tmp_path, capsys,
                                                                      pixel, negate):
    # Before: -1, 1.5 and nan were taken (nan as an unknown cell, -1 negated as more than
    # white), so a corrupt map became a world without a word.
    assert main(_import_map(tmp_path, pixel, negate)) == 2
    line = one_error(capsys)
    assert f"image {tmp_path / 'm.pgm'}: the PGM has a pixel that is not a whole number" in line \
        or (pixel == "inf" and "above its maximum" in line), line
    assert not (tmp_path / "w.xml").exists()


def test_a_text_pgm_of_whole_pixels_still_imports(tmp_path, capsys):
    assert main(_import_map(tmp_path, "0")) == 0
    assert (tmp_path / "w.xml").is_file()


def _sdf(body: str, head: str = "") -> str:
    return f"""{head}<sdf version="1.9"><world name="w">{body}</world></sdf>\n"""


_CRATE = ('<model name="crate"><static>1</static>{pose}<link name="l"><collision name="c">'
          '<geometry><box><size>1 1 1</size></box></geometry></collision></link></model>')


@pytest.mark.parametrize("encoding", ["bogus", "latin-9"])
def test_an_sdf_declaring_an_encoding_python_lacks_is_one_line(tmp_path, capsys, encoding):
    # Before: LookupError from expat, a traceback.
    source = tmp_path / "w.world"
    source.write_text(_sdf("", f'<?xml version="1.0" encoding="{encoding}"?>'))
    out = tmp_path / "w.xml"
    assert main(["world", "import-sdf", str(source), "-o", str(out)]) == 2
    line = one_error(capsys)
    assert f"SDF file {source}: unknown encoding: {encoding} in its XML declaration" in line
    assert not out.exists()


@pytest.mark.parametrize(("body", "said"), [
    ("<model>", "mismatched tag"),
    ("</world></sdf><sdf>", "junk after document element"),
])
def test_malformed_sdf_says_what_the_parser_found(tmp_path, capsys, body, said):
    source = tmp_path / "w.world"
    source.write_text(_sdf(body))
    assert main(["world", "import-sdf", str(source), "-o", str(tmp_path / "w.xml")]) == 2
    line = one_error(capsys)
    assert "malformed XML at line" in line and f"({said}" in line, line


def test_an_external_entity_is_named_not_just_malformed(tmp_path, capsys):
    source = tmp_path / "w.world"
    source.write_text('<?xml version="1.0"?><!DOCTYPE l [<!ENTITY x SYSTEM "file:///etc/passwd">'
                      ']><sdf><world name="w"><model name="&x;"/></world></sdf>')
    assert main(["world", "import-sdf", str(source), "-o", str(tmp_path / "w.xml")]) == 2
    assert "(reference to external entity in attribute)" in one_error(capsys)


@pytest.mark.parametrize("degrees", ["yes", "on", "2", ""])
def test_a_pose_degrees_that_is_neither_true_nor_false_is_left_out(tmp_path, degrees):
    # Before: anything but 1/true read as false: 90 became 90 radians without a word.
    source = tmp_path / "w.world"
    source.write_text(_sdf(_CRATE.format(pose=f'<pose degrees="{degrees}">1 2 0 0 0 90</pose>')))
    conversion = read_sdf(source)
    assert conversion.shapes == []
    assert conversion.skipped == [f"model 'crate': pose degrees={degrees!r} is neither true "
                                  "nor false"]


@pytest.mark.parametrize("degrees", ["false", "0", " TRUE "])
def test_a_pose_degrees_of_true_or_false_is_read(tmp_path, degrees):
    source = tmp_path / "w.world"
    source.write_text(_sdf(_CRATE.format(pose=f'<pose degrees="{degrees}">1 2 0 0 0 1</pose>')))
    assert len(read_sdf(source).shapes) == 1


@pytest.mark.parametrize(("body", "said"), [
    ('<actor name="walker"><skin><filename>walk.dae</filename></skin></actor>',
     "actor 'walker': actors (moving people) are not converted"),
    ('<model name="m"><static>1</static><include><uri>model://box</uri></include></model>',
     "model 'm': include 'model://box': included models are not converted"),
    ('</world><world name="second"><model name="m"><static>1</static></model>',
     "world 'second': only the first world is converted"),
])
def test_what_an_sdf_holds_that_is_not_converted_is_said(tmp_path, body, said):
    # Before: an actor, an include inside a model and a second world went without a word.
    source = tmp_path / "w.world"
    source.write_text(_sdf(body))
    assert read_sdf(source).skipped == [said]


_FOOTPRINT = '<geom name="footprint" class="footprint"/>'


@pytest.mark.parametrize(("footprint", "said"), [
    ('<geom name="footprint" class="footprint" euler="1.5708 0 0"/>',
     "robot footprint cylinder must stand upright (its axis along the chassis' z)"),
    ('<geom name="footprint" class="footprint" type="box" size="0.3 0.1 0.1" euler="0 0 1.5708"/>',
     "robot footprint box must have its sides along the chassis' x, y and z (not turned or "
     "tilted)"),
    ('<geom name="footprint" class="footprint" type="box" size="0.2 0.2 0.1" pos="3 0 0.05"/>',
     "robot footprint box must be centred over the chassis' origin (pos x, y = 0), got 3, 0"),
])
def test_a_footprint_its_outline_would_misstate_is_refused(tmp_path, capsys, footprint, said):
    # Before: each ran, the clearance measured from an outline the robot does not have (a box
    # turned a quarter, one lying 3 m ahead, a cylinder on its side taken as standing).
    text = default_robot().read_text()
    assert _FOOTPRINT in text
    robot = tmp_path / "r.xml"
    robot.write_text(text.replace(_FOOTPRINT, footprint))
    assert main(["run", "--world", "empty", "--robot", str(robot), "--no-record"]) == 2
    assert one_error(capsys) == f"apf-mj: error: robot file {robot}: {said}"


def test_a_footprint_on_a_wheel_is_refused(tmp_path, capsys):
    # Before: taken, its outline spinning with the wheel.
    text = default_robot().read_text()
    wheel = '<geom name="left_wheel" class="wheel"/>'
    robot = tmp_path / "r.xml"
    robot.write_text(text.replace(_FOOTPRINT, "").replace(wheel, wheel + _FOOTPRINT))
    assert main(["run", "--world", "empty", "--robot", str(robot), "--no-record"]) == 2
    assert one_error(capsys).endswith("robot footprint geom must be on the chassis body "
                                      "'robot/chassis' (the one with the free joint), not on "
                                      "'robot/left_wheel'")


@pytest.mark.parametrize("robot", ["diffbot", "diffbot_lidar", "jackal"])
def test_the_shipped_footprints_pass(robot):
    assert load_scenario(builtin_worlds()["empty"], robot_path(robot)).robot.radius > 0


@pytest.mark.parametrize(("setting", "said"), [
    # Before: OverflowError, MemoryError or "Maximum allowed dimension exceeded", a traceback.
    ("resolution=1e-308", "--set resolution: resolution 1e-308 m is too fine for world clutter"),
    ("resolution=1e308",
     "--set resolution: resolution 1e+308 m is coarser than the whole map of world clutter"),
    ("margin=1e308", "--set margin: margin 1e+308 m and comfort 0.5 m grow the map's walls by"),
    ("margin=1e4", "cells of 0.1 m, more than the 1,000 allowed"),
    ("comfort=1e308", "--set comfort: margin 0 m and comfort 1e+308 m grow the map's walls by"),
    ("unknown_weight=1e308", "--set: parameter unknown_weight must be at most 1e+06, got 1e+308"),
])
def test_escape_settings_beyond_reason_are_refused_before_the_run(tmp_path, capsys, setting,
                                                                  said):
    out = tmp_path / "x.mcap"
    assert main(["run", "--world", "clutter", "--method", "escape", "--set", setting,
                 "--time-limit", "0.2", "--out", str(out)]) == 2
    line = one_error(capsys)
    assert line.startswith("apf-mj: error: --set") and said in line, line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("lookahead", [1e9, 1e308])
def test_an_endless_lookahead_runs_as_a_long_one(lookahead):
    # Before: the way down the plan was given room for lookahead / resolution cells up front:
    # MemoryError at 1e9 m, "negative dimensions" at 1e308 m. No way is longer than the grid.
    from apf_mj import api
    from apf_mj.sim.config import RunConfig

    config = RunConfig(time_limit=1.0)
    far = api.simulate("clutter", method="escape", settings={"lookahead": lookahead},
                       config=config)
    near = api.simulate("clutter", method="escape", settings={"lookahead": 1e4}, config=config)
    assert far.status == near.status == "timeout"
    assert far.path_length == pytest.approx(near.path_length)


@pytest.mark.parametrize(("name", "close"), [("etaa", "eta"), ("ETA", "eta"),
                                             ("stuck_windw", "stuck_window"),
                                             ("cruise-speed", "cruise_speed")])
def test_a_setting_name_close_to_a_real_one_is_told_the_real_one(capsys, name, close):
    # Before: "unknown parameter 'etaa'; known: " and all 94 names, none singled out.
    assert main(["run", "--world", "empty", "--set", f"{name}=1", "--no-record"]) == 2
    assert one_error(capsys).startswith(f"apf-mj: error: --set: unknown parameter {name!r} "
                                        f"(did you mean {close!r}?); known: k, d, eta")


def test_a_setting_name_like_none_is_not_told_one(capsys):
    assert main(["run", "--world", "empty", "--set", "zzzz=1", "--no-record"]) == 2
    assert one_error(capsys).startswith("apf-mj: error: --set: unknown parameter 'zzzz'; known:")


@pytest.mark.parametrize("setting", ["carve=99999999999999999999", "track_confirm=1e19",
                                     "track_evidence=-99999999999999999999"])
def test_a_whole_number_setting_beyond_64_bits_is_refused(tmp_path, capsys, setting):
    # Before: numba's "Int value is too large" (or a failed type inference), a traceback, in
    # the first step of a world with movers; 1e19 was "not a whole number".
    name = setting.split("=")[0]
    world = tmp_path / "w.xml"
    assert main(["world", "random", "--movers", "2", "--size", "10", "-o", str(world)]) == 0
    capsys.readouterr()
    assert main(["run", "--world", str(world), "--method", "escape", "--set", setting,
                 "--time-limit", "0.5", "--no-record"]) == 2
    assert one_error(capsys).startswith(f"apf-mj: error: --set: parameter {name} must be "
                                        "within +-2**63")


def test_a_whole_number_setting_in_exponent_form_is_the_number_it_spells():
    assert Settings().with_values({"carve": "1e3"}).escape.carve == 1000
    assert Settings().with_values({"carve": "9223372036854775807"}).escape.carve == 2**63 - 1


def test_a_float_setting_of_an_endless_int_is_refused_not_an_overflow():
    # Before: OverflowError (int too large to convert to float) from the dataclass itself.
    with pytest.raises(ParameterError, match="range_noise must be within"):
        NoiseParams(range_noise=10**400)


def test_bench_barn_refuses_two_worlds_of_one_index(tmp_path, capsys):
    # Before: world_01.world and world_1.world were both index 1; whichever the folder listed
    # last ran, without a word.
    worlds = tmp_path / "worlds"
    worlds.mkdir()
    for name in ("world_1.world", "world_01.world"):
        (worlds / name).write_text(_sdf(""))
    assert main(["bench", "barn", str(worlds), "--jobs", "1", "--no-plots",
                 "--out", str(tmp_path / "out")]) == 2
    assert one_error(capsys) == (f"apf-mj: error: bench barn {worlds}: world_01.world and "
                                 "world_1.world are both world 1; keep one")
    assert not (tmp_path / "out").exists()


def test_a_backward_range_of_worlds_says_so(tmp_path, capsys):
    # Before: "expected at least one world index", of a range that named four.
    assert main(["bench", "barn", str(tmp_path), "--worlds", "5-2"]) == 2
    assert one_error(capsys) == ("apf-mj: error: argument --worlds: range 5-2 runs backwards; "
                                 "write 2-5")


def _mcap(path: Path, metadata: dict[str, dict[str, str]], topic: str = "/robot/pose") -> Path:
    """A complete MCAP file of another tool: one message, and ``metadata`` records."""
    from mcap.writer import CompressionType, Writer

    with path.open("wb") as file:
        writer = Writer(file, compression=CompressionType.ZSTD)
        writer.start(profile="", library="another tool")
        schema = writer.register_schema("foxglove.PoseInFrame", "jsonschema", b"{}")
        channel = writer.register_channel(topic, "json", schema)
        writer.add_message(channel, log_time=0, publish_time=0, data=b"{}")
        for name, values in metadata.items():
            writer.add_metadata(name, values)
        writer.finish()
    return path


@pytest.mark.parametrize("outcome", [
    {"status": "reached", "sim_time": '"abc"', "path_length": "null", "final_distance": "[1]"},
    {"sim_time": "1" * 5000},  # more digits than Python turns into an int
    {"status": "[" * 100_000 + "]" * 100_000},  # deeper than Python's JSON reader goes
])
@pytest.mark.parametrize("as_json", [False, True])
def test_info_of_an_outcome_of_odd_values_is_a_summary(tmp_path, capsys, outcome, as_json):
    # Before: "Unknown format code 'f' for object of type 'str'", "Exceeds the limit (4300
    # digits)" and RecursionError, each a traceback.
    recording = _mcap(tmp_path / "x.mcap", {"outcome": outcome})
    assert main(["info", *(["--json"] if as_json else []), str(recording)]) == 0
    out = capsys.readouterr().out
    assert "outcome" in out and "Traceback" not in out


def test_info_escapes_control_characters_a_file_holds(tmp_path, capsys):
    # Before: a topic or a scenario value with an escape sequence or a line break in it went
    # to the terminal as it was: it could recolour the terminal or forge a line of the summary.
    recording = _mcap(tmp_path / "x.mcap", {"scenario": {"world": "\x1b[31mred\noutcome fake"}},
                      topic="/a\x1b[2Jb")
    assert main(["info", str(recording)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out
    assert r"/a\x1b[2Jb" in out and r"world \x1b[31mred\noutcome fake" in out


def test_info_of_another_tool_s_complete_file_does_not_call_it_unfinished(tmp_path, capsys):
    # Before: "complete", then "the run did not finish the file" of the same file.
    assert main(["info", str(_mcap(tmp_path / "x.mcap", {}))]) == 0
    out = capsys.readouterr().out
    assert "did not finish" not in out
    assert "outcome   none recorded (no scenario either: not a recording of apf-mj run?)" in out


def test_definition_copies_nested_too_deeply_are_left_out():
    from apf_mj.record.definitions import from_metadata

    assert from_metadata({"schema/1": "[" * 100_000 + "]" * 100_000}) == ([], [])


def test_a_goal_from_a_viewer_nested_too_deeply_is_refused_as_not_json():
    from apf_mj.record.live import goal_of

    with pytest.raises(ValueError, match="not a JSON message"):
        goal_of(b"[" * 100_000 + b"]" * 100_000)


@pytest.mark.parametrize(("speed", "said"), [("1e-3", "0.001-0.001"), ("1e-3-2", "0.001-2"),
                                             ("1E-1-1", "0.1-1"), ("0.5-1.5", "0.5-1.5")])
def test_a_mover_speed_with_a_negative_exponent_is_one_number(tmp_path, capsys, speed, said):
    # Before: 1e-3 was cut at its exponent's minus, into '1e' and '3': "expected LO-HI".
    world = tmp_path / "w.xml"
    assert main(["world", "random", "--movers", "1", f"--mover-speed={speed}", "--size", "10",
                 "-o", str(world)]) == 0
    assert f"1 movers at {said} m/s" in capsys.readouterr().out


def test_a_negative_mover_speed_is_out_of_range_not_malformed(tmp_path, capsys):
    assert main(["world", "random", "--movers", "1", "--mover-speed=-1", "-o",
                 str(tmp_path / "w.xml")]) == 2
    assert "--mover-speed: mover speeds must satisfy 0 < LO <= HI <= 5 m/s" in one_error(capsys)
    assert list(tmp_path.iterdir()) == []


def test_numpy_scalars_and_fractions_are_numbers_to_the_parameters():
    # Before: "run setting control_period must be a number, got np.float32(0.02)" (and
    # np.int64 likewise): NumPy's scalars other than float64 were no numbers.
    import json
    from fractions import Fraction

    from apf_mj.sim.config import RunConfig

    config = RunConfig(time_limit=np.int64(5), control_period=np.float32(0.02))
    noise = NoiseParams(range_noise=Fraction(1, 10), noise_seed=np.int64(3))
    assert (type(config.time_limit), type(config.control_period)) == (int, float)
    assert (noise.range_noise, noise.noise_seed, type(noise.noise_seed)) == (0.1, 3, int)
    json.dumps([config.control_period, noise.noise_seed])  # plain numbers: JSON takes them


def test_numpy_s_true_is_no_number_either():
    with pytest.raises(ParameterError, match="range_noise must be a number, got np.True_"):
        NoiseParams(range_noise=np.bool_(True))


@pytest.mark.parametrize("start", [(np.bool_(True), 0.0, 0.0), ("1", 0, 0), (0, None, 0)])
def test_a_start_of_a_bool_a_str_or_none_is_refused_by_the_api(start):
    # Before: NumPy's True was taken as x = 1 m.
    from apf_mj import api

    with pytest.raises(ParameterError, match="start must be 3 finite numbers"):
        api.scenario("empty", start=start)


@pytest.mark.parametrize("setting", ["resolution=1e-308", "margin=1e308"])
def test_perf_checks_the_escape_map_as_a_run_does(capsys, setting):
    # Before: perf built the escape map unchecked: OverflowError, "Maximum allowed size".
    assert main(["perf", "--method", "escape", "--set", setting, "--duration", "0.1",
                 "--repeats", "1"]) == 2
    assert one_error(capsys).startswith(f"apf-mj: error: --set {setting.split('=')[0]}: ")


_COMPILER = '<compiler angle="radian" autolimits="true"/>'


@pytest.mark.parametrize("nested", [False, True])
def test_a_nan_in_an_included_file_is_refused_like_one_in_the_robot_file(tmp_path, capsys,
                                                                        nested):
    # Before: only the robot file itself was read for a NaN; one in a file it includes went
    # to MuJoCo, which warned ("XML contains a 'NaN'") and the run went on with a NaN geom.
    text = default_robot().read_text()
    assert _COMPILER in text
    (tmp_path / "parts").mkdir()
    (tmp_path / "nan.xml").write_text('<mujoco><worldbody><geom name="bad" type="box" '
                                      'size="nan 1 1"/></worldbody></mujoco>')
    name = "nan.xml"
    if nested:  # an include inside an included file: MuJoCo reads it from the main file's folder
        (tmp_path / "parts" / "outer.xml").write_text('<mujoco><include file="nan.xml"/></mujoco>')
        name = "parts/outer.xml"
    robot = tmp_path / "r.xml"
    robot.write_text(text.replace(_COMPILER, f'{_COMPILER}<include file="{name}"/>'))
    assert main(["run", "--world", "empty", "--robot", str(robot), "--no-record"]) == 2
    assert one_error(capsys) == (
        f'apf-mj: error: robot file {robot}: <include file="nan.xml">: {tmp_path / "nan.xml"}: '
        "geom 'bad' has size='nan 1 1' (line 1): a NaN; every number must be finite")


@pytest.mark.parametrize(("args", "said"), [
    (["--robot", "JACKAL"], "no shipped robot of that name (shipped: diffbot, diffbot_lidar, "
                            "jackal); did you mean 'jackal'?"),
    (["--world", "emtpy"], "; did you mean 'empty'?"),
    (["--profile", "Barn"], "(shipped: barn, indoor); did you mean 'barn'?"),
    (["--method", "modifed"], "unknown method 'modifed' (did you mean 'modified'?); known: "),
])
def test_a_name_close_to_a_shipped_one_is_told_it(capsys, args, said):
    # Before: the names were listed, none singled out; JACKAL for jackal as for anything.
    world = [] if args[0] == "--world" else ["--world", "empty"]  # an option is given once
    assert main(["run", *world, *args, "--no-record"]) == 2
    assert said in one_error(capsys)


def test_a_path_is_not_told_a_shipped_name(capsys):
    assert main(["run", "--world", "empty", "--robot", "/nowhere/jackal", "--no-record"]) == 2
    assert "did you mean" not in one_error(capsys)


def test_a_suite_name_close_to_a_real_one_is_told_it(capsys):
    assert main(["bench", "--suite", "peple", "--methods", "modified"]) == 2
    assert one_error(capsys).endswith("a folder of worlds or a world file; did you mean "
                                      "'people'?")


def test_rays_replicated_in_an_included_file_are_counted_before_mujoco_reads_them(tmp_path,
                                                                                 capsys):
    # Before: only the robot file's own rays were counted before MuJoCo parsed it; 5,000 in a
    # file it included took MuJoCo 99 s to expand, and only then was the robot refused.
    text = default_robot().read_text()
    (tmp_path / "rays.xml").write_text(
        '<mujoco><worldbody><body name="more"><replicate count="5000" euler="0 0 0.001">'
        '<site name="xr" pos="0 0 0.15" zaxis="1 0 0"/></replicate></body></worldbody>'
        '<sensor><rangefinder site="xr" cutoff="5"/></sensor></mujoco>')
    robot = tmp_path / "r.xml"
    robot.write_text(text.replace(_COMPILER, f'{_COMPILER}<include file="rays.xml"/>'))
    assert main(["run", "--world", "empty", "--robot", str(robot), "--no-record"]) == 2
    assert one_error(capsys).startswith(f"apf-mj: error: robot file {robot}: 5,036 rangefinders, "
                                        "more than the 1,000 allowed")


def test_info_json_says_null_for_what_is_no_finite_number(tmp_path, capsys):
    # Before: NaN and Infinity in a file's outcome went out as JSON's non-standard tokens,
    # which strict readers (jq, JavaScript's JSON.parse) refuse; run --json writes null.
    recording = _mcap(tmp_path / "x.mcap", {"outcome": {
        "status": '"reached"', "sim_time": "NaN", "path_length": "1e999",
        "final_distance": "[-Infinity, 0.5]"}})
    assert main(["info", "--json", str(recording)]) == 0
    text = capsys.readouterr().out

    def refuse(token: str) -> None:
        raise ValueError(token)

    outcome = json.loads(text, parse_constant=refuse)["outcome"]
    assert outcome == {"status": "reached", "sim_time": None, "path_length": None,
                       "final_distance": [None, 0.5]}


@pytest.mark.parametrize("what", ["--robot", "--world"])
@pytest.mark.parametrize("name", ["bot.urdf", "bot.xml"])
def test_a_urdf_is_named_as_one(tmp_path, capsys, what, name):
    # Before: MuJoCo read the URDF, and the robot was refused for lacking the wheels'
    # actuators (a world for lacking a start site), with no word that it was a URDF.
    urdf = tmp_path / name
    urdf.write_text('<?xml version="1.0"?>\n<!-- a robot -->\n<robot name="bot"><link '
                    'name="base"/></robot>\n')
    assert main(["run", what, str(urdf), "--no-record"]) == 2
    kind = "robot" if what == "--robot" else "world"
    assert one_error(capsys).startswith(f"apf-mj: error: {kind} file {urdf}: a URDF file, not "
                                        "MJCF; ")
