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


@pytest.mark.parametrize(("rays", "behind"), [(360, (2.7, 0.5)), (36, (2.7, 0.45))])
def test_two_cylinders_seen_as_one_segment_are_cut_in_two_with_track_split(rays, behind):
    # Two 1 m wide cylinders 2.5 m ahead, the second a little behind the first as seen
    # from the robot: their hits join in one segment.
    bearings = ring(rays)
    discs = [(2.5, -0.4 if rays == 36 else -0.45, 0.5), (*behind, 0.5)]
    ranges, hits = cast((0.0, 0.0), 0.0, bearings, discs=discs)
    whole = Tracker(TrackParams(track=1, track_split=0), bearings)
    whole.update(np.zeros(2), 0.0, hits, ranges, DT)
    assert len(whole.segments.radii) <= 1
    split = Tracker(TrackParams(track=1, track_split=1), bearings)
    split.update(np.zeros(2), 0.0, hits, ranges, DT)
    centres = split.segments.centres
    assert len(centres) == 2
    nearest = [int(np.argmin(np.hypot(centres[:, 0] - cx, centres[:, 1] - cy)))
               for cx, cy, _ in discs]
    assert sorted(nearest) == [0, 1]  # one segment at each
    assert np.hypot(*(centres[nearest[0]] - discs[0][:2])) < 0.1
    # One disc, a wall, a wall's corner seen from outside: nothing to cut.
    for scene in ({"discs": [(2.5, 0.2, 0.5)]}, {"walls": [(1.0, -0.6, 1.4, 0.6)]},
                  {"walls": [(2.0, -0.6, 1.5, 0.0), (1.5, 0.0, 2.0, 0.6)]}):
        ranges, hits = cast((0.0, 0.0), 0.0, bearings, **scene)
        split.reset()
        split.update(np.zeros(2), 0.0, hits, ranges, DT)
        whole.reset()
        whole.update(np.zeros(2), 0.0, hits, ranges, DT)
        assert len(whole.segments.radii) == 1
        assert np.array_equal(split.segments.centres, whole.segments.centres)


def _crossing_errors(params, rays=72, steps=150):
    """Velocity errors [m/s] of the reports of a 0.5 m cylinder crossing 2 m ahead at 1.5 m/s."""
    seen = _follow(rays, lambda t: (2.0, -2.0 + 1.5 * t), steps, radius=0.5, params=params)
    return [float(np.hypot(*(m.velocities[0] - (0.0, 1.5)))) for m in seen[60:]
            if len(m.radii) == 1]


def test_a_cylinders_centre_from_its_circle_steadies_its_velocity():
    # A 72-ray ring sees 5 to 8 hits on it: the circle through them stays at its centre,
    # where the middle of the segment, half its length behind, moves as rays come and go.
    circle = _crossing_errors(TrackParams(track=1, track_centre=1))
    middle = _crossing_errors(TrackParams(track=1, track_centre=0))
    assert len(circle) > 50 and len(middle) > 50
    assert np.median(circle) < 0.05 < np.median(middle)
    assert np.percentile(circle, 90) < 0.5 * np.percentile(middle, 90)


def _arc(count=73, reach=135.0):
    """Bearings of a scan that does not close a ring, ``reach`` [deg] each side (the Jackal's)."""
    return np.radians(np.linspace(-reach, reach, count))


def _blind_first(params, centre_at, yaw_at=lambda t: 0.0, steps=150):
    """The first time [s] the tracker of a 270-degree scan reports a mover, None if never."""
    bearings = _arc()
    tracker = Tracker(params, bearings, float(bearings[1] - bearings[0]), False)
    for k in range(steps):
        t = k * DT
        ranges, hits = cast((0.0, 0.0), yaw_at(t), bearings,
                            discs=[(*centre_at(t), 0.5)], walls=[(-6, 6, 6, 6)])
        if len(tracker.update(np.zeros(2), yaw_at(t), hits, ranges, DT).radii):
            return t
    return None


def test_a_cylinder_out_of_the_blind_arc_is_a_mover_sooner_with_track_blind():
    # It comes out from behind the robot's right at 0.5 m/s, 1.5 m away.
    def behind(t):
        return (-1.6 + 0.5 * t, -1.5)
    soon = _blind_first(TrackParams(track=1, track_blind=1), behind)
    late = _blind_first(TrackParams(track=1, track_blind=0), behind)
    assert soon is not None and (late is None or soon < late - 0.3)
    # A post the robot turns to see is no mover, either way.
    for blind in (0, 1):
        assert _blind_first(TrackParams(track=1, track_blind=blind), lambda t: (-1.2, -1.5),
                            yaw_at=lambda t: -0.8 * t) is None


def _first_report(seen):
    """The time [s] of the first scan after which a mover was reported, None if never."""
    return next((k * DT for k, m in enumerate(seen) if len(m.radii)), None)


