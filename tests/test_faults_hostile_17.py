"""Hostile input, round seventeen: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import pytest

import apf_mj
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.nav.methods import controller_for


@pytest.fixture(scope="module")
def case():
    """The empty world with the diffbot at its start."""
    return apf_mj.load_scenario(builtin_worlds()["empty"], default_robot())


@pytest.mark.parametrize(("arguments", "said"), [
    # Before: AttributeError ('str' object has no attribute 'make_data'), from the episode.
    (lambda case, ctrl: ("empty", ctrl), "scenario must be a Scenario (apf_mj.scenario or "
                                         "apf_mj.load_scenario make one), not str"),
    # Before: AttributeError ('str' object has no attribute 'method').
    (lambda case, ctrl: (case, "modified"), "controller must be a Controller (apf_mj.nav."
                                            "methods.controller_for makes one), not str"),
    # Before: AttributeError ('dict' object has no attribute 'stuck_window').
    (lambda case, ctrl: (case, ctrl, {"time_limit": 1.0}),
     "config must be a RunConfig or None, not dict"),
    # Before: TypeError ('NoneType' object is not iterable), after the controller's reset.
    (lambda case, ctrl: (case, ctrl, apf_mj.RunConfig(time_limit=1.0), None),
     "observers must be a sequence of observers, not NoneType"),
    (lambda case, ctrl: (case, ctrl, apf_mj.RunConfig(time_limit=1.0), [print]),
     "has no on_start, on_step, on_end: an observer has on_start, on_step and on_end"),
    # Before: TypeError ('str' object is not callable) after the first update.
    (lambda case, ctrl: (case, ctrl, apf_mj.RunConfig(time_limit=1.0), (), "SIGINT"),
     "stop must be a function of no arguments or None, not str"),
])
def test_run_refuses_arguments_of_the_wrong_kind_before_it_starts(case, arguments, said):
    controller = controller_for(case.robot, "modified")
    with pytest.raises(apf_mj.ParameterError) as raised:
        apf_mj.run(*arguments(case, controller))
    assert said in str(raised.value) and "\n" not in str(raised.value)


def test_run_takes_none_for_the_default_config(case):
    outcome = apf_mj.run(case, controller_for(case.robot, "modified"), None)
    assert outcome.status == "reached"


@pytest.mark.parametrize(("group", "value", "kind"), [
    ("apf", "eta=1.5", "str"),
    ("heading", None, "NoneType"),
    ("escape", apf_mj.ApfParams(), "ApfParams"),
])
def test_a_settings_with_a_group_of_another_kind_is_refused_by_name(group, value, kind):
    # Before: KeyError (<class 'str'>) from the kernels' parameter stacks, or AttributeError
    # ('ApfParams' object has no attribute 'turning_within'), naming no setting.
    import dataclasses

    # Since the eighteenth pass Settings refuses it as it is built, before any run
    # (tests/test_faults_hostile_18.py), as make_controller and controller_for meet it too.
    with pytest.raises(apf_mj.ParameterError) as raised:
        dataclasses.replace(apf_mj.Settings(), **{group: value})
    expected = type(getattr(apf_mj.Settings(), group)).__name__
    assert f"Settings.{group} must be {expected}, not {kind}" in str(raised.value)


def _empty_with(tmp_path, geom: str):
    """The shipped empty world with ``geom`` added to its worldbody, written in ``tmp_path``."""
    text = builtin_worlds()["empty"].read_text()
    path = tmp_path / "world.xml"
    path.write_text(text.replace('<site name="start"', f'{geom}\n    <site name="start"'))
    return path


@pytest.mark.parametrize(("euler", "lean"), [("0 1.5708 0", "90"), ("3.14159 0 0", "180"),
                                             ("0.1 0 0", "5.73")])
def test_a_colliding_plane_that_is_no_floor_is_refused(tmp_path, capsys, euler, lean):
    # Before: a plane on its side (a wall) was taken for a floor, no obstacle; the robot
    # started inside its half-space and was flung 151 m until MuJoCo reset the state:
    # "diverged ... sim time 0.02 s, 148 controller updates".
    from conftest import one_error

    from apf_mj.cli import main

    world = _empty_with(tmp_path, f'<geom name="wall" type="plane" size="1 1 0.1" '
                                  f'pos="2.5 0 0.5" euler="{euler}"/>')
    assert main(["run", "--world", str(world), "--no-record", "--time-limit", "1"]) == 2
    line = one_error(capsys)
    assert line == (f"apf-mj: error: world file {world}: geom 'wall' is a plane tilted {lean} "
                    "degrees from level: every colliding plane is a floor, facing up; make a "
                    'wall a box, or the plane visual only (contype="0" conaffinity="0")')


@pytest.mark.parametrize("geom", [
    '<geom type="plane" size="1 1 0.1" pos="0 0 0" euler="0 0.01 0"/>',  # within a degree
    '<geom type="plane" size="1 1 0.1" pos="2.5 0 0.5" euler="0 1.5708 0" contype="0" '
    'conaffinity="0"/>',  # a visual wall
])
def test_a_plane_nearly_level_or_visual_only_still_loads(tmp_path, geom):
    case = apf_mj.load_scenario(_empty_with(tmp_path, geom), default_robot())
    assert len(case.obstacles) == 0


@pytest.mark.parametrize("command", [
    ["run", "--world", "empty", "--time-limit", "0.2", "--out", "LONG.mcap"],
    ["recover", "IN", "LONG.mcap"],
])
def test_a_recording_whose_name_is_too_long_says_so_as_every_output_does(tmp_path, capsys,
                                                                         command):
    # Before: "--out ...: cannot be inspected (File name too long)", where a world, a video
    # or a bench folder of that name said the path is too long for the file system.
    from conftest import one_error

    from apf_mj.cli import main
    from apf_mj.outputs import TOO_LONG

    long = str(tmp_path / ("a" * 300))
    source = tmp_path / "in.mcap"
    source.write_bytes(b"")
    args = [a.replace("LONG", long) if "LONG" in a else str(source) if a == "IN" else a
            for a in command]
    assert main(args) == 2
    line = one_error(capsys)
    assert line.endswith(f"{long}.mcap: {TOO_LONG}"), line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.mcap"]


@pytest.mark.parametrize(("data", "said"), [
    ("motion=person speeds=1.2 mode=bounce", "motion person needs at least 1 point "
                                             "(points=x,y;x,y;...), got none"),
    ("motion=path speeds=1 points=0,2", "motion path needs at least 2 points "
                                        "(points=x,y;x,y;...), got 1"),
    ("motion=curve speeds=1 points=0,2;1,1", "motion curve needs at least 3 points "
                                             "(points=x,y;x,y;...), got 2"),
])
def test_a_mover_with_too_few_points_says_how_many_it_has(data, said):
    # Before: "motion person needs at least 1 points", for a person given no route at all.
    from apf_mj.errors import ModelError
    from apf_mj.movers.spec import parse

    with pytest.raises(ModelError) as raised:
        parse("p", data)
    assert str(raised.value).endswith(said), str(raised.value)


@pytest.mark.parametrize(("frames", "said"), [(1, "1 frame (libx264)"),
                                               (11, "11 frames (libx264)")])
def test_a_video_s_frames_are_counted_in_words(capsys, frames, said):
    # Before: "apf-mj: video v.mp4: 1 frames (libx264)" after a run of one update.
    from types import SimpleNamespace

    from apf_mj.cli.run import report_video

    assert report_video(None, SimpleNamespace(path="v.mp4", frames=frames,  # type: ignore
                                              codec="libx264")) is None
    assert capsys.readouterr().err == f"apf-mj: video v.mp4: {said}\n"


def test_a_bench_stopped_while_drawing_still_writes_its_report(tmp_path, capsys, monkeypatch):
    # Before: a Ctrl-C while the pictures were drawn (after every run had finished) left
    # runs.csv, runs.json and summary.png but no report.md, and said only "interrupted".
    from apf_mj.bench import plots
    from apf_mj.cli import main

    if not plots.available():
        pytest.skip("the plot extra is not installed")

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt("SIGINT")

    monkeypatch.setattr(plots, "plot_world", stopped)
    out = tmp_path / "bench"
    assert main(["bench", "--suite", "empty", "--methods", "modified", "--jobs", "1",
                 "--time-limit", "0.5", "--out", str(out)]) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == "apf-mj: interrupted"
    assert sorted(p.name for p in out.iterdir()) == ["report.md", "runs.csv", "runs.json",
                                                     "summary.png"]
    text = (out / "report.md").read_text()
    assert "summary.png" in text and "world_empty.png" not in text


@pytest.mark.parametrize(("extra", "option"), [([], "--video"), (["--camera", "top"], "--camera")])
def test_a_video_without_opengl_names_the_option_given(tmp_path, capsys, monkeypatch, extra,
                                                       option):
    # Before: "--camera: camera: no offscreen OpenGL (...)" for a run given --video alone.
    from conftest import one_error

    from apf_mj.cli import main
    from apf_mj.errors import InputError
    from apf_mj.record import camera

    def no_opengl(*args, **kwargs):
        raise InputError("camera: no offscreen OpenGL (egl: none here)")

    monkeypatch.setattr(camera, "Cameras", no_opengl)
    video = tmp_path / "v.mp4"
    assert main(["run", "--world", "empty", "--no-record", "--time-limit", "0.2", "--video",
                 str(video), *extra]) == 2
    assert one_error(capsys) == (f"apf-mj: error: {option}: camera: no offscreen OpenGL (egl: "
                                 "none here)")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("where", "said"), [
    ("nowhere", "OUT: no such folder"),
    ("file.mcap", "OUT: is a file, not a sweep's folder"),
    ("file.mcap/sweep", "OUT: DIR/file.mcap is a file, not a folder"),
])
def test_resume_of_no_folder_says_what_is_there(tmp_path, capsys, where, said):
    # Before: "--resume: .../nowhere: no sweep there (no sweep.json)", of a folder that did
    # not exist or of a recording.
    from conftest import one_error

    from apf_mj.cli import main

    (tmp_path / "file.mcap").write_bytes(b"")
    out = tmp_path / where
    assert main(["sweep", "--resume", str(out)]) == 2
    expected = said.replace("OUT", str(out)).replace("DIR", str(tmp_path))
    assert one_error(capsys) == f"apf-mj: error: --resume: {expected}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.mcap"]


HUGE = 10**400
"""A whole number no float holds: ``float(HUGE)`` and ``math.isfinite(HUGE)`` overflow."""


@pytest.mark.parametrize(("call", "said"), [
    # Before: OverflowError (int too large to convert to float), from the placement check,
    # wrap_yaw or the API's own finite check.
    (lambda: apf_mj.Pose2D(0.0, 0.0, HUGE), "pose yaw must be a number a float can hold, "
                                            "got 1e400"),
    (lambda: apf_mj.simulate("empty", start=apf_mj.Pose2D(HUGE, 0.0)),
     "pose x must be a number a float can hold, got 1e400"),
    (lambda: apf_mj.simulate("empty", start=(0.0, -HUGE, 0.0)), "start must be 3 finite "
                                                               "numbers"),
    (lambda: apf_mj.simulate("empty", goal=(HUGE, 0.0)), "goal must be 2 finite numbers"),
    (lambda: apf_mj.load_scenario(builtin_worlds()["empty"], default_robot(), goal=(HUGE, 0)),
     "goal must be two numbers (x, y) or None"),
])
def test_a_whole_number_beyond_any_float_is_refused_not_an_overflow(call, said):
    with pytest.raises(apf_mj.ParameterError) as raised:
        call()
    assert str(raised.value).startswith(said), str(raised.value)[:200]


def test_a_whole_number_parameter_beyond_64_bits_is_still_shown_short():
    with pytest.raises(apf_mj.ParameterError, match=r"within \+-2\*\*63 \(9.22e\+18\), got "
                                                    r"-1e400$"):
        apf_mj.ApfParams(eta=-HUGE)
