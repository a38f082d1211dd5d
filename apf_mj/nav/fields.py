"""Artificial potential fields: the classic method and the paper's modified one.

Pure NumPy. The forms are those of ``APF.md`` (Khatib 1986; Ge and Cui 2000; the paper
"Modified Potential Function for Obstacle Avoidance in an Unknown Environment"):

- classic: quadratic attraction ``U_att = k rho_g^2 / 2`` and Khatib's repulsion
  ``U_rep = eta (1/rho - 1/rho0)^2 / 2`` within ``rho0`` of each obstacle;
- modified: conic attraction beyond ``d`` (pull capped at ``k d``), GNRON repulsion
  ``U_rep = eta (1/rho - 1/rho0)^2 rho_g^n / 2``, and the repulsion of an obstacle near the goal
  dropped once the robot is near the goal.

Positions are 2D world coordinates [m]; forces are ``-grad U`` in the same frame [N, nominal].
Obstacles are given as an ``(M, 2)`` array of their nearest points to the robot.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from apf_mj.nav.params import check_numbers
from apf_mj.nav.stacking import Stack, stack_one

MIN_RHO = 1e-3
"""Smallest clearance the repulsion is evaluated at [m]; keeps forces finite on contact."""


@dataclass(frozen=True)
class ApfParams:
    """Gains and distances of the potential field; defaults are the paper's.

    Attributes:
        k: Attractive gain [N/m].
        d: Distance to the goal beyond which the attraction is conic [m].
        eta: Repulsive gain [N m^2].
        rho0: Influence distance of an obstacle [m].
        d_obstacle: Goal-to-obstacle distance that allows the repulsion to disappear [m].
        d_goal: Robot-to-goal distance within which it disappears [m].
        n: GNRON exponent on the distance to the goal [-].
    """

    k: float = 0.3
    d: float = 3.0
    eta: float = 2.0
    rho0: float = 0.5
    d_obstacle: float = 0.4
    d_goal: float = 0.6
    n: float = 2.0

    def __post_init__(self) -> None:
        check_numbers(self, non_negative=("d_obstacle", "d_goal"))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Names of the parameters, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))


class Field(NamedTuple):
    """The forces acting on the robot at one instant [N, nominal]."""

    attractive: np.ndarray
    repulsive: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Resultant force, attractive plus repulsive."""
        return self.attractive + self.repulsive


