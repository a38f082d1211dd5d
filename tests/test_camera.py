"""MuJoCo's rendered frames in the recording: /camera/NAME as JPEG, offscreen, headless."""

from __future__ import annotations

import math

import foxglove
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from apf_mj.cli.main import main
from apf_mj.errors import InputError
from apf_mj.model.resources import builtin_worlds, robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import controller_for
from apf_mj.record.camera import CameraOptions, CameraRecorder, Cameras, make_camera
from apf_mj.record.publisher import Publisher
from apf_mj.record.writer import McapRecording
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(builtin_worlds()["clutter"], robot_path("jackal"))


@pytest.fixture(scope="module")
def gl(scenario):
    pytest.importorskip("PIL", reason="Pillow (the render extra) is not installed")
    try:
        cameras = Cameras(scenario, CameraOptions(("top",), width=64, height=48))
    except InputError as exc:
        pytest.skip(f"no offscreen OpenGL here: {exc}")
    cameras.close()


@pytest.mark.parametrize("options, message", [
    (dict(names=()), "at least one camera"),
    (dict(rate=0.0), "rate must be > 0"),
    (dict(width=8), "16 to 4096"),
    (dict(quality=100), "1 to 95"),
])
def test_bad_options_are_refused(options, message):
    with pytest.raises(InputError, match=message):
        CameraOptions(**options)


def test_an_unknown_camera_lists_the_cameras_there_are(scenario):
    robot = scenario.robot
    with pytest.raises(InputError, match="no such camera; there are chase, top"):
        make_camera(scenario.model, "nowhere", robot.body, robot.prefix)


def test_a_camera_of_the_world_is_found_by_name(tmp_path):
    world = tmp_path / "w.xml"
    world.write_text("""<mujoco><worldbody>
      <geom name="floor" type="plane" size="5 5 0.1"/>
      <camera name="overhead" pos="0 0 5"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>
    </worldbody></mujoco>""")
    scene = load_scenario(world, robot_path("diffbot"))
    camera = make_camera(scene.model, "overhead", scene.robot.body, scene.robot.prefix)
    assert camera.fixedcamid == scene.model.camera("overhead").id


def test_frames_are_recorded_as_jpeg_at_their_rate(gl, scenario, tmp_path):
    path = tmp_path / "cam.mcap"
    controller = controller_for(scenario.robot, "modified")
    context = foxglove.Context()
    cameras = Cameras(scenario, CameraOptions(("chase", "top"), rate=5.0, width=160,
                                              height=120))
    run(scenario, controller, RunConfig(time_limit=1.0),
        [Publisher(context), McapRecording(path, context), CameraRecorder(cameras, context)])
    frames: dict[str, list] = {}
    with path.open("rb") as f:
        for _, channel, message, image in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                    topics=["/camera/chase", "/camera/top"]):
            frames.setdefault(channel.topic, []).append((message.log_time, image))
    assert set(frames) == {"/camera/chase", "/camera/top"}
    for topic, items in frames.items():
        times = [t for t, _ in items]
        assert times == [round(i * 0.2 * 1e9) for i in range(len(items))], topic
        assert len(items) == math.floor(1.0 / 0.2 + 1e-9) + 1
        for _, image in items:
            assert image.format == "jpeg" and image.data[:2] == b"\xff\xd8"
            assert image.frame_id == topic.removeprefix("/camera/")
    assert cameras.frames == 12 and cameras.seconds > 0


def test_the_chase_camera_sees_the_robot_from_behind(gl, scenario):
    from io import BytesIO

    from PIL import Image

    cameras = Cameras(scenario, CameraOptions(("chase", "top"), width=160, height=120))
    data = scenario.make_data()
    try:
        pictures = {name: np.asarray(Image.open(BytesIO(jpeg)))
                    for name, jpeg in cameras.jpegs(data).items()}
    finally:
        cameras.close()
    for picture in pictures.values():
        assert picture.shape == (120, 160, 3) and picture.std() > 5  # not a blank frame


