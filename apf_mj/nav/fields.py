"""Artificial potential fields: the classic method and the paper's modified one.

The forms are those of ``APF.md`` (Khatib 1986; Ge and Cui 2000; the paper
"Modified Potential Function for Obstacle Avoidance in an Unknown Environment"):

- classic: quadratic attraction ``U_att = k rho_g^2 / 2`` and Khatib's repulsion
  ``U_rep = eta (1/rho - 1/rho0)^2 / 2`` within ``rho0`` of each obstacle;
- modified: conic attraction beyond ``d`` (pull capped at ``k d``), GNRON repulsion
  ``U_rep = eta (1/rho - 1/rho0)^2 rho_g^n / 2``, and the repulsion of an obstacle near the goal
  dropped once the robot is near the goal.

The kernels :func:`classic_forces` and :func:`modified_forces` compute the forces that drive the
robot, many runs at once or one (:func:`classic_field`, :func:`modified_field`).
:func:`classic_potentials` and :func:`modified_potentials` compose the potentials of the same
terms, vectorised in NumPy (the attraction over runs, the repulsion over obstacle points), so a
test can check ``F = -grad U`` on the code that steers.

Positions are 2D world coordinates [m]; forces are ``-grad U`` in the same frame [N, nominal].
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.nav.jit import kernel
from apf_mj.nav.params import check_numbers
from apf_mj.nav.stacking import stack_one, stack_type

MIN_RHO = 1e-3
"""Smallest clearance the repulsion is evaluated at [m]; keeps forces finite on contact."""


MAX_EXPONENT = 20.0
"""Largest GNRON exponent ``n`` [-]: the paper's is 2; ``rho_g^n`` stays finite to 1e15 m.

At ``n = 1e9`` a robot more than 1 m from its goal was pushed by an infinite force and one
nearer by none: the commands were NaN from the first update."""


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
        if self.n > MAX_EXPONENT:
            raise ParameterError(f"parameter n must be at most {MAX_EXPONENT:g} (the paper's "
                                 f"is 2), got {self.n:g}")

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


def quadratic_attraction_potential(q: np.ndarray, goal: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``U_att = k rho_g^2 / 2``, shape (B,) [J, nominal]; arguments as the force's."""
    return 0.5 * k * _lengths(q - goal) ** 2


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


def khatib_repulsion_potential(rho: np.ndarray, eta: np.ndarray, rho0: np.ndarray) -> np.ndarray:
    """``U_rep = eta (1/rho - 1/rho0)^2 / 2``, 0 beyond ``rho0``; arguments as the force's."""
    return 0.5 * eta * _excess(rho, rho0) ** 2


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


