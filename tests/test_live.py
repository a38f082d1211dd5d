"""``apf-mj run --live``: a Foxglove WebSocket client on loopback sees the run as it happens."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time

from websockets.sync.client import connect

from apf_mj.cli.main import main
from apf_mj.record.topics import TOPIC_SCHEMAS


def test_live_run_advertises_every_topic_and_streams_scans_at_real_time_pace():
    process = subprocess.Popen(
        [sys.executable, "-m", "apf_mj", "run", "--world", "gnron", "--no-record", "--live",
         "--live-port", "0", "--live-speed", "4", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stderr.readline()
        started = time.monotonic()
        port = int(re.search(r"ws://127\.0\.0\.1:(\d+)", line).group(1))
        with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            channels = {}
            while len(channels) < len(TOPIC_SCHEMAS):
                message = json.loads(ws.recv(timeout=10))
                if message["op"] == "advertise":
                    channels.update({c["topic"]: c for c in message["channels"]})
            assert {t: c["schemaName"] for t, c in channels.items()} == TOPIC_SCHEMAS
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 7, "channelId": channels["/scan"]["id"]}]}))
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
    from apf_mj.record.topics import Publisher
    from apf_mj.sim.loop import RunConfig, run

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
    from apf_mj.record.topics import Publisher
    from apf_mj.sim.loop import RunConfig, run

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


def test_the_parameters_panel_shows_the_settings_and_refuses_changes():
    import threading

    import foxglove

    from apf_mj.model.resources import builtin_worlds, robot_path
    from apf_mj.model.world import load_scenario
    from apf_mj.nav.methods import make_controller
    from apf_mj.record.live import LiveServer
    from apf_mj.record.topics import Publisher
    from apf_mj.sim.loop import RunConfig, run

    scenario = load_scenario(builtin_worlds()["empty"], robot_path("diffbot"))
    controller = make_controller("modified", scenario.robot.drive, scenario.robot.radius)
    context = foxglove.Context()
    publisher = Publisher(context)
    server = LiveServer(context, port=0, speed=2.0, publisher=publisher)
    lines = []
    original_log = publisher.log

    def keep(time_, level, message):
        lines.append(message)
        return original_log(time_, level, message)

    publisher.log = keep
    runner = threading.Thread(target=run, args=(scenario, controller, RunConfig(time_limit=2.0),
                                                [publisher, server]))
    runner.start()
    try:
        with connect(f"ws://127.0.0.1:{server.port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            info = json.loads(ws.recv(timeout=10))
            assert "parameters" in info["capabilities"]
            while not server.parameters([]):
                time.sleep(0.05)
            ws.send(json.dumps({"op": "getParameters", "parameterNames": [], "id": "all"}))
            ws.send(json.dumps({"op": "setParameters", "id": "set",
                                "parameters": [{"name": "eta", "value": 9.5}]}))
            replies = {}
            until = time.monotonic() + 5
            while len(replies) < 3 and time.monotonic() < until:
                frame = ws.recv(timeout=5)
                if isinstance(frame, str):
                    message = json.loads(frame)
                    if message["op"] == "parameterValues" and message.get("id"):
                        replies[message["id"]] = message
                    elif message["op"] == "status":
                        replies["status"] = message
    finally:
        runner.join(timeout=30)
    values = {p["name"]: p["value"] for p in replies["all"]["parameters"]}
    assert values["eta"] == controller.params.eta and values["rho0"] == controller.params.rho0
    assert values["cruise_speed"] == controller.heading.cruise_speed
    after = {p["name"]: p["value"] for p in replies["set"]["parameters"]}
    assert after["eta"] == controller.params.eta  # refused: the run keeps its settings
    assert replies["status"]["level"] == 1 and "eta=9.5 refused" in replies["status"]["message"]
    assert any("eta=9.5 refused from Foxglove" in line for line in lines)  # on /log too
