"""Artificial potential fields: the classic method and the paper's modified one.

Pure NumPy. The forms are those of ``APF.md`` (Khatib 1986; Ge and Cui 2000; the paper
"Modified Potential Function for Obstacle Avoidance in an Unknown Environment"):

- classic: quadratic attraction ``U_att = k rho_g^2 / 2`` and Khatib's repulsion
  ``U_rep = eta (1/rho - 1/rho0)^2 / 2`` within ``rho0`` of each obstacle;
- modified: conic attraction beyond ``d`` (pull capped at ``k d``), GNRON repulsion
  ``U_rep = eta (1/rho - 1/rho0)^2 rho_g^n / 2``, and the repulsion of an obstacle near the goal
  dropped once the robot is near the goal.

Each term is written once, as a potential and as the force that is its negative gradient, and is
vectorised: the attraction over runs, the repulsion over obstacle points. The kernels
:func:`classic_forces` and :func:`modified_forces` compose the forces and drive the robot, many
runs at once or one (:func:`classic_field`, :func:`modified_field`); :func:`classic_potentials`
and :func:`modified_potentials` compose the potentials of the same terms in the same way, so a
test can check ``F = -grad U`` on the code that steers.

Positions are 2D world coordinates [m]; forces are ``-grad U`` in the same frame [N, nominal].
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from apf_mj.nav import compiled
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
    """The forces acting on the robots [N, nominal]: shape (B, 2), or (2,) for one robot."""

    attractive: np.ndarray
    repulsive: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Resultant force, attractive plus repulsive."""
        return self.attractive + self.repulsive


class Potential(NamedTuple):
    """The potentials whose negative gradients are a :class:`Field`, shape (B,) [J, nominal]."""

    attractive: np.ndarray
    repulsive: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Total potential, attractive plus repulsive."""
        return self.attractive + self.repulsive


# --- attraction, one value per run: q, goal shape (B, 2) [m]; k, d shape (B,) ---------------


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


def quadratic_attraction_potential(q: np.ndarray, goal: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``U_att = k rho_g^2 / 2``, shape (B,) [J, nominal]; arguments as the force's."""
    return 0.5 * k * _lengths(q - goal) ** 2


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


def conic_attraction_potential(q: np.ndarray, goal: np.ndarray, k: np.ndarray,
                               d: np.ndarray) -> np.ndarray:
    """Eq. 22: ``k rho_g^2 / 2`` within ``d``, ``d k rho_g - k d^2 / 2`` beyond.

    Continuous at ``d``. Arguments as :func:`conic_attraction`; shape (B,) [J, nominal].
    """
    rho_g = _lengths(q - goal)
    return np.where(rho_g <= d, 0.5 * k * rho_g**2, d * k * rho_g - 0.5 * k * d**2)


# --- repulsion, one value per obstacle point: rho shape (K,) [m], the rest broadcast ---------


def _excess(rho: np.ndarray, rho0: np.ndarray) -> np.ndarray:
    """``1/rho - 1/rho0`` within ``rho0`` of the obstacle, 0 beyond [1/m]."""
    return np.where(rho <= rho0, 1.0 / rho - 1.0 / rho0, 0.0)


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


def khatib_repulsion_potential(rho: np.ndarray, eta: np.ndarray, rho0: np.ndarray) -> np.ndarray:
    """``U_rep = eta (1/rho - 1/rho0)^2 / 2``, 0 beyond ``rho0``; arguments as the force's."""
    return 0.5 * eta * _excess(rho, rho0) ** 2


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


