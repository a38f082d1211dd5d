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
            frames = [ws.recv(timeout=10) for _ in range(5)]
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
