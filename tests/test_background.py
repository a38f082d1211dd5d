"""A recording written by a process of its own: the same file, and every way a run can end."""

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
from mcap.reader import make_reader

from apf_mj.model.resources import builtin_worlds, robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import controller_for
from apf_mj.record.background import BackgroundRecording
from apf_mj.record.observers import run_observers
from apf_mj.record.reader import read_info, salvage
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run

ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
FAR = world_xml("", goal='<site name="goal" pos="400 0 0"/>').replace(
    'size="10 10 0.05"', 'size="500 500 0.05"')
PROC = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")


def _messages(path: Path) -> list[tuple[str, int, bytes]]:
    with path.open("rb") as f:
        return [(channel.topic, message.log_time, message.data)
                for _, channel, message in make_reader(f).iter_messages(log_time_order=False)]


def _metadata(path: Path) -> dict[str, dict[str, str]]:
    with path.open("rb") as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}


@pytest.mark.parametrize(("world", "robot", "method"), [
    ("clutter", "diffbot", "modified"), ("indoor_office", "jackal", "escape")])
def test_a_recording_process_writes_what_the_runs_process_would(tmp_path, world, robot, method):
    files = {}
    for background in (False, True):
        scenario = load_scenario(builtin_worlds()[world], robot_path(robot))
        path = tmp_path / f"{background}.mcap"
        opened = run_observers(path, background=background)
        assert isinstance(opened.observers[-1], BackgroundRecording) == background
        outcome = run(scenario, controller_for(scenario.robot, method), RunConfig(time_limit=6),
                      opened.observers)
        assert opened.failure is None and path.exists()
        assert not path.with_name(path.name + ".partial").exists()
        files[background] = path, outcome
    (inline, first), (apart, second) = files[False], files[True]
    assert first.iterations == second.iterations > 250
    messages = _messages(apart)
    assert messages == _messages(inline)
    assert {topic for topic, _, _ in messages} >= {"/tf", "/scan", "/apf/state", "/scene/path"}
    assert sum(topic == "/scan" for topic, _, _ in messages) == first.iterations
    one, other = _metadata(inline), _metadata(apart)
    assert one["scenario"] == other["scenario"]
    timeless = {"wall_time", "realtime_factor"}
    assert {k: v for k, v in one["outcome"].items() if k not in timeless} == \
        {k: v for k, v in other["outcome"].items() if k not in timeless}
    assert json.loads(other["outcome"]["status"]) == "timeout"


def test_the_recording_process_is_sent_the_scenario_without_its_model():
    # The world's textures make the compiled model megabytes; the recording needs kilobytes.
    import pickle

    from apf_mj.record.robot_scene import RobotScene
    from apf_mj.record.scenario import RecordedScenario

    scenario = load_scenario(builtin_worlds()["clutter"], robot_path("diffbot"))
    recorded = RecordedScenario.of(scenario)
    assert len(pickle.dumps(recorded)) * 50 < len(pickle.dumps(scenario.model))
    model = scenario.model
    assert recorded.obstacle_rgba.tolist() == [model.geom_rgba[o.geom].tolist()
                                               for o in scenario.obstacles]
    assert recorded.name == scenario.name and recorded.obstacles == scenario.obstacles
    assert recorded.robot_scene.links == RobotScene.from_model(model, scenario.robot).links
    assert [link.frame for link in recorded.robot_scene.links] == ["left_wheel", "right_wheel"]


def test_a_bad_output_is_refused_before_any_process_starts(tmp_path):
    from apf_mj.errors import InputError

    with pytest.raises(InputError, match="does not exist"):
        BackgroundRecording(tmp_path / "missing" / "x.mcap")
    folder = tmp_path / "taken.mcap"
    folder.mkdir()
    with pytest.raises(InputError, match="is a folder"):
        BackgroundRecording(folder)


