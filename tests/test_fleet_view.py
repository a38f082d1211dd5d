"""Watching a world of several robots: cameras, video and viewer, one robot followed."""

from __future__ import annotations

import functools
import json
from contextlib import contextmanager

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from apf_mj.cli import common
from apf_mj.cli.main import main
from apf_mj.errors import InputError
from apf_mj.model import fleet_scenes
from apf_mj.model.fleet import load_fleet
from apf_mj.model.resources import default_robot
from apf_mj.record import camera as camera_module
from apf_mj.record import viewer
from apf_mj.sim.fleet import SharedObserver
from apf_mj.sim.loop import StepInfo

SHORT = ["--time-limit", "0.3", "--camera-rate", "10"]
"""Four frames a camera: t = 0, 0.1, 0.2 and 0.3 s."""


@pytest.fixture
def corridor(tmp_path):
    """Two robots at the two ends of a corridor, in a folder of its own."""
    folder = tmp_path / "run"
    folder.mkdir()
    path = folder / "corridor.xml"
    path.write_text(fleet_scenes.corridor(0))
    return path


@pytest.fixture
def tiny(monkeypatch):
    """Cameras of 64 x 48 px, cheap on a software renderer; skipped without offscreen GL."""
    pytest.importorskip("PIL", reason="Pillow (the render extra) is not installed")
    pytest.importorskip("av", reason="PyAV (the render extra) is not installed")
    monkeypatch.setattr(camera_module, "CameraOptions",
                        functools.partial(camera_module.CameraOptions, width=64, height=48))
    try:
        camera_module.OffscreenRenderer(mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody/></mujoco>"), 64, 48).close()
    except InputError as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")


class Probe:
    """An observer that notes what it is told."""

    def __init__(self):
        self.started, self.steps, self.ended = [], [], []

    def on_start(self, scenario, controller, config):
        self.started.append(scenario)

    def on_step(self, info):
        self.steps.append((info.time, info.position[0], info.data))

    def on_end(self, outcome):
        self.ended.append(outcome)


def _info(time, x, data):
    return StepInfo(0, time, np.array([x, 0.0]), 0.0, 1.0, 1.0, None, None, (0.0, 0.0),
                    data, np.zeros(2))


def test_the_shared_observers_see_the_followed_robot_to_the_end_of_the_run():
    probe = Probe()
    shared = SharedObserver([probe], 3, follow=1)
    seats = [shared.seat(i) for i in range(3)]
    for i, seat in enumerate(seats):
        seat.on_start(f"scenario {i}", None, None)
    assert probe.started == ["scenario 1"]
    for t in (0.0, 0.1):
        for i, seat in enumerate(seats):  # robot 0 comes first: not the one followed
            seat.on_step(_info(t, float(i), f"data {t}"))
    assert probe.steps == [(0.0, 1.0, "data 0.0"), (0.1, 1.0, "data 0.1")]
    seats[1].on_end("outcome 1")
    for i in (0, 2):  # the followed robot has ended: its last update, at the new times
        seats[i].on_step(_info(0.2, float(i), "data 0.2"))
    assert probe.steps[-1] == (0.2, 1.0, "data 0.2") and len(probe.steps) == 3
    seats[0].on_end("outcome 0")
    assert probe.ended == []
    seats[2].on_end("outcome 2")
    assert probe.ended == ["outcome 1"]
    with pytest.raises(ValueError):
        SharedObserver([probe], 2, follow=2)


def _one_line(capsys, code, *needles):
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


def test_an_unknown_robot_to_follow_is_one_line_naming_the_robots_there(corridor, capsys):
    code = main(["run", "--world", str(corridor), "--follow", "r9", "--camera", "chase"])
    _one_line(capsys, code, "--follow r9: no such robot", "there are r1, r2")
    assert [p.name for p in corridor.parent.iterdir()] == ["corridor.xml"]


def test_follow_needs_a_world_of_several_robots_and_something_that_follows(corridor, capsys):
    code = main(["run", "--world", "empty", "--follow", "r1", "--video", "x.mp4"])
    _one_line(capsys, code, "--follow: chooses one robot of a world of several")
    code = main(["run", "--world", str(corridor), "--follow", "r2", "--no-record"])
    _one_line(capsys, code, "--follow: chooses the robot that --camera")


@pytest.mark.parametrize("option", [["--start", "0,0,0"], ["--goal", "1,1"]])
def test_a_start_or_goal_is_still_refused_for_several_robots(corridor, capsys, option):
    code = main(["run", "--world", str(corridor), *option, "--camera", "chase"])
    _one_line(capsys, code, f"{option[0]}: not for a world of several robots")
    assert [p.name for p in corridor.parent.iterdir()] == ["corridor.xml"]


def _frames(path):
    import av

    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
        return frames, (stream.width, stream.height, stream.average_rate)


def test_a_fleet_video_films_the_whole_world(tiny, corridor, capsys):
    video = corridor.parent / "fleet.mp4"
    code = main(["run", "--world", str(corridor), "--no-record", "--video", str(video),
                 *SHORT])
    err = capsys.readouterr().err
    assert code == 1  # a timeout for both
    assert f"video {video}: 4 frames" in err
    frames, shape = _frames(video)
    assert len(frames) == 4 and shape == (64, 48, 10)
    assert frames[-1].std() > 5  # not a blank frame
    assert sorted(p.name for p in corridor.parent.iterdir()) == ["corridor.xml", "fleet.mp4"]


def test_a_camera_follows_the_robot_named_and_is_recorded_under_its_name(tiny, corridor,
                                                                        monkeypatch, capsys):
    made = []

    class Kept(camera_module.Cameras):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(camera_module, "Cameras", Kept)
    out = corridor.parent / "fleet.mcap"
    code = main(["run", "--world", str(corridor), "--out", str(out), "--follow", "r2",
                 "--camera", "chase", "--camera", "overview", *SHORT])
    assert code == 1, capsys.readouterr().err
    fleet = load_fleet(corridor, default_robot())
    (cameras,) = made
    assert cameras._cameras["chase"].trackbodyid == fleet.robots[1].body
    images: dict[str, list] = {}
    with out.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        for _, channel, message, image in reader.iter_decoded_messages(
                topics=["/r2/camera/chase", "/camera/overview"]):
            images.setdefault(channel.topic, []).append((message.log_time, image))
    assert set(images) == {"/r2/camera/chase", "/camera/overview"}
    for topic, items in images.items():
        assert [t for t, _ in items] == [round(k * 0.1 * 1e9) for k in range(4)], topic
        assert all(i.format == "jpeg" and i.data[:2] == b"\xff\xd8" for _, i in items)
    assert {i.frame_id for _, i in images["/r2/camera/chase"]} == {"r2/chase"}
    assert {i.frame_id for _, i in images["/camera/overview"]} == {"overview"}
    assert metadata["fleet"]["follow"] == "r2"


def test_a_fleet_video_cut_short_by_ctrl_c_is_whole(tiny, corridor, monkeypatch, capsys):
    @contextmanager
    def interrupted_after(polls):
        asked = []

        def stop():
            asked.append(1)
            return "SIGINT" if len(asked) > polls else None

        yield stop

    # The twelfth update (t = 0.22 s) is the last: frames at 0, 0.1 and 0.2 s.
    monkeypatch.setattr(common, "signals_end_the_run", lambda: interrupted_after(11))
    video = corridor.parent / "cut.mp4"
    code = main(["run", "--world", str(corridor), "--no-record", "--video", str(video),
                 "--follow", "r1", "--time-limit", "5", "--json"])
    record = json.loads(capsys.readouterr().out)
    assert code == 130
    assert {r["status"] for r in record["per_robot"].values()} == {"interrupted"}
    frames, _ = _frames(video)
    assert len(frames) == 3
    assert sorted(p.name for p in corridor.parent.iterdir()) == ["corridor.xml", "cut.mp4"]


def test_a_fleet_video_that_cannot_be_written_is_removed_and_said_so(tiny, corridor,
                                                                     monkeypatch, capsys):
    import errno

    from apf_mj.record.video import VideoFile

    def full(self, picture):
        self._fail(OSError(errno.ENOSPC, "No space left on device"))

    monkeypatch.setattr(VideoFile, "write", full)
    video = corridor.parent / "full.mp4"
    code = main(["run", "--world", str(corridor), "--no-record", "--video", str(video),
                 *SHORT])
    err = capsys.readouterr().err
    assert code == 3 and "the disk is full" in err and "removed" in err
    assert [p.name for p in corridor.parent.iterdir()] == ["corridor.xml"]


def test_a_fleet_run_that_fails_leaves_no_video_or_recording(tiny, corridor, monkeypatch):
    def broken(self, data):
        raise RuntimeError("the renderer broke")

    monkeypatch.setattr(camera_module.Cameras, "pictures", broken)
    with pytest.raises(RuntimeError, match="renderer broke"):
        main(["run", "--world", str(corridor), "--out", str(corridor.parent / "r.mcap"),
              "--camera", "top", "--video", str(corridor.parent / "v.mp4"), *SHORT])
    assert [p.name for p in corridor.parent.iterdir()] == ["corridor.xml"]


class FakeViewer:
    """What the run needs of mujoco.viewer.Handle, and a log of what it was shown."""

    opened: list[FakeViewer] = []

    def __init__(self, model, data):
        self.model, self.data = model, data
        self.cam = mujoco.MjvCamera()
        self.user_scn = mujoco.MjvScene(model, maxgeom=50)
        self.synced, self.closed = [], False
        FakeViewer.opened.append(self)

    @contextmanager
    def lock(self):
        yield

    def is_running(self):
        return True

    def sync(self):
        self.synced.append(self.data.time)

    def close(self):
        self.closed = True


def test_the_viewer_shows_the_world_tracking_the_followed_robot(corridor, monkeypatch,
                                                                capsys):
    FakeViewer.opened.clear()
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(viewer, "_launch_passive", FakeViewer)
    code = main(["run", "--world", str(corridor), "--viewer", "--follow", "r2", "--no-record",
                 "--time-limit", "0.3", "--json"])
    record = json.loads(capsys.readouterr().out)
    assert code == 1
    fleet = load_fleet(corridor, default_robot())
    (window,) = FakeViewer.opened
    assert window.cam.type == mujoco.mjtCamera.mjCAMERA_TRACKING
    assert window.cam.trackbodyid == fleet.robots[1].body
    assert len(window.synced) == record["per_robot"]["r2"]["iterations"] and window.closed
    assert np.all(np.diff(window.synced) > 0)  # each update time once
    np.testing.assert_allclose(window.user_scn.geoms[0].pos[:2], fleet.members[1].entry.goal)


def test_the_viewer_of_several_robots_without_a_display_is_refused(corridor, monkeypatch,
                                                                   capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(viewer.sys, "platform", "linux")
    code = main(["run", "--world", str(corridor), "--viewer",
                 "--out", str(corridor.parent / "r.mcap")])
    _one_line(capsys, code, "--viewer needs a display")
    assert [p.name for p in corridor.parent.iterdir()] == ["corridor.xml"]
