"""``apf-mj perf`` reports every case and ratio (its timings are not checked: it is a benchmark)."""

import json

import pytest

from apf_mj.cli.main import main


def test_perf_json_has_every_case_and_consistent_ratios(capsys):
    assert main(["perf", "--world", "gnron", "--duration", "2", "--repeats", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for case in ("floor", "naive", "trajectory", "full", "full_recording",
                 "full_recording_inline"):
        figures = result[case]
        assert figures["steps"] > 0 and figures["wall_time"] > 0
        assert figures["steps_per_second"] == figures["steps"] / figures["wall_time"]
    # The floor and the naive case step the same simulated time from the same state.
    assert result["floor"]["steps"] == result["naive"]["steps"] == 1000
    # The run's own path replayed: as many steps as the run took.
    assert result["trajectory"]["steps"] == result["full"]["steps"]
    expected = result["full"]["steps_per_second"] / result["floor"]["steps_per_second"]
    assert result["ratio_full_vs_floor"] == expected
    # The same ratio in the CPU time of the run's process, which a busy machine does not inflate.
    assert all(result[case]["cpu_time"] > 0 for case in ("floor", "full", "full_recording"))
    cpu = ((result["full"]["steps"] / result["full"]["cpu_time"])
           / (result["floor"]["steps"] / result["floor"]["cpu_time"]))
    assert result["cpu_ratio_full_vs_floor"] == pytest.approx(cpu)
    recording = ((result["full_recording"]["steps"] / result["full_recording"]["cpu_time"])
                 / (result["floor"]["steps"] / result["floor"]["cpu_time"]))
    assert result["cpu_ratio_full_recording_vs_floor"] == pytest.approx(recording)
    assert result["rays"] == 36 and result["obstacles"] == 3
    # An update's parts: perception, the controller and the clearance, and with the rest of
    # the loop they make up the whole.
    parts = result["update_parts_us"]
    assert set(parts) == {"perception", "controller", "clearance"}
    assert all(us > 0 for us in parts.values())
    assert sum(parts.values()) + result["loop_us_per_update"] == pytest.approx(
        result["controller_us_per_update"])
    # The recording's cost, topic by topic: every topic written each update took some time.
    topics = result["recording_us_per_topic"]
    assert {"/tf", "/robot/pose", "/scan", "/apf/forces", "/apf/state and /wheels"} < set(topics)
    assert all(topics[t] > 0 for t in ("/tf", "/robot/pose", "/scan", "/apf/forces"))
    # The rest of the publisher's work is timed as well.
    assert topics["(other)"] > 0


def test_perf_breaks_an_escape_update_into_its_parts(capsys):
    assert main(["perf", "--world", "gnron", "--method", "escape", "--duration", "1",
                 "--repeats", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    parts = result["update_parts_us"]
    assert set(parts) == {"perception", "controller", "clearance"}
    assert all(us > 0 for us in parts.values())
    # The escape's plans, within its controller's update.
    assert parts["controller"] > result["update_plans_us"] > 0


def test_perf_batch_compares_throughput_and_checks_the_outcomes(capsys):
    assert main(["perf", "--world", "gnron", "--duration", "2", "--repeats", "1", "--batch", "3",
                 "--json"]) == 0
    batch = json.loads(capsys.readouterr().out)["batch"]
    assert batch["runs"] == 3 and batch["identical_outcomes"] is True
    assert batch["steps"] == 3 * 1000
    assert batch["ratio_batch_vs_single"] == pytest.approx(
        batch["single_wall_time"] / batch["batch_wall_time"])


def test_perf_batch_refuses_escape(capsys):
    assert main(["perf", "--method", "escape", "--batch", "2"]) == 2
    assert "--batch: method escape cannot run batched" in capsys.readouterr().err


def test_perf_bad_method(capsys):
    assert main(["perf", "--method", "teleport"]) == 2
    assert "--method: unknown method 'teleport'" in capsys.readouterr().err


def test_a_ring_robot_can_be_resized_and_a_posts_world_has_its_count(tmp_path):
    from apf_mj.bench.scaling import _posts_world, _ring_robot
    from apf_mj.model.resources import builtin_worlds, default_robot
    from apf_mj.model.world import load_scenario

    robot = _ring_robot(default_robot(), 180, tmp_path)
    world = _posts_world(100, tmp_path)
    scenario = load_scenario(world, robot)
    assert scenario.robot.ray_count == 180
    assert len(scenario.obstacles) == 100
    assert load_scenario(builtin_worlds()["empty"], robot).robot.ray_spacing == \
        pytest.approx(2 * 3.141592653589793 / 180)


def test_memory_of_a_long_recorded_run_does_not_grow_with_its_length(tmp_path):
    from apf_mj.bench.scaling import _long_run
    from apf_mj.model.resources import builtin_worlds, default_robot

    result = _long_run(builtin_worlds()["clutter"], default_robot(), 120.0, "modified")
    assert result["sim_time"] == pytest.approx(120.0, abs=0.05)
    assert result["path_length"] > 30.0  # it kept driving
    # Whatever the first tenth needed, the last tenth needs no more than a few MB on top.
    assert result["rss_mb_last_tenth"] - result["rss_mb_first_tenth"] < 5.0


POSTS = """<?xml version="1.0"?>
<sdf version="1.6"><world name="default">
  <model name="post_a"><static>1</static><pose>-1 6 0.5 0 0 0</pose><link name="l">
    <collision name="c"><geometry><cylinder><radius>0.1</radius><length>1</length></cylinder>
    </geometry></collision></link></model>
  <model name="post_b"><static>1</static><pose>-3 9 0.5 0 0 0</pose><link name="l">
    <collision name="c"><geometry><box><size>0.3 0.3 1</size></box></geometry></collision>
  </link></model>
</world></sdf>
"""


def test_perf_takes_a_barn_world_and_refuses_other_sdf(tmp_path, capsys):
    barn = tmp_path / "world_7.world"
    barn.write_text(POSTS)
    assert main(["perf", "--world", str(barn), "--robot", "jackal", "--duration", "1",
                 "--repeats", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["world"] == "world_7" and result["obstacles"] == 2 and result["rays"] == 73
    other = tmp_path / "yard.sdf"
    other.write_text(POSTS)
    assert main(["perf", "--world", str(other)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"apf-mj: error: world file {other}: an SDF world other than BARN's")
    assert "Traceback" not in err


def test_the_breakdown_of_repeats_is_each_parts_median():
    from apf_mj.bench.perf import _median_of

    runs = [{"fused": False, "a_us": a, "parts": {"x": x, "y": 1.0}}
            for a, x in ((30.0, 1.0), (1.0, 90.0), (2.0, 4.0))]
    # Not the means (11 and 31.67), nor the first run's.
    assert _median_of(runs) == {"fused": False, "a_us": 2.0, "parts": {"x": 4.0, "y": 1.0}}


def test_a_duration_of_ages_is_refused_naming_the_option(capsys):
    # It blamed stuck_window, a setting nobody gave: the repeats never stop as stuck.
    from apf_mj.cli.main import main

    assert main(["perf", "--duration", "1e308"]) == 2
    err = capsys.readouterr().err
    assert "--duration" in err and "stuck_window" not in err
