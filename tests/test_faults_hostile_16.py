"""Hostile input, round sixteen: each one a single line naming what is wrong, and no file left."""

from __future__ import annotations

import json

import pytest
from conftest import one_error

from apf_mj.cli import main
from apf_mj.cli.main import build_parser

QUICK = ["--time-limit", "0.2", "--no-record"]


@pytest.mark.parametrize(("args", "said"), [
    (["run", "--world", "empty", *QUICK, "--profile", "barn", "--profile", "none"],
     "--profile: given twice, as barn and none"),
    (["run", "--world", "empty", "--no-record", "--time-limit", "2", "--time-limit", "1"],
     "--time-limit: given twice, as 2 and 1"),
    (["run", "--world", "empty", *QUICK, "--start", "0,0,0", "--start", "-1,0,0"],
     "--start: given twice, as 0,0,0 and -1,0,0"),
    (["run", "--world", "empty", "--world", "clutter", *QUICK],
     "--world: given twice, as"),
    (["bench", "--suite", "empty", "--methods", "classic", "--methods", "classic,escape",
      "--out", "OUT"], "--methods: given twice, as classic and classic,escape"),
    (["world", "swap", "-o", "OUT", "--out", "OTHER"], "--out: given twice, as"),
])
def test_an_option_of_one_value_given_twice_is_refused(tmp_path, capsys, args, said):
    # Before: argparse kept the last: --profile barn --profile none ran with no profile, and
    # --time-limit 2 --time-limit 1 for 1 s, without a word.
    args = [str(tmp_path / a) if a in ("OUT", "OTHER") else a for a in args]
    assert main(args) == 2
    line = one_error(capsys)
    assert line.startswith(f"apf-mj: error: {said}") and line.endswith("; give it once"), line
    assert list(tmp_path.iterdir()) == []


def test_an_option_of_a_value_with_parts_given_twice_is_said_without_them(capsys):
    assert main(["bench", "--worlds", "1-2", "--worlds", "3"]) == 2
    assert one_error(capsys) == "apf-mj: error: --worlds: given twice; give it once"


def test_an_option_given_twice_with_one_value_is_taken(capsys):
    assert main(["run", "--world", "empty", *QUICK, "--profile", "barn", "--profile",
                 "barn"]) == 1
    assert "timeout: empty" in capsys.readouterr().out


def test_help_says_an_option_is_given_once(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--help"])
    assert "given twice with two values, it is refused" in " ".join(
        capsys.readouterr().out.split())


SWEEP = ["--suite", "empty", "--methods", "modified", "--grid", "eta=1,2", "--time-limit", "0.2"]


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """The folder of a finished sweep of ``SWEEP``, two runs."""
    out = tmp_path_factory.mktemp("swept") / "s"
    assert main(["sweep", *SWEEP, "--jobs", "1", "--no-plots", "--out", str(out)]) == 0
    return out


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("extra", [["--methods", "escape"], ["--time-limit", "5"],
                                   ["--set", "k=1"], ["--profile", "barn"], ["--record"],
                                   ["--seeds", "3"], ["--suite", "clutter"],
                                   ["--robot", "jackal"]])
def test_resume_alone_refuses_an_option_of_the_plan(swept, capsys, extra):
    # Before: sweep --resume DIR --methods escape finished DIR's modified sweep and said
    # nothing of escape; --time-limit, --set, --profile, --record, --seeds, --suite and
    # --robot were dropped as silently.
    before = _snapshot(swept)
    assert main(["sweep", "--resume", str(swept), "--jobs", "1", *extra]) == 2
    assert one_error(capsys) == (
        f"apf-mj: error: {extra[0]} with --resume {swept} would be ignored: that sweep is "
        "planned in its sweep.json; give the folder alone to finish it, or the whole sweep "
        "with its --grid to check it")
    assert _snapshot(swept) == before


@pytest.mark.parametrize(("extra", "said"), [
    (["--time-limit", "5"], "time limit 5 s given, 0.2 s there"),
    (["--set", "k=1"], "setting k 1 given, not set there"),
    (["--record"], "recordings on given, off there"),
])
def test_resume_with_the_sweep_refuses_settings_its_run_names_do_not_show(swept, capsys,
                                                                           extra, said):
    # Before: only the runs' names were compared (world|method|eta=1|seed=0), so the same
    # sweep given with another time limit, setting or recording was taken for this one.
    args = [a for a in SWEEP if extra[0] != "--time-limit" or a not in ("--time-limit", "0.2")]
    before = _snapshot(swept)
    assert main(["sweep", *args, *extra, "--resume", str(swept), "--jobs", "1"]) == 2
    assert one_error(capsys) == (
        f"apf-mj: error: --resume: {swept}: the sweep given differs from the one there "
        f"({said}); give the folder alone to finish it")
    assert _snapshot(swept) == before


def test_resume_alone_or_with_its_whole_sweep_finishes_it(swept, capsys):
    for args in (["sweep", "--resume", str(swept)],
                 ["sweep", *SWEEP, "--resume", str(swept)]):
        assert main([*args, "--jobs", "1", "--no-plots"]) == 0
        assert "2 done, 0 to run" in capsys.readouterr().out


def _mover_world(path, data):
    """A floor, a start and a goal, and one capsule mover whose custom text is ``data``."""
    path.write_text(f"""<mujoco model="m">
  <custom><text name="apf_mj:mover:p" data="{data}"/></custom>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.05"/>
    <site name="start" pos="0 0 0"/><site name="goal" pos="5 0 0"/>
    <body name="p" mocap="true" pos="2 3 0.86"><geom type="capsule" size="0.25 0.6"/></body>
  </worldbody>
</mujoco>
""")
    return path


@pytest.mark.parametrize("data", ["motion=path speeds=1e-320 points=2,3;2,-3",
                                  "motion=curve speeds=4.9e-324 points=2,3;3,3;3,4",
                                  "motion=path speeds=1,0.0009 points=2,3;2,-3 mode=bounce",
                                  "motion=person speeds=1e-300 points=2,-3"])
def test_a_mover_speed_too_slow_to_go_round_is_refused(tmp_path, capsys, data):
    # Before: 1e-320 m/s is above 0, so it ran, with "apf-mj: warning: overflow encountered
    # in divide" twice: the time round its route was beyond any float.
    world = _mover_world(tmp_path / "w.xml", data)
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys) == (f"apf-mj: error: world file {world}: mover 'p': every speed "
                                 "must be from 0.001 to 5 m/s")


