"""Multi-robot scenes, suites, the command line and the recording of several robots."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from apf_mj.cli.main import main
from apf_mj.errors import ParameterError
from apf_mj.model import fleet_scenes
from apf_mj.model.fleet import load_fleet
from apf_mj.model.resources import default_robot, suite_names
from apf_mj.record.fleet_recorder import ROBOT_TOPICS, SHARED_TOPICS, topic
from apf_mj.record.topic_table import TOPIC_SCHEMAS

JS = Path(__file__).resolve().parent / "js"


def write(tmp_path, text, name="scene.xml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_swap_scene_has_a_door_of_its_width_and_two_robots_swapping(tmp_path):
    fleet = load_fleet(write(tmp_path, fleet_scenes.swap(5)), default_robot())
    a, b = (m.entry for m in fleet.members)
    assert a.goal == b.start[:2] and b.goal == a.start[:2]
    assert a.start[0] < 0 < b.start[0]
    door = [o for o in fleet.members[0].scenario.obstacles if o.name.startswith("wall_door")]
    south, north = sorted(door, key=lambda o: o.pos[1])
    gap = (north.pos[1] - north.size[1]) - (south.pos[1] + south.size[1])
    assert gap == pytest.approx(fleet_scenes.DOOR, abs=1e-3)
    assert fleet_scenes.swap(5) == fleet_scenes.swap(5) != fleet_scenes.swap(6)


@pytest.mark.parametrize("count", [4, 8])
def test_the_circle_puts_each_robot_opposite_its_goal(tmp_path, count):
    fleet = load_fleet(write(tmp_path, fleet_scenes.circle(2, count)), default_robot())
    assert len(fleet.members) == count
    for member in fleet.members:
        start, goal = np.array(member.entry.start[:2]), np.array(member.entry.goal)
        assert goal == pytest.approx(-start, abs=1e-3)
        assert 3.0 <= np.linalg.norm(start) <= 3.5
        facing = np.array([math.cos(member.entry.start[2]), math.sin(member.entry.start[2])])
        assert facing @ -start > 0.99 * np.linalg.norm(start)  # towards the centre
    with pytest.raises(ParameterError):
        fleet_scenes.circle(2, 9)


def test_the_corridor_sends_robots_from_each_end_to_the_other(tmp_path):
    fleet = load_fleet(write(tmp_path, fleet_scenes.corridor(3)), default_robot())
    (a, b) = (m.entry for m in fleet.members)
    assert a.start[0] == -b.start[0] == -5.0
    assert a.goal[0] == 5.0 and b.goal[0] == -5.0


def test_people_in_the_corridor_leave_its_static_part_and_robots_as_they_were(tmp_path):
    plain = load_fleet(write(tmp_path, fleet_scenes.corridor(3), "a.xml"), default_robot())
    busy = load_fleet(write(tmp_path, fleet_scenes.corridor(3, 2, 3), "b.xml"),
                      default_robot())
    assert [m.entry for m in busy.members] == [m.entry for m in plain.members]
    names = [[o.name for o in f.members[0].scenario.obstacles] for f in (plain, busy)]
    assert names[0] == names[1]  # the people are movers, not obstacles
    movers = busy.members[0].scenario.movers
    assert len(movers) == 3 and all(m.person for m in movers)
    assert all(abs(m.start[0]) <= 2.5 for m in movers)  # in the middle, away from the robots
    with pytest.raises(ParameterError, match="people"):
        fleet_scenes.corridor(3, 2, 7)


def test_people_walk_among_several_robots_and_each_robot_is_scored_among_them(tmp_path):
    from apf_mj.nav.methods import controller_for
    from apf_mj.sim.config import RunConfig
    from apf_mj.sim.fleet import run_fleet

    fleet = load_fleet(write(tmp_path, fleet_scenes.corridor(4, 2, 2)), default_robot())
    starts = np.array([m.start[:2] for m in fleet.members[0].scenario.movers])
    seen = []

    class Probe:
        def on_start(self, scenario, controller, config):
            pass

        def on_step(self, info):
            seen.append(info.data.mocap_pos[:, :2].copy())

        def on_end(self, outcome):
            pass

    controllers = [controller_for(m.scenario.robot, "modified") for m in fleet.members]
    outcome = run_fleet(fleet, controllers, RunConfig(time_limit=3.0), [[Probe()], []])
    walked = np.linalg.norm(seen[-1] - starts, axis=1)
    assert (walked > 1.0).all()  # 3 s at 0.5-1.5 m/s
    for robot in outcome.outcomes:
        assert robot.status == "timeout"
        assert robot.min_person_distance is not None and robot.min_person_distance > 0.0
        assert robot.time_near_person is not None
        assert robot.min_mover_distance <= robot.min_person_distance  # the other robot too
    # Each robot's least distance is its own: the two stand 10 m apart.
    first, second = outcome.outcomes
    assert first.min_person_distance != second.min_person_distance


def test_world_corridor_refuses_too_many_people_naming_the_option(tmp_path, capsys):
    code = main(["world", "corridor", "--people", "7", "-o", str(tmp_path / "c.xml")])
    assert code == 2
    err = capsys.readouterr().err
    assert "--people" in err and "Traceback" not in err
    assert not (tmp_path / "c.xml").exists()


def test_the_suites_are_named_and_tuning_seeds_kept_apart():
    from apf_mj.model.fleet_suite import SEEDS

    for name in ("swap", "circle", "corridor"):
        assert {name, f"{name}-tuning"} <= set(suite_names())
        assert not set(SEEDS[name]) & set(SEEDS[f"{name}-tuning"])
        assert len(SEEDS[name]) == 10


def test_world_swap_writes_a_world_that_runs_and_reports_per_robot(tmp_path, capsys):
    path = tmp_path / "swap.xml"
    assert main(["world", "swap", "--seed", "1", "-o", str(path)]) == 0
    assert path.read_text() == fleet_scenes.swap(1)
    capsys.readouterr()
    code = main(["run", "--world", str(path), "--time-limit", "3", "--no-record", "--json"])
    record = json.loads(capsys.readouterr().out)
    assert code == 1  # nobody arrives in 3 s
    assert set(record["per_robot"]) == {"r1", "r2"}
    assert record["robots"] == 2 and record["all_reached"] is False
    assert all(r["status"] == "timeout" for r in record["per_robot"].values())
    assert record["per_robot"]["r2"]["start"][2] == pytest.approx(math.pi)
    # Each robot tracks movers by default here (the others, once they move) ...
    assert all(r["settings"]["track"] == 1 for r in record["per_robot"].values())
    # ... unless told not to.
    main(["run", "--world", str(path), "--time-limit", "0.1", "--no-record", "--json",
          "--set", "track=0"])
    record = json.loads(capsys.readouterr().out)
    assert all(r["settings"]["track"] == 0 for r in record["per_robot"].values())


def test_tracking_is_on_in_a_moving_world_unless_it_is_set():
    from apf_mj.nav.methods import Settings

    assert Settings().track.track == -1  # auto
    assert Settings().for_world(True).track.track == 1
    assert Settings().for_world(False).track.track == 0
    for given in (0, 1):
        chosen = Settings().with_values({"track": given})
        assert chosen.for_world(True).track.track == chosen.for_world(False).track.track == given
    tuned = Settings().with_values({"eta": 3.0})
    assert tuned.for_world(True).values() == tuned.with_values({"track": 1}).values()


def test_run_refuses_a_start_for_a_world_of_several_robots(tmp_path, capsys):
    path = write(tmp_path, fleet_scenes.corridor(0))
    code = main(["run", "--world", str(path), "--start", "0,0,0", "--no-record"])
    assert code == 2
    assert "several robots" in capsys.readouterr().err


def recorded(folder, text, name, method, seconds):
    """The recording of ``apf-mj run`` on the world ``text``, which nobody finishes in time."""
    world = write(folder, text, f"{name}.xml")
    path = folder / f"{name}.mcap"
    assert main(["run", "--world", str(world), "--method", method, "--time-limit",
                 str(seconds), "--out", str(path)]) == 1
    return path


def topic_counts(reader):
    """Each topic's message count, from the summary of an MCAP ``reader``."""
    summary = reader.get_summary()
    return {c.topic: summary.statistics.channel_message_counts[c.id]
            for c in summary.channels.values()}


