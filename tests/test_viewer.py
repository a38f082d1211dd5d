"""apf-mj run --viewer: MuJoCo's passive viewer wired to the run, tested without a display."""

from __future__ import annotations

import json
import time
from contextlib import contextmanager

import mujoco
import numpy as np

from apf_mj.cli.main import main
from apf_mj.record import viewer


class FakeViewer:
    """What the run needs of mujoco.viewer.Handle, and a log of what it was asked."""

    opened: list[FakeViewer] = []

    def __init__(self, model, data, close_after=None):
        self.model, self.data = model, data
        self.cam = mujoco.MjvCamera()
        self.user_scn = mujoco.MjvScene(model, maxgeom=50)
        self.synced_times = []
        self.closed = False
        self.close_after = close_after
        FakeViewer.opened.append(self)

    @contextmanager
    def lock(self):
        yield

    def is_running(self):
        return self.close_after is None or len(self.synced_times) < self.close_after

    def sync(self):
        self.synced_times.append((self.data.time, time.perf_counter()))

    def close(self):
        self.closed = True


def test_without_a_display_it_is_a_one_line_error(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(viewer.sys, "platform", "linux")
    assert main(["run", "--world", "empty", "--viewer", "--no-record"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("apf-mj: error: --viewer needs a display") and err.count("\n") == 1


def test_the_viewer_shows_every_update_paced_with_goal_and_points(monkeypatch, capsys):
    FakeViewer.opened.clear()
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(viewer, "_launch_passive", FakeViewer)
    started = time.perf_counter()
    code = main(["run", "--world", "clutter", "--robot", "jackal", "--viewer", "--no-record",
                 "--time-limit", "0.5", "--json"])
    elapsed = time.perf_counter() - started
    outcome = json.loads(capsys.readouterr().out)
    assert code == 1 and outcome["status"] == "timeout"
    (window,) = FakeViewer.opened
    assert len(window.synced_times) == outcome["iterations"]
    assert window.closed
    assert window.cam.type == mujoco.mjtCamera.mjCAMERA_TRACKING
    # The run's own data is shown, and the wall clock keeps up with simulated time.
    sim = np.array([t for t, _ in window.synced_times])
    assert np.all(np.diff(sim) > 0) and elapsed >= 0.45
    scene = window.user_scn
    assert scene.ngeom >= 1
    goal = scene.geoms[0]
    np.testing.assert_allclose(goal.pos[:2], outcome["goal"], rtol=1e-6)
    np.testing.assert_allclose(goal.rgba, viewer.GOAL_RGBA)
    # The sensed points: red spheres at the obstacle points of the last update.
    assert scene.ngeom > 1
    np.testing.assert_allclose(scene.geoms[1].rgba, viewer.POINT_RGBA)


def test_closing_the_window_lets_the_run_finish(monkeypatch, capsys):
    FakeViewer.opened.clear()
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(viewer, "_launch_passive",
                        lambda model, data: FakeViewer(model, data, close_after=3))
    code = main(["run", "--world", "empty", "--viewer", "--no-record", "--time-limit", "2",
                 "--json"])
    assert code in (0, 1)
    (window,) = FakeViewer.opened
    assert len(window.synced_times) == 3 and window.closed