def _offsets(q: np.ndarray, obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors obstacle -> robot, shape (M, 2), and clearances rho, shape (M,) [m]."""
    diff = q[None, :] - np.asarray(obstacles, dtype=float).reshape(-1, 2)
    rho = np.linalg.norm(diff, axis=1)
    safe = np.maximum(rho, MIN_RHO)
    return diff / safe[:, None], safe


# --- attraction ---------------------------------------------------------------------------


def attractive_potential_quadratic(q: np.ndarray, goal: np.ndarray, k: float) -> float:
    """Khatib's attraction ``k rho_g^2 / 2`` [J, nominal]."""
    return 0.5 * k * float(np.sum((q - goal) ** 2))


def attractive_force_quadratic(q: np.ndarray, goal: np.ndarray, k: float) -> np.ndarray:
    """``-k (q - q_goal)``: grows without bound with the distance to the goal."""
    return -k * (q - goal)


def attractive_potential_conic(q: np.ndarray, goal: np.ndarray, k: float, d: float) -> float:
    """Quadratic within ``d`` of the goal, conic beyond (eq. 22), continuous at ``d``."""
    rho_g = float(np.linalg.norm(q - goal))
    if rho_g <= d:
        return 0.5 * k * rho_g**2
    return d * k * rho_g - 0.5 * k * d**2


def attractive_force_conic(q: np.ndarray, goal: np.ndarray, k: float, d: float) -> np.ndarray:
    """Eq. 23: ``-k (q - q_goal)`` within ``d``, else the same direction capped at ``k d``."""
    rho_g = float(np.linalg.norm(q - goal))
    if rho_g <= d:
        return -k * (q - goal)
    return -d * k * (q - goal) / rho_g


# --- repulsion ----------------------------------------------------------------------------


def repulsive_potential_classic(
    q: np.ndarray, obstacles: np.ndarray, eta: float, rho0: float
) -> float:
    """Khatib's ``sum eta (1/rho - 1/rho0)^2 / 2`` over obstacles within ``rho0``."""
    _, rho = _offsets(q, obstacles)
    near = rho <= rho0
    return float(np.sum(0.5 * eta * (1.0 / rho[near] - 1.0 / rho0) ** 2))


def repulsive_force_classic(
    q: np.ndarray, obstacles: np.ndarray, eta: float, rho0: float
) -> np.ndarray:
    """``sum eta (1/rho - 1/rho0) / rho^2 * grad rho`` over obstacles within ``rho0``."""
    unit, rho = _offsets(q, obstacles)
    near = rho <= rho0
    magnitude = eta * (1.0 / rho[near] - 1.0 / rho0) / rho[near] ** 2
    return np.sum(magnitude[:, None] * unit[near], axis=0) if near.any() else np.zeros(2)


def repulsive_potential_gnron(
    q: np.ndarray, obstacles: np.ndarray, goal: np.ndarray, eta: float, rho0: float, n: float
) -> float:
    """Ge and Cui's ``sum eta (1/rho - 1/rho0)^2 rho_g^n / 2`` (eq. 26)."""
    rho_g = float(np.linalg.norm(q - goal))
    return repulsive_potential_classic(q, obstacles, eta, rho0) * rho_g**n


def repulsive_force_gnron(
    q: np.ndarray, obstacles: np.ndarray, goal: np.ndarray, eta: float, rho0: float, n: float
) -> np.ndarray:
    """Eq. 27-28: ``F_rep1 n_OR + F_rep2 n_RG`` summed over obstacles within ``rho0``.

    ``F_rep1 = eta (1/rho - 1/rho0) rho_g^n / rho^2`` pushes away from the obstacle and
    ``F_rep2 = (n/2) eta (1/rho - 1/rho0)^2 rho_g^(n-1)`` pulls toward the goal.
    """
    unit, rho = _offsets(q, obstacles)
    near = rho <= rho0
    if not near.any():
        return np.zeros(2)
    to_goal = goal - q
    rho_g = float(np.linalg.norm(to_goal))
    n_rg = to_goal / rho_g if rho_g > 0 else np.zeros(2)
    excess = 1.0 / rho[near] - 1.0 / rho0
    f_rep1 = eta * excess * rho_g**n / rho[near] ** 2
    f_rep2 = 0.5 * n * eta * excess**2 * rho_g ** (n - 1)
    return np.sum(f_rep1[:, None] * unit[near], axis=0) + np.sum(f_rep2) * n_rg


def disappearing(
    q: np.ndarray, obstacles: np.ndarray, goal: np.ndarray, d_obstacle: float, d_goal: float
) -> np.ndarray:
    """Mask of the obstacles whose repulsion disappears (eq. 24-25).

    An obstacle's repulsion is dropped when it lies within ``d_obstacle`` of the goal and the
    robot is within ``d_goal`` of the goal.
    """
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 2)
    if float(np.linalg.norm(q - goal)) > d_goal:
        return np.zeros(len(obstacles), dtype=bool)
    return np.linalg.norm(obstacles - goal[None, :], axis=1) <= d_obstacle


# --- the two methods, vectorised over runs -----------------------------------------------
#
# The run loop calls these: ``B`` robots at once, each with its own goal, parameters and
# obstacle points. Obstacle points of all runs are concatenated; ``owner`` says whose each is.
# Sums over a run's points run in the points' order (``np.bincount``), so a run's forces do not
# depend on which other runs share the call: a batch of one is a single run.


def _per_run(owner: np.ndarray, values: np.ndarray, runs: int) -> np.ndarray:
    """Sum ``values`` (K,) or (K, 2) over each run's points, in order: shape (B,) or (B, 2)."""
    if values.ndim == 1:
        return np.bincount(owner, weights=values, minlength=runs)
    sums = np.empty((runs, values.shape[1]))
    for j in range(values.shape[1]):
        sums[:, j] = np.bincount(owner, weights=values[:, j], minlength=runs)
    return sums


