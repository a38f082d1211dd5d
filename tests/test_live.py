"""``apf-mj run --live``: a Foxglove WebSocket client on loopback sees the run as it happens."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time

import numpy as np
import pytest
from websockets.sync.client import connect

from apf_mj.cli.main import main
from apf_mj.record.topic_table import TOPIC_SCHEMAS


def _advertised(ws, count):
    """The channels a live server advertises, by topic, once there are ``count`` of them."""
    channels = {}
    while len(channels) < count:
        frame = ws.recv(timeout=10)
        if isinstance(frame, bytes):  # the run's clock, ticking already: nothing else
            assert frame[0] == 0x02  # is sent before a subscription
            continue
        message = json.loads(frame)
        if message["op"] == "advertise":
            channels.update({c["topic"]: c for c in message["channels"]})
    return channels


def _serve(*args):
    """``apf-mj run ARGS --no-record --live --live-port 0 --json`` in a process of its own.

    Returns the process, when its server said where it listens (monotonic [s]), and the port.
    """
    process = subprocess.Popen(
        [sys.executable, "-m", "apf_mj", "run", *args, "--no-record", "--live", "--live-port",
         "0", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stderr.readline()
    started = time.monotonic()
    found = re.search(r"ws://127\.0\.0\.1:(\d+)", line)
    if found is None:
        process.kill()
        raise AssertionError(line + process.stderr.read())
    return process, started, int(found.group(1))


def _subscribe(ws, expected, topic, subscription):
    """Check the server advertises the topics of ``expected`` (topic: schema); subscribe."""
    channels = _advertised(ws, len(expected))
    assert {t: c["schemaName"] for t, c in channels.items()} == expected
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": subscription, "channelId": channels[topic]["id"]}]}))


def test_live_run_advertises_every_topic_and_streams_scans_at_real_time_pace():
    process, started, port = _serve("--world", "gnron", "--live-speed", "4")
    try:
        with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            _subscribe(ws, TOPIC_SCHEMAS, "/scan", 7)
            frames = []
            while len(frames) < 5:
                frame = ws.recv(timeout=10)
                if not (isinstance(frame, bytes) and frame[0] == 0x02):  # not a time frame
                    frames.append(frame)
        assert all(isinstance(f, bytes) and f[0] == 0x01 for f in frames)  # message data
        assert all(int.from_bytes(f[1:5], "little") == 7 for f in frames)  # our subscription
        out, err = process.communicate(timeout=60)
        elapsed = time.monotonic() - started
    finally:
        process.kill()
    outcome = json.loads(out)
    assert process.returncode == 0, err
    # Paced: 4x real time, so the wall clock tracks a quarter of the simulated time.
    assert elapsed >= outcome["sim_time"] / 4 * 0.9


def test_live_run_among_movers_streams_the_movers_and_their_estimates(tmp_path):
    from apf_mj.record.estimate_scene import ESTIMATE_TOPICS
    from apf_mj.record.mover_scene import MOVER_TOPICS

    world = tmp_path / "walk.xml"
    world.write_text("""<mujoco model="walk">
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.05"/>
    <site name="start" pos="0 0 0"/>
    <site name="goal" pos="-3 0 0"/>
    <body name="cart" mocap="true" pos="1.5 2 0.41">
      <geom type="box" size="0.3 0.2 0.4"/>
    </body>
  </worldbody>
  <custom>
    <text name="apf_mj:mover:cart" data="motion=path speeds=1 mode=loop points=1.5,2;3.5,2"/>
  </custom>