def test_a_mover_at_the_slowest_speed_runs(tmp_path, capsys):
    world = _mover_world(tmp_path / "w.xml", "motion=path speeds=0.001 points=2,3;2,-3")
    assert main(["run", "--world", str(world), *QUICK]) == 1
    captured = capsys.readouterr()
    assert "timeout: w " in captured.out and "warning" not in captured.err


@pytest.mark.parametrize("command", ["run", "swap", "recover"])
def test_a_path_with_a_line_break_is_printed_escaped_on_one_line(tmp_path, capsys, command):
    # Before: the outcome's "recording  /tmp/new" and "line.mcap" on two lines, as were
    # recover's and the world writers' "<path>: ..." lines: a reader of the output split one
    # line in two. The file keeps its name; only what is printed of it is escaped.
    if command == "run":
        out = tmp_path / "new\nline.mcap"
        assert main(["run", "--world", "empty", "--time-limit", "0.2", "--out", str(out)]) == 1
        last = capsys.readouterr().out.splitlines()[-1]
        assert last == f"  recording       {tmp_path}/new\\nline.mcap"
    elif command == "swap":
        out = tmp_path / "new\nline.xml"
        assert main(["world", "swap", "-o", str(out)]) == 0
        assert capsys.readouterr().out.startswith(f"{tmp_path}/new\\nline.xml: swap, seed 0")
    else:
        source = tmp_path / "a.mcap"
        assert main(["run", "--world", "empty", "--time-limit", "0.2", "--out",
                     str(source)]) == 1
        capsys.readouterr()
        out = tmp_path / "new\nline.mcap"
        assert main(["recover", str(source), str(out)]) == 0
        assert capsys.readouterr().out.count("\n") == 1
    assert out.is_file()


def test_sweep_says_its_jobs_are_capped_at_its_runs_as_bench_does(tmp_path, capsys):
    # Before: "2 to run on local (99999999999999999999999 workers)", and that many jobs in the
    # report's meta, where the pool ran 2; with --executor ray, Ray refused the CPU count
    # after the sweep's folder was made.
    out = tmp_path / "s"
    assert main(["sweep", *SWEEP, "--jobs", "99999999999999999999999", "--no-plots", "--out",
                 str(out)]) == 0
    captured = capsys.readouterr()
    assert "2 to run on local (2 workers)" in captured.out
    assert ("apf-mj: note: --jobs 99999999999999999999999 capped at the 2 runs of this sweep"
            in captured.err)
    assert json.loads((out / "runs.json").read_text())["meta"]["jobs"] == 2
    assert main(["sweep", "--resume", str(out), "--jobs", "8", "--no-plots"]) == 0
    assert "capped" not in capsys.readouterr().err  # nothing left to run: nothing to say


@pytest.mark.parametrize("rate", ["1e9", "1000"])
def test_a_control_rate_past_twice_the_physics_rate_is_refused(capsys, rate):
    # Before: it ran at 500 Hz, one physics step of 2 ms per update, without a word.
    assert main(["run", "--world", "empty", *QUICK, "--control-rate", rate]) == 2
    assert one_error(capsys) == (
        f"apf-mj: error: --control-rate: control period {1 / float(rate):g} s rounds to no "
        "physics step of 0.002 s; an update takes one at least (a control rate of at most "
        "500 Hz)")


