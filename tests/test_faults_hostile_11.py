"""Hostile input, round eleven: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, one_error

import apf_mj
from apf_mj.cli import main
from apf_mj.cli.main import guarded
from apf_mj.errors import InputError, ParameterError
from apf_mj.outputs import OutputError, make_folder

MAP = ("image: {image}\nresolution: {resolution}\norigin: [0, 0, 0]\nnegate: 0\n"
       "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


def _map(folder: Path, text: str = MAP, image: str = "m.pgm", resolution: str = "0.1") -> Path:
    """A map of 30 x 30 free cells (``m.pgm``) and its YAML, ``text`` filled in."""
    (folder / "m.pgm").write_bytes(b"P5\n30 30\n255\n" + bytes([254]) * 900)
    source = folder / "map.yaml"
    source.write_text(text.format(image=image, resolution=resolution))
    return source


def _import(source: Path, out: Path, start: str = "1.5,1.5,0", goal: str = "2,2") -> int:
    return main(["world", "import-map", str(source), "-o", str(out), "--start", start,
                 "--goal", goal])


@pytest.mark.parametrize(("text", "said"), [
    # Before: the second value silently won (map_server's reader may take the first).
    (MAP + "resolution: 0.05\n", "key resolution is given twice (lines 2 and 7); keep one"),
    # Before: ValueError (embedded null byte), a traceback.
    (MAP.replace("{image}", '"m\\0.pgm"'), "image must be a file name, got 'm\\x00.pgm'"),
])
def test_a_map_yaml_with_a_key_twice_or_a_nul_in_its_image_is_refused(tmp_path, capsys, text,
                                                                      said):
    source = _map(tmp_path, text)
    assert _import(source, tmp_path / "w.xml") == 2
    assert one_error(capsys) == f"apf-mj: error: map {source}: {said}"
    assert not (tmp_path / "w.xml").exists()


def test_a_start_far_off_a_map_of_tiny_cells_is_off_the_map_without_a_warning(tmp_path,
                                                                               capsys):
    # Before: a RuntimeWarning (invalid value encountered in cast) above the error line.
    source = _map(tmp_path, resolution="1e-300")
    assert _import(source, tmp_path / "w.xml") == 2
    assert one_error(capsys).startswith(f"apf-mj: error: map {source}: start (1.5, 1.5) is "
                                        "off the map")


def test_a_map_with_a_byte_order_mark_and_one_of_each_key_still_imports(tmp_path, capsys):
    source = _map(tmp_path)
    source.write_bytes(b"\xef\xbb\xbf" + source.read_bytes())
    assert _import(source, tmp_path / "w.xml") == 0
    assert (tmp_path / "w.xml").is_file()


def test_make_folder_makes_the_folders_above_and_refuses_a_file_in_the_way(tmp_path):
    assert make_folder(tmp_path / "a" / "b").is_dir()
    assert make_folder(tmp_path / "a").is_dir()  # one that exists is taken as it is
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputError, match=f"--out {tmp_path / 'f'}: is a file$"):
        make_folder(tmp_path / "f", "--out")
    with pytest.raises(OutputError, match=f"{tmp_path / 'f'} is a file, not a folder$"):
        make_folder(tmp_path / "f" / "g", "--out")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes in a read-only folder")
def test_make_folder_in_a_read_only_folder_is_one_error(tmp_path):
    (tmp_path / "ro").mkdir(mode=0o500)
    with pytest.raises(OutputError, match="cannot be made \\(Permission denied\\)"):
        make_folder(tmp_path / "ro" / "x")


def test_guarded_says_an_input_error_in_one_line_named_after_its_program(capsys):
    def body() -> int:
        raise InputError("--seeds 'x': wrong")

    assert guarded(body, "map_worlds.py") == 2
    assert capsys.readouterr().err == "map_worlds.py: error: --seeds 'x': wrong\n"


def _script(name: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, str(REPO / "benchmarks" / name), *args], cwd=cwd,
                          capture_output=True, text=True, env=env, timeout=300)


@pytest.mark.parametrize(("name", "args", "said"), [
    # Before, each: a traceback (ValueError: expected non-negative integer; FileExistsError;
    # ValueError from int()), or nothing said and nothing made (--pairs 0, --near > --far,
    # a clearance the import refuses for every pair).
    ("map_styles.py", ["--seed", "-5"], "argument --seed: seed must be a whole number >= 0, "
                                        "got -5"),
    ("map_styles.py", ["--out", "file"], "--out file: is a file"),
    ("map_worlds.py", ["--seeds", "5-3"], "argument --seeds: expected FIRST-LAST, two whole "
                                          "numbers >= 0 with FIRST <= LAST, or one seed, got "
                                          "'5-3'"),
    ("map_worlds.py", ["--seeds", "x"], "argument --seeds: expected FIRST-LAST, two whole "
                                        "numbers >= 0 with FIRST <= LAST, or one seed, got 'x'"),
    ("map_worlds.py", ["--resolution", "0.0001"], "argument --resolution: expected a cell "
                                                  "from 0.01 to 0.5 m, got '0.0001'"),
    ("map_worlds.py", ["--speckle", "2"], "argument --speckle: expected a number from 0 to 1, "
                                          "got '2'"),
    ("map_worlds.py", ["--clearance", "5"], "--clearance: clearance must be above 0 and at "
                                            "most 2 m, got 5"),
    ("map_pairs.py", ["map.yaml", "--seed", "-1"], "argument --seed: seed must be a whole "
                                                   "number >= 0, got -1"),
    ("map_pairs.py", ["map.yaml", "--pairs", "0"], "argument --pairs: expected at least 1, "
                                                   "got 0"),
    ("map_pairs.py", ["map.yaml", "--tight", "3"], "--tight: clearance must be above 0 and at "
                                                   "most 2 m, got 3"),
    ("map_pairs.py", ["map.yaml", "--near", "10", "--far", "1"], "--near 10 is beyond --far 1"),
    ("map_pairs.py", ["map.yaml", "--out", "file"], "--out file: is a file"),
    # Before: the output folder was made, then the traceback (InputError) of the missing map.
    ("map_pairs.py", ["nope.yaml"], "map nope.yaml: cannot be read (No such file or "
                                    "directory)"),
])
def test_the_map_scripts_refuse_bad_options_in_one_line_and_make_nothing(tmp_path, name, args,
                                                                         said):
    _map(tmp_path)
    (tmp_path / "file").write_text("")
    before = sorted(p.name for p in tmp_path.iterdir())
    done = _script(name, *(args if "--out" in args else [*args, "--out", "out"]), cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr == f"{name}: error: {said}\n"
    assert done.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_map_worlds_stops_in_one_line_when_a_world_cannot_be_generated(tmp_path):
    # Before: CalledProcessError, a traceback, once `apf-mj world random` refused its target.
    (tmp_path / "out" / "generated" / "map_rooms_0001.xml").mkdir(parents=True)
    done = _script("map_worlds.py", "--seeds", "1", "--out", "out", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("map_worlds.py: error: -o out/generated/map_rooms_0001.xml: "
                                  "is a folder"), done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize(("call", "said"), [
    # Before, each: ValueError (embedded null byte) from deep inside pathlib, a traceback.
    (lambda: apf_mj.simulate("a\0b"), "world file 'a\\x00b': holds a NUL byte, which no "
                                      "path may"),
    (lambda: apf_mj.simulate("empty", robot="a\0b"), "robot file 'a\\x00b': holds a NUL "
                                                     "byte, which no path may"),
    (lambda: apf_mj.simulate("empty", profile="a\0b"), "profile 'a\\x00b': holds a NUL byte, "
                                                       "which no path may"),
    (lambda: apf_mj.simulate("empty", record="a\0b.mcap"), "recording 'a\\x00b.mcap': holds "
                                                           "a NUL byte, which no path may"),
    (lambda: apf_mj.load_scenario("a\0b", "diffbot"), "world_path must be a file path, got "
                                                      "'a\\x00b'"),
])
def test_a_path_with_a_nul_byte_is_refused_by_the_api(tmp_path, call, said):
    with pytest.raises(InputError, match=f"^{re.escape(said)}$"):
        call()
    assert list(tmp_path.iterdir()) == []


def test_not_a_file_says_a_nul_byte_is_in_the_path():
    from apf_mj.model.resources import not_a_file

    assert not_a_file(Path("a\0b")) == "a path with a NUL byte, which no file has"


def test_run_bench_names_a_robot_that_is_no_path():
    # Before: "robot file 5: no such file, and no shipped robot of that name", as if a name.
    with pytest.raises(ParameterError, match="^robot must be a shipped robot's name or a "
                                             "robot file, got 5$"):
        apf_mj.run_bench(["empty"], ["classic"], robot=5)


@pytest.mark.parametrize(("kwargs", "said"), [
    # Before: TypeError ('<' not supported between instances of 'int' and 'str').
    ({"threads": "2"}, "threads must be a whole number >= 1 or None, got '2'"),
    # Before: accepted; -1 and 1.5 ran on one thread, as if 1 had been given.
    ({"threads": -1}, "threads must be a whole number >= 1 or None, got -1"),
    ({"threads": 1.5}, "threads must be a whole number >= 1 or None, got 1.5"),
    # Before: accepted; 0 truncated every run at its first step, "5" failed at the first.
    ({"max_episode_steps": 0}, "max_episode_steps must be a whole number >= 1 or None, got 0"),
    ({"max_episode_steps": "5"}, "max_episode_steps must be a whole number >= 1 or None, got "
                                 "'5'"),
])
def test_the_vector_environment_refuses_counts_that_are_no_whole_numbers(kwargs, said):
    pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")
    from apf_mj.rl.vector import NavigateVectorEnv

    with pytest.raises(ParameterError, match=f"^{re.escape(said)}$"):
        NavigateVectorEnv(2, world="empty", **kwargs)


def test_check_count_takes_numpy_whole_numbers_and_none_only_when_asked():
    from apf_mj.nav.params import check_count

    check_count(np.int64(3), "jobs")
    check_count(None, "threads", none_ok=True)
    with pytest.raises(ParameterError, match="^jobs must be a whole number >= 1, got None$"):
        check_count(None, "jobs")
    with pytest.raises(ParameterError, match="got True$"):
        check_count(True, "jobs")


@pytest.mark.parametrize(("args", "said"), [
    # Before: each ignored without a word (--live-speed alone was already refused).
    (["--live-port", "5"], "--live-port is the live server's; add --live, or drop --live-port"),
    (["--live-host", "::1"], "--live-host is the live server's; add --live, or drop "
                             "--live-host"),
    (["--camera-rate", "5"], "--camera-rate paces --camera or --video; add one, or drop "
                             "--camera-rate"),
])
def test_an_option_of_a_part_left_off_is_refused(tmp_path, capsys, args, said):
    assert main(["run", "--world", "empty", "--time-limit", "0.2", *args]) == 2
    assert one_error(capsys) == f"apf-mj: error: {said}"
    assert list(tmp_path.iterdir()) == []


def test_a_live_server_on_an_ipv6_address_is_announced_as_a_url_writes_it(capsys):
    from apf_mj.cli.run import announce_live

    # Before: ws://::1:8765, which no browser or Foxglove takes.
    announce_live("::1", 8765)
    assert "serving live on ws://[::1]:8765 " in capsys.readouterr().err
    announce_live("127.0.0.1", 8765)
    assert "serving live on ws://127.0.0.1:8765 " in capsys.readouterr().err


def test_the_kernels_run_as_python_with_numba_s_jit_disabled(tmp_path):
    # Before: AttributeError ('numpy.void' object has no attribute 'k') at the first update,
    # a traceback, though the kernels' docs say to debug them so.
    env = {**os.environ, "PYTHONPATH": str(REPO), "NUMBA_DISABLE_JIT": "1"}
    done = subprocess.run([sys.executable, "-m", "apf_mj", "run", "--world", "clutter",
                           "--method", "classic", "--time-limit", "0.5", "--no-record",
                           "--json"], capture_output=True, text=True, env=env, timeout=600,
                          cwd=tmp_path)
    assert done.returncode == 1, done.stderr  # a timeout
    assert "Traceback" not in done.stderr
    assert json.loads(done.stdout)["status"] == "timeout"


def test_a_kernel_as_python_reads_a_stacked_row_by_name_and_writes_in_place():
    from apf_mj.nav.jit import _as_python

    def kernel(params, out):
        out[0] = params[0].k
        params[0].k = 5.0  # the caller's stack, not a copy

    stacked = np.zeros(1, dtype=[("k", np.float64)])
    stacked["k"] = 2.0
    out = np.zeros(1)
    _as_python(kernel)(stacked, out)
    assert out[0] == 2.0 and stacked["k"][0] == 5.0


def test_a_warning_during_a_command_is_one_line(capsys):
    import warnings

    # Before: Python's two lines, the file and line of the warning, then its source line
    # (NUMBA_CACHE_DIR naming a file: "jit.py:226: RuntimeWarning: apf_mj: no writable
    # folder ...", then "  warnings.warn(...").
    def body() -> int:
        warnings.warn("apf_mj: no writable folder for the compiled kernels, so they compile "
                      "in every process", RuntimeWarning, stacklevel=1)
        return 0

    assert guarded(body) == 0
    assert capsys.readouterr().err == ("apf-mj: warning: no writable folder for the compiled "
                                       "kernels, so they compile in every process\n")
    assert warnings.showwarning.__module__ == "warnings"  # Python's own again afterwards


def _robot(folder: Path, numerics: str) -> Path:
    """The shipped diffbot with ``numerics`` in place of its acceleration limit's numeric."""
    text = (REPO / "models" / "diffbot" / "diffbot.xml").read_text()
    line = '<numeric name="wheel_accel_limit" data="40"/>'
    assert line in text
    robot = folder / "robot.xml"
    robot.write_text(text.replace(line, numerics))
    return robot