</mujoco>""")
    # The world has a mover, so the controller tracks (track's default) and reports it.
    process, _, port = _serve("--world", str(world), "--robot", "diffbot_lidar",
                              "--live-speed", "1", "--time-limit", "4")
    try:
        with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            _subscribe(ws, {**TOPIC_SCHEMAS, **MOVER_TOPICS, **ESTIMATE_TOPICS},
                       "/apf/movers", 3)
            frames = []
            while len(frames) < 5:
                frame = ws.recv(timeout=10)
                if isinstance(frame, bytes) and frame[0] == 0x01:  # message data
                    frames.append(frame)
        assert all(int.from_bytes(f[1:5], "little") == 3 for f in frames)
        out, err = process.communicate(timeout=60)
    finally:
        process.kill()
    # The run went on to its time limit, as it would have without the viewer: exit code 1.
    assert json.loads(out)["status"] == "timeout" and process.returncode == 1, err


def test_busy_port_is_a_clear_error(capsys):
    import foxglove

    server = foxglove.start_server(host="127.0.0.1", port=0)
    port = server.port
    try:
        code = main(["run", "--world", "empty", "--no-record", "--live", "--live-port", str(port)])
    finally:
        server.stop()
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"apf-mj: error: live server 127.0.0.1:{port}: cannot listen")


def test_a_busy_port_for_several_robots_is_a_clear_error_and_leaves_no_file(tmp_path, capsys):
    import foxglove

    from apf_mj.model import fleet_scenes

    world = tmp_path / "corridor.xml"
    world.write_text(fleet_scenes.corridor(0))
    server = foxglove.start_server(host="127.0.0.1", port=0)
    port = server.port
    try:
        code = main(["run", "--world", str(world), "--out", str(tmp_path / "run.mcap"),
                     "--live", "--live-port", str(port)])
    finally:
        server.stop()
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"apf-mj: error: live server 127.0.0.1:{port}: cannot listen")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["corridor.xml"]


def _decode(schemas: dict[int, dict], subscriptions: dict[int, int], frame: bytes):
    """A message-data frame: (topic, log time [ns], decoded message)."""
    import base64

    from mcap.records import Schema
    from mcap_protobuf.decoder import DecoderFactory

    channel = schemas[subscriptions[int.from_bytes(frame[1:5], "little")]]
    log_time = int.from_bytes(frame[5:13], "little")
    payload = frame[13:]
    if channel["encoding"] == "json":
        return channel["topic"], log_time, json.loads(payload)
    schema = Schema(id=channel["id"], name=channel["schemaName"], encoding="protobuf",
                    data=base64.b64decode(channel["schema"]))
    return channel["topic"], log_time, DecoderFactory().decoder_for("protobuf", schema)(payload)


def test_a_late_viewer_gets_the_start_the_settings_the_scene_and_sim_time():
    import threading

    import foxglove

    from apf_mj.model.resources import builtin_worlds, robot_path
    from apf_mj.model.world import load_scenario
    from apf_mj.nav.methods import make_controller
    from apf_mj.record.live import LiveServer
    from apf_mj.record.publisher import Publisher
    from apf_mj.sim.config import RunConfig
    from apf_mj.sim.loop import run

    scenario = load_scenario(builtin_worlds()["gnron"], robot_path("jackal"))
    controller = make_controller("modified", scenario.robot.drive, scenario.robot.radius)
    context = foxglove.Context()
    publisher = Publisher(context)
    server = LiveServer(context, port=0, speed=2.0, publisher=publisher)
    late = threading.Event()

    class Gate:
        def on_start(self, scenario, controller, config):
            pass

        def on_step(self, info):
            if info.time >= 1.0:
                late.set()

        def on_end(self, outcome):
            late.set()

    runner = threading.Thread(target=run, args=(scenario, controller, RunConfig(time_limit=4.0),
                                                [publisher, server, Gate()]))
    runner.start()
    try:
        assert late.wait(timeout=30)
        with connect(f"ws://127.0.0.1:{server.port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            info = json.loads(ws.recv(timeout=10))
            assert info["op"] == "serverInfo" and "time" in info["capabilities"]
            channels = {}
            while len(channels) < len(TOPIC_SCHEMAS):
                message = ws.recv(timeout=10)
                if isinstance(message, str) and json.loads(message)["op"] == "advertise":
                    channels.update({c["id"]: c for c in json.loads(message)["channels"]})
            by_topic = {c["topic"]: c for c in channels.values()}
            wanted = ["/log", "/run/settings", "/scene/robot", "/scene/obstacles"]
            subscriptions = {i: by_topic[t]["id"] for i, t in enumerate(wanted, start=1)}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": c} for i, c in subscriptions.items()]}))
            got: dict[str, list] = {}
            times = []
            subscribed = time.monotonic()
            first: dict[str, float] = {}
            while time.monotonic() - subscribed < 0.8:
                try:
                    frame = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                if isinstance(frame, bytes) and frame[0] == 0x01:
                    topic, log_time, decoded = _decode(channels, subscriptions, frame)
                    got.setdefault(topic, []).append((log_time, decoded))
                    first.setdefault(topic, time.monotonic() - subscribed)
                elif isinstance(frame, bytes) and frame[0] == 0x02:
                    times.append(int.from_bytes(frame[1:9], "little"))
    finally:
        runner.join(timeout=60)
    # The start line and the settings from t = 0, though the viewer came a second late.
    start_time, start = got["/log"][0]
    assert start_time == 0 and start.message.startswith("start: world gnron")
    _, settings = got["/run/settings"][0]
    assert settings["method"] == "modified" and settings["world"] == "gnron"
    assert settings["params"]["eta"] == controller.params.eta
    assert settings["robot_file"].endswith("jackal.xml")
    # The scenes at once, not a second later with their next republication.
    assert first["/scene/robot"] < 0.4 and first["/scene/obstacles"] < 0.4
    entities = {e.id for e in got["/scene/robot"][0][1].entities}
    assert "robot/base_link" in entities and "robot/front_left_wheel" in entities
    # Foxglove's clock: simulated time, broadcast at every update, rising, a second in.
    assert len(times) >= 10 and times == sorted(times) and times[0] >= 1_000_000_000
    assert all(b - a == 20_000_000 for a, b in zip(times, times[1:], strict=False))


def _playback_request(command: int, speed: float, request_id: str) -> bytes:
    """A client's playback control request (foxglove.sdk.v1, binary opcode 3)."""
    import struct

    rid = request_id.encode()
    return struct.pack("<BBfBQI", 3, command, speed, 0, 0, len(rid)) + rid