def _clearances(q: np.ndarray, points: np.ndarray, owner: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors point -> robot (K, 2) and clearances rho >= ``MIN_RHO`` (K,) [m]."""
    diff = q[owner] - points
    rho = np.maximum(np.hypot(diff[:, 0], diff[:, 1]), MIN_RHO)
    return diff / rho[:, None], rho


def classic_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                   params: Stack) -> Field:
    """Khatib's APF for ``B`` robots.

    Args:
        q: Robot positions, shape (B, 2) [m].
        goal: Goals, shape (B, 2) [m].
        points: Obstacle points of every run, shape (K, 2) [m].
        owner: Run index of each point, shape (K,).
        params: :class:`ApfParams` stacked over the runs.

    Returns:
        Attractive and repulsive forces, each shape (B, 2).
    """
    runs = len(q)
    attractive = -params.k[:, None] * (q - goal)
    unit, rho = _clearances(q, points, owner)
    rho0 = params.rho0[owner]
    with np.errstate(divide="ignore", invalid="ignore"):
        magnitude = np.where(rho <= rho0,
                             params.eta[owner] * (1.0 / rho - 1.0 / rho0) / rho**2, 0.0)
    return Field(attractive, _per_run(owner, magnitude[:, None] * unit, runs))


def modified_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                    params: Stack) -> Field:
    """The paper's method for ``B`` robots: conic attraction, GNRON repulsion, disappearance.

    Arguments and result as :func:`classic_forces`.
    """
    runs = len(q)
    to_goal = goal - q
    rho_g = np.hypot(to_goal[:, 0], to_goal[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        attractive = np.where((rho_g <= params.d)[:, None], params.k[:, None] * to_goal,
                              (params.d * params.k / rho_g)[:, None] * to_goal)
        n_rg = np.where((rho_g > 0)[:, None], to_goal / rho_g[:, None], 0.0)
    unit, rho = _clearances(q, points, owner)
    from_goal = points - goal[owner]
    gone = (rho_g[owner] <= params.d_goal[owner]) \
        & (np.hypot(from_goal[:, 0], from_goal[:, 1]) <= params.d_obstacle[owner])
    rho0, eta, n, own_rho_g = params.rho0[owner], params.eta[owner], params.n[owner], \
        rho_g[owner]
    acting = (rho <= rho0) & ~gone
    excess = np.where(acting, 1.0 / rho - 1.0 / rho0, 0.0)
    f_rep1 = eta * excess * own_rho_g**n / rho**2
    with np.errstate(divide="ignore", invalid="ignore"):
        f_rep2 = np.where(acting, 0.5 * n * eta * excess**2 * own_rho_g ** (n - 1), 0.0)
    repulsive = _per_run(owner, f_rep1[:, None] * unit, runs) \
        + _per_run(owner, f_rep2, runs)[:, None] * n_rg
    return Field(attractive, repulsive)


def _single(forces, q: np.ndarray, goal: np.ndarray, obstacles: np.ndarray,
            params: ApfParams) -> Field:
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 2)
    result = forces(np.asarray(q, dtype=float)[None, :], np.asarray(goal, dtype=float)[None, :],
                    obstacles, np.zeros(len(obstacles), dtype=np.intp), stack_one(params))
    return Field(result.attractive[0], result.repulsive[0])


def classic_field(
    q: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, params: ApfParams
) -> Field:
    """The existing method of the paper, Khatib's APF, for one robot (``(2,)`` forces)."""
    return _single(classic_forces, q, goal, obstacles, params)


def modified_field(
    q: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, params: ApfParams
) -> Field:
    """The paper's method for one robot: conic attraction, GNRON repulsion, disappearance."""
    return _single(modified_forces, q, goal, obstacles, params)


def modified_potential(
    q: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, params: ApfParams
) -> float:
    """Total potential of the modified method, disappearance aside [J, nominal]."""
    return attractive_potential_conic(q, goal, params.k, params.d) + repulsive_potential_gnron(
        q, obstacles, goal, params.eta, params.rho0, params.n
    )


def classic_potential(
    q: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, params: ApfParams
) -> float:
    """Total potential of the classic method [J, nominal]."""
    return attractive_potential_quadratic(q, goal, params.k) + repulsive_potential_classic(
        q, obstacles, params.eta, params.rho0
    )
