"""Recorded runs read back with mcap: topics, schemas, content, faults."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import foxglove
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from apf_mj.cli.main import main
from apf_mj.errors import InputError
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import Settings, make_controller
from apf_mj.outputs import partial_path
from apf_mj.record.publisher import Publisher
from apf_mj.record.reader import read_info, recover, salvage
from apf_mj.record.topic_table import TOPIC_SCHEMAS
from apf_mj.record.writer import McapRecording
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run

PER_UPDATE = ["/tf", "/robot/pose", "/scan", "/apf/forces", "/apf/state", "/wheels"]


class RawRanges:
    """Keeps the raw rangefinder readings of every update, straight from sensordata."""

    def __init__(self):
        self.readings = []

    def on_start(self, scenario, controller, config):
        self.adr = scenario.robot.ray_adr
        self.cutoff = scenario.robot.ray_cutoff

    def on_step(self, info):
        self.readings.append(info.data.sensordata[self.adr].copy())

    def on_end(self, outcome):
        pass


def record(path: Path, world: str = "gnron", extra=()):
    scenario = load_scenario(builtin_worlds()[world], default_robot())
    controller = make_controller("modified", scenario.robot.drive, scenario.robot.radius)
    context = foxglove.Context()
    probe = RawRanges()
    observers = [Publisher(context), McapRecording(path, context), probe, *extra]
    outcome = run(scenario, controller, RunConfig(), observers)
    return scenario, outcome, probe


def read(path: Path):
    """Every message decoded, by topic, in file order."""
    messages: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                decoded = json.loads(message.data)
            else:
                decoded = DecoderFactory().decoder_for(channel.message_encoding, schema)(
                    message.data)
            messages.setdefault(channel.topic, []).append((message.log_time, decoded))
    return schemas, metadata, messages, summary


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "gnron.mcap"
    scenario, outcome, probe = record(path)
    return path, scenario, outcome, probe, read(path)


def stamp_ns(ts) -> int:
    return ts.seconds * 1_000_000_000 + ts.nanos


def test_every_topic_has_its_schema(recorded):
    _, _, _, _, (schemas, _, messages, _) = recorded
    assert schemas == TOPIC_SCHEMAS
    assert set(messages) == set(TOPIC_SCHEMAS)


def test_counts_match_the_controller_iterations(recorded):
    _, _, outcome, _, (_, _, messages, summary) = recorded
    for topic in PER_UPDATE:
        assert len(messages[topic]) == outcome.iterations, topic
    last = (outcome.iterations - 1) * 0.02
    # The static scene at t=0 and at least once per second after; the trail 5 Hz and at the end.
    assert len(messages["/scene/obstacles"]) == math.floor(last / 1.0 + 1e-9) + 1
    assert len(messages["/scene/path"]) == math.floor(last / 0.2 + 1e-9) + 2
    assert len(messages["/log"]) == 2  # start and end
    # One chunk per second of simulated time, at most, so a kill loses at most one second.
    assert len(summary.chunk_indexes) >= math.floor(last)


def test_timestamps_are_sim_time_and_monotonic(recorded):
    _, _, _, _, (_, _, messages, _) = recorded
    for topic, items in messages.items():
        times = [t for t, _ in items]
        assert times == sorted(times), topic
    tf_times = [t for t, _ in messages["/tf"]]
    assert tf_times[0] == 0 and tf_times[1] == 20_000_000
    for log_time, scan in messages["/scan"]:
        assert stamp_ns(scan.timestamp) == log_time
    for log_time, tf in messages["/tf"]:
        assert all(stamp_ns(t.timestamp) == log_time for t in tf.transforms)


def test_scan_ranges_equal_the_rangefinder_readings(recorded):
    _, scenario, _, probe, (_, _, messages, _) = recorded
    robot = scenario.robot
    scans = messages["/scan"]
    assert len(scans) == len(probe.readings)
    assert any((raw > 0).any() for raw in probe.readings)  # something was seen
    for (_, scan), raw in zip(scans, probe.readings, strict=True):
        free = (raw < 0) | (raw >= robot.ray_cutoff)
        expected = np.where(free, np.inf, raw)
        np.testing.assert_array_equal(np.array(scan.ranges), expected)
        assert scan.frame_id == "laser"
        assert scan.start_angle == pytest.approx(robot.ray_bearings[0])
        assert scan.end_angle == pytest.approx(robot.ray_bearings[-1])
        assert scan.pose.orientation.w == 1.0


def test_tf_chain_is_complete_and_quaternions_are_unit(recorded):
    _, _, _, _, (_, _, messages, _) = recorded
    for _, tf in messages["/tf"]:
        parents = {t.child_frame_id: t.parent_frame_id for t in tf.transforms}
        assert parents == {"base_link": "world", "laser": "base_link",
                           "left_wheel": "base_link", "right_wheel": "base_link"}
        for t in tf.transforms:
            q = t.rotation
            assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, rel_tol=1e-9)
    frames = {"world", "base_link", "laser"}
    for _, pose in messages["/robot/pose"]:
        q = pose.pose.orientation
        assert pose.frame_id in frames
        assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, rel_tol=1e-9)
    for topic in ("/scene/obstacles", "/scene/path", "/apf/forces"):
        for _, update in messages[topic]:
            for entity in update.entities:
                assert entity.frame_id in frames
                for prim in [*entity.cubes, *entity.cylinders, *entity.spheres, *entity.arrows]:
                    q = prim.pose.orientation
                    assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, rel_tol=1e-9)


def test_scene_obstacles_equal_the_worlds_geoms(recorded):
    _, scenario, _, _, (_, _, messages, _) = recorded
    for _, update in messages["/scene/obstacles"]:
        entities = {e.id: e for e in update.entities}
        assert set(entities) == {f"obstacle/{o.name}" for o in scenario.obstacles} | {"goal"}
        for obstacle in scenario.obstacles:
            entity = entities[f"obstacle/{obstacle.name}"]
            prims = [*entity.cubes, *entity.cylinders]
            assert len(prims) == 1
            p = prims[0]
            position = [p.pose.position.x, p.pose.position.y, p.pose.position.z]
            np.testing.assert_allclose(position, obstacle.pos, atol=1e-9)
            s = obstacle.size
            expected = 2 * s if obstacle.kind == "box" else [2 * s[0], 2 * s[0], 2 * s[1]]
            np.testing.assert_allclose([p.size.x, p.size.y, p.size.z], expected, atol=1e-9)
            assert p.color.a > 0
        goal = entities["goal"].spheres[0].pose.position
        assert (goal.x, goal.y) == pytest.approx(tuple(scenario.goal))


def test_json_topics_carry_forces_and_wheels(recorded):
    _, _, outcome, _, (_, _, messages, _) = recorded
    state = messages["/apf/state"][-1][1]
    assert state["mode"] == "field" and state["method"] == "modified"
    assert state["goal_distance"] == pytest.approx(outcome.final_distance, abs=0.02)
    assert state["total"]["norm"] >= 0
    wheels = messages["/wheels"][len(messages["/wheels"]) // 2][1]
    assert set(wheels) >= {"left", "right", "v", "omega", "v_measured", "omega_measured"}
    assert wheels["left"]["measured"] == pytest.approx(wheels["left"]["commanded"], abs=3.0)


def test_metadata_records_scenario_and_outcome(recorded):
    path, scenario, outcome, _, (_, metadata, messages, _) = recorded
    sc = metadata["scenario"]
    assert sc["world"] == "gnron" and sc["method"] == "modified"
    assert json.loads(sc["params"])["eta"] == 2.0
    assert json.loads(sc["goal"]) == scenario.goal.tolist()
    assert sc["mujoco_version"] and sc["apf_mj_version"]
    assert json.loads(metadata["outcome"]["status"]) == outcome.status == "reached"
    assert "end: reached" in messages["/log"][-1][1].message
    info = read_info(path)
    assert info.complete and info.outcome["status"] == "reached"


def test_two_runs_give_identical_messages(tmp_path):
    record(tmp_path / "a.mcap")
    record(tmp_path / "b.mcap")

    def raw(path):
        with path.open("rb") as f:
            return [(c.topic, m.log_time, m.data)
                    for _, c, m in make_reader(f).iter_messages(log_time_order=False)]

    assert raw(tmp_path / "a.mcap") == raw(tmp_path / "b.mcap")


def test_cli_records_by_default_into_logs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--world", "empty", "--json"]) == 0
    record_path = Path(json.loads(capsys.readouterr().out)["recording"])
    assert record_path.parent == Path("logs")
    assert record_path.name.endswith("_empty_modified.mcap")
    assert read_info(record_path).complete
    assert main(["run", "--world", "empty", "--json", "--no-record"]) == 0
    assert json.loads(capsys.readouterr().out)["recording"] is None
    assert len(list(Path("logs").iterdir())) == 1


@pytest.mark.parametrize("out, message", [
    ("/nonexistent-folder/run.mcap", "folder /nonexistent-folder does not exist"),
    ("/proc/apf-mj-test.mcap", "cannot be written"),
])
def test_bad_output_path_fails_before_the_run(out, message, capsys):
    assert main(["run", "--world", "empty", "--out", out]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith(f"apf-mj: error: --out {out}: ")
    assert message in captured.err


def test_output_path_that_is_a_folder(tmp_path, capsys):
    assert main(["run", "--world", "empty", "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


def test_info_reports_topics_and_outcome(recorded, capsys):
    path, _, outcome, _, _ = recorded
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["complete"] is True
    counts = {t["topic"]: t["count"] for t in info["topics"]}
    assert counts["/scan"] == outcome.iterations
    rates = {t["topic"]: t["rate"] for t in info["topics"]}
    assert rates["/tf"] == pytest.approx(50.0, rel=1e-6)
    assert info["duration"] == pytest.approx((outcome.iterations - 1) * 0.02)
    assert info["scenario"]["world"] == "gnron"
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert "complete" in text and "/scan" in text and "outcome   reached" in text


def test_info_on_bad_files(tmp_path, capsys):
    assert main(["info", str(tmp_path / "none.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    assert main(["info", str(junk)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err


def _spawn(args, **kwargs):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "apf_mj", "run", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            **kwargs)


def _wait_for_growth(path: Path, size: int = 200_000, limit: float = 60.0) -> None:
    deadline = time.monotonic() + limit
    while not (path.exists() and path.stat().st_size >= size):
        assert time.monotonic() < deadline, "the run did not start recording"
        time.sleep(0.05)


def _first_chunk(path: Path, limit: float = 60.0) -> float:
    """When (``time.monotonic``) a run paced to real time began, from its first chunk's end."""
    deadline = time.monotonic() + limit
    while True:
        assert time.monotonic() < deadline, "the run wrote no chunk"
        try:
            end = read_info(path).end
        except InputError:  # not there yet, or not yet past its header
            end = 0.0
        if end > 0:
            return time.monotonic() - end
        time.sleep(0.01)