def test_a_slow_wide_cylinder_is_a_mover_sooner_with_track_follow():
    # 1 m wide, 0.35 m/s, crossing 2 m ahead of the 36-ray ring: moving its radius twice
    # takes it over 2.5 s; once seen through, its way along its velocity is evidence enough.
    def crossing(t):
        return (-2.0 + 0.35 * t, 2.0)
    soon = _first_report(_follow(36, crossing, 400, radius=0.5,
                                 params=TrackParams(track=1, track_follow=1)))
    late = _first_report(_follow(36, crossing, 400, radius=0.5,
                                 params=TrackParams(track=1, track_follow=0)))
    assert soon is not None and late is not None and soon < late - 0.3
    # Posts the robot drives past stay posts.
    for rays in (36, 360):
        seen = _follow(rays, lambda t: (1.0, 1.0), 150, radius=0.3,
                       robot_at=lambda t: ((-1.0 + 0.6 * t, 0.0), 0.2 * np.sin(t)),
                       params=TrackParams(track=1, track_follow=1))
        assert all(len(m.radii) == 0 for m in seen)


def _fan(count=271, degrees=270.0):
    """Bearings of a laser's fan ``degrees`` wide, centred ahead, as the Jackal's [rad]."""
    half = math.radians(0.5 * degrees)
    return np.linspace(-half, half, count)


def _through_the_blind_arc(params):
    """The movers of a 270-degree laser's scans of a cylinder crossing behind the robot.

    The robot stands at the origin facing +x; a 0.5 m cylinder walks at 1.5 m/s along x = -1.2
    m, from y = 3 m to y = -3 m, unseen while within 45 degrees of straight behind.
    """
    bearings = _fan()
    tracker = Tracker(params, bearings, circular=False)
    seen = []
    for k in range(200):
        at = (-1.2, 3.0 - 1.5 * k * DT)
        ranges, hits = cast((0.0, 0.0), 0.0, bearings, discs=[(*at, 0.5)])
        seen.append((at, tracker.update(np.zeros(2), 0.0, hits, ranges, DT)))
    return seen


def test_with_track_hold_a_mover_in_the_blind_arc_is_kept_where_it_goes():
    held = _through_the_blind_arc(TrackParams(track=1, track_hold=2.0))
    plain = _through_the_blind_arc(TrackParams(track=1, track_hold=0.0))
    # Behind the robot (|y| < 0.7 m: the cylinder's near edge well inside the blind arc).
    behind = [k for k, (at, _) in enumerate(held) if abs(at[1]) < 0.7]
    assert behind
    assert all(len(plain[k][1].radii) == 0 for k in behind)
    for k in behind:
        at, movers = held[k]
        assert len(movers.radii) == 1
        assert math.hypot(*(movers.centres[0] - at)) < 0.3
    # It comes out of the arc as the same track, still a mover.
    idents = {int(m.idents[0]) for _, m in held[behind[0]:] if len(m.radii)}
    assert len(idents) == 1
    assert len(held[-1][1].radii) == 1


def test_with_track_hold_a_mover_the_rays_see_through_is_dropped():
    # The cylinder vanishes in front of the robot: the rays see through where it would be.
    bearings = _fan()
    tracker = Tracker(TrackParams(track=1, track_hold=2.0), bearings, circular=False)
    for k in range(150):
        at = (2.0, -1.5 + 1.0 * k * DT)
        ranges, hits = cast((0.0, 0.0), 0.0, bearings, discs=[(*at, 0.3)] if k < 100 else [])
        movers = tracker.update(np.zeros(2), 0.0, hits, ranges, DT)
        if k == 99:
            assert len(movers.radii) == 1
    assert len(movers.radii) == 0


def test_track_hold_leaves_a_ring_of_rays_as_it_was():
    # A person crosses 3 m from the 36-ray ring, lost and found again between its rays.
    def way(t):
        return -2.0 + t, 3.0

    held = _follow(36, way, 200, params=TrackParams(track=1, track_hold=2.0))
    plain = _follow(36, way, 200, params=TrackParams(track=1, track_hold=0.0))
    assert any(len(m.radii) for m in plain)
    for a, b in zip(held, plain, strict=True):
        assert np.array_equal(a.centres, b.centres) and np.array_equal(a.radii, b.radii)


def _up_the_edge(params):
    """The movers of a 270-degree laser's scans of a cylinder coming at the robot along the
    scan's edge, 135 degrees to its right: from 4.5 m to 1.5 m at 1 m/s, always cut by the edge.

    Returns:
        Each scan's centre distance [m] and movers.
    """
    bearings = _fan()
    tracker = Tracker(params, bearings, circular=False)
    way = np.array([math.cos(-0.75 * math.pi), math.sin(-0.75 * math.pi)])
    seen = []
    for k in range(int(3.0 / DT)):
        distance = 4.5 - 1.0 * k * DT
        ranges, hits = cast((0.0, 0.0), 0.0, bearings, discs=[(*(distance * way), 0.5)])
        seen.append((distance, tracker.update(np.zeros(2), 0.0, hits, ranges, DT)))
    return seen


def test_a_mover_coming_up_the_edge_of_the_laser_is_tracked_with_track_edge():
    edge = _up_the_edge(TrackParams(track=1, track_edge=1))
    plain = _up_the_edge(TrackParams(track=1, track_edge=0))
    assert all(len(movers.radii) == 0 for _, movers in plain)
    reported = [(d, m) for d, m in edge if len(m.radii)]
    assert reported and reported[0][0] > 3.0  # a mover with over 2 s to go
    d, movers = reported[-1]
    way = np.array([math.cos(-0.75 * math.pi), math.sin(-0.75 * math.pi)])
    assert math.hypot(*(movers.centres[0] - d * way)) < 0.3
    assert float(movers.velocities[0] @ way) < -0.5  # coming at the robot
