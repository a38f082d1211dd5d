"""A circle through a segment's hits: the radius of a round object, and what has none."""

from __future__ import annotations

import math

import numpy as np
from oracles.scans import cast, ring

from apf_mj.nav.circle_fit import circle_fits
from apf_mj.nav.tracking import Tracker, TrackParams


def _on_circle(angles, centre=(0.0, 2.0), radius=0.5):
    return np.array([[centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a)]
                     for a in angles])


def test_three_hits_on_a_circle_give_its_centre_and_radius():
    hits = _on_circle(np.radians([-120.0, -90.0, -60.0]))  # its near side, seen from (0, 0)
    fit = circle_fits(hits, np.zeros(3, dtype=np.int64), 1, 0.0, 0.0, 0.8)
    assert np.allclose(fit[0], [0.0, 2.0, 0.5])


def test_two_hits_a_flat_wall_and_a_concave_corner_give_none():
    two = _on_circle(np.radians([-100.0, -80.0]))
    assert np.isnan(circle_fits(two, np.zeros(2, dtype=np.int64), 1, 0.0, 0.0, 0.8)).all()
    wall = np.array([[-0.4, 2.0], [0.0, 2.0], [0.4, 2.0001]])
    assert np.isnan(circle_fits(wall, np.zeros(3, dtype=np.int64), 1, 0.0, 0.0, 0.8)).all()
    # The far side of a circle, as the inside of a corner is seen: its centre is in front.
    far = _on_circle(np.radians([60.0, 90.0, 120.0]), centre=(0.0, 1.0))
    assert np.isnan(circle_fits(far, np.zeros(3, dtype=np.int64), 1, 0.0, 0.0, 0.8)).all()


def test_segments_are_fitted_each_from_its_own_rays_and_free_rays_are_skipped():
    hits = np.concatenate((_on_circle(np.radians([-120.0, -90.0, -60.0])),
                           np.full((1, 2), np.nan),
                           _on_circle(np.radians([150.0, 180.0, 210.0]), centre=(3.0, 0.0),
                                      radius=0.3)))
    of_ray = np.array([0, 0, 0, -1, 1, 1, 1])
    fit = circle_fits(hits, of_ray, 2, 0.0, 0.0, 0.8)
    assert np.allclose(fit, [[0.0, 2.0, 0.5], [3.0, 0.0, 0.3]])


def _report(params, steps=120, radius=0.5, hide=()):
    """The movers reported as a 36-ray robot watches a 0.5 m cylinder cross 2 m ahead."""
    bearings = ring(36)
    tracker = Tracker(params, bearings)
    seen = []
    for k in range(steps):
        t = 0.02 * k
        ranges, hits = cast((0.0, 0.0), 0.0, bearings, discs=[(2.0, -2.0 + 1.5 * t, radius)])
        if k in hide:
            ranges, hits = np.full_like(ranges, np.inf), np.full_like(hits, np.nan)
        seen.append(tracker.update(np.zeros(2), 0.0, hits, ranges, 0.02))
    return seen


def test_a_fitted_radius_is_reported_where_half_the_segment_falls_short():
    fitted = _report(TrackParams(track=1))
    plain = _report(TrackParams(track=1, track_fit=0))
    assert len(fitted[-1].radii) == len(plain[-1].radii) == 1
    assert abs(fitted[-1].radii[0] - 0.5) < 0.05
    assert plain[-1].radii[0] < fitted[-1].radii[0] - 0.05
    # Its centre moves back with it: the near edge stays where the rays saw it.
    true = np.array([2.0, -2.0 + 1.5 * 0.02 * 119])
    assert np.hypot(*(fitted[-1].centres[0] - true)) < 0.1


def test_a_mover_unseen_for_a_scan_is_reported_where_its_velocity_took_it():
    coasting = _report(TrackParams(track=1, track_fit=0), steps=101, hide={100})
    held = _report(TrackParams(track=1, track_fit=0, track_coast=0), steps=101, hide={100})
    assert len(coasting[-1].radii) == len(held[-1].radii) == 1
    # Both last saw it at the previous scan; one reports it 0.02 s further on.
    step = coasting[-1].centres[0] - held[-1].centres[0]
    assert np.allclose(step, 0.02 * coasting[-1].velocities[0])
    assert np.hypot(*step) > 0.02
