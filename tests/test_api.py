import runpy
import sys
from pathlib import Path

import pytest

import apf_mj
from apf_mj.errors import InputError

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_simulate_by_names_reaches_and_records(tmp_path):
    out = tmp_path / "run.mcap"
    outcome = apf_mj.simulate(world="empty", robot="diffbot", method="modified", record=out,
                              settings={"eta": 1.5})
    assert outcome.reached and outcome.world == "empty"
    assert out.stat().st_size > 0


def test_simulate_refuses_an_unknown_robot_by_name():
    with pytest.raises(InputError, match="no_such_robot"):
        apf_mj.simulate(world="empty", robot="no_such_robot")


def test_simulate_batch_gives_each_run_its_own_outcome():
    config = apf_mj.RunConfig(time_limit=30.0)
    batched = apf_mj.simulate_batch(["empty", "gnron"], method="modified", config=config,
                                    threads=1)
    alone = [apf_mj.simulate(world=w, config=config) for w in ("empty", "gnron")]
    assert [b.status for b in batched] == [a.status for a in alone]
    assert [b.path_length for b in batched] == [a.path_length for a in alone]


def test_simulate_batch_runs_worlds_with_movers_tracking_as_a_run_alone_does(tmp_path):
    from apf_mj.model.moving_worlds import dynabarn

    world = tmp_path / "moving.xml"
    world.write_text(dynabarn(3)[0])
    config = apf_mj.RunConfig(time_limit=4.0)
    batched = apf_mj.simulate_batch([str(world), "gnron"], config=config, threads=1)
    alone = [apf_mj.simulate(world=w, config=config) for w in (str(world), "gnron")]
    assert [b.to_dict()["settings"]["track"] for b in batched] == [1, 0]
    assert [(b.status, b.path_length) for b in batched] == [
        (a.status, a.path_length) for a in alone]


def test_the_example_runs_and_escape_reaches(tmp_path, monkeypatch, capsys):
    out = tmp_path / "example.mcap"
    monkeypatch.setattr(sys, "argv", ["drive_and_compare.py", "--record", str(out)])
    with pytest.raises(SystemExit) as ended:
        runpy.run_path(str(EXAMPLES / "drive_and_compare.py"), run_name="__main__")
    assert ended.value.code == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4 and all("escape" not in line or "reached" in line for line in lines)
    assert out.stat().st_size > 0


def test_run_bench_scores_every_world_and_method_and_the_subpackage_stays_importable():
    import apf_mj.bench.suite  # noqa: F401  (must not hide the API's run_bench)

    records = apf_mj.run_bench(["empty"], ["modified", "escape"], time_limit=60.0)
    assert [(r.world, r.method) for r in records] == [("empty", "modified"), ("empty", "escape")]
    assert all(r.reached and r.path_ratio is not None for r in records)
    assert "optimal_time" not in records[0].to_dict()
    assert callable(apf_mj.run_bench)


@pytest.mark.parametrize(("call", "message"), [
    (lambda: apf_mj.simulate("empty", settings=5), "settings must be Settings"),
    (lambda: apf_mj.simulate("empty", start="abc"), "start must be 3 finite numbers"),
    (lambda: apf_mj.simulate("empty", goal=(1,)), "goal must be 2 finite numbers"),
    (lambda: apf_mj.simulate("empty", goal=(1.0, float("nan"))), "goal must be 2 finite"),
    (lambda: apf_mj.simulate_batch(["empty", "gnron"], settings=[None]),
     "settings: 1 for 2 worlds"),
    (lambda: apf_mj.simulate_batch(["empty"], threads=-1), "threads must be"),
    (lambda: apf_mj.simulate_batch(["empty"], method="escape"), "'escape' .* cannot run batched"),
    (lambda: apf_mj.simulate("empty", method="escape", settings={"resolution": 1e-9}),
     "resolution .* too fine"),
    (lambda: apf_mj.simulate("empty", method="escape", settings={"map_margin": 1e308}),
     "map_margin .* too large"),
    (lambda: apf_mj.run_bench(methods=["bogus"]), "unknown 'bogus'"),
])
def test_bad_arguments_raise_the_library_s_own_error_naming_them(call, message):
    # Before, each raised a bare TypeError, ValueError, MemoryError or OverflowError, ran, or
    # returned error records.
    with pytest.raises(InputError, match=message):
        call()


def test_one_method_by_name_is_one_method(monkeypatch):
    from apf_mj.bench import suite

    asked = {}

    def plan_suites(suites, robot, methods, *args, **kwargs):
        asked.update(suites=suites, methods=methods)
        raise InputError("planned")

    monkeypatch.setattr(suite, "plan_suites", plan_suites)
    with pytest.raises(InputError, match="planned"):
        apf_mj.run_bench("paper", methods="modified")
    assert asked == {"suites": ["paper"], "methods": ["modified"]}