def check_consistent(path: Path) -> dict[str, list]:
    """The content checks that hold for any recording, finished or recovered."""
    schemas, _, messages, _ = read(path)
    assert schemas == TOPIC_SCHEMAS
    counts = {len(messages[t]) for t in PER_UPDATE}
    assert len(counts) == 1
    tf_times = np.array([t for t, _ in messages["/tf"]])
    np.testing.assert_array_equal(np.diff(tf_times), 20_000_000)  # no update missing
    return messages


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_or_ctrl_c_finishes_the_file(tmp_path, signum, code):
    path = tmp_path / "term.mcap"
    process = _spawn(["--world", "clutter", "--out", str(path), "--json"])
    _wait_for_growth(partial_path(path))  # written under a temporary name until the end
    process.send_signal(signum)
    out, err = process.communicate(timeout=60)
    assert process.returncode == code, err
    assert "Traceback" not in err
    outcome = json.loads(out)
    assert outcome["status"] == "interrupted"
    assert outcome["detail"] == signal.Signals(signum).name
    info = read_info(path)
    assert info.complete
    assert info.outcome["status"] == "interrupted"
    messages = check_consistent(path)
    assert len(messages["/scan"]) == outcome["iterations"]
    assert "end: interrupted" in messages["/log"][-1][1].message


