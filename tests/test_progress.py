import pytest

from apf_mj.errors import ParameterError
from apf_mj.nav.progress import ProgressMonitor


def test_steady_progress_is_never_stuck():
    monitor = ProgressMonitor(window=5.0, min_progress=0.1)
    assert not any(monitor.update(t * 0.1, 10.0 - 0.05 * t) for t in range(1000))


def test_no_progress_for_a_window_is_stuck():
    monitor = ProgressMonitor(window=5.0, min_progress=0.1)
    flags = [monitor.update(t * 0.1, 3.0) for t in range(100)]
    assert flags.index(True) == 51  # first update more than 5 s after the last progress


def test_wandering_back_and_forth_is_stuck():
    monitor = ProgressMonitor(window=5.0, min_progress=0.1)
    flags = [monitor.update(t * 0.1, 3.0 + 0.5 * (-1) ** t) for t in range(100)]
    assert any(flags)


def test_progress_resets_the_window():
    monitor = ProgressMonitor(window=5.0, min_progress=0.1)
    for t in range(45):
        assert not monitor.update(t * 0.1, 3.0)
    assert not monitor.update(4.5, 2.5)
    assert not monitor.update(9.0, 2.5)
    assert monitor.update(9.6, 2.5)


def test_bad_settings():
    with pytest.raises(ParameterError, match="window"):
        ProgressMonitor(window=0.0, min_progress=0.1)


def test_motion_monitor_fires_only_when_staying_put():
    from apf_mj.nav.progress import MotionMonitor

    moving = MotionMonitor(window=5.0, min_motion=1.0)
    assert not any(moving.update(t * 0.1, 0.05 * t, 0.0) for t in range(500))
    still = MotionMonitor(window=5.0, min_motion=1.0)
    flags = [still.update(t * 0.1, 0.3 * (-1) ** t, 0.0) for t in range(100)]
    assert flags.index(True) == 51


def test_stuck_detector_reasons():
    from apf_mj.nav.progress import StuckDetector

    def first(values):
        detector = StuckDetector(window=5.0, min_progress=0.3, min_force=0.02, max_reversals=8)
        for i, (distance, force, yaw_rate) in enumerate(values):
            reason = detector.update(i * 0.02, distance, force, yaw_rate)
            if reason:
                return reason, i * 0.02
        return None, None

    steady = [(10 - 0.012 * i, 1.0, 0.0) for i in range(600)]
    assert first(steady) == (None, None)
    assert first([(5.0, 1.0, 0.0)] * 600)[0] == "no progress"
    reason, when = first([(10 - 0.012 * i, 0.001, 0.0) for i in range(600)])
    assert reason == "balanced forces" and when == pytest.approx(1.0)
    swinging = [(10 - 0.012 * i, 1.0, 1.0 if (i // 10) % 2 else -1.0) for i in range(600)]
    reason, when = first(swinging)
    assert reason == "oscillation" and when < 5.0
    # Small yaw-rate wobbles are not reversals.
    wobble = [(10 - 0.012 * i, 1.0, 0.05 if i % 2 else -0.05) for i in range(600)]
    assert first(wobble) == (None, None)


def test_stuck_detector_reset_restarts_the_window():
    from apf_mj.nav.progress import StuckDetector

    detector = StuckDetector(window=5.0)
    for i in range(200):
        assert detector.update(i * 0.02, 5.0, 1.0, 0.0) is None
    detector.reset(4.0)
    assert detector.update(4.02, 5.0, 1.0, 0.0) is None
    assert detector.update(8.9, 5.0, 1.0, 0.0) is None
    assert detector.update(9.1, 5.0, 1.0, 0.0) == "no progress"


def test_a_monitor_keeps_its_memory_in_its_state():
    from apf_mj.nav.progress import MotionMonitor

    progress = ProgressMonitor(window=5.0, min_progress=0.1)
    progress.update(1.0, 3.0)
    assert progress.state.tolist() == [3.0, 1.0]  # the best distance, and since when
    progress.update(2.0, 2.95)  # less than min_progress better: not progress
    assert progress.state.tolist() == [3.0, 1.0]
    motion = MotionMonitor(window=5.0, min_motion=0.5)
    motion.update(1.0, 0.0, 0.0)
    motion.update(2.0, 0.3, 0.4)  # 0.5 m from the anchor: a new anchor
    assert motion.state.tolist() == [1.0, 0.3, 0.4, 2.0]