def gnron_repulsion_potential(rho: np.ndarray, rho_g: np.ndarray, eta: np.ndarray,
                              rho0: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Eq. 26: ``U_rep = eta (1/rho - 1/rho0)^2 rho_g^n / 2``, 0 beyond ``rho0``.

    Arguments as :func:`gnron_repulsion`; shape (K,) [J, nominal].
    """
    return 0.5 * eta * _excess(rho, rho0) ** 2 * rho_g**n


def disappearing(rho_g: np.ndarray, goal_clearance: np.ndarray, d_goal: np.ndarray,
                 d_obstacle: np.ndarray) -> np.ndarray:
    """Eq. 24-25: whether each obstacle point's repulsion is dropped.

    It is when the point lies within ``d_obstacle`` of the goal and the robot within ``d_goal``.

    Args:
        rho_g: Distance from the robot that senses each point to its goal, shape (K,) [m].
        goal_clearance: Distance from each point to that goal, shape (K,) [m].
        d_goal: Robot-to-goal trigger distances [m].
        d_obstacle: Goal-to-obstacle trigger distances [m].

    Returns:
        Boolean mask, shape (K,).
    """
    return (rho_g <= d_goal) & (goal_clearance <= d_obstacle)


# --- the two methods, vectorised over runs -----------------------------------------------
#
# The run loop calls these: ``B`` robots at once, each with its own goal, parameters and
# obstacle points. Obstacle points of all runs are concatenated; ``owner`` says whose each is.
# Sums over a run's points run in the points' order (``np.bincount``), so a run's forces do not
# depend on which other runs share the call: a batch of one is a single run.


def _lengths(v: np.ndarray) -> np.ndarray:
    """Lengths of the rows of ``v``, shape (N, 2) -> (N,)."""
    return np.hypot(v[:, 0], v[:, 1])


def _per_run(owner: np.ndarray, values: np.ndarray, runs: int) -> np.ndarray:
    """Sum ``values`` (K,) or (K, 2) over each run's points, in order: shape (B,) or (B, 2)."""
    if values.ndim == 1:
        return np.bincount(owner, weights=values, minlength=runs)
    sums = np.empty((runs, values.shape[1]))
    for j in range(values.shape[1]):
        sums[:, j] = np.bincount(owner, weights=values[:, j], minlength=runs)
    return sums


def _kernel_args(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arrays of a field kernel in the layouts its compiled form takes."""
    return (np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(goal, dtype=float),
            np.ascontiguousarray(points, dtype=float).reshape(-1, 2),
            np.ascontiguousarray(owner, dtype=np.intp))


def _clearances(q: np.ndarray, points: np.ndarray, owner: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors point -> robot (K, 2), ``grad rho``, and clearances ``rho >= MIN_RHO`` (K,)."""
    diff = q[owner] - points
    rho = np.maximum(_lengths(diff), MIN_RHO)
    return diff / rho[:, None], rho


def _acting(rho_g: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
            params: Stack) -> np.ndarray:
    """Mask of the points whose repulsion has not disappeared (the modified method)."""
    return ~disappearing(rho_g[owner], _lengths(points - goal[owner]), params.d_goal[owner],
                         params.d_obstacle[owner])


def classic_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                   params: Stack) -> Field:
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
    if compiled.enabled():
        return Field(*compiled.classic_forces(*_kernel_args(q, goal, points, owner), params.k,
                                              params.eta, params.rho0, MIN_RHO))
    unit, rho = _clearances(q, points, owner)
    magnitude = khatib_repulsion(rho, params.eta[owner], params.rho0[owner])
    return Field(quadratic_attraction(q, goal, params.k),
                 _per_run(owner, magnitude[:, None] * unit, len(q)))


def classic_potentials(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                       params: Stack) -> Potential:
    """The potentials of :func:`classic_forces`, shape (B,) each; arguments as there."""
    _, rho = _clearances(q, points, owner)
    repulsive = khatib_repulsion_potential(rho, params.eta[owner], params.rho0[owner])
    return Potential(quadratic_attraction_potential(q, goal, params.k),
                     _per_run(owner, repulsive, len(q)))


def modified_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                    params: Stack) -> Field:
    """The paper's method for ``B`` robots: conic attraction, GNRON repulsion, disappearance.

    Arguments and result as :func:`classic_forces`.
    """
    if compiled.enabled():
        return Field(*compiled.modified_forces(
            *_kernel_args(q, goal, points, owner), params.k, params.d, params.eta, params.rho0,
            params.n, params.d_obstacle, params.d_goal, MIN_RHO))
    runs = len(q)
    to_goal = goal - q
    rho_g = _lengths(to_goal)
    with np.errstate(divide="ignore", invalid="ignore"):
        n_rg = np.where((rho_g > 0)[:, None], to_goal / rho_g[:, None], 0.0)
    unit, rho = _clearances(q, points, owner)
    away, toward_goal = gnron_repulsion(rho, rho_g[owner], params.eta[owner],
                                        params.rho0[owner], params.n[owner])
    acting = _acting(rho_g, goal, points, owner, params)
    away, toward_goal = np.where(acting, away, 0.0), np.where(acting, toward_goal, 0.0)
    repulsive = _per_run(owner, away[:, None] * unit, runs) \
        + _per_run(owner, toward_goal, runs)[:, None] * n_rg
    return Field(conic_attraction(q, goal, params.k, params.d), repulsive)