def _start(tmp_path: Path, out: Path) -> subprocess.Popen:
    world = tmp_path / "far.xml"
    world.write_text(FAR)
    return subprocess.Popen(
        [sys.executable, "-m", "apf_mj", "run", "--world", str(world), "--time-limit", "3000",
         "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=ENV, start_new_session=True)


def _wait_for(condition, limit: float = 60.0, what: str = "") -> None:
    deadline = time.monotonic() + limit
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _parents() -> dict[int, int]:
    """The parent of every live (not zombie) process, from /proc."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                parents[int(entry.name)] = int(fields[1])
    return parents


def _children(pids: list[int]) -> list[int]:
    return [p for p, parent in _parents().items() if parent in pids]


def _recording_started(partial: Path) -> bool:
    return partial.exists() and partial.stat().st_size > 20000


@PROC
def test_a_killed_run_leaves_a_whole_partial_file_finished_by_its_recording_process(tmp_path):
    out = tmp_path / "run.mcap"
    partial = tmp_path / "run.mcap.partial"
    process = _start(tmp_path, out)
    try:
        _wait_for(lambda: _recording_started(partial), what="the recording")
        # The file shows the first chunks (some 100 updates); the run is let go on well past
        # them, so that the kill comes with more updates sent than the file showed.
        time.sleep(0.5)
        servers = _children([process.pid])
        below = servers + _children(servers)  # the fork server and the recording process
        assert len(below) >= 2
        process.send_signal(signal.SIGKILL)
        process.communicate(timeout=30)
        _wait_for(lambda: not set(below) & set(_parents()), what="the recording process to end")
    finally:
        if process.poll() is None:
            process.kill()
    assert not out.exists() and partial.exists()
    info = read_info(partial)
    assert info.complete  # summary and index: the recording process closed it
    assert "outcome" not in _metadata(partial) and "scenario" in _metadata(partial)
    # Every update that reached the recording process is in the file whole, all its topics.
    counts = {}
    for topic, _, _ in _messages(partial):
        counts[topic] = counts.get(topic, 0) + 1
    assert counts["/scan"] > 100
    assert counts["/scan"] == counts["/tf"] == counts["/apf/state"] == counts["/wheels"]
    assert len(salvage(partial).messages) == sum(counts.values())


@PROC
@pytest.mark.parametrize(("signum", "code", "group"), [
    (signal.SIGINT, 130, True), (signal.SIGTERM, 143, True), (signal.SIGTERM, 143, False)])
def test_a_signal_ends_the_run_and_its_recording_whole(tmp_path, signum, code, group):
    """Ctrl-C in a terminal reaches the whole process group; the recording process waits for
    the run's end."""
    out = tmp_path / "run.mcap"
    process = _start(tmp_path, out)
    try:
        _wait_for(lambda: _recording_started(tmp_path / "run.mcap.partial"),
                  what="the recording")
        if group:
            os.killpg(process.pid, signum)
        else:
            process.send_signal(signum)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == code, err
    assert "Traceback" not in err
    assert out.exists() and not (tmp_path / "run.mcap.partial").exists()
    outcome = _metadata(out)["outcome"]
    assert json.loads(outcome["status"]) == "interrupted"
    updates = json.loads(outcome["iterations"])
    assert sum(topic == "/scan" for topic, _, _ in _messages(out)) == updates


@PROC
def test_a_recording_process_that_dies_fails_the_recording_not_the_run(tmp_path):
    out = tmp_path / "run.mcap"
    world = tmp_path / "far.xml"
    world.write_text(FAR)
    process = subprocess.Popen(
        [sys.executable, "-m", "apf_mj", "run", "--world", str(world), "--time-limit", "300",
         "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=ENV)
    try:
        _wait_for(lambda: _recording_started(tmp_path / "run.mcap.partial"),
                  what="the recording")
        # The run's children: the fork server; its child: the recording process.
        recording = _children(_children([process.pid]))
        assert recording
        for pid in recording:
            os.kill(pid, signal.SIGKILL)
        out_text, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 3
    assert out_text.startswith("timeout:")  # the run went on to its end
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "recording process ended" in lines[0], err
    assert "run.mcap.partial" in lines[0] and not out.exists()
    assert len(salvage(tmp_path / "run.mcap.partial").messages) > 0


CRASH = '''
import sys
from pathlib import Path
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import controller_for
from apf_mj.record.observers import run_observers
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run

class Boom:
    def on_start(self, *args): pass
    def on_step(self, info):
        if info.iteration == 300:
            raise RuntimeError("boom")
    def on_end(self, outcome): pass

if __name__ == "__main__":
    scenario = load_scenario(builtin_worlds()["clutter"], default_robot())
    opened = run_observers(Path(sys.argv[1]), background=True)
    run(scenario, controller_for(scenario.robot, "modified"), RunConfig(time_limit=20),
        [*opened.observers, Boom()])
'''


def test_a_run_that_fails_leaves_its_recording_finished_and_no_process_waiting(tmp_path):
    script = tmp_path / "crash.py"
    script.write_text(CRASH)
    out = tmp_path / "run.mcap"
    result = subprocess.run([sys.executable, str(script), str(out)], capture_output=True,
                            text=True, env=ENV, timeout=120)
    assert result.returncode == 1 and "RuntimeError: boom" in result.stderr
    partial = tmp_path / "run.mcap.partial"
    assert not out.exists() and partial.exists()
    assert read_info(partial).complete
    scans = sum(topic == "/scan" for topic, _, _ in _messages(partial))
    assert 275 <= scans <= 301  # every batch sent before the error


class _NoProcesses:
    """A start method that cannot start a process (a user at the limit of processes)."""

    Pipe = staticmethod(__import__("multiprocessing").Pipe)

    class Process:
        def __init__(self, target, args, name):
            self.pid = None

        def start(self):
            raise OSError(11, "Resource temporarily unavailable")


def test_without_a_recording_process_the_run_records_in_its_own(tmp_path, monkeypatch):
    from apf_mj.record import background
    from apf_mj.record.writer import McapRecording

    monkeypatch.setattr(background, "_context", _NoProcesses)
    path = tmp_path / "run.mcap"
    opened = run_observers(path, background=True)
    assert any(isinstance(o, McapRecording) for o in opened.observers)
    scenario = load_scenario(builtin_worlds()["gnron"], robot_path("diffbot"))
    outcome = run(scenario, controller_for(scenario.robot, "modified"), RunConfig(time_limit=2),
                  opened.observers)
    assert opened.failure is None and read_info(path).complete
    assert sum(topic == "/scan" for topic, _, _ in _messages(path)) == outcome.iterations


@PROC
def test_no_one_takes_over_a_file_its_recording_process_still_writes(tmp_path):
    out = tmp_path / "run.mcap"
    partial = tmp_path / "run.mcap.partial"
    world = tmp_path / "far.xml"
    world.write_text(FAR)
    # No pipes to the run: the recording process would hold them open while it is stopped.
    process = subprocess.Popen(
        [sys.executable, "-m", "apf_mj", "run", "--world", str(world), "--time-limit", "3000",
         "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    recording: list[int] = []
    try:
        _wait_for(lambda: _recording_started(partial), what="the recording")
        recording = _children(_children([process.pid]))
        assert recording
        for pid in recording:  # a recording process that lags behind its run
            os.kill(pid, signal.SIGSTOP)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
        again = subprocess.run(
            [sys.executable, "-m", "apf_mj", "run", "--world", "empty", "--time-limit", "1",
             "--out", str(out), "--force"], capture_output=True, text=True, env=ENV, timeout=120)
        assert again.returncode == 2, again.stderr
        assert "another process is writing it now" in again.stderr
    finally:
        for pid in recording:
            os.kill(pid, signal.SIGCONT)
        if process.poll() is None:
            process.kill()
    _wait_for(lambda: not set(recording) & set(_parents()), what="the recording process to end")
    assert not out.exists() and read_info(partial).complete


def test_recording_processes_end_on_their_own_once_their_files_are_whole(tmp_path):
    import multiprocessing

    scenario = load_scenario(builtin_worlds()["gnron"], robot_path("diffbot"))
    recordings = []
    for k in range(3):
        path = tmp_path / f"run{k}.mcap"
        recording = BackgroundRecording(path)
        outcome = run(scenario, controller_for(scenario.robot, "modified"),
                      RunConfig(time_limit=0.5), [recording])
        # In place and whole as soon as the run returns, its process not waited for.
        assert recording.failure is None and read_info(path).complete
        assert sum(topic == "/scan" for topic, _, _ in _messages(path)) == outcome.iterations
        recordings.append(recording)
    for recording in recordings:
        recording._process.join(10)
        assert recording._process.exitcode == 0
    assert not [p for p in multiprocessing.active_children() if p.name == "apf-mj recording"]