def test_the_playback_bar_pauses_resumes_and_speeds_up_a_live_run():
    import struct
    import threading

    import foxglove

    from apf_mj.model.resources import builtin_worlds, robot_path
    from apf_mj.model.world import load_scenario
    from apf_mj.nav.methods import make_controller
    from apf_mj.record.live import LiveServer
    from apf_mj.record.publisher import Publisher
    from apf_mj.sim.config import RunConfig
    from apf_mj.sim.loop import run

    scenario = load_scenario(builtin_worlds()["empty"], robot_path("diffbot"))
    controller = make_controller("modified", scenario.robot.drive, scenario.robot.radius)
    context = foxglove.Context()
    publisher = Publisher(context)
    server = LiveServer(context, port=0, speed=1.0, publisher=publisher, end=3.0)
    runner = threading.Thread(target=run, args=(scenario, controller, RunConfig(time_limit=3.0),
                                                [publisher, server]))

    def sim_times(ws, seconds):
        """Sim times broadcast in the next ``seconds``, and the playback states received."""
        times, states = [], []
        until = time.monotonic() + seconds
        while time.monotonic() < until:
            try:
                frame = ws.recv(timeout=0.05)
            except TimeoutError:
                continue
            if isinstance(frame, bytes) and frame[0] == 0x02:
                times.append(int.from_bytes(frame[1:9], "little") / 1e9)
            elif isinstance(frame, bytes) and frame[0] == 0x05:
                status, current, speed = struct.unpack("<BQf", frame[1:14])
                length = int.from_bytes(frame[15:19], "little")
                states.append((status, current, speed, frame[19:19 + length].decode()))
        return times, states

    with connect(f"ws://127.0.0.1:{server.port}", subprotocols=["foxglove.sdk.v1"]) as ws:
        info = json.loads(ws.recv(timeout=10))
        assert "playbackControl" in info["capabilities"]
        assert info["dataStartTime"] == {"sec": 0, "nsec": 0}
        assert info["dataEndTime"] == {"sec": 3, "nsec": 0}
        runner.start()
        try:
            started = time.monotonic()
            while time.monotonic() - started < 30:  # the first update may compile kernels
                times, _ = sim_times(ws, 0.1)
                if times and times[-1] > 0.1:
                    break
            playing, _ = sim_times(ws, 0.4)
            ws.send(_playback_request(1, 1.0, "pause-1"))
            _, paused_states = sim_times(ws, 0.15)
            held, _ = sim_times(ws, 0.5)
            ws.send(_playback_request(0, 4.0, "play-4x"))
            _, play_states = sim_times(ws, 0.05)
            fast, _ = sim_times(ws, 0.4)
        finally:
            server.paused = False
            runner.join(timeout=30)
    assert len(playing) > 5 and playing == sorted(playing)
    assert paused_states and paused_states[0][0] == 1 and paused_states[0][3] == "pause-1"
    assert len(set(held)) <= 1  # paused: the clock stands still (one update may be in flight)
    assert play_states and play_states[0][0] == 0 and play_states[0][2] == 4.0
    assert play_states[0][3] == "play-4x"
    # At 4x: simulated time runs about four times the wall clock.
    assert fast[-1] - fast[0] > 2.0 * 0.4


