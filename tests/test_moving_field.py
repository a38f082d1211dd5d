"""Ge and Cui's repulsion of moving obstacles: its force, and where it acts."""

from __future__ import annotations

import numpy as np
import pytest

from apf_mj.nav.moving_field import moving_potential, moving_repulsion

ETA, RHO0, ACCEL, BODY = 0.5, 1.0, 1.0, 0.2


def _force(state, centres, velocities, radii, slowest=0.0):
    x, y, vx, vy = state
    return np.array(moving_repulsion(x, y, vx, vy, BODY, np.asarray(centres, float),
                                     np.asarray(velocities, float), np.asarray(radii, float),
                                     ETA, RHO0, ACCEL, slowest))


@pytest.mark.parametrize("seed", range(5))
def test_the_force_is_minus_the_gradient_over_position_and_velocity(seed):
    rng = np.random.default_rng(seed)
    # A mover ahead, closing on the robot, within reach but not touching.
    centre = np.array([[1.0 + rng.uniform(0, 0.3), rng.uniform(-0.5, 0.5)]])
    velocity = np.array([[rng.uniform(-0.8, -0.2), rng.uniform(-0.5, 0.5)]])
    radii = np.array([0.25])
    state = np.array([0.0, 0.0, rng.uniform(0.2, 0.5), rng.uniform(-0.2, 0.2)])
    assert moving_potential(*state, BODY, centre, velocity, radii, ETA, RHO0, ACCEL) > 0
    grad = np.empty(4)
    h = 1e-6
    for k in range(4):
        up, down = state.copy(), state.copy()
        up[k] += h
        down[k] -= h
        grad[k] = (moving_potential(*up, BODY, centre, velocity, radii, ETA, RHO0, ACCEL)
                   - moving_potential(*down, BODY, centre, velocity, radii, ETA, RHO0,
                                      ACCEL)) / (2 * h)
    expected = -(grad[:2] + grad[2:])
    np.testing.assert_allclose(_force(state, centre, velocity, radii), expected, rtol=1e-5)


def test_no_force_when_the_robot_and_the_mover_part():
    # The mover walks away faster than the robot follows.
    assert not _force((0, 0, 0.3, 0), [[1.0, 0.0]], [[0.8, 0.0]], [0.25]).any()
    # Or it is out of reach.
    assert not _force((0, 0, 0.3, 0), [[4.0, 0.0]], [[-0.5, 0.0]], [0.25]).any()
    # Or it stands (left to the static field).
    assert not _force((0, 0, 0.3, 0), [[1.0, 0.0]], [[0.0, 0.0]], [0.25], slowest=0.1).any()


def test_it_pushes_harder_the_faster_the_mover_closes_and_sends_the_robot_aside():
    slow = _force((0, 0, 0.3, 0), [[1.2, 0.0]], [[-0.3, 0.2]], [0.25])
    fast = _force((0, 0, 0.3, 0), [[1.2, 0.0]], [[-0.9, 0.2]], [0.25])
    assert fast[0] < slow[0] < 0
    # The mover drifts toward +y: the robot is sent toward -y, behind it.
    assert fast[1] < 0 and slow[1] < 0
