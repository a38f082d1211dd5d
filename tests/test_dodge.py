"""Getting out of a mover's way: the threat, and the twist that keeps clear."""

from __future__ import annotations

import numpy as np

from apf_mj.nav.dodge import dodge_twist, threat

HERE, NORTH = np.zeros(2), 0.5 * np.pi


def _crossing(speed=1.0):
    """A 0.5 m cylinder 2 m to the robot's right, walking across its place (+x)."""
    return np.array([[-2.0, 0.0]]), np.array([[speed, 0.0]]), np.array([0.5])


NOTHING = np.zeros((0, 2))


def _dodge(centres, velocities, radii, known=NOTHING):
    return dodge_twist(HERE, NORTH, np.array([0.0, 6.0]), 0.0, centres, velocities, radii,
                       known, 0.2, 0.6, 2.5, 0.6, 2.0)


def test_a_mover_on_its_way_here_is_a_threat_and_one_walking_off_or_slow_is_not():
    centres, velocities, radii = _crossing()
    assert threat(HERE, centres, velocities, radii, 0.2, 2.0, 0.3)
    assert not threat(HERE, centres, -velocities, radii, 0.2, 2.0, 0.3)
    assert not threat(HERE, centres, 0.1 * velocities, radii, 0.2, 2.0, 0.3)
    assert not threat(HERE, centres, velocities, radii, 0.2, 0.0, 0.3)  # off


def test_the_robot_drives_out_of_a_crossing_along_its_heading():
    v, omega = _dodge(*_crossing())
    # Facing across the mover's way, it leaves it straight ahead or behind.
    assert abs(v) >= 0.3


def test_walled_in_it_stands_rather_than_drive_into_a_wall():
    ring = np.array([[0.3 * np.cos(a), 0.3 * np.sin(a)]
                     for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)])
    assert _dodge(*_crossing(), known=ring) == (0.0, 0.0)