def _clearances(q: np.ndarray, points: np.ndarray, owner: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors point -> robot (K, 2), ``grad rho``, and clearances ``rho >= MIN_RHO`` (K,)."""
    diff = q[owner] - points
    rho = np.maximum(_lengths(diff), MIN_RHO)
    return diff / rho[:, None], rho


def _acting(rho_g: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
            params: Any) -> np.ndarray:
    """Mask of the points whose repulsion has not disappeared (the modified method)."""
    return ~disappearing(rho_g[owner], _lengths(points - goal[owner]), params["d_goal"][owner],
                         params["d_obstacle"][owner])


ApfStack = stack_type(ApfParams)
""":class:`ApfParams` stacked over runs: the row type of their stack."""


@kernel
def _excess_at(rho: float, rho0: float) -> float:
    """``1/rho - 1/rho0`` within ``rho0`` [m] of the obstacle, 0 beyond [1/m]."""
    return 1.0 / rho - 1.0 / rho0 if rho <= rho0 else 0.0


@kernel
def classic_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                   params: Any) -> tuple[np.ndarray, np.ndarray]:
    """Khatib's APF for ``B`` robots: quadratic attraction, Khatib's repulsion.

    ``F_att = -k (q - q_goal)``; each point within ``rho0`` pushes along ``grad rho`` with
    ``eta (1/rho - 1/rho0) / rho^2``, ``rho`` at least :data:`MIN_RHO`.

    Args:
        q: Robot positions, shape (B, 2) [m].
        goal: Goals, shape (B, 2) [m].
        points: Obstacle points of every run, shape (K, 2) [m].
        owner: Run index of each point, shape (K,).
        params: The runs' :data:`ApfStack`.

    Returns:
        Attractive and repulsive forces, each shape (B, 2) [N, nominal].
    """
    runs = len(q)
    attractive = np.empty((runs, 2))
    repulsive = np.zeros((runs, 2))
    for b in range(runs):
        attractive[b, 0] = -params[b].k * (q[b, 0] - goal[b, 0])
        attractive[b, 1] = -params[b].k * (q[b, 1] - goal[b, 1])
    for i in range(len(points)):
        b = owner[i]
        dx, dy = q[b, 0] - points[i, 0], q[b, 1] - points[i, 1]
        rho = max(math.hypot(dx, dy), MIN_RHO)
        magnitude = params[b].eta * _excess_at(rho, params[b].rho0) / (rho * rho)
        repulsive[b, 0] += magnitude * (dx / rho)
        repulsive[b, 1] += magnitude * (dy / rho)
    return attractive, repulsive


@kernel
def modified_forces(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                    params: Any) -> tuple[np.ndarray, np.ndarray]:
    """The paper's method for ``B`` robots: conic attraction, GNRON repulsion, disappearance.

    Eq. 23: the pull is ``k (q_goal - q)`` within ``d`` of the goal and capped at ``k d``
    beyond. Eq. 27-28 (Ge and Cui): each point within ``rho0`` pushes away with ``F_rep1 =
    eta (1/rho - 1/rho0) rho_g^n / rho^2`` and pulls toward the goal with ``F_rep2 = (n/2)
    eta (1/rho - 1/rho0)^2 rho_g^(n-1)``. Eq. 24-25: a point within ``d_obstacle`` of the
    goal stops repelling once the robot is within ``d_goal`` of it. Arguments and result as
    :func:`classic_forces`.
    """
    runs = len(q)
    attractive = np.empty((runs, 2))
    away = np.zeros((runs, 2))
    toward = np.zeros(runs)
    rho_g = np.empty(runs)
    for b in range(runs):
        gx, gy = goal[b, 0] - q[b, 0], goal[b, 1] - q[b, 1]
        rho_g[b] = math.hypot(gx, gy)
        pull = params[b].k if rho_g[b] <= params[b].d else params[b].d * params[b].k / rho_g[b]
        attractive[b, 0] = pull * gx
        attractive[b, 1] = pull * gy
    for i in range(len(points)):
        b = owner[i]
        gx, gy = points[i, 0] - goal[b, 0], points[i, 1] - goal[b, 1]
        if rho_g[b] <= params[b].d_goal and math.hypot(gx, gy) <= params[b].d_obstacle:
            continue  # the repulsion has disappeared (eq. 24-25)
        dx, dy = q[b, 0] - points[i, 0], q[b, 1] - points[i, 1]
        rho = max(math.hypot(dx, dy), MIN_RHO)
        excess = _excess_at(rho, params[b].rho0)
        push = params[b].eta * excess * rho_g[b] ** params[b].n / (rho * rho)
        away[b, 0] += push * (dx / rho)
        away[b, 1] += push * (dy / rho)
        if rho <= params[b].rho0:
            n = params[b].n
            toward[b] += 0.5 * n * params[b].eta * (excess * excess) * rho_g[b] ** (n - 1)
    repulsive = np.empty((runs, 2))
    for b in range(runs):
        ux = (goal[b, 0] - q[b, 0]) / rho_g[b] if rho_g[b] > 0 else 0.0
        uy = (goal[b, 1] - q[b, 1]) / rho_g[b] if rho_g[b] > 0 else 0.0
        repulsive[b, 0] = away[b, 0] + toward[b] * ux
        repulsive[b, 1] = away[b, 1] + toward[b] * uy
    return attractive, repulsive


def classic_potentials(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                       params: Any) -> Potential:
    """The potentials of :func:`classic_forces`, shape (B,) each; arguments as there."""
    _, rho = _clearances(q, points, owner)
    repulsive = khatib_repulsion_potential(rho, params["eta"][owner], params["rho0"][owner])
    return Potential(quadratic_attraction_potential(q, goal, params["k"]),
                     _per_run(owner, repulsive, len(q)))


def modified_potentials(q: np.ndarray, goal: np.ndarray, points: np.ndarray, owner: np.ndarray,
                        params: Any) -> Potential:
    """The potentials of :func:`modified_forces`, shape (B,) each; arguments as there.

    A disappeared obstacle contributes nothing, so the repulsive potential jumps where the
    robot crosses ``d_goal``; elsewhere its negative gradient is the repulsive force.
    """
    rho_g = _lengths(q - goal)
    _, rho = _clearances(q, points, owner)
    repulsive = gnron_repulsion_potential(rho, rho_g[owner], params["eta"][owner],
                                          params["rho0"][owner], params["n"][owner])
    repulsive = np.where(_acting(rho_g, goal, points, owner, params), repulsive, 0.0)
    return Potential(conic_attraction_potential(q, goal, params["k"], params["d"]),
                     _per_run(owner, repulsive, len(q)))


Kernel = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Any],
                  tuple[np.ndarray, np.ndarray]]
"""A field method over runs: positions (B, 2), goals (B, 2), points (K, 2), owners (K,) and
the :data:`ApfStack` -> the attractive and repulsive forces (B, 2) each."""


def _single(forces: Kernel, q: np.ndarray, goal: np.ndarray, obstacles: np.ndarray,
            params: ApfParams) -> Field:
    obstacles = np.ascontiguousarray(obstacles, dtype=float).reshape(-1, 2)
    attractive, repulsive = forces(
        np.ascontiguousarray(q, dtype=float).reshape(1, 2),
        np.ascontiguousarray(goal, dtype=float).reshape(1, 2), obstacles,
        np.zeros(len(obstacles), dtype=np.intp), stack_one(params))
    return Field(attractive[0], repulsive[0])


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
        code: :data:`CLASSIC` or :data:`MODIFIED`.
    """

    field: Callable[[np.ndarray, np.ndarray, np.ndarray, ApfParams], Field]
    forces: Kernel
    code: int


CLASSIC, MODIFIED = 0, 1
"""The fields' codes, by which a kernel (:func:`~apf_mj.nav.controller.field_update`) picks
one."""

FIELDS: dict[str, FieldKind] = {
    "classic": FieldKind(classic_field, classic_forces, CLASSIC),
    "modified": FieldKind(modified_field, modified_forces, MODIFIED),
}
"""The potential fields by name: Khatib's classic APF and the paper's modified one. The
methods of :mod:`apf_mj.nav.methods` are these and ``escape``, which follows ``modified``."""
