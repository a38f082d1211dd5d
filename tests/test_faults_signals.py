"""Signals and child processes: the exit code says which signal, and no worker outlives us."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import world_xml

from apf_mj.cli import main

ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
# A goal 400 m away on a big floor: the run lasts far longer than any test waits.
NEAR = world_xml("", goal='<site name="goal" pos="0.5 0 0"/>')
# A run that lasts: 9 km to go (4 s of wall time took it 400 m, and a fast machine finished
# it before a test's signal came).
FAR = world_xml("", goal='<site name="goal" pos="9000 0 0"/>').replace(
    'size="10 10 0.05"', 'size="9500 9500 0.05"')


def _children(pid: int) -> list[int]:
    """Live (not zombie) processes whose parent is ``pid``, from /proc."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[1]) == pid and fields[0] != "Z":
            found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _cpu(pid: int) -> float:
    """User and system CPU time of a process so far [clock ticks], 0 if it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return float(fields[11]) + float(fields[12])


def _idle(pid: int) -> bool:
    """Whether a worker has done some work (imported, run) and now uses no CPU for a second."""
    before = _cpu(pid)
    time.sleep(1.0)
    return before > 20 and _cpu(pid) - before < 3


def _wait_for(condition, limit: float = 180.0, what: str = "") -> None:
    """Wait until ``condition()``; the limit [s] is generous, for a machine under load."""
    deadline = time.monotonic() + limit
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def _suite(tmp_path: Path) -> Path:
    folder = tmp_path / "suite"
    folder.mkdir()
    (folder / "near.xml").write_text(NEAR)
    (folder / "far.xml").write_text(FAR)
    return folder


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_sigterm_on_bench_ends_its_workers_and_keeps_finished_records(tmp_path):
    out = tmp_path / "bench"
    # The kernels compiled (or loaded) first: on a fresh clone, a worker that compiles them
    # while other tests load the machine took more than the minute the test waits.
    suite = _suite(tmp_path)
    assert main(["run", "--world", str(suite / "near.xml"), "--no-record"]) == 0
    process = subprocess.Popen(
        [sys.executable, "-m", "apf_mj", "bench", "--suite", str(suite),
         "--methods", "modified", "--jobs", "2", "--time-limit", "20000", "--no-plots",
         "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=ENV)
    try:
        _wait_for(lambda: len(_children(process.pid)) >= 2, what="the bench's workers")
        workers = _children(process.pid)
        # The near world's worker goes idle when its run is done; the far one keeps going.
        _wait_for(lambda: any(_idle(p) for p in workers), what="the near run to finish")
        process.send_signal(signal.SIGTERM)
        _, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 143, err
    assert "Traceback" not in err and "bench interrupted: 1 of 2 runs finished" in err
    _wait_for(lambda: not any(_alive(p) for p in workers), 10.0, "the workers to end")
    runs = json.loads((out / "runs.json").read_text())
    assert [r["world"] for r in runs["runs"]] == ["near"]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_no_sweep_worker_outlives_its_sweep(tmp_path, signum):
    suite = _suite(tmp_path)
    process = subprocess.Popen(
        [sys.executable, "-m", "apf_mj", "sweep", "--suite", str(suite), "--methods",
         "modified", "--grid", "eta=1,2", "--jobs", "2", "--time-limit", "1000", "--no-plots",
         "--out", str(tmp_path / "sweep")],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        _wait_for(lambda: len(_children(process.pid)) >= 2, what="the sweep's workers")
        workers = _children(process.pid)
        time.sleep(1.0)
        process.send_signal(signum)
        _, err = process.communicate(timeout=30)
        # SIGKILL: the workers see their parent gone and exit; SIGTERM: the sweep ends them.
        _wait_for(lambda: not any(_alive(p) for p in workers), 10.0, "the workers to exit")
    finally:
        process.kill()
    if signum == signal.SIGTERM:
        assert process.returncode == 143 and "sweep interrupted" in err
        assert "Traceback" not in err


@pytest.mark.parametrize("signum, code, word", [(signal.SIGTERM, 143, "terminated"),
                                                (signal.SIGINT, 130, "interrupted"),
                                                (signal.SIGHUP, 129, "hung up (SIGHUP)")])
def test_a_signal_while_the_world_loads_ends_with_its_code(monkeypatch, capsys, signum,
                                                           code, word):
    from apf_mj.cli import common

    real = common.load_scenario

    def load_and_signal(*args, **kwargs):
        os.kill(os.getpid(), signum)
        time.sleep(0.5)  # the handler runs here, as if loading took a while
        return real(*args, **kwargs)

    monkeypatch.setattr(common, "load_scenario", load_and_signal)
    # From Python's own Ctrl-C handler: a shell starts a background job with SIGINT ignored,
    # and Python then keeps it ignored (as the command does: a background job is deaf to it).
    # And SIGHUP at its default, as a terminal's command has it (``nohup`` ignores it, and a
    # SIGHUP ignored from the start stays ignored).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    hangup = signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        assert main(["run", "--world", "empty", "--no-record"]) == code
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGHUP, hangup)
    err = capsys.readouterr().err
    assert err.strip() == f"apf-mj: {word}"


@pytest.mark.parametrize("signum, code, word", [(signal.SIGTERM, 143, "terminated"),
                                                (signal.SIGINT, 130, "interrupted")])
def test_a_signal_inside_a_c_callback_is_not_lost(monkeypatch, capsys, signum, code, word):
    # numba loads the kernels through LLVM, which calls back into Python: a Ctrl-C there
    # (the world's first kernel call, at load) printed "Exception ignored on calling ctypes
    # callback function ... KeyboardInterrupt" with a traceback, and the run went on to exit 1.
    import ctypes

    from apf_mj.cli import common

    real = common.load_scenario

    @ctypes.CFUNCTYPE(None)
    def callback():
        os.kill(os.getpid(), signum)
        time.sleep(0.5)  # the handler runs here, inside the callback

    def load_through_a_callback(*args, **kwargs):
        callback()
        return real(*args, **kwargs)

    monkeypatch.setattr(common, "load_scenario", load_through_a_callback)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        assert main(["run", "--world", "empty", "--no-record", "--time-limit", "0.2"]) == code
    finally:
        signal.signal(signal.SIGINT, previous)
    captured = capsys.readouterr()
    assert captured.err.strip() == f"apf-mj: {word}" and captured.out == ""


def test_info_into_a_closed_pipe_exits_quietly(tmp_path):
    out = tmp_path / "run.mcap"
    assert main(["run", "--world", "empty", "--time-limit", "0.5", "--out", str(out)]) == 1
    reader = subprocess.Popen(["head", "-1"], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL)
    # Many files, so the output outlives the pipe's buffer after head has gone.
    writer = subprocess.run(
        [sys.executable, "-c", "import sys; from apf_mj.cli import main; "
         f"sys.exit(max(main(['info', {str(out)!r}]) for _ in range(120)))"],
        stdout=reader.stdin, stderr=subprocess.PIPE, text=True, env=ENV, timeout=120)
    reader.stdin.close()
    reader.wait(timeout=10)
    assert writer.returncode == 141, writer.stderr
    assert writer.stderr == ""


def test_bench_jobs_are_capped_at_the_runs(tmp_path, capsys):
    assert main(["bench", "--suite", "empty", "--methods", "modified", "--jobs", "1000",
                 "--time-limit", "1", "--no-plots", "--out", str(tmp_path / "b"), "--json"]) == 0
    captured = capsys.readouterr()
    assert "--jobs 1000 capped at the 1 runs" in captured.err
    assert json.loads(captured.out)["meta"]["jobs"] == 1


def test_a_run_cut_short_by_a_signal_is_not_logged_as_done(tmp_path, monkeypatch):
    from apf_mj.bench import executors as sweep
    from apf_mj.bench import pool as suite

    def one_task(units, workers, progress, runner, on_result, total):
        on_result(0, [{"run_id": "a", "status": "interrupted"},
                      {"run_id": "b", "status": "reached"}])

    monkeypatch.setattr(suite, "run_jobs", one_task)
    log = sweep.ResultLog(tmp_path / "runs.jsonl")
    assert sweep.execute([], [], log, "local", 2, None, False) == 1
    assert [r["run_id"] for r in log.read()] == ["b"]


def _signal_once_live(monkeypatch, signum: int, delay: float) -> list:
    """Send ``signum`` to this process ``delay`` [s] after a live run's server starts.

    Returns the timers (one once the run has started), for the test to cancel.
    """
    import threading

    from apf_mj.record.live import LiveServer

    timers = []
    real_start = LiveServer.on_start

    def start_then_signal(self, *args):
        real_start(self, *args)
        timers.append(threading.Timer(delay, os.kill, (os.getpid(), signum)))
        timers[-1].start()

    monkeypatch.setattr(LiveServer, "on_start", start_then_signal)
    return timers


def test_sigterm_stops_a_slowly_paced_live_run_at_once(monkeypatch, capsys):
    timers = _signal_once_live(monkeypatch, signal.SIGTERM, 0.3)
    started = time.perf_counter()
    try:
        code = main(["run", "--world", "empty", "--live", "--live-port", "0", "--live-speed",
                     "0.01", "--no-record"])
    finally:
        for timer in timers:
            timer.cancel()
    # Not after the 2 s wait for the next update's 20 ms of simulated time.
    assert code == 143 and time.perf_counter() - started < 2.0
    # At 1/100 of real time the run had covered 3 ms of its way when the signal came.
    assert capsys.readouterr().out.startswith("interrupted: empty")


def test_a_ctrl_c_ignored_from_the_start_stays_ignored_while_the_run_goes(monkeypatch, capsys):
    # A shell's background job starts with SIGINT ignored: Ctrl-C at the terminal is not for
    # it. The run's own handler took it anyway, and the run ended interrupted, exit 130.
    timers = _signal_once_live(monkeypatch, signal.SIGINT, 0.2)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        code = main(["run", "--world", "empty", "--live", "--live-port", "0", "--live-speed",
                     "2", "--time-limit", "1", "--no-record"])
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN  # and it is left so
    finally:
        signal.signal(signal.SIGINT, previous)
        for timer in timers:
            timer.cancel()
    assert timers and not timers[0].is_alive()  # the signal was sent, during the run
    assert code == 1 and capsys.readouterr().out.startswith("timeout: empty")


def _as_from_a_terminal() -> None:
    """In the child: Ctrl-C and SIGHUP at their defaults, as a command typed at a terminal has
    them, whatever the tests were started under (a background job ignores SIGINT, ``nohup``
    SIGHUP, and a child inherits both)."""
    for signum in (signal.SIGINT, signal.SIGHUP):
        signal.signal(signum, signal.SIG_DFL)


def _launched(args, **kwargs):
    """``apf-mj ARGS`` through its entry point, which says ``ready`` on stderr as it is called."""
    code = ("import sys; from apf_mj._launch import main; sys.stderr.write('ready\\n'); "
            "sys.stderr.flush(); sys.exit(main(sys.argv[1:]))")
    process = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=ENV,
                               preexec_fn=_as_from_a_terminal, **kwargs)
    assert process.stderr.readline() == "ready\n"
    return process


def test_a_signal_while_mujoco_imports_is_one_line(tmp_path):
    # 7 of 11 tries gave "ImportError: initialization failed" and a traceback.
    import random

    rng = random.Random(30)
    far = tmp_path / "far.xml"
    far.write_text(FAR)
    for batch in range(2):  # four at a time: eight tries in the time of five
        processes = [_launched(["run", "--world", str(far), "--time-limit", "1000",
                                "--no-record"]) for _ in range(4)]
        started = time.monotonic()
        try:
            for process, delay in sorted(zip(processes, (rng.uniform(0.0, 0.4)
                                                         for _ in processes), strict=True),
                                         key=lambda pair: pair[1]):
                time.sleep(max(0.0, started + delay - time.monotonic()))  # mid-import
                process.send_signal(signal.SIGINT)
            errors = [p.communicate(timeout=60)[1] for p in processes]
        finally:
            for process in processes:
                process.kill()
        for code, err in zip([p.returncode for p in processes], errors, strict=True):
            lines = err.strip().splitlines()
            assert code == 130, (batch, err)
            assert len(lines) == 1 and lines[0].startswith("apf-mj: interrupted"), (batch, err)


def test_ctrl_c_while_the_recording_process_starts_ends_the_run(tmp_path, monkeypatch, capsys):
    # The first recording of a process starts a fork server (a second or more), and a Ctrl-C
    # then was ignored: the run went on to its end.
    from apf_mj.record import background

    kind = type(background._context().Process())
    real = kind._Popen

    def signalled(process):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.2)
        return real(process)

    monkeypatch.setattr(kind, "_Popen", staticmethod(signalled))
    world, out = tmp_path / "far.xml", tmp_path / "run.mcap"
    world.write_text(FAR)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        code = main(["run", "--world", str(world), "--time-limit", "20", "--out", str(out)])
    finally:
        signal.signal(signal.SIGINT, previous)
    captured = capsys.readouterr()
    assert code == 130, captured.err
    assert captured.out.startswith("interrupted: far") and "- SIGINT" in captured.out
    from apf_mj.record.reader import read_info

    info = read_info(out)
    assert info.complete and info.outcome["status"] == "interrupted"
    assert info.outcome["sim_time"] < 1.0


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="no SIGHUP")
def test_a_closed_terminal_finishes_the_recording_and_exits_129(tmp_path):
    # SIGHUP killed the run: no outcome, and OUT.mcap.partial left behind.
    from apf_mj.record.reader import read_info

    world, out = tmp_path / "far.xml", tmp_path / "run.mcap"
    world.write_text(FAR)
    process = _launched(["run", "--world", str(world), "--time-limit", "1000", "--out",
                         str(out)], start_new_session=True)
    try:
        _wait_for(lambda: Path(f"{out}.partial").exists()
                  and Path(f"{out}.partial").stat().st_size > 5000, what="the recording")
        os.killpg(process.pid, signal.SIGHUP)  # the terminal's whole group, as when it closes
        stdout, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 129, err
    assert err.strip() == "" and stdout.startswith("interrupted: far")
    assert "- SIGHUP" in stdout.splitlines()[0]
    assert not Path(f"{out}.partial").exists()
    info = read_info(out)
    assert info.complete and info.outcome["detail"] == "SIGHUP"


def test_a_run_paused_by_viewers_that_left_goes_on_to_its_end(monkeypatch):
    # A viewer paused the run and went away: the run stayed paused, the process alive, for
    # ever (once for over 5 minutes, its viewers gone).
    from functools import partial

    from test_live import _live_run, _playback_request
    from websockets.sync.client import connect

    from apf_mj.record import live

    monkeypatch.setattr(live, "LiveServer", partial(live.LiveServer, end=2.0))  # a playback bar
    server, _, runner, lines, outcome, _ = _live_run("empty", "modified", 2.0, speed=2.0)
    try:
        with connect(f"ws://127.0.0.1:{server.port}", subprotocols=["foxglove.sdk.v1"]) as ws:
            json.loads(ws.recv(timeout=10))  # serverInfo
            channels = []
            while not channels:
                frame = ws.recv(timeout=10)
                if isinstance(frame, bytes):  # the run's clock, ticking already
                    assert frame[0] == 0x02  # is all that comes before a subscription
                    continue
                message = json.loads(frame)
                if message.get("op") == "advertise":
                    channels = [c["id"] for c in message["channels"]]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": c} for i, c in enumerate(channels)]}))
            _wait_for(lambda: server._now() > 0.1, 30.0, "the run to start")
            ws.send(_playback_request(1, 1.0, "pause"))
            _wait_for(lambda: server.paused, 10.0, "the pause")
            # The update under way when the pause came still takes its time, then holds.
            time.sleep(0.2)
            held = server._now()
            time.sleep(0.3)
            assert server._now() == held  # paused
        runner.join(timeout=20)  # the viewer is gone
        assert not runner.is_alive() and outcome[0].status == "timeout", lines
        assert any("every viewer left the paused run" in line for line in lines)
    finally:
        server.paused = False
        runner.join(timeout=30)


def test_a_pause_at_the_end_of_the_playback_range_does_not_hold_the_run():
    # Foxglove's player pauses at the end of its range, the run's time limit: the run stayed
    # at its last update for ever.
    from types import SimpleNamespace

    import foxglove
    from foxglove.websocket import PlaybackCommand

    from apf_mj.record.live import LiveServer

    server = LiveServer(foxglove.Context(), port=0, speed=1.0, end=2.0)
    try:
        server._period = 0.02
        pause = SimpleNamespace(playback_command=PlaybackCommand.Pause, playback_speed=1.0,
                                seek_time=None, request_id="p")
        server._time = 1.0
        server.control(pause)
        assert server.paused  # mid-run: taken
        server.paused, server._time = False, 1.98
        server.control(pause)
        assert not server.paused  # at the last update: not taken
    finally:
        server._server.stop()
