import numpy as np
import pytest
from oracles.fields import conic_attraction, gnron_repulsion, khatib_repulsion, quadratic_attraction

from apf_mj.errors import ParameterError
from apf_mj.nav.fields import (
    ApfParams,
    Field,
    classic_field,
    classic_forces,
    classic_potentials,
    conic_attraction_potential,
    disappearing,
    modified_field,
    modified_forces,
    modified_potentials,
)
from apf_mj.nav.params import override
from apf_mj.nav.stacking import stack

P = ApfParams()
KERNELS = {"classic": (classic_forces, classic_potentials),
           "modified": (modified_forces, modified_potentials)}


def numeric_forces(potential, q, h=1e-6):
    """-grad U by central differences, for every run at once: U (B,) of q (B, 2) -> (B, 2).

    A run's potential depends on its own position only, so one shift of all positions gives
    each run its own partial derivative.
    """
    grad = np.zeros_like(q)
    for i in range(2):
        e = np.zeros(2)
        e[i] = h
        grad[:, i] = (potential(q + e) - potential(q - e)) / (2 * h)
    return -grad


def assert_forces_match(got, expected, what=""):
    """Row by row, to 1e-7 of the row's largest component (or absolutely below 1 N)."""
    scale = np.maximum(1.0, np.abs(expected).max(axis=1))
    error = np.abs(got - expected).max(axis=1)
    assert np.all(error <= 1e-7 * scale), f"{what}: worst relative error {np.max(error / scale)}"


def random_runs(seed, runs=40, n=None):
    """Runs with their own parameters, goals near and far (both sides of ``d``), and obstacle
    points within and beyond ``rho0``, some of them beside the goal (so that they disappear)."""
    rng = np.random.default_rng(seed)
    params = [ApfParams(k=rng.uniform(0.1, 1.0), d=rng.uniform(0.5, 4.0),
                        eta=rng.uniform(0.5, 4.0), rho0=rng.uniform(0.3, 1.0),
                        d_obstacle=rng.uniform(0.0, 0.8), d_goal=rng.uniform(0.0, 1.5),
                        n=rng.uniform(0.5, 3.5) if n is None else n) for _ in range(runs)]
    q = rng.uniform(-5, 5, (runs, 2))
    goal = q + rng.normal(size=(runs, 2)) * rng.choice([0.3, 1.0, 6.0], (runs, 1))
    owner = np.sort(rng.integers(0, runs, 8 * runs))
    # Clearances from 0.05 m up: away from MIN_RHO, where the potential is clamped.
    bearing = rng.uniform(-np.pi, np.pi, len(owner))
    points = q[owner] + rng.uniform(0.05, 1.2, (len(owner), 1)) * np.c_[np.cos(bearing),
                                                                       np.sin(bearing)]
    beside_goal = rng.random(len(owner)) < 0.2
    points[beside_goal] = goal[owner[beside_goal]] + rng.normal(0, 0.3, (beside_goal.sum(), 2))
    return q, goal, points, owner, stack(params)


@pytest.mark.parametrize("method", KERNELS)
@pytest.mark.parametrize("seed", range(5))
def test_the_driving_forces_are_minus_the_gradient_of_their_potentials(method, seed):
    forces, potentials = KERNELS[method]
    q, goal, points, owner, params = random_runs(seed)
    field = Field(*forces(q, goal, points, owner, params))
    for part in ("attractive", "repulsive"):
        expected = numeric_forces(
            lambda x, part=part: getattr(potentials(x, goal, points, owner, params), part), q)
        assert_forces_match(getattr(field, part), expected, f"{method} {part}")


@pytest.mark.parametrize("n", [1.0, 2.0, 3.0])
def test_gnron_forces_are_minus_the_gradient_for_the_usual_exponents(n):
    q, goal, points, owner, params = random_runs(11, n=n)
    expected = numeric_forces(
        lambda x: modified_potentials(x, goal, points, owner, params).total, q)
    assert_forces_match(Field(*modified_forces(q, goal, points, owner, params)).total, expected)


def test_the_random_cases_cover_every_branch():
    q, goal, points, owner, params = random_runs(0)
    rho_g = np.hypot(*(q - goal).T)
    rho = np.hypot(*(q[owner] - points).T)
    gone = disappearing(rho_g[owner], np.hypot(*(points - goal[owner]).T),
                        params["d_goal"][owner], params["d_obstacle"][owner])
    assert (rho_g <= params["d"]).any() and (rho_g > params["d"]).any()
    assert (rho <= params["rho0"][owner]).any() and (rho > params["rho0"][owner]).any()
    assert (gone & (rho <= params["rho0"][owner])).any()


