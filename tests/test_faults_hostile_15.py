"""Hostile input, round fifteen: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import pytest
from conftest import one_error

from apf_mj.cli import main
from apf_mj.errors import did_you_mean
from apf_mj.nav.params import PLAIN

QUICK = ["--time-limit", "0.2", "--no-record"]


def test_did_you_mean_is_one_ending_in_two_styles():
    assert did_you_mean("etaa", ["eta", "k"]) == "; did you mean 'eta'?"
    assert did_you_mean("ETA", ["eta", "k"], aside=True) == " (did you mean 'eta'?)"
    assert did_you_mean("zzzzzz", ["eta", "k"]) == ""
    assert did_you_mean("maps/etaa", ["eta"]) == ""  # a path, not a name


def test_no_module_but_errors_builds_a_did_you_mean():
    from pathlib import Path

    import apf_mj

    root = Path(apf_mj.__file__).parent
    builders = sorted(str(p.relative_to(root)) for p in root.rglob("*.py")
                      if "get_close_matches" in p.read_text() or "close!r" in p.read_text())
    assert builders == ["errors.py"]


def test_sweep_grid_suggests_the_parameter_meant(tmp_path, capsys):
    # Before: "unknown parameter 'etaa'" with no word of eta, as --set says.
    assert main(["sweep", "--grid", "etaa=1,2", "--out", str(tmp_path / "s")]) == 2
    assert one_error(capsys) == ("apf-mj: error: --grid 'etaa=1,2': unknown parameter 'etaa'; "
                                 "did you mean 'eta'?")


NOT_ASCII = ["\u0661\u0662", "\uff11", "1_000", "\u00b2"]
"""Arabic-Indic 12, a fullwidth 1, 1_000 (numbers to float()), a superscript 2 (to isdigit())."""


@pytest.mark.parametrize("text", NOT_ASCII)
@pytest.mark.parametrize(("argv", "option"), [
    (["run", "--world", "empty", "--no-record", "--time-limit", "{}"], "argument --time-limit"),
    (["run", "--world", "empty", *QUICK, "--start", "{},0,0"], "argument --start"),
    (["run", "--world", "empty", *QUICK, "--goal", "0,{}"], "argument --goal"),
    (["run", "--world", "empty", *QUICK, "--set", "eta={}"], "--set: parameter eta"),
    (["run", "--world", "empty", *QUICK, "--set", "carve={}"], "--set: parameter carve"),
    (["run", "--world", "empty", *QUICK, "--live", "--live-port", "{}"], "argument --live-port"),
    (["world", "random", "--seed", "{}", "-o", "OUT"], "argument --seed"),
    (["world", "random", "--movers", "2", "--mover-speed", "{}-2", "-o", "OUT"],
     "argument --mover-speed"),
    (["world", "random", "--count", "{}", "-o", "OUT"], "argument --count"),
    (["sweep", "--grid", "eta=1,{}", "--out", "OUT"], "--grid 'eta=1,"),
])
def test_a_number_not_in_ascii_digits_is_refused(tmp_path, capsys, text, argv, option):
    # Before: float() and int() took them: --time-limit ١٢ ran for 12 s, --seed １ was seed 1.
    out = tmp_path / "out.xml"
    argv = [a.replace("{}", text).replace("OUT", str(out)) for a in argv]
    assert main(argv) == 2
    line = one_error(capsys)
    assert line.startswith(f"apf-mj: error: {option}") and line.endswith(f"({PLAIN})"), line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text", ["1e1", "+2.5", " 3", "10", "4\u00a0"])
def test_a_number_in_ascii_is_still_taken(text):
    from apf_mj.cli.common import positive
    from apf_mj.nav.methods import Settings

    assert positive(text) == float(text)
    assert Settings().with_values({"carve": text.replace(".5", "")}).escape.carve \
        == int(float(text.replace(".5", "")))


@pytest.mark.parametrize("data", ["start=\u0661,0,0 goal=2,0", "start=-2,0,0 goal=2_0,0"])
def test_a_robot_text_with_a_number_not_in_ascii_is_refused(data):
    from apf_mj.errors import ModelError
    from apf_mj.model.fleet_spec import parse

    with pytest.raises(ModelError, match=rf"robot 'r1': start must be x,y,yaw .*\({PLAIN}\)"):
        parse("r1", data)
    assert parse("r1", "start=-2,0,0 goal=2e0,0").goal == (2.0, 0.0)


@pytest.mark.parametrize("data", ["points=\uff13,3;4,4 speeds=1", "points=3,3;4,4 speeds=1_0"])
def test_a_mover_text_with_a_number_not_in_ascii_is_refused(data):
    from apf_mj.errors import ModelError
    from apf_mj.movers.spec import parse

    with pytest.raises(ModelError, match=rf"mover 'p': points must be .*\({PLAIN}\)"):
        parse("p", f"motion=path {data}")


@pytest.mark.parametrize("name", ["w.mcap", "w.png", "w.yaml", "w", "w.xml.partial2"])
@pytest.mark.parametrize("argv", [["world", "random", "--size", "8"],
                                  ["world", "random", "--size", "8", "--movers", "1"],
                                  ["world", "random", "--layout", "rooms", "--size", "8"],
                                  ["world", "dynabarn"],
                                  ["world", "swap"],
                                  ["world", "circle", "--robots", "4"],
                                  ["world", "corridor"]])
def test_a_world_written_under_another_format_s_name_is_refused(tmp_path, capsys, name, argv):
    # Before: the MJCF was written as w.mcap, w.png, ... and apf-mj info took it for MCAP.
    out = tmp_path / name
    assert main([*argv, "-o", str(out)]) == 2
    suffix = out.suffix
    shown = f"ends in {suffix}" if suffix else "has no suffix"
    assert one_error(capsys) == (f"apf-mj: error: world file {out}: {shown}, but a world file "
                                 f"is MJCF and ends in .xml; name it {out.stem}.xml")
    assert list(tmp_path.iterdir()) == []


def test_the_importers_refuse_a_world_named_otherwise(tmp_path, capsys):
    from test_faults_hostile_14 import _CRATE_SDF

    sdf = tmp_path / "w.world"
    sdf.write_text(_CRATE_SDF)
    assert main(["world", "import-sdf", str(sdf), "-o", str(tmp_path / "w.mcap")]) == 2
    assert "world file" in one_error(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.world"]
    assert main(["world", "import-sdf", str(sdf), "-o", str(tmp_path / "w.XML"),
                 "--start", "-3,0,0", "--goal", "3,0"]) == 0  # any case of .xml
    capsys.readouterr()


def test_the_library_writers_refuse_a_world_named_otherwise(tmp_path):
    from apf_mj.errors import InputError
    from apf_mj.model.generators import RandomWorldParams, write_world

    with pytest.raises(InputError, match="ends in .png, but a world file is MJCF"):
        write_world(tmp_path / "w.png", 0, RandomWorldParams(size=8))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("methods", ["modified,modified", "classic,escape,classic",
                                     "modified, modified"])
@pytest.mark.parametrize("command", [["bench", "--suite", "empty"],
                                     ["sweep", "--suite", "empty", "--grid", "eta=1"]])
def test_a_method_given_twice_is_refused(tmp_path, capsys, methods, command):
    # Before: the second was dropped without a word.
    out = tmp_path / "out"
    assert main([*command, "--methods", methods, "--out", str(out)]) == 2
    twice = methods.split(",")[0]
    assert one_error(capsys) == (f"apf-mj: error: argument --methods: method {twice!r} is "
                                 "given twice; name each method once")
    assert not out.exists()


def test_the_api_refuses_a_method_given_twice():
    import apf_mj
    from apf_mj.errors import ParameterError

    with pytest.raises(ParameterError, match="method 'modified' is given twice"):
        apf_mj.run_bench(["empty"], ["modified", "modified"])


def test_a_large_random_world_draws_fewer_layouts(monkeypatch, capsys):
    from apf_mj.errors import InputError
    from apf_mj.model import generators

    # Before: 200 draws of a 100 m world, some 7 s each, when none had a free path.
    params = generators.RandomWorldParams(size=100, density=0.0)
    assert generators.RandomWorldParams(size=40).draws == 200
    assert params.draws == 32
    drawn = []

    def length(*args):  # none for the clearance; one for half of it, so the draws go on
        if args[5] < params.clearance:  # (tests/test_faults_hostile_18.py)
            return 1.0
        drawn.append(1)
        return float("inf")

    monkeypatch.setattr(generators, "shortest_path_length", length)
    monkeypatch.setattr(generators, "floor_plan",
                        lambda *args: (generators.np.zeros((3, 3), bool), None))
    with pytest.raises(InputError, match="in 32 draws from seed 0"):
        generators.generate(0, params)
    assert len(drawn) == 32


def test_a_prediction_horizon_beyond_a_minute_is_refused(capsys):
    from apf_mj.errors import ParameterError
    from apf_mj.nav.track_params import MAX_PREDICT_HORIZON, TrackParams

    # Before: 1e12 ran until a mover was tracked, then died of a MemoryError traceback
    # (predicted_discs asked for ~1e13 discs).
    assert main(["run", "--world", "empty", *QUICK, "--set", "predict_horizon=1e12"]) == 2
    assert one_error(capsys) == ("apf-mj: error: --set: parameter predict_horizon must be at "
                                 "most 60 s, got 1e+12")
    assert TrackParams(predict_horizon=MAX_PREDICT_HORIZON).predict_horizon == 60.0
    with pytest.raises(ParameterError, match="predict_horizon"):
        TrackParams(predict_horizon=60.5)


def test_a_map_margin_too_large_is_named_not_the_resolution(capsys):
    # Before: "--set resolution: resolution 0.1 m is too fine ... use 4e+05 m or coarser",
    # though the default resolution fits and map_margin=1e9 made the map huge.
    assert main(["run", "--world", "clutter", "--method", "escape", *QUICK,
                 "--set", "map_margin=1e9"]) == 2
    assert one_error(capsys) == ("apf-mj: error: --set map_margin: map_margin 1e+09 m is too "
                                 "large for world clutter: with it the map could need more than "
                                 "the 25,000,000 cells allowed at resolution 0.1 m; use a smaller "
                                 "map_margin")


@pytest.mark.parametrize("name", ["run.xml", "run.XML"])
def test_a_recording_named_as_a_world_is_refused(tmp_path, capsys, name):
    import apf_mj
    from apf_mj.errors import InputError

    # Before: the MCAP was written as run.xml, which bench then read as a world.
    out = tmp_path / name
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--out", str(out)]) == 2
    assert one_error(capsys) == (f"apf-mj: error: --out {out}: named as a world (.{name[-3:]}), "
                                 "but it is an MCAP recording; name it FILE.mcap")
    recording = tmp_path / "r.mcap"
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--out", str(recording)]) == 1
    capsys.readouterr()
    assert main(["recover", str(recording), str(out)]) == 2
    assert "recovered file" in one_error(capsys)
    with pytest.raises(InputError, match="named as a world"):
        apf_mj.simulate("empty", record=out)  # refused before it runs
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mcap"]


@pytest.mark.parametrize("command", [["bench", "--suite", "empty", "--no-plots"],
                                     ["sweep", "--suite", "empty", "--grid", "eta=1"],
                                     ["run", "--world", "empty"]])
@pytest.mark.parametrize("kind", ["file", "dangling link"])
def test_a_logs_folder_in_the_way_is_one_line(tmp_path, capsys, monkeypatch, command, kind):
    # Before: bench and sweep died of a FileExistsError traceback; run said "File exists" of
    # a link to nothing.
    monkeypatch.chdir(tmp_path)
    logs = tmp_path / "logs"
    if kind == "file":
        logs.write_text("mine")
    else:
        logs.symlink_to(tmp_path / "gone")
    assert main([*command, "--methods", "modified", "--time-limit", "0.2"]
                if command[0] != "run" else [*command, "--time-limit", "0.2"]) == 2
    says = "is a file" if kind == "file" else f"is a link to {tmp_path / 'gone'}, which does not"
    line = one_error(capsys)
    assert line.startswith(f"apf-mj: error: logs folder {logs}: {says}"), line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["logs"]


def test_a_grid_point_whose_values_do_not_go_together_is_named(tmp_path, capsys):
    # Before: "parameters dropout and spurious ... must sum to at most 1" without a word of
    # which point of the grid (or that it was the grid at all).
    out = tmp_path / "s"
    assert main(["sweep", "--suite", "empty", "--methods", "modified", "--grid", "dropout=0.2,0.6",
                 "--grid", "spurious=0.6", "--out", str(out)]) == 2
    assert one_error(capsys) == ("apf-mj: error: grid point dropout=0.6, spurious=0.6: parameters "
                                 "dropout and spurious are probabilities of one ray and must sum "
                                 "to at most 1, got 0.6 + 0.6")
    assert not out.exists()


def test_every_unknown_method_or_perception_suggests_the_one_meant(tmp_path, capsys):
    from apf_mj.errors import ParameterError
    from apf_mj.model import fleet_scenes
    from apf_mj.nav.controller import field_method
    from apf_mj.sim.config import RunConfig

    # Before: only --method said "did you mean"; a robot's method= in a world did not.
    text = fleet_scenes.corridor(0).replace('goal=-5.0000', 'method=modifed goal=-5.0000', 1)
    world = tmp_path / "w.xml"
    world.write_text(text)
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert "unknown method 'modifed' (did you mean 'modified'?); known: " in one_error(capsys)
    with pytest.raises(ParameterError, match=r"'clasic' \(did you mean 'classic'\?\)"):
        field_method("clasic")
    with pytest.raises(ParameterError, match=r"'oracel' \(did you mean 'oracle'\?\)"):
        RunConfig(perception="oracel")


def test_a_camera_given_twice_is_refused(tmp_path, capsys):
    from apf_mj.errors import InputError, given_twice
    from apf_mj.record.camera import CameraOptions

    # Before: --camera top --camera top was one camera, without a word (as --methods was).
    video = tmp_path / "v.mp4"
    assert main(["run", "--world", "empty", *QUICK, "--camera", "top", "--camera", "chase",
                 "--camera", "top", "--video", str(video)]) == 2
    assert one_error(capsys) == ("apf-mj: error: --camera: camera 'top' is given twice; name "
                                 "each camera once")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(InputError, match="camera 'chase' is given twice"):
        CameraOptions(("chase", "chase"))
    assert given_twice(["a", "b", "a", "b"]) == "a" and given_twice(["a", "b"]) is None


def test_people_keep_a_bounded_number_of_distance_fields_and_the_same_world(monkeypatch):
    from apf_mj.model import indoor, moving_worlds

    # Before: one 5 MB field per anchor drawn, kept to the end: 200 people in a 40 m maze
    # peaked at 2.3 GB (0.26 GB now, and the same file, compared byte for byte).
    params, movers = indoor.IndoorParams(layout="maze", size=16), moving_worlds.MoverParams(40)
    whole = moving_worlds.indoor_with_people(3, params, movers)
    computed, geodesic = [], indoor._geodesic
    monkeypatch.setattr(moving_worlds, "FIELDS_KEPT", 1)
    monkeypatch.setattr(indoor, "_geodesic",
                        lambda *args: computed.append(args[1]) or geodesic(*args))
    assert moving_worlds.indoor_with_people(3, params, movers) == whole
    assert len(computed) > len(set(computed))  # some were dropped, and made again the same


def test_follow_and_camera_suggest_the_name_meant(tmp_path, capsys):
    from apf_mj.model import fleet_scenes

    # Before: both listed the names there are, and --method's "did you mean" was theirs alone.
    world = tmp_path / "c.xml"
    world.write_text(fleet_scenes.corridor(0))
    assert main(["run", "--world", str(world), *QUICK, "--follow", "R1", "--camera",
                 "top"]) == 2
    assert one_error(capsys) == (f"apf-mj: error: --follow R1: no such robot in {world}; there "
                                 "are r1, r2; did you mean 'r1'?")
    assert main(["run", "--world", "empty", *QUICK, "--camera", "Chse", "--video",
                 str(tmp_path / "v.mp4")]) == 2
    assert one_error(capsys).endswith("there are chase, top, overview; did you mean 'chase'?")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.xml"]


@pytest.mark.parametrize("name", ["worlds.xml", "worlds.MCAP"])
def test_count_refuses_a_new_folder_named_as_a_file(tmp_path, capsys, name):
    # Before: --count 2 -o worlds.xml made a folder named worlds.xml of two worlds.
    out = tmp_path / name
    assert main(["world", "random", "--count", "2", "-o", str(out)]) == 2
    assert one_error(capsys) == (f"apf-mj: error: -o {out}: names a {out.suffix} file, but "
                                 "--count writes a folder of worlds; name the folder worlds")
    assert not out.exists()


def test_a_grid_keeps_a_whole_number_past_2_to_the_53_exactly():
    from apf_mj.bench.sweep import Grid

    # Before: read as a float, 2**53 + 1 was swept as 2**53.
    grid = Grid.parse(["noise_seed=9007199254740993,1", "eta=1,2.5"])
    assert grid.axes == (("noise_seed", (2**53 + 1, 1)), ("eta", (1.0, 2.5)))