def test_sigkill_loses_at_most_about_a_second(tmp_path):
    path = tmp_path / "kill.mcap"
    # Paced to real time (and served live on a free loopback port), so the sim time at the
    # kill is known from the wall clock.
    process = _spawn(["--world", "clutter", "--out", str(path), "--live",
                      "--live-port", "0", "--live-speed", "1"])
    line = process.stderr.readline()
    assert "serving live" in line, line
    # The run's first update comes after its kernels load, which a busy machine slows: its
    # clock starts then. The first chunk in the file tells when, to within a poll.
    partial = tmp_path / "kill.mcap.partial"
    started = _first_chunk(partial)
    time.sleep(3.0)
    process.kill()
    process.wait(timeout=30)
    elapsed = time.monotonic() - started
    # The killed run leaves its partial file, never a torn file under the name asked for.
    assert not path.exists()
    info = read_info(partial)
    assert not info.complete and info.salvaged_chunks >= 1
    assert info.outcome == {}
    assert info.end >= elapsed - 1.0 - 0.5  # one flush period, plus slack for start-up
    fixed = tmp_path / "fixed.mcap"
    found = recover(partial, fixed)
    assert not found.complete
    recovered = read_info(fixed)
    assert recovered.complete and recovered.end == info.end
    check_consistent(fixed)
    assert salvage(fixed).complete