def _live_run(world, method, time_limit, speed=2.0, until=None):
    """A run served live on a free port, on a thread: (server, controller, thread, log, outcome).

    ``until(info)`` is asked at every update; the run is stopped once it says True.
    """
    import threading

    import foxglove

    from apf_mj.model.resources import builtin_worlds, robot_path
    from apf_mj.model.world import load_scenario
    from apf_mj.nav.methods import make_controller
    from apf_mj.record.live import LiveServer
    from apf_mj.record.publisher import Publisher
    from apf_mj.sim.config import RunConfig
    from apf_mj.sim.loop import run

    scenario = load_scenario(builtin_worlds()[world], robot_path("diffbot"))
    controller = make_controller(method, scenario.robot.drive, scenario.robot.radius)
    context = foxglove.Context()
    publisher = Publisher(context)
    server = LiveServer(context, port=0, speed=speed, publisher=publisher)
    lines: list[str] = []
    original_log = publisher.log

    def keep(time_, level, message):
        lines.append(message)
        return original_log(time_, level, message)

    publisher.log = keep
    outcome: list = []
    seen: list = []

    class Watch:
        def on_start(self, scenario, controller, config):
            pass

        def on_step(self, info):
            seen.append((info.time, info.position.copy(), controller.params.eta))

        def on_end(self, result):
            pass

    def target():
        outcome.append(run(scenario, controller, RunConfig(time_limit=time_limit),
                           [publisher, server, Watch()],
                           stop=lambda: "done" if until and seen and until(seen[-1]) else None,
                           inbox=server.inbox))

    runner = threading.Thread(target=target)
    runner.start()
    return server, controller, runner, lines, outcome, seen


def _replies(ws, wanted, seconds=5.0):
    """Text replies by request id (and the last status as ``status``) until all are in."""
    replies = {}
    until = time.monotonic() + seconds
    while not wanted <= set(replies) and time.monotonic() < until:
        try:
            frame = ws.recv(timeout=0.5)
        except TimeoutError:
            continue
        if isinstance(frame, str):
            message = json.loads(frame)
            if message["op"] == "parameterValues" and message.get("id"):
                replies[message["id"]] = message
            elif message["op"] == "status":
                replies["status"] = message
    return replies


