"""Getting out of a mover's way: the threat, and the twist that keeps clear."""

from __future__ import annotations

import numpy as np

from apf_mj.nav.dodge import HEADINGS, SAMPLES, Reach, dodge_twist, fan_paths, threat, wide_dodge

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


# The diffbot's wheels: 0.05 m radius, 0.31 m apart, 20 rad/s, 40 rad/s^2; 2.5 rad/s of yaw.
REACH = Reach(0.05, 0.155, 20.0, 40.0, 2.5)


def _wide(centres, velocities, radii, known=NOTHING, spread=0.1):
    return wide_dodge(HERE, NORTH, np.array([0.0, 6.0]), (0.0, 0.0), centres, velocities,
                      radii, known, 0.2, REACH, 2.0, spread)


def test_the_wide_fan_follows_the_wheels_limits():
    v, omega, path = fan_paths(HERE, NORTH, (0.0, 0.0), REACH, 2.0)
    ahead = int(np.flatnonzero((v == 1.0) & (omega == 0.0))[0])
    # From rest at 2 m/s^2 to the wheels' 1 m/s, then on: about 0.25 + 1.5 m, all north.
    assert abs(path[ahead, -1, 1] - 1.75) < 0.15
    assert abs(path[ahead, -1, 0]) < 1e-9
    # A turn to a heading ends on it, and no motion goes faster than the wheels allow.
    steps = np.diff(path, axis=1)
    assert np.hypot(steps[..., 0], steps[..., 1]).max() <= 1.0 * 2.0 / SAMPLES + 1e-9
    side = np.flatnonzero(v == 1.0)[-1]  # full ahead, turning to the last heading
    last = steps[side, -1]
    off = np.arctan2(last[1], last[0]) - (NORTH + HEADINGS[-1])
    assert abs((off + np.pi) % (2 * np.pi) - np.pi) < 0.05


def test_a_fast_crossing_is_left_at_the_wheels_top_speed():
    # A 1.5 m/s cylinder 1.5 m to the right: the cruise speed's fan cannot leave its way.
    centres, velocities, radii = np.array([[-1.5, 0.0]]), np.array([[1.5, 0.0]]), np.array([0.5])
    v, _ = _wide(centres, velocities, radii)
    assert abs(v) > 0.6


def test_head_on_it_turns_aside_rather_than_back_away():
    # Backing off at 1 m/s from a 1.5 m/s cylinder only puts off the hit.
    v, omega = _wide(np.array([[0.0, 2.2]]), np.array([[0.0, -1.5]]), np.array([0.5]))
    assert omega != 0.0 and v != 0.0


def test_walled_in_the_wide_fan_stands_too():
    ring = np.array([[0.3 * np.cos(a), 0.3 * np.sin(a)]
                     for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)])
    assert _wide(*_crossing(), known=ring) == (0.0, 0.0)


def test_a_robot_blind_behind_never_backs_up_in_a_dodge():
    # A cylinder coming head-on: with a ring of rays the best escape backs off and turns;
    # a robot whose rays leave a blind arc behind (the Jackal's laser) goes ahead or stands.
    blind = REACH._replace(sees_behind=False)
    cases = [((0.0, 2.2), (0.0, -1.5)), ((0.0, 1.5), (0.0, -0.8)), ((0.5, 1.2), (-0.5, -1.0)),
             ((1.2, 0.8), (-1.2, 0.0))]
    backed = 0
    for centre, velocity in cases:
        movers = np.array([centre]), np.array([velocity]), np.array([0.5])
        seeing = wide_dodge(HERE, NORTH, np.array([0.0, 6.0]), (0.0, 0.0), *movers, NOTHING,
                            0.2, REACH, 2.0, 0.1)
        v, _ = wide_dodge(HERE, NORTH, np.array([0.0, 6.0]), (0.0, 0.0), *movers, NOTHING,
                          0.2, blind, 2.0, 0.1)
        backed += seeing[0] < 0.0
        assert v >= 0.0
    assert backed == len(cases)  # each case is one where backing up is what a ring would do


def test_a_dodge_released_wider_goes_on_while_a_mover_passes_close():
    # A cylinder passes 0.45 m from the edge of a robot standing here: no threat to start
    # a dodge (0.3 m), but one that keeps a dodge going with dodge_release = 0.6 m.
    centres, velocities, radii = np.array([[-2.0, 1.15]]), np.array([[1.0, 0.0]]), \
        np.array([0.5])
    assert not threat(HERE, centres, velocities, radii, 0.2, 2.0, 0.3)
    assert threat(HERE, centres, velocities, radii, 0.2, 2.0, 0.3, enough=0.6)