ACCEL = '<numeric name="wheel_accel_limit" data="40"/>'


@pytest.mark.parametrize(("numerics", "said"), [
    # Before: run with the seed 1 (int(1.5)), where --set and a profile refuse 1.5.
    (ACCEL + '<numeric name="noise_seed" data="1.5"/>',
     "robot noise numerics: parameter noise_seed must be a whole number, got 1.5"),
    # Before, each: the first number taken, the rest ignored without a word.
    (ACCEL + '<numeric name="dropout" data="0.5 0.5"/>',
     "robot custom numeric 'dropout' must hold one number, it holds 2"),
    ('<numeric name="wheel_accel_limit" data="40 50"/>',
     "robot custom numeric 'wheel_accel_limit' must hold one number, it holds 2"),
    (ACCEL + '<numeric name="max_yaw_rate" data="2 3"/>',
     "robot custom numeric 'max_yaw_rate' must hold one number, it holds 2"),
])
def test_a_robot_file_s_numeric_of_a_wrong_kind_is_refused(tmp_path, capsys, numerics, said):
    robot = _robot(tmp_path, numerics)
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--no-record",
                 "--robot", str(robot)]) == 2
    assert one_error(capsys) == f"apf-mj: error: robot file {robot}: {said}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.xml"]


def test_a_robot_file_s_whole_noise_seed_still_runs(tmp_path, capsys):
    robot = _robot(tmp_path, ACCEL + '<numeric name="noise_seed" data="3"/>'
                   '<numeric name="range_noise" data="0.01"/>')
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--no-record",
                 "--robot", str(robot)]) == 1  # a timeout