@pytest.fixture(scope="module")
def fleet_recording(tmp_path_factory):
    return recorded(tmp_path_factory.mktemp("fleet"), fleet_scenes.corridor(1000), "corridor",
                    "escape", 4)


def test_each_robot_has_its_own_topics_and_frames(fleet_recording):
    with fleet_recording.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        counts = topic_counts(reader)
        frames, scans = set(), {}
        for _, channel, _, proto in reader.iter_decoded_messages(
                topics=["/tf", "/r1/scan", "/r2/scan"]):
            if channel.topic == "/tf":
                frames |= {(t.parent_frame_id, t.child_frame_id) for t in proto.transforms}
            else:
                scans.setdefault(channel.topic, set()).add(proto.frame_id)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    expected = {topic(r, t) for r in ("r1", "r2") for t in ROBOT_TOPICS} | set(SHARED_TOPICS)
    assert set(counts) == expected and all(n > 0 for n in counts.values())
    for robot in ("r1", "r2"):  # one scan an update, as many as the robot's outcome says
        updates = int(metadata[f"outcome/{robot}"]["iterations"])
        assert counts[f"/{robot}/scan"] == counts[f"/{robot}/robot/pose"] == updates > 150
    for robot in ("r1", "r2"):
        assert ("world", f"{robot}/base_link") in frames
        assert (f"{robot}/base_link", f"{robot}/laser") in frames
        assert (f"{robot}/base_link", f"{robot}/left_wheel") in frames
        assert scans[f"/{robot}/scan"] == {f"{robot}/laser"}
    assert not any(child == "base_link" for _, child in frames)
    assert [r["name"] for r in json.loads(metadata["fleet"]["robots"])] == ["r1", "r2"]
    # The single-robot topics keep their names.
    assert {"/scan", "/robot/pose", "/tf"} <= set(TOPIC_SCHEMAS)


