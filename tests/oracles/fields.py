"""The fields' forces array at a time: the NumPy form of :mod:`apf_mj.nav.fields`' kernels.

Each term is the negative gradient of its potential in :mod:`apf_mj.nav.fields`.
"""

from typing import Any

import numpy as np

from apf_mj.nav.fields import Field, _acting, _clearances, _excess, _lengths, _per_run


def quadratic_attraction(q: np.ndarray, goal: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Khatib's ``F_att = -k (q - q_goal)``: grows without bound with the distance to the goal.

    Args:
        q: Robot positions, shape (B, 2) [m].
        goal: Goals, shape (B, 2) [m].
        k: Attractive gains, shape (B,) [N/m].

    Returns:
        Forces, shape (B, 2) [N, nominal].
    """
    return -k[:, None] * (q - goal)


def conic_attraction(q: np.ndarray, goal: np.ndarray, k: np.ndarray,
                     d: np.ndarray) -> np.ndarray:
    """Eq. 23: ``-k (q - q_goal)`` within ``d`` of the goal, ``-d k (q - q_goal) / rho_g`` beyond.

    Beyond ``d`` the pull keeps its direction and is capped at ``k d``.

    Args:
        q: Robot positions, shape (B, 2) [m].
        goal: Goals, shape (B, 2) [m].
        k: Attractive gains, shape (B,) [N/m].
        d: Quadratic-to-conic switch distances, shape (B,) [m].

    Returns:
        Forces, shape (B, 2) [N, nominal].
    """
    to_goal = goal - q
    rho_g = _lengths(to_goal)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where((rho_g <= d)[:, None], k[:, None] * to_goal,
                        (d * k / rho_g)[:, None] * to_goal)


def khatib_repulsion(rho: np.ndarray, eta: np.ndarray, rho0: np.ndarray) -> np.ndarray:
    """Magnitude along ``grad rho`` of Khatib's ``eta (1/rho - 1/rho0) / rho^2``, 0 beyond ``rho0``.

    Args:
        rho: Clearances to the obstacle points, shape (K,) [m], at least :data:`MIN_RHO`.
        eta: Repulsive gains [N m^2].
        rho0: Influence distances [m].

    Returns:
        Magnitudes, shape (K,) [N, nominal].
    """
    return eta * _excess(rho, rho0) / rho**2


def gnron_repulsion(rho: np.ndarray, rho_g: np.ndarray, eta: np.ndarray, rho0: np.ndarray,
                    n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 27-28 (Ge and Cui): magnitudes of ``F_rep1`` along ``n_OR``, ``F_rep2`` along ``n_RG``.

    ``F_rep1 = eta (1/rho - 1/rho0) rho_g^n / rho^2`` pushes away from the obstacle and
    ``F_rep2 = (n/2) eta (1/rho - 1/rho0)^2 rho_g^(n-1)`` pulls toward the goal; both are 0
    beyond ``rho0``.

    Args:
        rho: Clearances to the obstacle points, shape (K,) [m], at least :data:`MIN_RHO`.
        rho_g: Distance from the robot that senses each point to its goal, shape (K,) [m].
        eta: Repulsive gains [N m^2].
        rho0: Influence distances [m].
        n: GNRON exponents [-].

    Returns:
        ``F_rep1`` and ``F_rep2``, each shape (K,) [N, nominal].
    """
    excess = _excess(rho, rho0)
    away = eta * excess * rho_g**n / rho**2
    with np.errstate(divide="ignore", invalid="ignore"):
        toward_goal = np.where(rho <= rho0, 0.5 * n * eta * excess**2 * rho_g ** (n - 1), 0.0)
    return away, toward_goal


def classic_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                   params: Any) -> Field:
    """Khatib's APF for ``B`` robots: quadratic attraction, Khatib's repulsion.

    Args:
        q: Robot positions, shape (B, 2) [m].
        goal: Goals, shape (B, 2) [m].
        points: Obstacle points of every run, shape (K, 2) [m].
        owner: Run index of each point, shape (K,).
        params: :class:`ApfParams` stacked over the runs.

    Returns:
        Attractive and repulsive forces, each shape (B, 2).
    """
    unit, rho = _clearances(q, points, owner)
    magnitude = khatib_repulsion(rho, params["eta"][owner], params["rho0"][owner])
    return Field(quadratic_attraction(q, goal, params["k"]),
                 _per_run(owner, magnitude[:, None] * unit, len(q)))


def modified_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                    params: Any) -> Field:
    """The paper's method for ``B`` robots: conic attraction, GNRON repulsion, disappearance.

    Arguments and result as :func:`classic_forces`.
    """
    runs = len(q)
    to_goal = goal - q
    rho_g = _lengths(to_goal)
    with np.errstate(divide="ignore", invalid="ignore"):
        n_rg = np.where((rho_g > 0)[:, None], to_goal / rho_g[:, None], 0.0)
    unit, rho = _clearances(q, points, owner)
    away, toward_goal = gnron_repulsion(rho, rho_g[owner], params["eta"][owner],
                                        params["rho0"][owner], params["n"][owner])
    acting = _acting(rho_g, goal, points, owner, params)
    away, toward_goal = np.where(acting, away, 0.0), np.where(acting, toward_goal, 0.0)
    repulsive = _per_run(owner, away[:, None] * unit, runs) \
        + _per_run(owner, toward_goal, runs)[:, None] * n_rg
    return Field(conic_attraction(q, goal, params["k"], params["d"]), repulsive)
