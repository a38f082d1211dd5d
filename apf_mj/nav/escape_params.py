"""The ``escape`` method's settings (:class:`EscapeParams`) and the planner's fixed reaches."""

from __future__ import annotations

from dataclasses import dataclass

from apf_mj.errors import ParameterError
from apf_mj.nav.params import check_numbers

PLAN_ROOM = 3.0
"""A plan marches this much beyond the robot's cost [m], in cost and straight line to the
robot: the way down from the robot only visits cheaper cells, and the robot may climb a little,
or stray, before the next plan."""
PLAN_NEAR = 0.5
"""The robot's cost is the cheapest within this reach of it [m] (its own cell may be blocked)."""
WALL_SECTORS = 32
"""Following the plan, the brake sees the nearest mapped wall in each of this many directions
within a metre of the robot's circle."""
PLAN_KEEP = 2.0
"""Within this much of the robot [m] a plan costs every cell up to its room, on the way or off
it: the 2 m in which the way starts from the nearest reachable cell in sight when the robot's
own cell is blocked."""

MAX_UNKNOWN_WEIGHT = 1e6
"""Most ``unknown_weight`` may be [-]: unknown space a million times the open's cost (the
default is 8); near 1e19 the levels of its cost no longer fit a whole number."""


@dataclass(frozen=True)
class EscapeParams:
    """Settings of the escape method.

    Attributes:
        resolution: Occupancy-grid cell size [m].
        margin: Obstacles are grown by the robot radius plus this for planning [m].
        escape_rho0: Influence distance of the repulsion while escaping [m].
        lookahead: How far down the navigation function the carrot sits [m].
        replan_period: Time between navigation-function updates while the map changes [s].
            1.5 s since issue 15's ninth round (1 s before): a quarter fewer plans, and
            the same median time to the goal on the indoor tuning worlds.
        stuck_window: Window of the stuck detector [s].
        stuck_progress: Goal-distance improvement per window that counts as progress [m].
        leave_margin: Leave the escape once this much closer to the goal than where it began [m].
        straightness: ...and the mapped way to the goal is at most this times the straight
            distance [-]. The carrot is the goal itself, within ``lookahead``, only where the
            way there is at most this times the straight distance too.
        map_margin: The grid first covers the start and goal with this much room around [m].
        comfort: The map's way keeps up to this much extra distance from obstacles where there
            is room [m]; 0 takes the shortest way.
        detour_range: Also escape, before getting stuck, when the map shows an obstacle on the
            straight line to the goal within this distance [m]; 0 waits for the detector.
        field_first: 1 follows the field while the way ahead looks clear; 0 follows the plan
            from the start and never leaves it [-].
        carve: Carve the space along the rays free on the map, each ray every ``carve``-th
            update (each update a different share of the rays); 0 maps hits only [-].
        guess_walls: 1 guesses a wall between neighbouring hits of one obstacle less than the
            robot's diameter apart; 0 does not [-].
        min_replan: Shortest time between two plans, even when the way ahead is blocked [s].
        check_ahead: Length of the way ahead checked for newly blocked cells [m].
        recover_window: Time without ``recover_motion`` of motion that starts a recovery [s].
        recover_motion: Motion that counts as getting somewhere while escaping [m].
        recover_time: How long a recovery backs out [s].
        recover_speed: Speed of backing out [m/s].
        recover_align: After backing out, a rectangle turns in place toward the way until it
            heads within this angle of it (for at most ``recover_time``), so that it does not
            drive its corner into the same jamb again; 0 does not turn [rad].
        map_reach: Mapped obstacles within this distance are also shown to the safety layer
            and the brake [m].
        map_slack: A mapped point behind the robot that this scan did not hit again is a disc
            of this radius to the safety layer: the map keeps a point per cell, and a corner
            can lie between two [m].
        unknown_weight: A plan crosses unknown space at ``1 + unknown_weight * share`` times
            the cost of the open, ``share`` the fraction of the cells seen that were occupied
            (:mod:`~apf_mj.nav.unknown`); 0 takes unknown space as open; at most
            :data:`MAX_UNKNOWN_WEIGHT` [-].
        centre_gaps: 1 aims the carrot at the middle of a gap on the way, where mapped
            surfaces lie within the robot's radius and 1.5 cells of it on both sides
            (:func:`~apf_mj.nav.gaps.tightest_gap`), not at a cell centre up to half a cell
            off it; 0 aims at the cell centres, as before issue 29. A rectangular robot's
            carrot stays on the cell centres: on the tuning mazes and offices the diffbots
            gained a run each with it, the Jackal none [-].
        noise_clear: 1, where the scans show range noise (the robot's own estimate,
            :mod:`~apf_mj.nav.roughness`), takes :data:`~apf_mj.nav.grid_cells.PASS` from an
            occupied cell each scan a ray sees through its surface point
            (:func:`~apf_mj.nav.grid_scan.clear_noise`): a return short by the noise marks
            the cell in front of a wall, carving never opens a cell a ray ended in, and the
            walls would grow a cell into the rooms; 0 keeps every such cell. Exact scans are
            mapped as without it [-].
        narrow_growth: A robot round in outline narrows its map by half a cell, once (as
            after a plan with no way), when its way to the goal has grown to more than this
            many times the least it was and by ``narrow_extra``: in a maze, a gap as wide as
            the robot that the cells shut may be the way on
            (:class:`~apf_mj.nav.escape_plan.WayGrowth`). A rectangle's map does not (the
            Jackal was boxed in at the gaps it opened). 0, the default, narrows only where no
            way is left: at 1.5 the diffbot reached two tuning mazes it timed out in, but was
            boxed in at the gaps it opened in two others, 70 of 74 either way [-].
        narrow_extra: The growth ``narrow_growth`` also asks for [m].
    """

    resolution: float = 0.1
    margin: float = 0.0
    escape_rho0: float = 0.1
    lookahead: float = 1.0
    replan_period: float = 1.5
    stuck_window: float = 5.0
    stuck_progress: float = 0.3
    leave_margin: float = 0.5
    straightness: float = 1.1
    map_margin: float = 5.0
    comfort: float = 0.5
    detour_range: float = 2.0
    field_first: int = 0
    carve: int = 4
    guess_walls: int = 1
    min_replan: float = 0.2
    check_ahead: float = 2.0
    recover_window: float = 6.0
    recover_motion: float = 0.3
    recover_time: float = 1.5
    recover_speed: float = 0.2
    recover_align: float = 0.35
    map_reach: float = 1.2
    map_slack: float = 0.05
    unknown_weight: float = 8.0
    centre_gaps: int = 1
    noise_clear: int = 1
    narrow_growth: float = 0.0
    narrow_extra: float = 10.0

    def __post_init__(self) -> None:
        check_numbers(self, non_negative=("margin", "comfort", "detour_range", "field_first",
                                          "map_slack", "carve", "guess_walls", "min_replan",
                                          "check_ahead", "recover_align", "unknown_weight",
                                          "centre_gaps", "noise_clear", "narrow_growth",
                                          "narrow_extra"))
        if self.unknown_weight > MAX_UNKNOWN_WEIGHT:  # its cost's levels overflowed beyond
            raise ParameterError(f"parameter unknown_weight must be at most "
                                 f"{MAX_UNKNOWN_WEIGHT:g}, got {self.unknown_weight:g}",
                                 "unknown_weight")
        if self.straightness < 1.0:
            raise ParameterError(f"parameter straightness must be >= 1, got {self.straightness}")
        for name in ("field_first", "guess_walls", "centre_gaps", "noise_clear"):
            if getattr(self, name) not in (0, 1):
                raise ParameterError(f"parameter {name} must be 0 or 1, got "
                                     f"{getattr(self, name)}")
