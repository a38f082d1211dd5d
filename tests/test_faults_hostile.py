"""Hostile input, round four: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import one_error

import apf_mj
from apf_mj.cli import main
from apf_mj.errors import InputError, ParameterError
from apf_mj.sim.config import RunConfig

QUICK = ["--time-limit", "0.2", "--no-record"]

MOVER_WORLD = """<mujoco><worldbody><geom name="floor" type="plane" size="8 8 .1"/>
<site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>{body}</worldbody>
<custom><text name="apf_mj:mover:{text}" data="{data}"/></custom></mujoco>"""
PERSON = '<body name="p" mocap="true" pos="0 3 0.86"><geom type="capsule" size="0.25 0.6"/></body>'


@pytest.mark.parametrize(("data", "body", "message"), [
    # Before: nan positions (a route of no length has a period of 0) and a RuntimeWarning.
    ("motion=path speeds=1 mode=bounce points=0,2;0,2", PERSON,
     "motion path needs points that are not all the same"),
    ("motion=curve speeds=1 points=1,1;1,1;1,1", PERSON,
     "motion curve needs points that are not all the same"),
    # Before: an overflow warning, then a run with the mover nowhere.
    ("motion=path speeds=1 points=1e300,0;0,0", PERSON,
     "every point must be finite and within 10000 m of the origin"),
    # Before: the second points= won silently.
    ("motion=path speeds=1 points=0,2;0,-2 points=1,1;2,2", PERSON, "points= is given twice"),
    # Before: ignored in a world with no mocap body at all.
    ("motion=still", "", "custom text apf_mj:mover:p names no mocap body"),
])
def test_a_broken_mover_text_is_refused_naming_the_mover(tmp_path, capsys, data, body,
                                                        message):
    world = tmp_path / "movers.xml"
    world.write_text(MOVER_WORLD.format(body=body, text="p", data=data))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    line = one_error(capsys)
    assert f"world file {world}: " in line and message in line


POLICIES = """
def raises(observation):
    raise ValueError("no weights loaded\\nsecond line")


def wrong(observation):
    return "forward"
