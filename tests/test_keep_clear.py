"""Keeping clear of movers' ways ahead of time: the outline's clearance and the choice."""

from __future__ import annotations

import math

import numpy as np

from apf_mj.nav.dodge import Reach, follow
from apf_mj.nav.keep_clear import keep_clear, outline_gaps
from apf_mj.nav.perception import Outline

JACKAL = Outline(0.229, 0.208, True)
REACH = Reach(0.098, 0.188, 20.4, 20.0, 2.5, sees_behind=False)


def _gap(position, yaw, disc, outline=JACKAL):
    path = np.array([[position]], dtype=float)
    headings = np.array([[yaw]], dtype=float)
    points = np.array([[disc[:2]]], dtype=float)
    return float(outline_gaps(path, headings, points, np.array([[disc[2]]]), outline)[0])


def test_the_outline_gap_is_the_rectangles_not_a_discs():
    # A disc off the corner: the corner reaches 0.309 m, the half width only 0.208 m.
    at = 0.5 / math.sqrt(2.0)
    assert math.isclose(_gap((0.0, 0.0), 0.0, (at + 0.229, at + 0.208, 0.1)), 0.4, abs_tol=1e-9)
    # Beside the robot, the half width counts; turned a quarter, the half length does.
    assert math.isclose(_gap((0.0, 0.0), 0.0, (0.0, 1.0, 0.5)), 1.0 - 0.208 - 0.5)
    assert math.isclose(_gap((0.0, 0.0), 0.5 * math.pi, (0.0, 1.0, 0.5)), 1.0 - 0.229 - 0.5)
    # A circle's is the distance less both radii; an overlap is negative.
    assert math.isclose(_gap((0.0, 0.0), 0.3, (1.0, 0.0, 0.5), Outline.circle(0.2)), 0.3)
    assert _gap((0.0, 0.0), 0.0, (0.3, 0.0, 0.2)) < 0.0


def _choose(own, centre, velocity, safe=None):
    return keep_clear(np.zeros(2), 0.0, np.array([6.0, 0.0]), (0.0, 0.0), own,
                      np.array([centre], dtype=float), np.array([velocity], dtype=float),
                      np.array([0.5]), np.zeros((0, 2)), JACKAL, REACH, 2.0, 0.1, 0.15, safe)


def test_its_own_motion_is_kept_where_it_keeps_clear():
    # A cylinder walks away across the far side: the robot's own way stays clear.
    assert _choose((0.6, 0.0), (3.0, 2.0), (0.0, 1.0)) is None


def test_a_motion_into_a_crossings_way_is_replaced_by_one_that_keeps_clear():
    # A cylinder will cross 1.5 m ahead in a second; driving on at 0.6 m/s meets it.
    own, centre, velocity = (0.6, 0.0), (1.5, -1.5), (0.0, 1.4)
    chosen = _choose(own, centre, velocity)
    assert chosen is not None and chosen[2] == "clear"
    v, w, _ = chosen
    _, _, path, headings = follow(np.zeros(2), 0.0, (0.0, 0.0), REACH, 2.0, np.array([v]),
                                  np.array([w]), np.array([np.nan]), 40)
    t = np.linspace(0.0, 2.0, 41)
    ways = (np.array(centre) + np.array(velocity) * t[:, None])[None]
    assert outline_gaps(path, headings, ways, 0.5 + 0.1 * t[None], JACKAL)[0] >= 0.15
    # ... where the robot's own motion would not have
    _, _, path, headings = follow(np.zeros(2), 0.0, (0.0, 0.0), REACH, 2.0, np.array([0.6]),
                                  np.array([0.0]), np.array([np.nan]), 40)
    assert outline_gaps(path, headings, ways, 0.5 + 0.1 * t[None], JACKAL)[0] < 0.15


def test_a_turn_the_safety_layer_would_not_let_is_followed_as_what_it_lets():
    # Head on, a cylinder at 1.3 m/s. Turning away would keep clear, but where the safety
    # layer of the walls lets no turn, a turning motion drives straight on into it: the
    # robot must not take it, and (blind behind, so never backing) stands.
    centre, velocity = (3.5, 0.0), (-1.3, 0.0)
    free = _choose((0.6, 0.0), centre, velocity)
    assert free is not None and free[1] != 0.0  # it would turn away

    def no_turns(v, omega):
        return v.copy(), np.zeros_like(omega)

    walled = _choose((0.6, 0.0), centre, velocity, safe=no_turns)
    assert walled is not None and walled[0] <= 0.0 + 1e-9
