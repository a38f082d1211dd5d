"""Keeping clear of the movers' ways ahead of time, rather than dodging them late.

The dodge (:mod:`apf_mj.nav.dodge`) starts only when standing still would let a mover come
within reach; until then the method drives as it would among static things, and the safety
layer stops it short of a mover's predicted way, often in the way of a mover that does not
turn aside. Here, each update among movers, the method's own motion is followed over the
horizon as the drive would follow it (:func:`~apf_mj.nav.dodge.follow`), with the robot's
true outline (a rectangle for the Jackal), against every mover's constant-velocity way, its
disc growing with how far ahead it is. Where that motion keeps a margin clear, nothing
changes. Where it does not, the robot takes, of a sampled set of motions (the dodge's wide
fan, and the method's own twist at other speeds), the one that closes most on where the
method steers (its carrot) among those that keep clear and keep off the known points; where
none keeps clear, the one that puts a touch off longest, then keeps clearest.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from apf_mj.nav.dodge import ROOM, Reach, fan, first_rates, follow
from apf_mj.nav.perception import Outline

BETTER = 0.05
"""How much better than the method's own motion (or standing, where standing is threatened)
another must score, where none keeps the margin, to be taken instead: in seconds the touch
is put off, plus half the clearance kept [s]."""

PACES = (0.0, 0.5, 1.5)
"""The method's own twist is also tried at these fractions of its speed [-]."""


def outline_gaps(path: np.ndarray, headings: np.ndarray, points: np.ndarray,
                 grown: np.ndarray, outline: Outline) -> np.ndarray:
    """Each motion's least clearance [m] between its outline and the discs over the horizon.

    The arguments are :func:`outline_edges`'; +inf where there are no discs.
    """
    return outline_edges(path, headings, points, grown, outline).min(axis=1)


def outline_edges(path: np.ndarray, headings: np.ndarray, points: np.ndarray,
                  grown: np.ndarray, outline: Outline) -> np.ndarray:
    """Each motion's clearance [m] between its outline and the nearest disc, at each sample.

    Args:
        path: The robot's centre along each motion (C, S, 2) [m].
        headings: Its heading along each (C, S) [rad].
        points: The discs' centres at each sample (M, S, 2) [m]; a point that does not move
            is one repeated.
        grown: Their radii (M, S), or (M, 1) for the same all along [m].
        outline: The robot's outline.

    Returns:
        Each motion's clearance at each sample (C, S) [m]: negative where a disc overlaps the
        outline; +inf where there are no discs.
    """
    if not len(points):
        return np.full(path.shape[:2], np.inf)
    offset = points[None, :, :, :] - path[:, None, :, :]  # (C, M, S, 2)
    yaws = np.broadcast_to(headings[:, None, :], offset.shape[:3])
    edge = outline.clearance(offset.reshape(-1, 2), yaws.reshape(-1), signed=True)
    return np.asarray((edge.reshape(offset.shape[:3]) - grown[None]).min(axis=1))


STEPS = 40
"""Times checked over the horizon: at 3.5 m/s closing, 0.18 m apart over 2 s [-]."""