@pytest.fixture(scope="module")
def fleet_people_recording(tmp_path_factory):
    return recorded(tmp_path_factory.mktemp("fleet_people"), fleet_scenes.corridor(1000, 2, 2),
                    "corridor_people", "modified", 2)


def test_a_fleet_recording_draws_the_people_too(fleet_people_recording):
    with fleet_people_recording.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        counts = topic_counts(reader)
        frames, shapes = {}, set()
        for _, channel, _, proto in reader.iter_decoded_messages(
                topics=["/tf", "/scene/movers"]):
            if channel.topic == "/tf":
                for t in proto.transforms:
                    frames.setdefault((t.parent_frame_id, t.child_frame_id), []).append(
                        (t.translation.x, t.rotation.w ** 2 + t.rotation.z ** 2))
            else:
                shapes |= {e.frame_id for e in proto.entities}
    assert counts["/scene/movers"] > 0 and counts["/scene/mover_trails"] > 0
    for name in ("person_00", "person_01"):
        poses = frames[("world", f"mover/{name}")]
        assert len(poses) == counts["/r1/scan"]  # one pose an update
        assert poses[0][0] != poses[-1][0]  # walking
        assert all(abs(norm - 1.0) < 1e-9 for _, norm in poses)  # unit quaternions
    assert shapes == {"mover/person_00", "mover/person_01"}


@pytest.mark.parametrize("which", ["fleet_recording", "fleet_people_recording"])
def test_the_fleet_recording_decodes_with_foxgloves_js_stack(which, request):
    fleet_recording = request.getfixturevalue(which)
    if shutil.which("node") is None:
        pytest.skip("node is not installed: the JS check needs Node.js 18 or later")
    if not (JS / "node_modules" / "@mcap" / "core").is_dir():
        pytest.skip(f"@mcap/core and @foxglove/schemas are not installed: npm ci --prefix {JS}")
    done = subprocess.run(["node", str(JS / "validate.mjs"), str(fleet_recording)],
                          capture_output=True, text=True, timeout=120)
    result = json.loads(done.stdout)
    assert result["errors"] == [] and done.returncode == 0
    assert result["topics"]["/r2/scan"]["schema"] == "foxglove.LaserScan"


def test_the_bench_summary_counts_runs_not_robots():
    from apf_mj.bench.fleet_report import fleet_summary
    from apf_mj.bench.records import RunRecord

    def record(world, status, at_fault=None):
        return RunRecord(status=status, reached=status == "reached", sim_time=1.0,
                         iterations=1, path_length=1.0, min_clearance=None,
                         final_distance=0.1, wall_time=0.1, realtime_factor=10.0, world=world,
                         method="escape", perception="rangefinder", detail="",
                         at_fault=at_fault)

    records = [record("swap_0000/r1", "reached"), record("swap_0000/r2", "reached"),
               record("swap_0001/r1", "collision", True),
               record("swap_0001/r2", "collision", False),
               record("swap_0002/r1", "reached"), record("swap_0002/r2", "stuck"),
               record("empty", "reached")]
    summary = fleet_summary(records, ["escape"])["escape"]
    assert summary == {"runs": 3, "all_reached": 1, "collision": 1, "at_fault": 1,
                       "deadlock": 1, "robots": 6, "robots_reached": 3}


def test_bench_on_worlds_of_several_robots_draws_each_world_with_every_robot(tmp_path,
                                                                             capsys):
    pytest.importorskip("matplotlib")
    suite = tmp_path / "suite"
    suite.mkdir()
    write(suite, fleet_scenes.corridor(2, 2, 1), "corridor_people.xml")
    out = tmp_path / "bench"
    code = main(["bench", "--suite", str(suite), "--methods", "modified", "--time-limit",
                 "0.5", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    records = json.loads((out / "runs.json").read_text())["runs"]
    assert sorted(r["world"] for r in records) == ["corridor_people/r1", "corridor_people/r2"]
    assert (out / "world_corridor_people.png").stat().st_size > 1000
    assert "world_corridor_people.png" in (out / "report.md").read_text()