def test_the_parameters_panel_sets_a_setting_for_the_next_update_and_refuses_bad_ones():
    server, controller, runner, lines, outcome, seen = _live_run("empty", "modified", 3.0)
    eta = controller.params.eta
    try:
        with connect(f"ws://127.0.0.1:{server.port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            info = json.loads(ws.recv(timeout=10))
            assert "parameters" in info["capabilities"]
            while not server.parameters([]):
                time.sleep(0.05)
            ws.send(json.dumps({"op": "getParameters", "parameterNames": [], "id": "all"}))
            ws.send(json.dumps({"op": "setParameters", "id": "bad",
                                "parameters": [{"name": "rho0", "value": -1.0}]}))
            replies = _replies(ws, {"all", "bad", "status"})
            # Once the run has made an update (its first may wait for the kernels to load,
            # longer than the replies take), the new value is set mid-run.
            waited = time.monotonic() + 10.0
            while not seen and time.monotonic() < waited:
                time.sleep(0.01)
            # Every update up to this one was made before the new value was sent. (Read after
            # the reply, the last update could already be one made with the new value.)
            asked_at = seen[-1][0]
            ws.send(json.dumps({"op": "setParameters", "id": "set",
                                "parameters": [{"name": "eta", "value": 9.5}]}))
            replies.update(_replies(ws, {"set"}))
    finally:
        runner.join(timeout=30)
    values = {p["name"]: p["value"] for p in replies["all"]["parameters"]}
    assert values["eta"] == eta and values["cruise_speed"] == controller.heading.cruise_speed
    # A bad value is refused, as --set refuses it, and the run goes on with what it had.
    bad = {p["name"]: p["value"] for p in replies["bad"]["parameters"]}
    assert bad["rho0"] == 0.5 and replies["status"]["level"] == 1
    assert "rho0=-1.0 refused" in replies["status"]["message"]
    assert any("rho0=-1.0 refused from Foxglove" in line for line in lines)
    # A good one is in force from the next update on, and on /log with its time.
    assert {p["name"]: p["value"] for p in replies["set"]["parameters"]}["eta"] == 9.5
    assert controller.params.eta == 9.5 and outcome[0].status == "timeout"
    assert all(e == eta for t, _, e in seen if t <= asked_at)
    assert any(e == 9.5 for t, _, e in seen if t > asked_at)
    assert any(line.startswith("parameters: eta=9.5 set from Foxglove at t=") for line in lines)


def _advertise_and_publish(ws, topic, schema, message):
    """Advertise a client channel (JSON) and publish one message on it (binary opcode 1)."""
    import struct

    ws.send(json.dumps({"op": "advertise", "channels": [
        {"id": 7, "topic": topic, "encoding": "json", "schemaName": schema}]}))
    time.sleep(0.2)
    ws.send(struct.pack("<BI", 1, 7) + json.dumps(message).encode())


def test_a_point_published_from_the_3d_panel_is_the_new_goal():
    # In the empty world the goal is ahead; the click sends the robot somewhere else.
    server, controller, runner, lines, outcome, seen = _live_run("empty", "escape", 40.0,
                                                                 speed=8.0)
    try:
        with connect(f"ws://127.0.0.1:{server.port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            info = json.loads(ws.recv(timeout=10))
            assert "clientPublish" in info["capabilities"]
            assert "json" in info.get("supportedEncodings", [])
            while not seen:
                time.sleep(0.05)
            _advertise_and_publish(ws, "/clicked_point", "geometry_msgs/PointStamped",
                                   {"header": {"frame_id": "map"},
                                    "point": {"x": 0.0, "y": 3.0, "z": 0.0}})
            _advertise_and_publish(ws, "/move_base_simple/goal", "geometry_msgs/PoseStamped",
                                   {"header": {"frame_id": "world"}, "pose": {
                                       "position": {"x": 0.5, "y": 2.0, "z": 0.0},
                                       "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}})
            replies = _replies(ws, {"status"})
    finally:
        runner.join(timeout=60)
    # A point in another frame is refused; the pose in the world frame is taken.
    assert "frame 'map' is not the 'world' frame" in replies["status"]["message"]
    assert any(line.startswith("goal: (0.500, 2.000) set from Foxglove") for line in lines)
    result = outcome[0]
    assert result.status == "reached"
    assert np.linalg.norm(seen[-1][1] - np.array([0.5, 2.0])) < 0.3


def test_a_goal_message_that_is_not_a_point_is_refused():
    from apf_mj.record.live import goal_of

    assert goal_of(b'{"point": {"x": 1, "y": -2}}').tolist() == [1.0, -2.0]
    for data, why in [(b"nope", "not a JSON message"), (b"[1, 2]", "not a point or a pose"),
                      (b'{"point": {"x": 1}}', "no point.x/y"),
                      (b'{"point": {"x": "nan", "y": 0}}', "not finite"),
                      (b'{"header": {"frame_id": "odom"}, "point": {"x": 0, "y": 0}}',
                       "frame 'odom'")]:
        with pytest.raises(ValueError, match=re.escape(why)):
            goal_of(data)


def test_a_refused_request_is_echoed_within_a_bound():
    # A parameter named with a megabyte, or a list of 100 000 values, went whole into every
    # viewer's status bar and the recording's /log.
    from apf_mj.record.live import ECHO_LIMIT, bounded

    assert bounded("eta=-1 refused") == "eta=-1 refused"
    long = "parameters: " + "x" * 1_000_000 + "=1 refused"
    cut = bounded(long)
    assert len(cut) < ECHO_LIMIT + 60 and cut.startswith("parameters: xxx")
    assert f"({len(long) - ECHO_LIMIT:,} more characters left out)" in cut


def test_a_goal_from_a_viewer_is_checked_as_a_world_s_goal():
    # It was taken 1e6 m away, 1e300 m away and inside an obstacle; the run drove at it.
    from apf_mj.errors import PlacementError
    from apf_mj.model.resources import builtin_worlds, robot_path
    from apf_mj.model.world import check_goal, load_scenario

    scenario = load_scenario(builtin_worlds()["gnron"], robot_path("diffbot"))
    assert check_goal(scenario, (1.0, 2.0)).tolist() == [1.0, 2.0]
    for goal, why in [((1e6, 0.0), "beyond"), ((1e300, 0.0), "beyond"),
                      ((3.6, 0.0), "inside obstacle 'crate_behind_goal'")]:
        with pytest.raises(PlacementError, match=why):
            check_goal(scenario, goal)


def test_a_live_run_of_several_robots_streams_each_one_and_takes_no_steering(tmp_path):
    from apf_mj.model import fleet_scenes
    from apf_mj.record.fleet_recorder import ROBOT_TOPICS, SHARED_TOPICS, topic

    world = tmp_path / "corridor.xml"
    world.write_text(fleet_scenes.corridor(0))
    robots = ("r1", "r2")
    expected = {**SHARED_TOPICS,
                **{topic(r, t): s for r in robots for t, s in ROBOT_TOPICS.items()}}
    process, started, port = _serve("--world", str(world), "--live-speed", "2",
                                    "--time-limit", "3")
    try:
        with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            _subscribe(ws, expected, "/r2/scan", 5)
            ws.send(json.dumps({"op": "setParameters", "id": "eta",
                                "parameters": [{"name": "eta", "value": 9.5}]}))
            frames, replies = [], {}
            while len(frames) < 5 or "status" not in replies:
                frame = ws.recv(timeout=10)
                if isinstance(frame, bytes) and frame[0] == 0x01:  # message data
                    frames.append(frame)
                elif isinstance(frame, str):
                    message = json.loads(frame)
                    replies[message["op"]] = message
        assert all(int.from_bytes(f[1:5], "little") == 5 for f in frames)
        assert "several robots" in replies["status"]["message"]
        out, err = process.communicate(timeout=60)
        elapsed = time.monotonic() - started
    finally:
        process.kill()
    record = json.loads(out)
    assert set(record["per_robot"]) == set(robots)
    # Paced: twice real time, so the wall clock tracks half the simulated time.
    assert elapsed >= max(r["sim_time"] for r in record["per_robot"].values()) / 2 * 0.9, err



def test_a_live_run_of_several_robots_streams_the_overview_camera(tmp_path):
    pytest.importorskip("PIL", reason="Pillow (the render extra) is not installed")
    from apf_mj.errors import InputError
    from apf_mj.model import fleet_scenes
    from apf_mj.model.resources import builtin_worlds, robot_path
    from apf_mj.model.world import load_scenario
    from apf_mj.record.camera import CameraOptions, Cameras

    try:
        Cameras(load_scenario(builtin_worlds()["clutter"], robot_path("diffbot")),
                CameraOptions(("top",), width=64, height=48)).close()
    except InputError as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")
    world = tmp_path / "corridor.xml"
    world.write_text(fleet_scenes.corridor(0))
    process, _, port = _serve("--world", str(world), "--camera", "overview", "--camera-rate", "5",
                              "--live-speed", "4", "--time-limit", "2")
    try:
        with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            channels: dict = {}
            while "/camera/overview" not in channels or "/r1/scan" not in channels:
                frame = ws.recv(timeout=10)
                if isinstance(frame, str) and json.loads(frame)["op"] == "advertise":
                    channels.update({c["topic"]: c for c in json.loads(frame)["channels"]})
            assert channels["/camera/overview"]["schemaName"] == "foxglove.CompressedImage"
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 3, "channelId": channels["/camera/overview"]["id"]}]}))
            images = []
            while len(images) < 2:
                frame = ws.recv(timeout=20)
                if isinstance(frame, bytes) and frame[0] == 0x01 \
                        and int.from_bytes(frame[1:5], "little") == 3:
                    images.append(frame[13:])  # after the op, the subscription and the time
        out, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode in (0, 1), err  # reached or not: the run went to its end
    assert all(b"\xff\xd8" in image[:64] for image in images)  # a JPEG's start of image
    assert set(json.loads(out)["per_robot"]) == {"r1", "r2"}