@pytest.mark.parametrize("command", [
    ["run", "--world", "empty", "--time-limit", "0.2", "--no-record"],
    ["bench", "--suite", "empty", "--methods", "classic", "--time-limit", "0.2", "--jobs", "1",
     "--no-plots", "--out", "b"],
])
def test_a_parameter_set_twice_to_two_values_is_refused(tmp_path, capsys, command):
    # Before: the last value won without a word.
    assert main([*command, "--set", "eta=1", "--set", "eta=2"]) == 2
    assert one_error(capsys) == ("apf-mj: error: --set eta: given twice, as 1 and 2; give it "
                                 "once")
    assert list(tmp_path.iterdir()) == []


def test_a_parameter_set_twice_to_one_value_runs(capsys):
    assert main(["run", "--world", "empty", "--time-limit", "0.2", "--no-record",
                 "--set", "eta=1", "--set", "eta=1"]) == 1


def test_a_profile_that_starts_with_a_byte_order_mark_is_read(tmp_path):
    from apf_mj.profiles import load_profile

    # Before: "not valid TOML (Invalid statement (at line 1, column 1))", of a file Notepad
    # saved; a map YAML with one was read already.
    profile = tmp_path / "p.toml"
    profile.write_bytes(b"\xef\xbb\xbf[settings]\neta = 1.5\n")
    assert load_profile(str(profile)).apf.eta == 1.5


