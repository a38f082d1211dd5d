"""The tracker: scans' hits grouped into objects, their velocities from successive scans."""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles.scans import cast, ring

from apf_mj.errors import ParameterError
from apf_mj.nav.tracking import Tracker, TrackParams

DT = 0.02


ON = TrackParams(track=1)


def _follow(rays, disc_at, steps, robot_at=lambda t: ((0.0, 0.0), 0.0), walls=(), radius=0.25,
            params=ON):
    """The tracker's movers after each of ``steps`` scans of a disc at ``disc_at(t)``."""
    bearings = ring(rays)
    tracker = Tracker(params, bearings)
    seen = []
    for k in range(steps):
        t = k * DT
        position, yaw = robot_at(t)
        ranges, hits = cast(position, yaw, bearings, discs=[(*disc_at(t), radius)], walls=walls)
        seen.append(tracker.update(np.asarray(position, float), yaw, hits, ranges, DT))
    return seen


@pytest.mark.parametrize(("rays", "within"), [(360, 0.1), (36, 0.3)])
def test_a_crossing_disc_is_a_mover_with_its_velocity(rays, within):
    # A person-sized disc crosses 1.5 m in front of a standing robot at 1 m/s.
    seen = _follow(rays, lambda t: (-1.5 + t, 1.5), 150, walls=[(-5, -2, 5, -2)])
    late = seen[100:]
    assert all(len(m.radii) == 1 for m in late)
    errors = [np.hypot(*(m.velocities[0] - (1.0, 0.0))) for m in late]
    assert np.median(errors) < within / 2 and max(errors) < within
    assert all(abs(m.centres[0, 1] - 1.5) < 0.15 for m in late)
    # The rays that hit it are the movers' rays, and no others.
    assert late[-1].rays.sum() >= 1


def test_a_standing_disc_is_no_mover_while_the_robot_drives_past():
    seen = _follow(360, lambda t: (1.0, 1.0), 150,
                   robot_at=lambda t: ((-1.0 + 0.6 * t, 0.0), 0.2 * np.sin(t)))
    assert all(len(m.radii) == 0 for m in seen)


def test_the_36_ray_ring_loses_a_person_at_5_m():
    # 10 degrees apart, its rays are 0.87 m apart at 5 m: a 0.5 m wide person falls between.
    seen = _follow(36, lambda t: (-1.5 + t, 5.0), 150)
    assert all(len(m.radii) == 0 for m in seen)
    assert any(len(m.radii) for m in _follow(360, lambda t: (-1.5 + t, 5.0), 150))


def test_a_track_dies_when_unseen_and_a_new_one_is_born():
    params = TrackParams(track=1)
    bearings = ring(360)
    tracker = Tracker(params, bearings)
    for k in range(80):
        ranges, hits = cast((0, 0), 0.0, bearings, discs=[(-1.0 + k * DT, 1.5, 0.25)])
        tracker.update(np.zeros(2), 0.0, hits, ranges, DT)
    first = set(tracker.movers.idents.tolist())
    assert len(first) == 1
    empty = np.full(360, np.inf), np.full((360, 2), np.nan)
    for _ in range(int(params.track_memory / DT) + 2):
        tracker.update(np.zeros(2), 0.0, empty[1], empty[0], DT)
    assert not tracker.state.alive.any()
    ranges, hits = cast((0, 0), 0.0, bearings, discs=[(0.0, 1.5, 0.25)])
    tracker.update(np.zeros(2), 0.0, hits, ranges, DT)
    alive = tracker.state.ident[:-1][tracker.state.alive]
    assert len(alive) == 1 and alive[0] not in first


def test_a_wall_is_not_tracked():
    bearings = ring(360)
    tracker = Tracker(TrackParams(track=1), bearings)
    ranges, hits = cast((0, 0), 0.0, bearings, walls=[(-3, 1, 3, 1)])
    tracker.update(np.zeros(2), 0.0, hits, ranges, DT)
    assert not tracker.state.alive.any()


def test_settings_are_checked():
    with pytest.raises(ParameterError):
        TrackParams(track=2)
    with pytest.raises(ParameterError):
        TrackParams(track_gate=-1.0)
    for name in ("track_fit", "track_coast", "dodge_fan"):
        with pytest.raises(ParameterError):
            TrackParams(**{name: 2})
    with pytest.raises(ParameterError):
        TrackParams(dodge_spread=-0.1)
    assert TrackParams(track_fit=0, track_coast=0, dodge_fan=0, dodge_spread=0.0).dodge_fan == 0


def test_a_mover_walking_straight_at_the_robot_is_told_from_a_post():
    # It hides where it was, but stands where the rays passed before: a mover well before
    # it arrives. A 1 m wide cylinder, 36 rays.
    bearings = ring(36)
    tracker = Tracker(TrackParams(track=1), bearings, 2 * math.pi / 36, True)
    first = None
    for k in range(200):
        t = k * 0.02
        centre = (5.0 - 1.0 * t, 0.3)
        ranges, hits = cast((0.0, 0.0), 0.0, bearings, discs=[(*centre, 0.5)])
        movers = tracker.update(np.zeros(2), 0.0, hits, ranges, 0.02)
        if len(movers.radii) and first is None:
            first = centre[0]
            # The reported disc reaches out to where its edges may lie between the rays.
            assert movers.radii[0] >= 0.4
    assert first is not None and first > 2.0