def modified_potentials(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                        params: Stack) -> Potential:
    """The potentials of :func:`modified_forces`, shape (B,) each; arguments as there.

    A disappeared obstacle contributes nothing, so the repulsive potential jumps where the
    robot crosses ``d_goal``; elsewhere its negative gradient is the repulsive force.
    """
    rho_g = _lengths(q - goal)
    _, rho = _clearances(q, points, owner)
    repulsive = gnron_repulsion_potential(rho, rho_g[owner], params.eta[owner],
                                          params.rho0[owner], params.n[owner])
    repulsive = np.where(_acting(rho_g, goal, points, owner, params), repulsive, 0.0)
    return Potential(conic_attraction_potential(q, goal, params.k, params.d),
                     _per_run(owner, repulsive, len(q)))


Kernel = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Stack], Field]
"""A field method over runs: positions, goals, points, owners, stacked parameters -> forces."""


def _single(forces: Kernel, q: np.ndarray, goal: np.ndarray, obstacles: np.ndarray,
            params: ApfParams) -> Field:
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 2)
    result = forces(np.asarray(q, dtype=float)[None, :], np.asarray(goal, dtype=float)[None, :],
                    obstacles, np.zeros(len(obstacles), dtype=np.intp), stack_one(params))
    return Field(result.attractive[0], result.repulsive[0])


def classic_field(
    q: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, params: ApfParams
) -> Field:
    """The existing method of the paper, Khatib's APF, for one robot (``(2,)`` forces).

    Args:
        q: Robot position, shape (2,) [m].
        goal: Goal, shape (2,) [m].
        obstacles: Nearest points of the obstacles, shape (M, 2) [m].
        params: Gains and distances of the field.
    """
    return _single(classic_forces, q, goal, obstacles, params)


def modified_field(
    q: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, params: ApfParams
) -> Field:
    """The paper's method for one robot: conic attraction, GNRON repulsion, disappearance.

    Arguments as :func:`classic_field`.
    """
    return _single(modified_forces, q, goal, obstacles, params)


class FieldKind(NamedTuple):
    """One potential field, in its two forms.

    Attributes:
        field: The field at one robot (:func:`classic_field`, :func:`modified_field`).
        forces: The same field for many robots at once (:func:`classic_forces`,
            :func:`modified_forces`), which batched runs use.
    """

    field: Callable[[np.ndarray, np.ndarray, np.ndarray, ApfParams], Field]
    forces: Kernel


FIELDS: dict[str, FieldKind] = {
    "classic": FieldKind(classic_field, classic_forces),
    "modified": FieldKind(modified_field, modified_forces),
}
"""The potential fields by name: Khatib's classic APF and the paper's modified one. The
methods of :mod:`apf_mj.nav.methods` are these and ``escape``, which follows ``modified``."""
