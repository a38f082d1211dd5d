"""Hostile input, round ten: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import one_error

import apf_mj
from apf_mj.bench.records import WALL_CLOCK, RunRecord
from apf_mj.cli import main
from apf_mj.errors import ParameterError

RECORD = RunRecord(status="timeout", reached=False, sim_time=0.1, iterations=6,
                   path_length=0.02, min_clearance=None, final_distance=4.98, wall_time=0.0,
                   realtime_factor=None, world="empty", method="classic",
                   perception="rangefinder", detail="time limit 0.1 s", start=[0.0, 0.0, 0.0])


def _sweep_folder(tmp_path, lines: list[str] | bytes):
    """A sweep of one run in ``tmp_path`` (its plan), with ``lines`` as its log."""
    from apf_mj.bench.sweep import Grid, Plan
    from apf_mj.model.resources import builtin_worlds, robot_path

    plan = Plan((builtin_worlds()["empty"],), robot_path("diffbot"), ("classic",),
                Grid((("eta", (1.0,)),)), time_limit=0.1)
    (tmp_path / "sweep.json").write_text(json.dumps(plan.to_dict()))
    log = tmp_path / "runs.jsonl"
    log.write_bytes(lines if isinstance(lines, bytes) else "".join(f"{x}\n" for x in lines)
                    .encode())
    return log


def _line(**change) -> str:
    values = {k: v for k, v in RECORD.to_dict().items() if k not in ("trail", *WALL_CLOCK)}
    values.update(run_id="empty|classic|eta=1|seed=0", seed=0, eta=1.0)
    values.update(change)
    return json.dumps({k: v for k, v in values.items() if v is not ...})


@pytest.mark.parametrize(("lines", "said"), [
    # Before, each one: a traceback (AttributeError, KeyError, TypeError) once the log was read
    # or the report written from it, exit 1.
    (["[1, 2]", _line()], ":1: not a run record (no run_id string)"),
    ([_line(run_id=[1])], ":1: not a run record (no run_id string)"),
    ([_line(method=...)], ":1: not a record of run 'empty|classic|eta=1|seed=0' (no method)"),
    ([_line(status=5)], ":1: not a record of run 'empty|classic|eta=1|seed=0' (status is 5, "
                        "not a str)"),
    ([_line(world=None)], ":1: not a record of run 'empty|classic|eta=1|seed=0' (world is "
                          "None, not a str)"),
    ([_line(sim_time="x")], ":1: not a record of run 'empty|classic|eta=1|seed=0' (sim_time "
                            "is 'x', not a float)"),
    ([_line(start=["a"])], ":1: not a record of run 'empty|classic|eta=1|seed=0' (start is "
                           "['a'], not a list[float] or null)"),
    # Before: resumed as if run with eta=1, and reported with the edited value.
    ([_line(eta=2.0)], ":1: not a record of run 'empty|classic|eta=1|seed=0' (its seed or "
                       "parameters are not those of its run_id)"),
    # Before: UnicodeDecodeError.
    (b"\xff\xfe{}\n", ": not a sweep log (not UTF-8 text, byte 0)"),
])
def test_a_sweep_log_edited_wrong_is_refused_naming_its_line(tmp_path, capsys, lines, said):
    log = _sweep_folder(tmp_path, lines)
    before = log.read_bytes()
    assert main(["sweep", "--resume", str(tmp_path), "--jobs", "1", "--no-plots"]) == 2
    line = one_error(capsys)
    assert line.startswith(f"apf-mj: error: {log}{said}"), line
    assert log.read_bytes() == before  # not rewritten: the user can mend it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs.jsonl", "sweep.json"]


def test_a_sweep_log_that_is_a_folder_is_one_line(tmp_path, capsys):
    # Before: IsADirectoryError, a traceback.
    log = _sweep_folder(tmp_path, [])
    log.unlink()
    log.mkdir()
    assert main(["sweep", "--resume", str(tmp_path), "--jobs", "1", "--no-plots"]) == 2
    assert one_error(capsys) == f"apf-mj: error: {log}: cannot be read (Is a directory)"


def test_a_parameter_both_swept_and_set_is_refused(tmp_path, capsys):
    # Before: the grid's values silently won over --set's.
    out = tmp_path / "sweep"
    assert main(["sweep", "--grid", "eta=1,2", "--set", "eta=3", "--suite", "paper",
                 "--out", str(out), "--jobs", "1", "--no-plots"]) == 2
    assert one_error(capsys) == ("apf-mj: error: --set eta: also swept by --grid; give it in "
                                 "one of them")
    assert not out.exists()


def test_a_whole_sweep_log_resumes_to_its_report(tmp_path, capsys):
    # The check passes what a sweep writes, and a torn last line is still dropped.
    _sweep_folder(tmp_path, [_line(), '{"status": "tim'])
    assert main(["sweep", "--resume", str(tmp_path), "--jobs", "1", "--no-plots",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["meta"]["runs_this_time"] == 0


@pytest.mark.parametrize(("call", "message"), [
    # Before: AttributeError ('int' object has no attribute 'removesuffix') or TypeError
    # ('NoneType' object is not iterable) from deep inside.
    (lambda: apf_mj.run_bench([1]), "a suite must be a suite's name, a folder of worlds or a "
                                    "world file, got 1"),
    (lambda: apf_mj.run_bench(None), "suites must be a sequence of suite names, folders or "
                                     "world files, not NoneType"),
    (lambda: apf_mj.run_bench(["empty"], None), "methods must be a sequence of method names, "
                                                "not NoneType"),
    # Before: TypeError (object of type 'list_iterator' has no len()); and one mapping for all
    # the worlds was read as a list of its names.
    (lambda: apf_mj.simulate_batch(["empty"], settings={"eta": 1.0}),
     "settings must be a sequence of settings, one per world, not dict"),
    (lambda: apf_mj.simulate_batch(["empty"], settings="eta"),
     "settings must be a sequence of settings, one per world, not str 'eta'"),
    # Before: "world file : is a folder", of the working folder.
    (lambda: apf_mj.simulate(""), "world must be a built-in world's name or a world file, "
                                  "got ''"),
    (lambda: apf_mj.simulate("empty", robot=""), "robot must be a shipped robot's name or a "
                                                 "robot file, got ''"),
    # Before: TypeError (must be real number, not str) from the placement check.
    (lambda: apf_mj.simulate("empty", start=apf_mj.Pose2D(0.0, 0.0, "north")),
     "pose yaw must be a number, got 'north'"),
    (lambda: apf_mj.Pose2D(None, 0.0), "pose x must be a number, got None"),
    # Before: TypeError (expected str, bytes or os.PathLike object, not NoneType), TypeError
    # ('int' object is not iterable), AttributeError ('tuple' object has no attribute 'x').
    (lambda: apf_mj.load_scenario(None, "robot.xml"), "world_path must be a file path, got "
                                                      "None"),
    (lambda: apf_mj.load_scenario("w.xml", "r.xml", goal=1), "goal must be two numbers"),
    (lambda: apf_mj.load_scenario("w.xml", "r.xml", start=(0, 0, 0)),
     "start must be a Pose2D or None, not tuple"),
    # Before: AttributeError ('list' object has no attribute 'items').
    (lambda: apf_mj.Settings().with_values([("eta", 1.0)]),
     "settings must be a mapping of names to numbers, not list"),
    # Before: taken as true, the string "no" included: every sensor every step.
    (lambda: apf_mj.RunConfig(sense_every_step="no"),
     "run setting sense_every_step must be True or False, got 'no'"),
])
def test_the_api_refuses_more_arguments_of_the_wrong_kind(call, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        call()
    assert not list(Path().iterdir()), "nothing written in the working folder"


def test_run_bench_takes_a_path_for_a_suite_and_a_generator_of_settings_per_world(worlds):
    # Before: AttributeError ('PosixPath' object has no attribute 'removesuffix').
    (record,) = apf_mj.run_bench(worlds["empty"], "classic", time_limit=0.2)
    assert record.world == "empty"
    (outcome,) = apf_mj.simulate_batch(["empty"], settings=(s for s in [{"eta": 1.5}]),
                                       config=apf_mj.RunConfig(time_limit=0.2))
    assert outcome.settings["eta"] == 1.5


def _navigate(**kwargs):
    pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")
    from apf_mj.rl.env import NavigateEnv

    return NavigateEnv(**kwargs)


@pytest.mark.parametrize(("kwargs", "message"), [
    # Before: TypeError ('NoneType' object is not iterable).
    ({"worlds": None}, "worlds must be 'random', a suite's name, barn:DIR, or world names or "
                       "files, not NoneType"),
    # Before: TypeError (cannot convert dictionary update sequence element #0 to a sequence).
    ({"world": "empty", "settings": [1]}, "settings must be a mapping of names to numbers, "
                                          "not list"),
    # Before: AttributeError at once, or at the first step for reward and observation.
    ({"world": "empty", "config": {}}, "config must be RunConfig, not dict"),
    ({"world": "empty", "reward": {}}, "reward must be RewardParams, not dict"),
    ({"world": "empty", "observation": {}}, "observation must be ObservationParams, not dict"),
    ({"random_worlds": {}}, "random_worlds must be RandomWorldParams, not dict"),
    # Before: accepted, and a failure at the first render; "no" switched the safety layer on.
    ({"world": "empty", "render_mode": "rgb_array", "render_size": (0, -1)},
     "render_size must be (width, height), each 16 to 4096 px, got (0, -1)"),
    ({"world": "empty", "safety": "no"}, "safety must be True or False, got 'no'"),
])
def test_the_environment_refuses_arguments_of_the_wrong_kind(kwargs, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        _navigate(**kwargs)


@pytest.mark.parametrize(("options", "message"), [
    # Before: IndexError, or (-1) silently the last world; ValueError for "x".
    ({"world": 1}, "options['world'] must be 0 to 0, the index of a listed world, got 1"),
    ({"world": -1}, "options['world'] must be 0 to 0, the index of a listed world, got -1"),
    ({"world": "x"}, "options['world'] must be 0 to 0, the index of a listed world, got 'x'"),
    # Before: AttributeError ('list' object has no attribute 'get').
    ([1], "options must be a dict or None, not list"),
])
def test_a_reset_asking_for_a_world_it_has_not_is_refused(options, message):
    env = _navigate(world="empty")
    with pytest.raises(ParameterError, match=re.escape(message)):
        env.reset(options=options)
    env.reset(options={"world": 0})  # the one world it has


@pytest.mark.parametrize("action", [
    # Before: ValueError (cannot reshape array of size 3 into shape (1,2)), and (could not
    # convert string to float: 'go').
    np.zeros(3), "go", None])
def test_a_step_with_no_action_of_two_numbers_is_refused(action):
    env = _navigate(world="empty")
    env.reset(seed=0)
    with pytest.raises(ParameterError, match=re.escape("an action is two numbers (v, omega) "
                                                       "in [-1, 1], got ")):
        env.step(action)
    env.step([0.5, 0.0])  # the run goes on


def test_the_multi_agent_environment_refuses_what_is_no_world_or_action():
    pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")
    pytest.importorskip("pettingzoo", reason="the rl extra (pettingzoo) is not installed")
    import apf_mj.rl

    # Before: TypeError ('NoneType' object is not iterable), at the making and at a step.
    with pytest.raises(ParameterError, match=re.escape(
            "worlds must be a scene's name (swap, circle, corridor) or world files, not "
            "NoneType")):
        apf_mj.rl.parallel_env(worlds=None)
    env = apf_mj.rl.parallel_env(worlds="swap")
    env.reset(seed=0)
    with pytest.raises(ParameterError, match="actions must be a dict of each agent's action, "
                                             "not NoneType"):
        env.step(None)
    with pytest.raises(ParameterError, match=re.escape(
            "options['world'] must be a whole number >= 0, the seed of a generated world, "
            "got -1")):
        env.reset(options={"world": -1})
    env.step({agent: [0.5, 0.0] for agent in env.agents})


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=600, check=False)


def test_a_numba_setting_numba_cannot_start_with_is_one_line():
    # Before: a traceback from numba's import at the first kernel's call, exit 1.
    done = _python("import sys; from apf_mj.cli import main; sys.exit(main(['run', '--world', "
                   "'empty', '--no-record', '--time-limit', '0.1']))", NUMBA_NUM_THREADS="0")
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [
        "apf-mj: error: numba cannot start (ValueError: Number of threads specified must be "
        "> 0.); its environment variables: NUMBA_NUM_THREADS=0"]


def test_a_numba_setting_numba_ignores_is_said_in_one_line_and_ignored_here_too(monkeypatch):
    # Before: numba's warning with a traceback in it; and apf_mj took NUMBA_DISABLE_JIT=abc
    # for "no compiling" (no announcement, no record of the kernels), while numba compiled.
    done = _python("from apf_mj.nav import jit; jit._import_numba()", NUMBA_DISABLE_JIT="abc")
    assert done.returncode == 0
    assert done.stderr.splitlines() == [
        "apf-mj: warning: numba: Environment variable 'NUMBA_DISABLE_JIT' is defined but its "
        "associated value 'abc' could not be parsed. It is ignored."]
    from apf_mj.nav import jit

    for value, disabled in (("abc", False), ("", False), ("0", False), ("1", True)):
        monkeypatch.setenv("NUMBA_DISABLE_JIT", value)
        assert jit._disabled() is disabled


@pytest.mark.parametrize(("worlds", "said"), [
    # Before: a list of a billion indices built in memory, until the kernel killed the process.
    ("1-1000000000", "'1-1000000000' names more than 100,000 indices; select fewer (BARN has "
                     "300)"),
    # Before: "invalid literal for int() with base 10: '²'" (a digit to str.isdigit).
    ("²", "expected indices like 0,6,12 or 0-9, got '²'"),
])
def test_bench_barn_refuses_a_selection_beyond_any_dataset(tmp_path, capsys, worlds, said):
    (tmp_path / "world_1.world").write_text("<sdf/>")
    assert main(["bench", "barn", str(tmp_path), "--worlds", worlds, "--jobs", "1",
                 "--out", str(tmp_path / "out")]) == 2
    assert one_error(capsys) == f"apf-mj: error: argument --worlds: {said}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["world_1.world"]


@pytest.mark.parametrize(("image", "said"), [
    # Before: "no such file", of a folder and of a device that are there.
    (".", "is a folder"), ("/dev/null", "a device, not a regular file"),
    ("nope.pgm", "no such file")])
def test_a_map_image_that_is_no_file_says_what_it_is(tmp_path, capsys, image, said):
    source = tmp_path / "map.yaml"
    source.write_text(f"image: {image}\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
                      "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    assert main(["world", "import-map", str(source), "-o", str(tmp_path / "w.xml"),
                 "--start", "0.5,0.5,0", "--goal", "1.5,1.5"]) == 2
    where = Path(image) if Path(image).is_absolute() else tmp_path / image
    assert one_error(capsys) == (f"apf-mj: error: map {source}: image {where}: {said}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.yaml"]


def test_simulate_refuses_a_folder_s_path_for_its_recording(tmp_path):
    # Before: the run recorded to a file named "logs", the slash dropped; the command line
    # refused the same path ("expected a file, got 'logs/', a folder's path").
    with pytest.raises(ParameterError, match=re.escape(
            "record must be a file path, got 'logs/', a folder's path")):
        apf_mj.simulate("empty", record="logs/", config=apf_mj.RunConfig(time_limit=0.2))
    assert list(tmp_path.iterdir()) == []