Filter = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""The safety layer of the static points: twists (v [m/s], omega [rad/s]) to what it lets."""


def keep_clear(position: np.ndarray, yaw: float, aim: np.ndarray, wheels: tuple[float, float],
               own: tuple[float, float], centres: np.ndarray, velocities: np.ndarray,
               radii: np.ndarray, known: np.ndarray, outline: Outline, reach: Reach,
               horizon: float, spread: float, margin: float, safe: Filter | None = None,
               threatened: bool = False) -> tuple[float, float, str] | None:
    """The twist to take instead of the method's own, or None where its own keeps clear.

    Each motion's first twist goes through ``safe`` first; one it changes is followed as the
    twist it lets, held. A robot ``threatened`` where it stands (:func:`~apf_mj.nav.dodge.
    threat`) always chooses, and where no motion keeps clear, stands unless one keeps
    :data:`BETTER` clearer than standing.

    Args:
        position: The robot's centre (2,) [m].
        yaw: Its heading [rad].
        aim: Where the method steers (its carrot, or the goal) (2,) [m].
        wheels: The last wheel command (left, right) [rad/s].
        own: The method's own twist (v [m/s], omega [rad/s]).
        centres: The movers' centres (M, 2) [m]; only those to keep clear of.
        velocities: Their velocities (M, 2) [m/s].
        radii: Their radii (M,) [m].
        known: The static points the robot knows (K, 2) [m].
        outline: The robot's outline.
        reach: Its wheels' limits; a robot blind behind never backs up here either.
        horizon: How far ahead to look [s].
        spread: Each mover's disc grows by this per second it is predicted ahead [m/s].
        margin: The least clearance of every disc that keeps clear [m].
        safe: The safety layer of the static points, or None.
        threatened: Whether a mover would reach the robot standing here.

    Returns:
        The twist (v [m/s], omega [rad/s]) to command now and its mode (``clear`` where it
        keeps clear, ``dodge`` where it keeps clearest), or None to keep the method's own.
    """
    if horizon <= 0 or not len(radii):
        return None
    fv, fw, fto = fan(reach)
    top = reach.top_wheel * reach.wheel_radius
    paces = np.clip(np.array(PACES) * own[0], -top, top)
    v = np.concatenate(([own[0]], paces, fv))
    w = np.concatenate(([own[1]], np.full(len(paces), own[1]), fw))
    to = np.concatenate((np.full(1 + len(paces), np.nan), fto))
    if not reach.sees_behind:  # ahead or turning in place only, as the dodge
        keep = (v >= 0.0) | (np.arange(len(v)) == 0)
        v, w, to = v[keep], w[keep], to[keep]
    if safe is not None:
        first = first_rates(w, to, reach, horizon / STEPS)
        sv, sw = safe(v, first)
        changed = (np.abs(sv - v) > 1e-9) | (np.abs(sw - first) > 1e-9)
        changed[0] = False  # the method's own is its own layer's already
        v, w, to = np.where(changed, sv, v), np.where(changed, sw, w), np.where(
            changed, np.nan, to)
    v, first, path, headings = follow(position, yaw, wheels, reach, horizon, v, w, to, STEPS)
    t = np.linspace(0.0, horizon, STEPS + 1)
    ways = centres[:, None, :] + velocities[:, None, :] * t[None, :, None]
    edges = outline_edges(path, headings, ways, radii[:, None] + spread * t[None, :], outline)
    gaps = edges.min(axis=1)
    if gaps[0] >= margin and not threatened:
        return None
    free = np.ones(len(v), dtype=bool)
    if len(known):
        half = STEPS // 2 + 1
        near = outline_gaps(path[:, :half], headings[:, :half],
                            np.repeat(known[:, None, :], half, axis=1),
                            np.zeros((len(known), 1)), outline)
        free = near >= ROOM
    free[0] = True  # the method's own motion is its own to answer for
    closing = np.hypot(*(aim - position)) - np.hypot(*(aim - path[:, -1, :]).T)
    ok = free & (gaps >= margin)
    if ok.any():
        best = int(np.flatnonzero(ok)[np.argmax(closing[ok])])
        if best == 0:
            return None
        return float(v[best]), float(first[best]), "clear"
    # None keeps clear: put the touch off longest, then keep clearest. Once a touch is
    # certain, how deep the discs would overlap says nothing.
    touch = np.where((edges < 0.0).any(axis=1), t[np.argmax(edges < 0.0, axis=1)],
                     horizon + t[1])
    score = touch + 0.5 * np.minimum(gaps, margin) + 0.01 * closing
    stand = np.flatnonzero((v == 0.0) & (w == 0.0) & np.isnan(to))
    base = int(stand[0]) if threatened and len(stand) else 0
    best = int(np.argmax(np.where(free, score, -np.inf)))
    if score[best] < score[base] + BETTER:
        best = base
    if best == 0:
        return None
    return float(v[best]), float(first[best]), "dodge"