def test_a_control_rate_that_rounds_to_one_step_runs_at_the_physics_rate(capsys):
    assert main(["run", "--world", "empty", *QUICK, "--control-rate", "999"]) == 1
    assert "controller updates at 500 Hz" in capsys.readouterr().out


WORLD_BODY = ('<worldbody>\n<geom name="floor" type="plane" size="10 10 0.05"/>\n'
              '<site name="start" pos="0 0 0"/><site name="goal" pos="5 0 0"/>\n</worldbody>\n')


@pytest.mark.parametrize("nested", [False, True])
def test_a_malformed_included_file_is_named_with_its_own_line(tmp_path, capsys, nested):
    # Before: "world file w.xml: malformed XML at line 2": the line of the included file,
    # said of the world, whose line 2 was empty.
    (tmp_path / "junk.txt").write_text("not xml at all\n<<<\n")
    (tmp_path / "mid.xml").write_text('<mujoco>\n<include file="junk.txt"/>\n</mujoco>\n')
    world = tmp_path / "w.xml"
    world.write_text(f'<mujoco>\n\n\n<include file="{"mid.xml" if nested else "junk.txt"}"/>\n'
                     f"{WORLD_BODY}</mujoco>\n")
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys) == (f'apf-mj: error: world file {world}: <include file="junk.txt">: '
                                 f"{tmp_path / 'junk.txt'}: malformed XML at line 2")


def test_a_malformed_world_is_still_said_of_its_own_line(tmp_path, capsys):
    world = tmp_path / "w.xml"
    world.write_text(f"<mujoco>\n\n{WORLD_BODY}<worldbody>\n</mujoco>\n")
    assert main(["run", "--world", str(world), *QUICK]) == 2
    assert one_error(capsys) == f"apf-mj: error: world file {world}: malformed XML at line 7"


@pytest.mark.parametrize("name", ["chase", "top", "overview"])
def test_a_camera_of_the_world_named_as_a_built_in_one_is_refused_when_asked_for(tmp_path,
                                                                                 name):
    # Before: --camera chase drew the built-in chase camera, and the world's camera of that
    # name, the one asked for, never, without a word.
    from apf_mj.errors import InputError
    from apf_mj.model.resources import robot_path
    from apf_mj.model.world import load_scenario
    from apf_mj.record.camera import make_camera

    world = tmp_path / "w.xml"
    world.write_text(f'<mujoco><worldbody>{WORLD_BODY}<camera name="{name}" pos="0 0 5"/>'
                     f'<camera name="mine" pos="0 0 5"/></worldbody></mujoco>'.replace(
                         "<worldbody>\n", "").replace("</worldbody>\n", ""))
    scene = load_scenario(world, robot_path("diffbot"))
    robot = scene.robot
    with pytest.raises(InputError, match=f"^camera '{name}': the world or robot file has a "
                                         f"camera of that name, which the built-in {name} "
                                         "camera hides; rename it"):
        make_camera(scene.model, name, robot.body, robot.prefix)
    other = "top" if name == "chase" else "chase"
    assert make_camera(scene.model, other, robot.body, robot.prefix) is not None
    assert make_camera(scene.model, "mine", robot.body, robot.prefix).fixedcamid >= 0


@pytest.mark.parametrize("args", [["run", "--world", "empty", *QUICK[:2], "--out", "-"],
                                  ["world", "swap", "-o", "-"], ["info", "-"],
                                  ["bench", "--suite", "empty", "--out", "-"]])
def test_a_dash_for_a_path_is_refused_not_taken_for_a_file_named_so(tmp_path, capsys,
                                                                     monkeypatch, args):
    # Before: run --out - wrote a recording named "-" in the current folder, where a user of
    # Unix tools meant stdout; info - read a file named "-".
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    assert one_error(capsys).endswith("expected a path, got '-': no stdin or stdout here, only "
                                      "files; give ./- for a file of that name")
    assert list(tmp_path.iterdir()) == []


def test_a_file_named_dash_is_given_as_dot_slash_dash(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--world", "empty", *QUICK[:2], "--out", "./-"]) == 1
    assert (tmp_path / "-").is_file()


def test_bench_given_a_folder_without_suite_says_it_is_suite_s(tmp_path, capsys):
    # Before: "bench: expected 'barn DIR', got '/tmp/w'", with no word of --suite.
    folder = tmp_path / "my worlds"
    folder.mkdir()
    assert main(["bench", str(folder)]) == 2
    assert one_error(capsys) == (f"apf-mj: error: bench: expected 'barn DIR', got '{folder}'; "
                                 "a suite, a folder of worlds or a world file is --suite "
                                 f"'{folder}'")
    assert main(["bench", "barn"]) == 2
    assert one_error(capsys) == "apf-mj: error: bench: expected 'barn DIR', got 'barn'"