def test_recover_cli(tmp_path, recorded, capsys):
    path = recorded[0]
    torn = tmp_path / "torn.mcap"
    data = path.read_bytes()
    torn.write_bytes(data[: len(data) // 2])
    assert main(["info", str(torn)]) == 0
    assert "TORN: salvaged" in capsys.readouterr().out
    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(torn), str(fixed)]) == 0
    assert "was torn" in capsys.readouterr().out
    check_consistent(fixed)
    assert main(["recover", str(torn), str(tmp_path / "missing" / "x.mcap")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_escape_mode_changes_appear_on_log_and_state(tmp_path):
    path = tmp_path / "u.mcap"
    scenario = load_scenario(builtin_worlds()["u_trap"], default_robot())
    # The field first (not the default): the run changes mode when the trap stops it.
    controller = make_controller("escape", scenario.robot.drive, scenario.robot.radius,
                                 settings=Settings().with_values({"field_first": 1}))
    context = foxglove.Context()
    outcome = run(scenario, controller, RunConfig(),
                  [Publisher(context), McapRecording(path, context)])
    assert outcome.status == "reached"
    _, _, messages, _ = read(path)
    logs = [m.message for _, m in messages["/log"]]
    assert any(line.startswith("mode: field -> escape") for line in logs)
    modes = {state["mode"] for _, state in messages["/apf/state"]}
    assert modes == {"field", "escape"}


def test_the_trail_of_a_long_run_stays_bounded_and_keeps_its_ends():
    from apf_mj.record.publisher import PATH_MAX_POINTS, Publisher

    publisher = Publisher(foxglove.Context())
    publisher._trail, publisher._trail_xy = [], []
    publisher._trail_step, publisher._trail_end = 0.02, None
    for x in np.arange(0.0, 1000.0, 0.01):  # a 1 km drive
        publisher._extend_trail(np.array([x, 0.0]))
    trail = publisher._trail_xy
    assert len(publisher._trail) == len(trail)
    assert PATH_MAX_POINTS // 2 <= len(trail) <= PATH_MAX_POINTS
    assert trail[0][0] == 0.0 and trail[-1][0] > 990.0
    steps = np.diff([x for x, _ in trail])
    assert steps.max() < 4 * steps.mean()  # thinned evenly, not just cut


def test_a_new_goal_moves_the_goal_marker_when_the_run_heads_there(tmp_path):
    from apf_mj.record.writer import McapRecording
    from apf_mj.sim.inbox import Inbox

    path = tmp_path / "goal.mcap"
    scenario = load_scenario(builtin_worlds()["empty"], default_robot())
    controller = make_controller("modified", scenario.robot.drive, scenario.robot.radius)
    context = foxglove.Context()
    inbox = Inbox()

    class Viewer:  # asks for the new goal 1 s in, as a click in Foxglove would
        def on_start(self, scenario, controller, config):
            pass

        def on_step(self, info):
            if round(info.time, 6) == 1.0:
                inbox.post_goal(np.array([0.5, 1.5]))

        def on_end(self, outcome):
            pass

    outcome = run(scenario, controller, RunConfig(time_limit=20.0),
                  [Publisher(context), McapRecording(path, context), Viewer()], inbox=inbox)
    assert outcome.status == "reached" and outcome.final_distance <= 0.15
    _, _, messages, _ = read(path)
    marks = []
    for log_time, update in messages["/scene/obstacles"]:
        goal = next(e for e in update.entities if e.id == "goal").spheres[0].pose.position
        marks.append((log_time / 1e9, (goal.x, goal.y)))
    # The old goal until the update that heads for the new one (t = 1.02 s), which shows it.
    assert [m for t, m in marks if t < 1.01] == [tuple(scenario.goal)] * 2
    assert marks[2][0] == pytest.approx(1.02) and marks[2][1] == (0.5, 1.5)
    assert marks[-1][1] == (0.5, 1.5)
