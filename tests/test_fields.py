import numpy as np
import pytest

from apf_mj.errors import ParameterError
from apf_mj.nav.fields import (
    ApfParams,
    attractive_force_conic,
    attractive_force_quadratic,
    attractive_potential_conic,
    attractive_potential_quadratic,
    classic_field,
    disappearing,
    modified_field,
    repulsive_force_classic,
    repulsive_force_gnron,
    repulsive_potential_classic,
    repulsive_potential_gnron,
)
from apf_mj.nav.params import override

P = ApfParams()
GOAL = np.array([2.0, 1.0])
OBSTACLES = np.array([[0.3, 0.1], [-0.2, 0.35], [5.0, 5.0]])


def numeric_force(potential, q, h=1e-6):
    """-grad U by central differences."""
    grad = np.zeros(2)
    for i in range(2):
        e = np.zeros(2)
        e[i] = h
        grad[i] = (potential(q + e) - potential(q - e)) / (2 * h)
    return -grad


POINTS = [np.array(p) for p in ([0.1, 0.0], [0.05, 0.2], [-0.1, -0.15], [0.4, 0.3])]


@pytest.mark.parametrize("q", POINTS)
def test_quadratic_attraction_is_minus_gradient(q):
    expected = numeric_force(lambda x: attractive_potential_quadratic(x, GOAL, P.k), q)
    np.testing.assert_allclose(attractive_force_quadratic(q, GOAL, P.k), expected, rtol=1e-6)


@pytest.mark.parametrize("q", [np.array([1.0, 0.5]), np.array([-3.0, -2.0]), np.array([9.0, 1.0])])
def test_conic_attraction_is_minus_gradient_on_both_sides_of_d(q):
    expected = numeric_force(lambda x: attractive_potential_conic(x, GOAL, P.k, P.d), q)
    np.testing.assert_allclose(attractive_force_conic(q, GOAL, P.k, P.d), expected, rtol=1e-6)


def test_conic_potential_is_continuous_at_d():
    inside = GOAL + np.array([P.d - 1e-9, 0.0])
    outside = GOAL + np.array([P.d + 1e-9, 0.0])
    assert attractive_potential_conic(inside, GOAL, P.k, P.d) == pytest.approx(
        attractive_potential_conic(outside, GOAL, P.k, P.d), abs=1e-8)


@pytest.mark.parametrize("q", POINTS)
def test_classic_repulsion_is_minus_gradient(q):
    expected = numeric_force(lambda x: repulsive_potential_classic(x, OBSTACLES, P.eta, P.rho0), q)
    np.testing.assert_allclose(
        repulsive_force_classic(q, OBSTACLES, P.eta, P.rho0), expected, rtol=1e-5, atol=1e-9)


@pytest.mark.parametrize("n", [1.0, 2.0, 3.0])
@pytest.mark.parametrize("q", POINTS)
def test_gnron_repulsion_is_minus_gradient(q, n):
    expected = numeric_force(
        lambda x: repulsive_potential_gnron(x, OBSTACLES, GOAL, P.eta, P.rho0, n), q)
    np.testing.assert_allclose(
        repulsive_force_gnron(q, OBSTACLES, GOAL, P.eta, P.rho0, n), expected,
        rtol=1e-5, atol=1e-9)


def test_repulsion_is_zero_beyond_rho0_and_points_away_within():
    q = np.zeros(2)
    far = np.array([[P.rho0 + 0.01, 0.0]])
    assert np.all(repulsive_force_classic(q, far, P.eta, P.rho0) == 0)
    near = np.array([[0.2, 0.0]])
    force = repulsive_force_classic(q, near, P.eta, P.rho0)
    assert force[0] < 0 and force[1] == pytest.approx(0)


def test_attraction_is_capped_at_k_d_beyond_d():
    magnitudes = [np.linalg.norm(attractive_force_conic(GOAL + [r, 0.0], GOAL, P.k, P.d))
                  for r in (0.5, 1.0, 2.0, 3.0, 5.0, 20.0, 100.0)]
    assert magnitudes[:4] == pytest.approx([P.k * r for r in (0.5, 1.0, 2.0, 3.0)])
    assert magnitudes[4:] == pytest.approx([P.k * P.d] * 3)
    quadratic = np.linalg.norm(attractive_force_quadratic(GOAL + [100.0, 0.0], GOAL, P.k))
    assert quadratic == pytest.approx(100 * P.k)


