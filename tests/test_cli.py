"""The command line as a user calls it."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from apf_mj.cli.main import main
from apf_mj.model.resources import default_robot

JSON_KEYS = {"status", "reached", "sim_time", "iterations", "path_length", "min_clearance",
             "final_distance", "wall_time", "realtime_factor", "world", "method"}


def test_run_json_in_the_empty_world(capsys):
    code = main(["run", "--world", "empty", "--json"])
    record = json.loads(capsys.readouterr().out)
    assert code == 0
    assert JSON_KEYS <= record.keys()
    assert record["status"] == "reached" and record["reached"] is True
    assert record["world"] == "empty" and record["method"] == "modified"
    assert record["min_clearance"] is None  # nothing to be near


def test_run_prints_a_human_summary(capsys):
    code = main(["run", "--world", "gnron", "--method", "classic"])
    out = capsys.readouterr().out
    assert code == 1
    assert out.startswith("stuck: gnron with the classic field")
    assert re.search(r"min clearance +\d+\.\d{3} m", out)


def test_start_goal_and_parameters_from_the_command_line(capsys):
    code = main(["run", "--world", "empty", "--start", "1,1,1.5708", "--goal", "1,3",
                 "--set", "k=0.5", "--set", "rho0=0.6", "--json"])
    record = json.loads(capsys.readouterr().out)
    assert code == 0
    assert record["params"]["k"] == 0.5 and record["params"]["rho0"] == 0.6
    assert record["start"] == pytest.approx([1.0, 1.0, 1.5708])
    assert record["path_length"] == pytest.approx(2.0, abs=0.2)


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


WORLD = """<mujoco><worldbody><geom name="floor" type="plane" size="5 5 .1"/>
<site name="start" pos="0 0 0"/>{goal}
<geom name="block" type="box" size="0.25 0.25 0.5" pos="2 0 0.5"/>
</worldbody></mujoco>"""


def bad_inputs(tmp_path):
    robot = default_robot().read_text()
    no_wheels = re.sub(r"<actuator>.*?</actuator>", "", robot, flags=re.S)
    no_rays = re.sub(r"<sensor>.*?</sensor>", "", robot, flags=re.S)
    return [
        (["--world", str(tmp_path / "missing.xml")], r"world file .*missing.xml: no such file"),
        (["--world", _write(tmp_path, "broken.xml", "<mujoco>\n<worldbody\n")],
         r"broken.xml: malformed XML at line \d+"),
        (["--world", _write(tmp_path, "nogoal.xml", WORLD.format(goal=""))],
         r"nogoal.xml: no 'goal' site and no --goal given"),
        (["--world", _write(tmp_path, "w.xml", WORLD.format(goal="")), "--goal", "2,0"],
         r"--goal: goal \(2, 0\) is inside obstacle 'block'"),
        (["--world", _write(tmp_path, "w2.xml", WORLD.format(goal="")), "--goal", "4,0",
          "--start", "1.9,0.1,0"], r"--start: start \(1.9, 0.1\) is inside obstacle 'block'"),
        (["--world", _write(tmp_path, "w3.xml", WORLD.format(goal="")), "--goal", "4,0",
          "--start", "1.65,0,0"], r"--start: the robot .* collides with obstacle 'block' at t=0"),
        (["--method", "vortex"], r"--method: unknown method 'vortex'; known: classic, modified"),
        (["--set", "gain=2"], r"--set: unknown parameter 'gain'"),
        (["--set", "eta=abc"], r"--set: parameter eta must be a number"),
        (["--set", "eta=nan"], r"--set: parameter eta must be finite"),
        (["--set", "eta=-1"], r"--set: parameter eta must be > 0"),
        (["--set", "eta"], r"--set: expected NAME=VALUE"),
        (["--start", "1,2"], r"--start takes X,Y,YAW"),
        (["--goal", "1,x"], r"--goal takes X,Y"),
        (["--time-limit", "-5"], r"--time-limit: expected a finite number > 0"),
        (["--perception", "lidar"],
         r"--perception: unknown perception 'lidar'; known: rangefinder, oracle"),
        (["--world", "empty", "--robot", _write(tmp_path, "r1.xml", no_wheels)],
         r"r1.xml: robot has no actuator named 'left_wheel'"),
        (["--world", "empty", "--robot", _write(tmp_path, "r2.xml", no_rays)],
         r"r2.xml: robot has no rangefinder sensors"),
    ]


def test_every_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    for args, pattern in bad_inputs(tmp_path):
        code = main(["run", *args])
        captured = capsys.readouterr()
        assert code == 2, args
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1, (args, captured.err)
        assert lines[0].startswith("apf-mj: error: "), lines[0]
        assert re.search(pattern, lines[0]), (pattern, lines[0])
        assert captured.out == ""


def test_module_entry_point_has_no_traceback_on_bad_input(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "apf_mj", "run", "--world", str(tmp_path / "none.xml")],
        capture_output=True, text=True, check=False)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert result.stderr.startswith("apf-mj: error: world file")


def test_missing_command_is_a_usage_error(capsys):
    assert main([]) == 2
    assert capsys.readouterr().err.startswith("apf-mj: error: ")


def test_the_summary_says_whose_fault_a_collision_with_a_mover_was_and_keeps_slow_factors():
    from apf_mj.cli.run import summary
    from apf_mj.sim.outcome import Outcome

    base = dict(status="collision", sim_time=8.0, iterations=400, path_length=4.0,
                min_clearance=None, final_distance=5.0, wall_time=16.0, realtime_factor=0.5,
                world="w", method="modified", perception="rangefinder",
                detail="touched mover_01")
    driving = summary(Outcome(**base, at_fault=True, min_mover_distance=-0.03), 50.0, None)
    standing = summary(Outcome(**base, at_fault=False, min_mover_distance=0.0), 50.0, None)
    assert "(driving into it)" in driving and "nearest mover" in driving
    assert "(hit while standing still)" in standing
    assert "0.5x real time" in driving
    static = summary(Outcome(**{**base, "status": "reached", "detail": ""}), 50.0, None)
    assert "mover" not in static and "standing" not in static