def test_conic_potential_is_continuous_at_d():
    goal = np.zeros((2, 2))
    q = np.array([[P.d - 1e-9, 0.0], [P.d + 1e-9, 0.0]])
    inside, outside = conic_attraction_potential(q, goal, np.full(2, P.k), np.full(2, P.d))
    assert inside == pytest.approx(outside, abs=1e-8)


def test_repulsion_is_zero_beyond_rho0_and_points_away_within():
    q = np.zeros(2)
    far = np.array([[P.rho0 + 0.01, 0.0]])
    assert np.all(classic_field(q, q, far, P).repulsive == 0)
    assert np.all(modified_field(q, q + [0.0, 5.0], far, P).repulsive == 0)
    near = np.array([[0.2, 0.0]])
    force = classic_field(q, q, near, P).repulsive
    assert force[0] < 0 and force[1] == pytest.approx(0)
    assert khatib_repulsion(np.array([0.2, P.rho0, 0.6]), P.eta, P.rho0).tolist() == [
        pytest.approx(P.eta * (1 / 0.2 - 1 / P.rho0) / 0.2**2), 0.0, 0.0]


def test_attraction_is_capped_at_k_d_beyond_d():
    distances = np.array([0.5, 1.0, 2.0, 3.0, 5.0, 20.0, 100.0])
    goal = np.zeros((len(distances), 2))
    q = np.c_[distances, np.zeros(len(distances))]
    k, d = np.full(len(distances), P.k), np.full(len(distances), P.d)
    magnitudes = np.hypot(*conic_attraction(q, goal, k, d).T)
    assert magnitudes[:4] == pytest.approx(P.k * distances[:4])
    assert magnitudes[4:] == pytest.approx([P.k * P.d] * 3)
    quadratic = np.hypot(*quadratic_attraction(q, goal, k).T)
    assert quadratic == pytest.approx(P.k * distances)
    # The single-robot field is the same kernel.
    assert np.linalg.norm(modified_field(q[-1], goal[-1], np.zeros((0, 2)), P).attractive) \
        == pytest.approx(P.k * P.d)


def test_repulsion_disappears_near_a_goal_beside_an_obstacle():
    goal = np.array([0.0, 0.0])
    obstacle = np.array([[0.3, 0.0]])  # within d_obstacle of the goal
    near_goal = np.array([-0.1, 0.0])  # within d_goal of the goal, within rho0 of the obstacle
    assert disappearing(np.array([0.1]), np.array([0.3]), P.d_goal, P.d_obstacle).tolist() \
        == [True]
    field = modified_field(near_goal, goal, obstacle, P)
    assert np.all(field.repulsive == 0)
    np.testing.assert_allclose(field.total, field.attractive)
    # Farther from the goal than d_goal, the same obstacle repels again.
    away = np.array([0.65, 0.2])
    assert np.hypot(*away) > P.d_goal
    assert np.linalg.norm(modified_field(away, goal, obstacle, P).repulsive) > 0


def test_obstacle_far_from_goal_does_not_disappear():
    goal = np.zeros(2)
    obstacle = np.array([[-0.5, 0.0]])
    q = np.array([-0.2, 0.0])
    assert not disappearing(np.array([0.2]), np.array([0.5]), P.d_goal, P.d_obstacle).any()
    assert np.linalg.norm(modified_field(q, goal, obstacle, P).repulsive) > 0


def test_gnron_repulsion_vanishes_at_the_goal_but_classic_does_not():
    goal = np.zeros(2)
    obstacle = np.array([[0.0, 0.3]])
    # d_obstacle = 0: the obstacle never disappears, so this is GNRON alone.
    params = ApfParams(d_obstacle=0.0)
    gnron = [np.linalg.norm(modified_field(goal + [0.0, -e], goal, obstacle, params).repulsive)
             for e in (1e-2, 1e-3, 1e-4)]
    assert gnron[0] > gnron[1] > gnron[2] and gnron[2] < 1e-3
    rho = np.array([0.3, 0.3])
    away, toward_goal = gnron_repulsion(rho, np.array([1e-2, 1e-4]), P.eta, P.rho0, P.n)
    assert np.all(away[1:] < away[:1]) and np.all(toward_goal[1:] < toward_goal[:1])
    classic = np.linalg.norm(classic_field(goal, goal, obstacle, P).repulsive)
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
    goal = np.array([2.0, 1.0])
    empty = np.zeros((0, 2))
    assert np.all(classic_field(q, goal, empty, P).repulsive == 0)
    assert np.all(modified_field(q, goal, empty, P).repulsive == 0)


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