def test_repulsion_disappears_near_a_goal_beside_an_obstacle():
    goal = np.array([0.0, 0.0])
    obstacle = np.array([[0.3, 0.0]])  # within d_obstacle of the goal
    near_goal = np.array([-0.1, 0.0])  # within d_goal of the goal, within rho0 of the obstacle
    assert disappearing(near_goal, obstacle, goal, P.d_obstacle, P.d_goal).tolist() == [True]
    field = modified_field(near_goal, goal, obstacle, P)
    assert np.all(field.repulsive == 0)
    np.testing.assert_allclose(field.total, field.attractive)
    # Farther from the goal than d_goal, the same obstacle repels again.
    away = np.array([0.65, 0.2])
    assert not disappearing(away, obstacle, goal, P.d_obstacle, P.d_goal).any()
    assert np.linalg.norm(modified_field(away, goal, obstacle, P).repulsive) > 0


def test_obstacle_far_from_goal_does_not_disappear():
    goal = np.zeros(2)
    obstacle = np.array([[-0.5, 0.0]])
    q = np.array([-0.2, 0.0])
    assert not disappearing(q, obstacle, goal, P.d_obstacle, P.d_goal).any()


def test_gnron_repulsion_vanishes_at_the_goal_but_classic_does_not():
    goal = np.zeros(2)
    obstacle = np.array([[0.0, 0.3]])
    gnron = [np.linalg.norm(repulsive_force_gnron(goal + [0.0, -e], obstacle, goal, P.eta,
                                                  P.rho0, P.n)) for e in (1e-2, 1e-3, 1e-4)]
    assert gnron[0] > gnron[1] > gnron[2] and gnron[2] < 1e-3
    classic = np.linalg.norm(repulsive_force_classic(goal, obstacle, P.eta, P.rho0))
    assert classic > 1.0


def test_classic_field_has_equilibrium_short_of_goal_near_obstacle():
    # The goal 0.1 m from an obstacle: classic repulsion outweighs the attraction at the goal.
    goal = np.zeros(2)
    obstacle = np.array([[0.1, 0.0]])
    classic = classic_field(goal, goal, obstacle, P)
    assert classic.total[0] < 0
    modified = modified_field(goal, goal, obstacle, P)
    assert np.linalg.norm(modified.total) == pytest.approx(0.0)


def test_no_obstacles_gives_zero_repulsion():
    q = np.array([1.0, 1.0])
    empty = np.zeros((0, 2))
    assert np.all(classic_field(q, GOAL, empty, P).repulsive == 0)
    assert np.all(modified_field(q, GOAL, empty, P).repulsive == 0)


def test_params_default_to_the_papers():
    assert (P.k, P.d, P.eta, P.rho0, P.d_obstacle, P.d_goal, P.n) == (
        0.3, 3.0, 2.0, 0.5, 0.4, 0.6, 2.0)


@pytest.mark.parametrize("overrides, message", [
    ({"eta": "-1"}, "eta must be > 0"),
    ({"rho0": "0"}, "rho0 must be > 0"),
    ({"k": "nan"}, "k must be finite"),
    ({"d": "inf"}, "d must be finite"),
    ({"n": "two"}, "n must be a number"),
    ({"d_goal": "-0.1"}, "d_goal must be >= 0"),
    ({"gain": "1"}, "unknown parameter 'gain'"),
])
def test_bad_params_are_refused(overrides, message):
    with pytest.raises(ParameterError, match=message):
        override([P], overrides)


def test_overrides_replace_only_what_is_named():
    (params,) = override([P], {"eta": "1.5", "rho0": 0.8})
    assert (params.eta, params.rho0, params.k) == (1.5, 0.8, P.k)
    with pytest.raises(AttributeError):
        params.eta = 3.0  # frozen