def test_the_cameras_show_the_diffbots_body(gl):
    # Its chassis (light grey) is drawn, not only its wheels and casters: over the blue floor,
    # the pixels of a light, colourless grey are the chassis's.
    from io import BytesIO

    from PIL import Image

    diffbot = load_scenario(builtin_worlds()["empty"], robot_path("diffbot"))
    cameras = Cameras(diffbot, CameraOptions(("chase", "top"), width=160, height=120))
    try:
        jpegs = cameras.jpegs(diffbot.make_data())
    finally:
        cameras.close()
    for name, jpeg in jpegs.items():
        picture = np.asarray(Image.open(BytesIO(jpeg))).astype(int)
        grey = (np.ptp(picture, axis=2) < 30) & (picture.mean(axis=2) > 150)
        assert grey.sum() > 15, name  # 28 from the top, 97 from behind; none without it


def test_camera_needs_a_recording_or_the_live_view(capsys):
    assert main(["run", "--world", "empty", "--camera", "top", "--no-record"]) == 2
    assert "--camera goes with a recording or --live" in capsys.readouterr().err


def test_an_unknown_camera_fails_before_any_file_is_written(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    assert main(["run", "--world", "empty", "--camera", "nowhere", "--out", str(out)]) == 2
    assert "--camera: camera 'nowhere': no such camera" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_video_alone_writes_the_chase_camera_at_its_rate(gl, tmp_path, capsys):
    av = pytest.importorskip("av", reason="PyAV (the render extra) is not installed")
    video = tmp_path / "run.mp4"
    code = main(["run", "--world", "clutter", "--robot", "jackal", "--no-record", "--video",
                 str(video), "--camera-rate", "5", "--time-limit", "2"])
    assert code == 1  # a timeout: the run is cut short
    assert f"video {video}: 11 frames" in capsys.readouterr().err
    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        frames = list(container.decode(stream))
        assert (stream.width, stream.height) == (640, 480)
        assert stream.average_rate == 5
    assert len(frames) == 11  # t = 0, 0.2, ..., 2.0 s
    assert np.asarray(frames[-1].to_ndarray(format="rgb24")).std() > 5


def test_a_video_of_another_camera_needs_no_recording(gl, tmp_path, capsys):
    pytest.importorskip("av", reason="PyAV (the render extra) is not installed")
    video = tmp_path / "run.mp4"
    code = main(["run", "--world", "empty", "--camera", "top", "--video", str(video),
                 "--no-record", "--camera-rate", "5", "--time-limit", "0.2"])
    err = capsys.readouterr().err
    assert code == 1 and f"video {video}: 2 frames" in err  # t = 0 and 0.2 s, a timeout
    assert [p.name for p in tmp_path.iterdir()] == ["run.mp4"]  # and no recording


def test_an_existing_video_is_kept_unless_forced(tmp_path, capsys):
    video = tmp_path / "run.mp4"
    video.write_bytes(b"mine")
    assert main(["run", "--world", "empty", "--no-record", "--video", str(video)]) == 2
    assert "--video" in capsys.readouterr().err and video.read_bytes() == b"mine"


def _refused(tmp_path, capsys, video, *more):
    code = main(["run", "--world", "empty", "--no-record", "--video", str(video),
                 "--time-limit", "0.5", *more])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    return err


def test_a_video_obeys_the_output_rules(tmp_path, capsys):
    # As the recording does: never through a link, onto a pipe or a folder, into a missing
    # folder, over an input, or onto the recording itself; and nothing is left behind.
    import os

    world = tmp_path / "mine.xml"
    world.write_text(builtin_worlds()["empty"].read_text())
    (tmp_path / "link.mp4").symlink_to(tmp_path / "target.mp4")
    os.mkfifo(tmp_path / "pipe.mp4")
    (tmp_path / "folder.mp4").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    assert "symbolic link" in _refused(tmp_path, capsys, tmp_path / "link.mp4", "--force")
    assert "named pipe" in _refused(tmp_path, capsys, tmp_path / "pipe.mp4", "--force")
    assert "is a folder" in _refused(tmp_path, capsys, tmp_path / "folder.mp4", "--force")
    assert "does not exist" in _refused(tmp_path, capsys, tmp_path / "no" / "x.mp4")
    assert "no video container" in _refused(tmp_path, capsys, world, "--force")
    same = tmp_path / "run.mp4"
    code = main(["run", "--world", "empty", "--video", str(same), "--out", str(same),
                 "--time-limit", "0.5"])
    assert code == 2 and "also the recording" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert not (tmp_path / "target.mp4").exists() and world.read_text().startswith("<")


def test_a_video_is_written_under_a_partial_name_and_locked(tmp_path):
    pytest.importorskip("av", reason="PyAV (the render extra) is not installed")
    from apf_mj.outputs import OutputBusy, SameAsInput
    from apf_mj.record.video import VideoFile

    target = tmp_path / "run.mp4"
    video = VideoFile(target, "chase", 10.0, 64, 48)
    assert not target.exists() and (tmp_path / "run.mp4.partial").exists()
    with pytest.raises(OutputBusy, match="another process is writing it"):
        VideoFile(target, "chase", 10.0, 64, 48, overwrite=True)
    video.write(np.zeros((48, 64, 3), dtype=np.uint8))
    assert video.close() == target and target.exists()
    assert not (tmp_path / "run.mp4.partial").exists()
    with pytest.raises(SameAsInput):
        VideoFile(target, "chase", 10.0, 64, 48, overwrite=True, inputs=(target,))


@pytest.mark.parametrize("suffix", [".webm", ".mkv", ".mov", ".avi", ".m4v"])
def test_every_container_a_video_suffix_names_is_written(tmp_path, suffix):
    # Before: .webm, listed among the containers, was always refused: "'webm' format does
    # not support 'libx264' codec". WebM takes VP9 (or VP8), which is what it gets.
    av = pytest.importorskip("av", reason="PyAV (the render extra) is not installed")
    from apf_mj.record.video import VideoFile

    target = tmp_path / f"run{suffix}"
    video = VideoFile(target, "chase", 10.0, 64, 48)
    for k in range(5):
        video.write(np.full((48, 64, 3), 40 * k, dtype=np.uint8))
    assert video.close() == target
    with av.open(str(target)) as container:
        stream = container.streams.video[0]
        assert len(list(container.decode(stream))) == 5
        assert (stream.width, stream.height) == (64, 48)
    if suffix == ".webm":
        assert video.codec in ("libvpx-vp9", "libvpx")


def test_a_webm_video_without_its_encoders_is_refused_before_any_file(tmp_path, monkeypatch):
    av = pytest.importorskip("av", reason="PyAV (the render extra) is not installed")
    from apf_mj.record.video import VideoFile

    monkeypatch.setattr(av, "codecs_available", {"libx264", "mpeg4"})
    with pytest.raises(InputError, match=r"run.webm: WebM takes VP9 or VP8, and this FFmpeg "
                                         r"build encodes neither; use .mp4 or .mkv"):
        VideoFile(tmp_path / "run.webm", "chase", 10.0, 64, 48)
    assert list(tmp_path.iterdir()) == []


def test_a_video_that_cannot_be_written_is_removed_and_said_so(tmp_path):
    pytest.importorskip("av", reason="PyAV (the render extra) is not installed")
    import errno

    from apf_mj.outputs import OutputError
    from apf_mj.record.video import VideoFile

    video = VideoFile(tmp_path / "run.mp4", "chase", 10.0, 64, 48)

    class Full:
        """The container on a full disk: every packet's write fails."""

        def __init__(self, real):
            self.real = real

        def mux(self, packet):
            raise OSError(errno.ENOSPC, "No space left on device")

        def close(self):
            self.real.close()

    video._container = Full(video._container)
    with pytest.raises(OutputError, match="the disk is full.*removed"):
        for k in range(100):  # the encoder hands packets on after some frames, or at the end
            video.write(np.full((48, 64, 3), k, dtype=np.uint8))
        video.close()
    assert list(tmp_path.iterdir()) == []
    assert video.close() is None  # closed already; safe to call again


def test_the_overview_frames_the_whole_world_from_above(tmp_path):
    import mujoco

    from apf_mj.record.camera import follows_robot, overview_camera

    world = tmp_path / "w.xml"
    world.write_text("""<mujoco><worldbody>
      <geom name="floor" type="plane" size="50 50 0.1"/>
      <geom name="far" type="box" size="0.5 0.5 0.5" pos="6 1 0.5"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="-2 -3 0"/>
    </worldbody></mujoco>""")
    scene = load_scenario(world, robot_path("diffbot"))
    camera = overview_camera(scene.model, [scene.goal], aspect=2.0)
    assert camera.type == mujoco.mjtCamera.mjCAMERA_FREE and camera.elevation == -90
    # The box (x to 6.5 m, y to 1.5 m) and the goal (-2, -3) bound it; the 50 m floor does not.
    assert camera.lookat[0] == pytest.approx((-2.0 + 6.5) / 2, abs=0.01)
    assert camera.lookat[1] == pytest.approx((-3.0 + 1.5) / 2, abs=0.01)
    slope = math.tan(math.radians(scene.model.vis.global_.fovy) / 2)
    seen = (camera.distance - 1.0) * slope  # half the picture's height, at the box's top
    assert seen * 2.0 >= 8.5 / 2 and seen >= 4.5 / 2
    assert seen * 2.0 < 8.5 / 2 * 1.2  # no wider than the world and its margin
    robot = scene.robot
    assert follows_robot(scene.model, "chase", robot.prefix)
    assert follows_robot(scene.model, "top", robot.prefix)
    assert not follows_robot(scene.model, "overview", robot.prefix)


def test_the_overview_frames_where_the_movers_go(tmp_path):
    from apf_mj.record.camera import overview_camera, overview_points

    world = tmp_path / "w.xml"
    world.write_text("""<mujoco><worldbody>
      <geom name="floor" type="plane" size="50 50 0.1"/>
      <geom name="wall" type="box" size="0.5 0.5 0.5" pos="2 0 0.5"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>
      <body name="cart" mocap="true" pos="1 3 0.4">
        <geom type="box" size="0.3 0.2 0.4"/>
      </body>
    </worldbody>
    <custom>
      <text name="apf_mj:mover:cart" data="motion=path speeds=1 mode=loop points=1,3;12,3"/>
    </custom></mujoco>""")
    scene = load_scenario(world, robot_path("diffbot"))
    points = overview_points(scene)
    assert [tuple(map(float, p)) for p in points[1:]] == [(1.0, 3.0), (12.0, 3.0)]
    camera = overview_camera(scene.model, points, aspect=1.0)
    # The cart's far end (12, 3) widens the box from x at most 3 m to 12 m.
    assert camera.lookat[0] == pytest.approx((-0.2 + 12.0) / 2, abs=0.3)
    slope = math.tan(math.radians(scene.model.vis.global_.fovy) / 2)
    assert (camera.distance - 1.0) * slope >= (12.0 - 0.0) / 2


def test_the_chase_camera_looks_along_its_robots_heading_in_the_data(gl, scenario):
    cameras = Cameras(scenario, CameraOptions(("chase",), width=64, height=48))
    data = scenario.make_data()
    try:
        adr = scenario.robot.qpos_adr
        data.qpos[adr + 3:adr + 7] = [math.cos(0.3), 0.0, 0.0, math.sin(0.3)]  # yaw 0.6 rad
        cameras.pictures(data)
        assert cameras._cameras["chase"].azimuth == pytest.approx(math.degrees(0.6))
    finally:
        cameras.close()