"""


@pytest.mark.parametrize(("name", "message"), [
    # Before: a traceback ending in ValueError, exit 1, and the recording left half-written.
    ("raises", "the policy failed with ValueError: no weights loaded"),
    # Before: one line, exit 2, but the recording left half-written as OUT.mcap.partial.
    ("wrong", "the policy answered 'forward', not two numbers"),
])
def test_a_policy_that_fails_mid_run_leaves_no_recording(tmp_path, capsys, name, message):
    script = tmp_path / "policies.py"
    script.write_text(POLICIES)
    out = tmp_path / "run.mcap"
    code = main(["run", "--world", "empty", "--time-limit", "0.2", "--out", str(out),
                 "--method", f"policy:{script}:{name}"])
    line = one_error(capsys)
    assert code == 2 and message in line and f"policy:{script}:{name}" in line
    assert list(tmp_path.iterdir()) == [script], "no recording, whole or partial"


def test_simulate_with_a_failing_policy_raises_input_error_and_keeps_no_recording(tmp_path):
    script = tmp_path / "policies.py"
    script.write_text(POLICIES)
    out = tmp_path / "api.mcap"
    with pytest.raises(InputError, match="the policy failed with ValueError"):
        apf_mj.simulate("empty", method=f"policy:{script}:raises", record=out,
                        config=RunConfig(time_limit=0.2))
    assert list(tmp_path.iterdir()) == [script]


@pytest.mark.parametrize("command", [
    ["bench", "--suite", "empty", "--no-plots"],
    ["sweep", "--grid", "eta=1,2", "--suite", "empty", "--no-plots"],
])
def test_a_policy_that_does_not_load_stops_a_bench_or_sweep_before_any_run(tmp_path, capsys,
                                                                          command):
    # Before: every run was an error record, and the command wrote its report and exited 0.
    out = tmp_path / "out"
    code = main([*command, "--methods", "policy:nofile.zip", "--time-limit", "0.2",
                 "--out", str(out)])
    assert code == 2
    assert one_error(capsys) == "apf-mj: error: --methods: policy file nofile.zip: not found"
    assert not out.exists()
    with pytest.raises(InputError, match="policy file nofile.zip: not found"):
        apf_mj.run_bench(["empty"], ["modified", "policy:nofile.zip"], time_limit=0.2)


@pytest.mark.parametrize(("args", "message"), [
    # Before: "world file : is a folder" (the empty path is the current folder).
    (["run", "--world", ""], "--world: empty; give a world file or a shipped world's name"),
    (["run", "--robot", " "], "--robot: empty; give a robot file or a shipped robot's name"),
    # Before: taken as no profile at all.
    (["run", "--profile", ""], "--profile: empty; give a profile's name or file, or none"),
    # Before: "--out .: is a folder", "--video: video .: the suffix names no video container".
    (["run", "--out", ""], "argument --out: expected a path, got ''"),
    (["run", "--video", ""], "argument --video: expected a path, got ''"),
    # Before: every world file in the current folder was benched.
    (["bench", "--suite", ""], "argument --suite: expected a suite, a folder or a world file"),
    (["sweep", "--grid", "eta=1,2", "--resume", ""], "argument --resume: expected a path"),
    (["info", ""], "argument FILE.mcap: expected a path, got ''"),
    (["recover", "in.mcap", ""], "argument OUT: expected a path, got ''"),
    (["world", "import-sdf", "", "-o", "w.xml"], "argument FILE.world: expected a path"),
    (["world", "import-map", "m.yaml", "-o", "", "--start", "0,0,0", "--goal", "1,1"],
     "argument -o/--out: expected a path, got ''"),
])
def test_an_empty_path_is_refused_naming_its_option(tmp_path, capsys, args, message):
    assert main(args) == 2
    assert message in one_error(capsys)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("call", "message"), [
    # Before: AttributeError, TypeError or AttributeError from deep inside, in that order.
    (lambda: apf_mj.simulate("empty", method=None), "a method is a name, not NoneType"),
    (lambda: apf_mj.simulate("empty", profile=5), "profile must be a shipped profile's name"),
    (lambda: apf_mj.simulate("empty", record=5), "record must be a file path, got 5"),
    (lambda: apf_mj.simulate("empty", record=""), "record must be a file path, got ''"),
    (lambda: apf_mj.simulate("empty", config={"time_limit": 1}),
     "config must be a RunConfig or None, not dict"),
    (lambda: apf_mj.simulate("empty", observers=None), "observers must be a sequence"),
    (lambda: apf_mj.simulate("empty", observers=[1]), "observer 1 has no on_start, on_step"),
    (lambda: apf_mj.simulate_batch(["empty"], config=5), "config must be a RunConfig"),
    # Before: jobs=0 ran in this process, jobs="2" raised TypeError in the pool.
    (lambda: apf_mj.run_bench(["empty"], jobs=0), "jobs must be a whole number >= 1, got 0"),
    (lambda: apf_mj.run_bench(["empty"], jobs="2"), "jobs must be a whole number >= 1"),
    # Before: an empty list of records, as if every world had been run.
    (lambda: apf_mj.run_bench([]), "suites: none given"),
])
def test_the_api_refuses_arguments_of_the_wrong_kind_with_its_own_error(call, message):
    with pytest.raises(ParameterError, match=message):
        call()
    assert not list(Path().iterdir()), "nothing written in the working folder"


def test_simulate_batch_takes_one_world_name_as_one_world():
    # Before: "world file e: no such file", the name taken letter by letter.
    (outcome,) = apf_mj.simulate_batch("empty", config=RunConfig(time_limit=0.2))
    assert outcome.world == "empty" and outcome.status == "timeout"


def test_an_empty_model_file_of_any_name_is_said_to_be_empty(tmp_path, capsys):
    # Before: "ParseXML: empty file 'model_.xml'", the name of MuJoCo's own temporary file.
    world = tmp_path / "world"
    world.write_text("\n  \n")
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys) == (f"apf-mj: error: world file {world}: empty; an MJCF file "
                                 "starts with <mujoco>")


def test_import_sdf_from_a_folder_says_it_is_a_folder(tmp_path, capsys):
    # Before: "SDF file DIR: no such file".
    assert main(["world", "import-sdf", str(tmp_path), "-o", str(tmp_path / "w.xml")]) == 2
    assert one_error(capsys) == f"apf-mj: error: SDF file {tmp_path}: is a folder"


def test_bench_barn_names_its_folder_and_leaves_no_bench_folder_behind(tmp_path, capsys):
    import numpy as np

    barn = tmp_path / "barn"
    (barn / "path_files").mkdir(parents=True)
    (barn / "world_1.world").write_bytes(b"\x00not xml")
    np.save(barn / "path_files" / "path_1.npy", np.zeros((4, 2)))
    # Before: "--worlds: bench barn DIR: no such folder", naming an option not given.
    nowhere = tmp_path / "nowhere"
    assert main(["bench", "barn", str(nowhere)]) == 2
    assert one_error(capsys) == f"apf-mj: error: bench barn {nowhere}: no such folder"
    # Before: the same for a file, as if it were not there at all.
    assert main(["bench", "barn", str(barn / "world_1.world")]) == 2
    assert "world_1.world: is a file; give the folder of the BARN worlds" in one_error(capsys)
    # Before: the bench folder was made, with an empty worlds/ in it, and left.
    out = tmp_path / "bench"
    assert main(["bench", "barn", str(barn), "--worlds", "1", "--out", str(out)]) == 2
    line = one_error(capsys)
    assert f"SDF file {barn / 'world_1.world'}: malformed XML" in line
    assert not out.exists()


@pytest.mark.parametrize(("args", "message"), [
    # Before: --batch 100000000 loaded a world 2e8 times until memory ran out; the others
    # ran for days of a shared machine.
    (["--batch", "100000000"], "argument --batch: at most 64, got 100000000"),
    (["--repeats", "1000000"], "argument --repeats: at most 100, got 1000000"),
    (["--scaling", "--long", "1e300"], "argument --long: at most 1e+06 s, got '1e300'"),
])
def test_perf_refuses_a_workload_beyond_any_machine(capsys, args, message):
    assert main(["perf", *args]) == 2
    assert message in one_error(capsys)


FLEET = """<mujoco><worldbody><geom name="floor" type="plane" size="8 8 .1"/></worldbody>
<custom><text name="apf_mj:robot:r1" data="{r1}"/>
<text name="apf_mj:robot:r2" data="start=2,0,3.14 goal=-2,0"/></custom></mujoco>"""


@pytest.mark.parametrize(("r1", "message"), [
    # Before: "unknown method 'vortex'; ...", naming neither the file nor the robot.
    ("start=-2,0,0 goal=2,0 method=vortex", "robot 'r1': unknown method 'vortex'"),
    # Before: the second start= won silently.
    ("start=-2,0,0 goal=2,0 start=1,1,1", "robot 'r1': start= is given twice"),
    # Before: run, 1e9 m from its goal, until the time limit.
    ("start=1e9,0,0 goal=2,0", "robot 'r1': start and goal must be within 10000 m"),
])
def test_a_broken_robot_text_of_a_fleet_world_is_refused_naming_the_robot(tmp_path, capsys,
                                                                         r1, message):
    world = tmp_path / "fleet.xml"
    world.write_text(FLEET.format(r1=r1))
    assert main(["run", "--world", str(world), *QUICK]) == 2
    line = one_error(capsys)
    assert f"world file {world}: " in line and message in line


def test_a_fleet_recording_in_a_missing_folder_names_out(tmp_path, capsys):
    # Before: "recording DIR/x.mcap: ...", where a single run says "--out DIR/x.mcap: ...".
    world = tmp_path / "fleet.xml"
    world.write_text(FLEET.format(r1="start=-2,0,0 goal=2,0"))
    out = tmp_path / "nowhere" / "x.mcap"
    assert main(["run", "--world", str(world), "--time-limit", "0.2", "--out", str(out)]) == 2
    assert one_error(capsys) == (f"apf-mj: error: --out {out}: folder {out.parent} does not "
                                 "exist")


@pytest.mark.parametrize(("text", "message"), [
    # Before: each ran with the paper's parameters, the profile silently doing nothing.
    ("eta = 1\n", "'eta' is outside the [settings] table"),
    ("[setting]\neta = 1\n", "'setting' is outside the [settings] table"),
    ("", "no [settings] table"),
])
def test_a_profile_whose_settings_would_do_nothing_is_refused(tmp_path, capsys, text, message):
    profile = tmp_path / "mine.toml"
    profile.write_text(text)
    assert main(["run", "--world", "empty", *QUICK, "--profile", str(profile)]) == 2
    assert f"--profile: profile {profile}: {message}" in one_error(capsys)


def test_a_display_no_window_opens_on_is_one_line_and_no_recording(tmp_path, capsys,
                                                                  monkeypatch):
    # Before: MuJoCo's viewer printed "ERROR: could not initialize GLFW" and ended the
    # process with exit code 1, no apf-mj line, and the recording half-written.
    pytest.importorskip("glfw")
    monkeypatch.setenv("DISPLAY", ":4242")  # no X server answers there
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = tmp_path / "v.mcap"
    code = main(["run", "--world", "empty", "--time-limit", "0.2", "--viewer", "--out", str(out)])
    assert code == 2
    assert one_error(capsys) == ("apf-mj: error: --viewer: no window can open on display :4242 "
                                 "(GLFW: X11: Failed to open display :4242); record the run "
                                 "and open it in Foxglove, or use --camera")
    assert list(tmp_path.iterdir()) == []


def test_a_mujoco_gl_that_mujoco_refuses_is_one_line_on_every_command(tmp_path):
    # Before: MuJoCo's import raised, so every command (models too) ended in a traceback.
    env = {**os.environ, "MUJOCO_GL": "bogus"}
    result = subprocess.run([sys.executable, "-c", "import sys; from apf_mj._launch import main;"
                             " sys.exit(main(['models']))"], capture_output=True, text=True,
                            env=env, cwd=tmp_path, check=False)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr == ("apf-mj: error: invalid value for environment variable MUJOCO_GL: "
                             "bogus (egl or osmesa headless, glfw with a display; or leave "
                             "MUJOCO_GL unset)\n")
