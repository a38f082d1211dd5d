"""The settings of the tracking of movers, and the layout of the rays it tracks through.

:class:`TrackParams` holds the tracker's settings (:mod:`apf_mj.nav.tracking`) and those of
what the methods do with its movers (:mod:`apf_mj.nav.moving`). Its default, ``track=-1``
(:data:`AUTO`), tracks in a world whose file declares movers or other robots, and leaves every
method as it is in a static world; ``track=1`` and ``track=0`` say so for any world.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.nav.params import check_numbers

AUTO = -1
"""``track``'s default: track where the world moves (:meth:`TrackParams.for_world`) [-]."""
MAX_PREDICT_HORIZON = 60.0
"""Longest ``predict_horizon`` [s]. The discs of a prediction lie half a radius apart, so
their number grows with it: a mover at 3 m/s of 0.1 m radius is 3,600 discs at 60 s, and
a horizon of 1e12 s asked for more memory than any machine has, mid-run."""


@dataclass(frozen=True)
class TrackParams:
    """Settings of the tracker of moving objects and of what the methods do with its movers.

    Attributes:
        track: 1 tracks movers and lets every part below act on them; 0 leaves every method
            as it is in a static world; -1 (:data:`AUTO`, the default) is 1 in a world that
            has movers or several robots and 0 elsewhere [-]. The world file declares its
            movers: that is the run's configuration, as a profile is, not something sensed.
        track_gap: Neighbouring hits closer than this join one segment [m].
        track_gap_factor: Or closer than this multiple of the arc between rays [-].
        track_extent: A segment longer than this is a wall, not tracked [m].
        track_radius: Smallest radius a tracked disc is taken to have [m].
        track_gate: A segment pairs with a track whose predicted centre is within this [m].
        track_memory: A track unseen for this long is dropped [s].
        track_confirm: Scans a track must be seen in before it counts [-].
        track_accel: Standard deviation of a mover's acceleration, the filter's process noise
            [m/s^2].
        track_noise: Smallest standard deviation of a measured centre [m].
        track_move: A track must have moved this far, and its radius, from where it was
            before the scan can see through that place [m].
        track_speed: A track slower than this is not taken for a mover, and a mover slower
            than this is taken to stand (no prediction, no moving repulsion) [m/s].
        track_split: 1 cuts a segment in two where its ranges, from one ray to the next, fall
            again after rising (two objects side by side, seen as one); 0 keeps it whole [-].
        track_blind: 1 takes a track born next to the edge of a scan that does not close a
            ring (come out of the blind arc) for a mover on one piece of evidence fewer; 0
            as any other [-].
        track_follow: 1 lets a track seen through once gain each further piece of evidence
            by moving on ``track_move`` the way its velocity points (within 45 degrees), faster
            than ``track_speed``, without the scan seeing through again; 0 needs the scan each
            time [-].
        track_edge: 1 lets a segment the edge of a scan that does not close a ring cuts,
            with a circle through its hits, start a track and update any, measured by the
            circle: a mover that comes up beside the Jackal from behind stays at the edge of
            its laser all the way and is otherwise never tracked; 0 (the default) lets such a
            segment update only a mover (with ``track_hold``). Indoors the ends of walls at
            the edge then start tracks too, and some become false movers [-].
        track_hold: Where the rays do not close a ring (the Jackal's 270-degree laser), a
            mover the scan loses (in the blind arc behind, or merged with a wall beside it)
            is kept this long, reported where its velocity takes it, as long as no ray sees
            through where it would be; a track unseen is paired again where its velocity has
            taken it since; and a segment the scan's edge cuts may update a mover with the
            circle through its hits. 0 drops a lost track after ``track_memory``, pairs it
            where it was last seen, and tracks no segment at the scan's edge; a ring of rays
            is always so [s].
        track_hold_spread: With ``track_hold``, a mover unseen is reported with its radius
            grown by this much per second it has been unseen [m/s].
        track_evidence: Times the scan must see through where a track was, each time from a
            place it has moved on from since the last, before it counts as a mover [-].
        track_fit: 1 reports a mover's radius from a circle fitted through its hits, where
            three or more hit it and the circle is larger than half the segment, its centre
            moved back to match; 0 from the segment's length only [-].
        track_centre: 1 measures a segment's centre by the circle fitted through its hits
            (as ``track_fit``'s), where there is one at least as large as half the segment;
            0 from the segment's middle and half its length [-].
        track_coast: 1 reports a mover unseen for a while where its velocity has taken it
            since; 0 where it was last seen [-].
        eta_move: Gain of the velocity-aware repulsion of movers (:mod:`apf_mj.nav.moving`);
            0 leaves movers to the static field [N m].
        rho0_move: Reach of that repulsion beyond the stopping distance [m].
        move_accel: The robot's largest deceleration the repulsion counts on [m/s^2].
        predict_horizon: How far ahead the safety layer predicts each mover [s], at most
            :data:`MAX_PREDICT_HORIZON`; 0 predicts nothing.
        dodge_horizon: Where standing still would let a mover reach the robot within this
            [s], the robot takes the twist that keeps clearest of the movers' ways
            (:mod:`apf_mj.nav.dodge`); 0 never dodges.
        dodge_fan: 1 dodges over the wide fan (:func:`~apf_mj.nav.dodge.wide_dodge`): up
            to the wheels' top speed, ahead and in reverse, and turns to headings each side;
            0 over the 25 twists up to the cruise speed (:func:`~apf_mj.nav.dodge.dodge_twist`)
            [-].
        dodge_spread: With the wide fan, each mover's disc grows by this much per second it
            is predicted ahead, for the turns a constant velocity does not foresee [m/s].
        dodge_release: Once dodging, the robot dodges on until standing still would leave
            it this clear of every mover's way over ``dodge_horizon``, and the dodge scores
            clearances up to this; a dodge starts at 0.3 m
            (:data:`~apf_mj.nav.dodge.ENOUGH`), and anything up to that ends it there too
            [m].
        clear_horizon: Among movers, ``escape``'s own motion is followed this far ahead
            with the robot's outline; where it would come near a mover's growing disc, the
            robot takes the motion of a sampled set that closes most on its carrot while
            keeping clear (:mod:`apf_mj.nav.keep_clear`), and this choice replaces the
            dodge [s]; 0 (the default) leaves the motion as it is.
        clear_margin: The least clearance of the robot's outline from every mover's disc that
            keeps clear over ``clear_horizon`` [m].
        clear_spread: Each mover's disc grows by this much per second it is predicted ahead
            there, for the turns a constant velocity does not foresee [m/s].
        map_movers: 1 keeps movers' hits out of the escape's map and clears the cells they
            left; 0 maps them as walls [-].
        map_clear: 1 lets escape's map forget any occupied cell whose surface point a ray
            has seen through, mover or not; 0 keeps every cell hit once, as the plain map
            does [-].
        map_through: 1 lets ``map_clear`` forget a cell only where the ray, past it, comes
            out into a cell that is not occupied before its hit's: a ray that runs along a
            wall's face to hit the face farther on does not open it; 0 clears it all the
            same [-].
        map_forget: 1 lets escape's map, among movers, forget the blobs of cells small
            enough to be a person when it shows no way to the goal, and when a robot boxed in
            has waited (:mod:`apf_mj.nav.map_forget`); 0 keeps them [-].
        map_visited: 1 lets escape's map, where ``map_forget`` forgets, also forget every
            occupied cell that lies within a mover's radius of a place a mover was reported
            at: a person's cells joined to a door's jamb form no small blob
            (:func:`~apf_mj.nav.map_forget.visited_cells`); 0 forgets only the blobs [-].
        map_way_own: 1 lets ``map_movers`` forget, along each mover's way, only the cells
            within that mover's own reported radius of it; 0 (the default) forgets those
            within the widest mover's radius and a cell more, for every mover. With 1 a
            person standing or walking by a wall leaves the wall on the map, where with 0
            each step of theirs forgets it and the plan may lead through the hole, behind the
            person; but the cells a person left by a door's jamb may stay and shut the door.
            On the tuning people worlds it gained the diffbot 3 runs of 90 and lost the Jackal
            2 of 60, with 2 more collisions at fault: off [-].
        open_speed: Among movers, ``escape`` cruises at this fraction of the robot's top
            speed where no static point it knows lies within ``open_range``, if that is faster
            than its cruise speed: 1.2 m/s for the Jackal, and for the diffbot (1 m/s) its
            cruise of 0.6 m/s, as before; 0 keeps the cruise speed everywhere [-].
        open_range: How far the ground must be clear of static points for ``open_speed`` [m].
    """

    track: int = AUTO
    track_gap: float = 0.3
    track_gap_factor: float = 1.5
    track_extent: float = 1.6
    track_radius: float = 0.1
    track_gate: float = 0.6
    track_memory: float = 0.6
    track_confirm: int = 3
    track_accel: float = 3.0
    track_noise: float = 0.03
    track_move: float = 0.3
    track_speed: float = 0.3
    track_evidence: int = 2
    track_split: int = 0
    track_blind: int = 0
    track_follow: int = 0
    track_edge: int = 0
    track_hold: float = 2.0
    track_hold_spread: float = 0.3
    track_centre: int = 0
    track_fit: int = 1
    track_coast: int = 1
    eta_move: float = 0.1
    rho0_move: float = 0.5
    move_accel: float = 1.0
    predict_horizon: float = 1.0
    dodge_horizon: float = 2.0
    dodge_fan: int = 1
    dodge_spread: float = 0.1
    dodge_release: float = 0.0
    clear_horizon: float = 0.0
    clear_margin: float = 0.15
    clear_spread: float = 0.1
    map_movers: int = 1
    map_clear: int = 1
    map_through: int = 1
    map_forget: int = 1
    map_visited: int = 1
    map_way_own: int = 0
    open_speed: float = 0.6
    open_range: float = 2.0

    def __post_init__(self) -> None:
        numbers = [f.name for f in dataclasses.fields(self) if f.name != "track"]
        check_numbers(self, only=numbers,
                      non_negative=("eta_move", "predict_horizon", "dodge_horizon", "dodge_spread",
                                    "dodge_release",
                                    "clear_horizon", "clear_margin", "clear_spread",
                                    "dodge_fan", "track_fit", "track_coast", "map_movers",
                                    "map_clear", "map_through", "map_forget", "map_visited",
                                    "map_way_own", "track_speed", "track_split", "track_blind",
                                    "track_centre", "track_follow", "track_edge", "track_hold",
                                    "track_hold_spread", "open_speed"))
        if self.predict_horizon > MAX_PREDICT_HORIZON:
            raise ParameterError(f"parameter predict_horizon must be at most "
                                 f"{MAX_PREDICT_HORIZON:g} s, got {self.predict_horizon:g}",
                                 "predict_horizon")
        if self.track not in (AUTO, 0, 1):
            raise ParameterError(f"parameter track must be -1 (auto), 0 or 1, got {self.track}")
        for name in ("map_movers", "map_clear", "map_through", "map_forget", "map_visited",
                     "map_way_own", "dodge_fan", "track_fit", "track_coast", "track_split",
                     "track_blind", "track_centre", "track_follow", "track_edge"):
            if getattr(self, name) not in (0, 1):
                raise ParameterError(f"parameter {name} must be 0 or 1, got {getattr(self, name)}")

    @property
    def tracks(self) -> bool:
        """Whether a controller built with these settings tracks movers (``track`` is 1)."""
        return self.track == 1

    def for_world(self, moving: bool) -> TrackParams:
        """These settings in a world that has movers or several robots (``moving``) or not.

        ``track=-1`` becomes 1 in a moving world and 0 in a static one; 0 and 1 stay.
        """
        if self.track != AUTO:
            return self
        return dataclasses.replace(self, track=1 if moving else 0)


@dataclass(frozen=True)
class RayLayout:
    """The rays a tracking controller's scans come from.

    Attributes:
        bearings: Each ray's bearing in the robot's frame, sorted as the scans (N,) [rad];
            None where not known.
        spacing: Angle between neighbouring rays [rad]; 0 takes it from ``bearings``.
        circular: Whether the rays close a ring.
    """

    bearings: np.ndarray | None = None
    spacing: float = 0.0
    circular: bool = True
