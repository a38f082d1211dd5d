import pytest

from apf_mj.errors import ParameterError
from apf_mj.progress import ProgressMonitor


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