def test_run_s_help_lists_every_exit_code_the_command_line_gives():
    from apf_mj.cli import common
    from apf_mj.cli.main import build_parser
    from apf_mj.stops import EXIT_CODES

    # Before: 3 (a write that failed) and 141 (a closed pipe) were missing.
    run = build_parser()._subparsers._group_actions[0].choices["run"]  # type: ignore[union-attr]
    text = " ".join(run.epilog.split())
    codes = {common.EXIT_REACHED, common.EXIT_NOT_REACHED, common.EXIT_BAD_INPUT,
             common.EXIT_WRITE_FAILED, common.EXIT_BROKEN_PIPE, *EXIT_CODES.values()}
    for code in codes:
        assert f" {code} " in text, code


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes here")
@pytest.mark.parametrize(("make", "args", "said"), [
    # Before, each: the command waited for ever, reading the named pipe.
    (lambda d: d / "fifo", ["world", "import-map", "fifo", "-o", "w.xml", "--start", "1,1,0",
                            "--goal", "2,2"], "map fifo: a named pipe, not a regular file"),
    (lambda d: (d / "w.xml").write_text((REPO / "models" / "worlds" / "empty.xml").read_text()
                                        .replace("<worldbody>",
                                                 '<include file="fifo"/><worldbody>')),
     ["run", "--world", "w.xml", "--no-record", "--time-limit", "0.2"],
     'world file w.xml: <include file="fifo">: fifo: a named pipe, not a regular file'),
    # Before: "SDF file fifo: no such file", of a pipe that is there.
    (lambda d: None, ["world", "import-sdf", "fifo", "-o", "w.xml"],
     "SDF file fifo: a named pipe, not a regular file"),
])
def test_a_named_pipe_for_an_input_is_refused_at_once(tmp_path, capsys, make, args, said):
    os.mkfifo(tmp_path / "fifo")
    make(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(args) == 2
    assert one_error(capsys) == f"apf-mj: error: {said}"
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes here")
@pytest.mark.parametrize(("name", "said"), [
    # Before: waited for ever reading the log; and "no sweep there (no sweep.json)", of a plan
    # that is there, a pipe.
    ("runs.jsonl", "runs.jsonl: a named pipe, not a regular file"),
    ("sweep.json", "--resume: sweep/sweep.json: a named pipe, not a regular file"),
])
def test_a_sweep_file_that_is_a_named_pipe_is_refused_at_once(tmp_path, capsys, name, said):
    from apf_mj.bench.sweep import Grid, Plan
    from apf_mj.model.resources import builtin_worlds, robot_path

    folder = tmp_path / "sweep"
    folder.mkdir()
    plan = Plan((builtin_worlds()["empty"],), robot_path("diffbot"), ("classic",),
                Grid((("eta", (1.0,)),)), time_limit=0.1)
    (folder / "sweep.json").write_text(json.dumps(plan.to_dict()))
    (folder / name).unlink(missing_ok=True)
    os.mkfifo(folder / name)
    assert main(["sweep", "--resume", "sweep", "--jobs", "1", "--no-plots"]) == 2
    line = one_error(capsys)
    assert line.endswith(said), line


@pytest.mark.parametrize(("name", "args", "said"), [
    # Before, each a traceback: ValueError (negative dimensions are not allowed),
    # StatisticsError (no median for empty data), ValueError (stack needs at least one item).
    ("movers_nav.py", ["--movers", "-1"], "argument --movers: expected a whole number >= 0, "
                                          "got -1"),
    # Before: a traceback (ValueError from int()) once the runs began.
    ("movers_nav.py", ["--seeds", "x"], "argument --seeds: expected FIRST-LAST, two whole "
                                        "numbers >= 0 with FIRST <= LAST, or one seed, got 'x'"),
    ("mover_cost.py", ["--repeats", "0"], "argument --repeats: expected at least 1, got 0"),
    ("rl_vector.py", ["--runs", "0"], "argument --runs: expected at least 1, got 0"),
    # Before: the InputError's traceback.
    ("collision_causes.py", ["nosuch"], "nosuch: not a suite"),
])
def test_the_other_benchmark_scripts_refuse_bad_options_in_one_line(tmp_path, name, args,
                                                                    said):
    if name == "rl_vector.py":
        pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")
    done = _script(name, *args, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith(f"{name}: error: {said}") and done.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("cells", "said"), [
    # Before, each: accepted; T_opt came out NaN or 2e8 s, and every score with it.
    (np.full((5, 2), np.nan), "its cells must be finite and lie within 10000 m of the origin, "
                              "got one at nan m"),
    (np.full((5, 2), 1e9), "its cells must be finite and lie within 10000 m of the origin, "
                           "got one at 1.5e+08 m"),
    # Before: "cannot be read (This file contains pickled (object) data. If you trust ...".
    (b"garbage", "not a NumPy .npy file"),
    (np.array([["a", "b"]]), "expected cells as numbers, got <U1"),
])
def test_a_barn_path_file_of_no_use_is_refused(tmp_path, cells, said):
    from apf_mj.bench.barn import load_optimal_time

    (tmp_path / "path_files").mkdir()
    path = tmp_path / "path_files" / "path_1.npy"
    if isinstance(cells, bytes):
        path.write_bytes(cells)
    else:
        np.save(path, cells)
    with pytest.raises(InputError, match=f"^{re.escape(f'path file {path}: {said}')}$"):
        load_optimal_time(tmp_path, 1)


def test_a_barn_path_file_that_is_a_folder_says_so(tmp_path):
    from apf_mj.bench.barn import load_optimal_time

    # Before: "no path_files/path_1.npy next to the worlds or in ../path_files", of one there.
    (tmp_path / "path_files" / "path_1.npy").mkdir(parents=True)
    with pytest.raises(InputError, match="path_1.npy: is a folder$"):
        load_optimal_time(tmp_path, 1)
    np.save(tmp_path / "path_files" / "path_2.npy", np.array([[9, 0], [26, 29]]))
    assert load_optimal_time(tmp_path, 2) > 0
