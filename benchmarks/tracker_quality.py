"""How well the tracker follows the movers of a suite: its reports against the true movers.

Each world of ``--suite`` is driven by ``escape`` (``--drive``: plain by default, so that the
robot's way does not depend on the tracker measured). A tracker of its own
(:class:`~apf_mj.nav.tracking.Tracker`, with ``--set`` settings) takes the robot's scans at
every update, as a tracking controller would; ``--closed`` measures instead the tracker of
the controller itself, driven with ``track=1`` and the same settings. The robot knows only its
rays: the true movers (their mocap poses, velocities by finite difference over a period) are
used for the measurement only.

At each update, a ray *sees* a mover where its hit lies within 5 cm of the mover's
footprint. Each reported mover is matched to the true movers its segment's rays see (or, if
the rays lost it this scan, to the true mover whose centre is within its radius and 0.5 m).
Per robot it prints:

- **latency**: from a mover coming into a ray's view (after 1 s out of every ray's view, or
  at the start) to its first report, median and p90, over the appearances reported; the
  share reported, and how many came within 1 m of the robot's edge unreported (*late*);
  separately for slow movers (under 0.6 m/s when they came into view) and for those that came
  into view at the edge of a scan that does not close a ring (from a blind arc);
- **velocity error**: of each report matched to one mover, median and p90, over every report,
  over the first 0.5 s of each track's reports, and over the movers within 2 m of the
  robot's edge;
- **centre error**: of each report matched to one mover, median and p90;
- **merges**: tracks whose segment's rays saw two movers at once (each track counted once),
  and the reports among them;
- **false movers**: reported tracks whose rays saw no mover (walls, posts taken for movers).

::

    python benchmarks/tracker_quality.py --suite dynamic-tuning --robots diffbot,jackal
    python benchmarks/tracker_quality.py --robots jackal --set track_evidence=1 --json out.json

With ``--scans PREFIX`` the first call keeps each robot's shadow runs (their scans and true
movers) in ``PREFIX-ROBOT.npz``; later calls with the same prefix replay them through a
tracker of their own settings, in seconds, without running a world again::

    python benchmarks/tracker_quality.py --scans /tmp/dyn --set track_split=1
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from apf_mj.bench.suite import resolve_suites
from apf_mj.cli import common
from apf_mj.cli.main import guarded
from apf_mj.errors import InputError
from apf_mj.model.resources import robot_path
from apf_mj.model.world import Scenario, load_scenario
from apf_mj.nav.controller import Controller
from apf_mj.nav.methods import Settings, controller_for, robot_settings
from apf_mj.nav.tracking import Tracker
from apf_mj.outputs import check_target, write_whole
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import StepInfo, run
from apf_mj.sim.outcome import Outcome

SEES = 0.05
"""A hit within this of a mover's footprint is a ray seeing it [m]."""

AWAY = 1.0
"""A mover out of every ray's view this long comes into view anew [s]."""

LATE = 1.0
"""A mover that comes this near the robot's edge before its first report is late [m]."""

SLOW = 0.6
"""A mover slower than this when it comes into view is slow [m/s]."""

EARLY = 0.5
"""A track's reports within this of its first are its early ones [s]."""

NEAR = 2.0
"""A mover within this of the robot's edge is near [m]."""


@dataclass
class Appearance:
    """One mover's coming into view, until its first report."""

    start: float
    slow: bool
    blind: bool
    nearest: float = math.inf
    latency: float | None = None
    last_seen: float = 0.0


@dataclass
class Tally:
    """What one robot's runs added up to."""

    appearances: list[Appearance] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)
    early_errors: list[float] = field(default_factory=list)
    near_errors: list[float] = field(default_factory=list)
    place_errors: list[float] = field(default_factory=list)
    merged_tracks: int = 0
    merged_reports: int = 0
    false_tracks: int = 0
    false_reports: int = 0
    reports: int = 0
    updates: int = 0
    runs: int = 0
    reached: int = 0
    collisions: int = 0


class Compare:
    """One run's comparison of a tracker's reports with the true movers, update by update.

    Attributes:
        tally: What the robot's runs add up to.
        circular: Whether the robot's rays close a ring.
        edge: The radius of the robot's footprint circle [m].
        radius: Each mover's radius (M,) [m].
    """

    def __init__(self, tally: Tally, circular: bool, edge: float, radius: np.ndarray) -> None:
        """Compare for one run, adding to ``tally``."""
        self.tally, self.circular, self.edge, self.radius = tally, circular, edge, radius
        self.open: dict[int, Appearance] = {}
        self.last: np.ndarray | None = None
        self.first_report: dict[int, float] = {}
        self.merged: set[int] = set()
        self.false: set[int] = set()

    def step(self, tracker: Tracker, now: float, position: np.ndarray, hits: np.ndarray,
             truth: np.ndarray, dt: float) -> None:
        """Compare ``tracker``'s reports after the scan of ``hits`` with the movers ``truth``."""
        known = self.last is not None
        velocity = (truth - self.last) / dt if known else np.zeros_like(truth)
        self.last = truth
        tally = self.tally
        tally.updates += 1
        # Which mover each ray sees, -1 none.
        gaps = np.hypot(hits[:, None, 0] - truth[None, :, 0],
                        hits[:, None, 1] - truth[None, :, 1]) - self.radius[None, :]
        near = np.where(np.isfinite(gaps), gaps, np.inf)
        sees = np.where(near.min(axis=1, initial=np.inf) < SEES,
                        near.argmin(axis=1) if len(self.radius) else -1, -1)
        edge = np.hypot(*(truth - position[None, :2]).T) - self.radius - self.edge
        self._appear(sees, velocity, edge, now)
        state, segments, owner = tracker.state, tracker.segments, tracker.owner
        slot_of = {int(state.ident[t]): t for t in np.flatnonzero(state.alive)}
        # Merges over every track this scan saw.
        for s in np.flatnonzero(owner >= 0):
            seen = set(sees[segments.of_ray == s].tolist()) - {-1}
            if len(seen) >= 2:
                self.merged.add(int(state.ident[owner[s]]))
        movers = tracker.movers
        for k, ident in enumerate(movers.idents.tolist()):
            tally.reports += 1
            t = slot_of.get(int(ident), -1)
            segs = np.flatnonzero(owner == t) if t >= 0 else np.zeros(0, dtype=np.int64)
            if len(segs):
                seen = set(sees[segments.of_ray == segs[0]].tolist()) - {-1}
            else:  # lost this scan: the mover it is near, if any
                d = np.hypot(*(truth - movers.centres[k][None, :]).T)
                seen = {int(j) for j in np.flatnonzero(d < self.radius + 0.5)}
            if not seen:
                self.false.add(int(ident))
                tally.false_reports += 1
                continue
            if len(seen) >= 2:
                tally.merged_reports += 1
                continue
            j = seen.pop()
            start = self.first_report.setdefault(int(ident), now)
            error = float(np.hypot(*(movers.velocities[k] - velocity[j])))
            tally.place_errors.append(float(np.hypot(*(movers.centres[k] - truth[j]))))
            if known:
                tally.errors.append(error)
                if now - start <= EARLY:
                    tally.early_errors.append(error)
                if edge[j] < NEAR:
                    tally.near_errors.append(error)
            appearance = self.open.get(j)
            if appearance is not None and appearance.latency is None:
                appearance.latency = now - appearance.start

    def _appear(self, sees: np.ndarray, velocity: np.ndarray, edge: np.ndarray, now: float
                ) -> None:
        """Open, follow and close each mover's appearances."""
        n = len(sees)
        for j in range(len(self.radius)):
            rays = np.flatnonzero(sees == j)
            appearance = self.open.get(j)
            if len(rays):
                if appearance is None or now - appearance.last_seen > AWAY:
                    if appearance is not None:
                        self.tally.appearances.append(appearance)
                    blind = not self.circular and bool(rays.min() == 0 or rays.max() == n - 1)
                    appearance = Appearance(now, float(np.hypot(*velocity[j])) < SLOW, blind)
                    self.open[j] = appearance
                appearance.last_seen = now
            if appearance is not None and appearance.latency is None:
                appearance.nearest = min(appearance.nearest, float(edge[j]))

    def end(self, reached: bool, collided: bool) -> None:
        """Close the open appearances; count the run."""
        tally = self.tally
        tally.appearances.extend(self.open.values())
        tally.merged_tracks += len(self.merged)
        tally.false_tracks += len(self.false)
        tally.runs += 1
        tally.reached += int(reached)
        tally.collisions += int(collided)


class Watcher:
    """An observer that compares a tracker's reports with the true movers at each update.

    It keeps the run's scans and true movers in ``kept`` where ``keep`` is set, for
    :func:`replay`.
    """

    def __init__(self, scenario: Scenario, tally: Tally, settings: Settings, closed: bool,
                 keep: bool = False) -> None:
        """Watch the runs of ``scenario``, adding to ``tally``."""
        robot = scenario.robot
        self.closed, self.keep = closed, keep
        # The robot file's tracker settings where the run gave none, as its controller has.
        self.tracker = Tracker(robot_settings(robot, settings).track, robot.ray_bearings,
                               robot.ray_spacing, robot.ray_circular)
        self.mocap = np.array([m.mocap for m in scenario.movers], dtype=np.int64)
        radius = np.array([m.radius for m in scenario.movers], dtype=float)
        self.compare = Compare(tally, robot.ray_circular, float(robot.radius), radius)
        self.kept: dict[str, list] = {"time": [], "position": [], "yaw": [], "hits": [],
                                      "ranges": [], "truth": []}
        self.radius = radius

    def on_start(self, scenario: Scenario, controller: Controller, config: RunConfig) -> None:
        """Take the controller's tracker where the tracker measured is its own."""
        self.dt = config.control_period
        if self.closed:
            self.tracker = controller.sight.tracker  # type: ignore[attr-defined]

    def on_step(self, info: StepInfo) -> None:
        """Compare this update's reports with the true movers."""
        truth = np.array(info.data.mocap_pos[self.mocap, :2])
        hits, ranges = info.percept.hits, info.percept.ranges
        if not self.closed:
            self.tracker.update(info.position, info.yaw, hits, ranges, self.dt)
        if self.keep:
            for name, value in (("time", info.time), ("position", info.position[:2]),
                                ("yaw", info.yaw), ("hits", hits), ("ranges", ranges),
                                ("truth", truth)):
                self.kept[name].append(np.array(value, dtype=float))
        self.compare.step(self.tracker, info.time, info.position, hits, truth, self.dt)

    def on_end(self, outcome: Outcome) -> None:
        """Close the comparison."""
        self.reached, self.collided = outcome.reached, outcome.status == "collision"
        self.compare.end(self.reached, self.collided)


def _quantiles(values: list[float]) -> tuple[float, float]:
    """Median and 90th percentile, NaN where there are none."""
    if not values:
        return math.nan, math.nan
    return float(np.median(values)), float(np.percentile(values, 90))


def summary(tally: Tally) -> dict[str, float | int]:
    """The numbers printed for one robot."""
    out: dict[str, float | int] = {"runs": tally.runs, "reached": tally.reached,
                                   "collisions": tally.collisions, "updates": tally.updates}
    groups = {"all": tally.appearances,
              "slow": [a for a in tally.appearances if a.slow],
              "blind": [a for a in tally.appearances if a.blind]}
    for name, group in groups.items():
        lat = [a.latency for a in group if a.latency is not None]
        out[f"{name}_appearances"] = len(group)
        out[f"{name}_reported"] = len(lat)
        out[f"{name}_latency_median"], out[f"{name}_latency_p90"] = _quantiles(lat)
        out[f"{name}_late"] = sum(1 for a in group if a.nearest < LATE)
    out["error_median"], out["error_p90"] = _quantiles(tally.errors)
    out["early_error_median"], out["early_error_p90"] = _quantiles(tally.early_errors)
    out["near_error_median"], out["near_error_p90"] = _quantiles(tally.near_errors)
    out["place_error_median"], out["place_error_p90"] = _quantiles(tally.place_errors)
    out["reports"] = tally.reports
    out["merged_tracks"], out["merged_reports"] = tally.merged_tracks, tally.merged_reports
    out["false_tracks"], out["false_reports"] = tally.false_tracks, tally.false_reports
    return out


def measure(robot: str, suite: str, values: dict[str, str], drive: dict[str, str],
            closed: bool, time_limit: float, worlds: list[int] | None, scans: str) -> dict:
    """Run every world of ``suite`` with ``robot``; the summary of its tracker.

    Where ``scans`` names a file (shadow runs only), the runs' scans and true movers are
    kept in it, and a later call with the same file replays them through the tracker
    instead of running the worlds again.
    """
    settings = Settings().with_values({**values, "track": 1})
    if scans and not closed and Path(scans).exists():
        return replay(scans, settings)
    driving = Settings().with_values({**values, "track": 1} if closed else drive)
    tally = Tally()
    kept: dict[str, np.ndarray] = {}
    files = resolve_suites([suite])
    for i, world in enumerate(files):
        if worlds is not None and i not in worlds:
            continue
        scenario = load_scenario(world, robot_path(robot))
        watcher = Watcher(scenario, tally, settings, closed, keep=bool(scans))
        run(scenario, controller_for(scenario.robot, "escape", driving),
            RunConfig(time_limit=time_limit), [watcher])
        if scans:
            robot_body = scenario.robot
            kept.update({f"{i}/{name}": np.array(value) for name, value in watcher.kept.items()})
            kept[f"{i}/radius"] = watcher.radius
            kept[f"{i}/end"] = np.array([watcher.reached, watcher.collided])
            kept["bearings"] = np.asarray(robot_body.ray_bearings, dtype=float)
            kept["layout"] = np.array([robot_body.ray_spacing, robot_body.ray_circular,
                                       robot_body.radius, watcher.dt])
    if scans and not closed:
        kept["suite"] = np.array(suite)
        np.savez_compressed(scans, **kept)
    return {**summary(tally), "suite": suite}


def replay(scans: str, settings: Settings) -> dict:
    """The summary of a tracker of ``settings`` over the runs kept in ``scans``."""
    tally = Tally()
    with np.load(scans) as kept:
        data = {name: kept[name] for name in kept.files}
    spacing, circular, edge, dt = data["layout"]
    runs = sorted({int(name.split("/")[0]) for name in data if "/" in name})
    for i in runs:
        tracker = Tracker(settings.track, data["bearings"], float(spacing), bool(circular))
        compare = Compare(tally, bool(circular), float(edge), data[f"{i}/radius"])
        for k, now in enumerate(data[f"{i}/time"]):
            position, hits = data[f"{i}/position"][k], data[f"{i}/hits"][k]
            tracker.update(position, float(data[f"{i}/yaw"][k]), hits,
                           data[f"{i}/ranges"][k], float(dt))
            compare.step(tracker, float(now), position, hits, data[f"{i}/truth"][k],
                         float(dt))
        reached, collided = data[f"{i}/end"]
        compare.end(bool(reached), bool(collided))
    # kept since the scans named their suite; older files did not
    suite = str(data["suite"]) if "suite" in data else "(a suite the scans do not name)"
    return {**summary(tally), "suite": suite}


def main() -> None:
    """Print a table of each robot's numbers."""
    parser = common.Parser(prog="tracker_quality.py", description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="dynamic-tuning")
    parser.add_argument("--robots", default="diffbot,jackal")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        type=common.assignment,
                        help="a tracker setting (and, with --closed, the controller's)")
    parser.add_argument("--drive", action="append", default=[], metavar="NAME=VALUE",
                        type=common.assignment,
                        help="a setting of the escape that drives the robot (plain: track=0)")
    parser.add_argument("--closed", action="store_true",
                        help="measure the controller's own tracker, driving with track=1")
    parser.add_argument("--time-limit", type=common.positive, default=200.0)
    parser.add_argument("--worlds", type=common.comma_list(common.whole_number), default=None,
                        help="indices into the suite, e.g. 0,3,7")
    parser.add_argument("--json", type=common.file_path, default=None,
                        help="also write the numbers to this file")
    parser.add_argument("--scans", default="", metavar="PREFIX",
                        help="keep each robot's runs in PREFIX-ROBOT.npz, or replay them "
                             "from there if it exists (shadow runs only)")
    args = parser.parse_args()
    if args.json:  # refused now, not after the runs
        check_target(args.json, overwrite=True, label="--json")
    worlds = args.worlds
    if worlds is not None:
        count = len(resolve_suites([args.suite]))
        beyond = [i for i in worlds if not 0 <= i < count]
        if beyond:
            raise InputError(f"--worlds: {', '.join(map(str, beyond))}: not an index of suite "
                             f"{args.suite} ({count} worlds, 0 to {count - 1})")
    results = {}
    for robot in args.robots.split(","):
        results[robot] = measure(robot, args.suite, dict(args.set), dict(args.drive),
                                 args.closed, args.time_limit, worlds,
                                 f"{args.scans}-{robot}.npz" if args.scans else "")
        r = results[robot]
        print(f"## {robot}: {r['suite']}, {r['runs']} runs ({r['reached']} reached, "
              f"{r['collisions']} collisions), {'closed' if args.closed else 'shadow'}")
        for name in ("all", "slow", "blind"):
            if not r[f"{name}_appearances"]:
                continue
            print(f"latency {name}: {r[f'{name}_reported']}/{r[f'{name}_appearances']} "
                  f"reported, median {r[f'{name}_latency_median']:.2f} s, p90 "
                  f"{r[f'{name}_latency_p90']:.2f} s, late {r[f'{name}_late']}")
        print(f"velocity error: median {r['error_median']:.2f}, p90 {r['error_p90']:.2f} m/s; "
              f"first {EARLY} s: median {r['early_error_median']:.2f}, p90 "
              f"{r['early_error_p90']:.2f} m/s; within {NEAR} m: median "
              f"{r['near_error_median']:.2f}, p90 {r['near_error_p90']:.2f} m/s")
        print(f"centre error: median {r['place_error_median']:.2f}, p90 "
              f"{r['place_error_p90']:.2f} m")
        print(f"merges: {r['merged_tracks']} tracks, {r['merged_reports']} of "
              f"{r['reports']} reports; false movers: {r['false_tracks']} tracks, "
              f"{r['false_reports']} reports", flush=True)
    if args.json:
        said = {key: [f"{name}={value}" for name, value in getattr(args, key)]
                for key in ("set", "drive")}  # as given, NAME=VALUE
        suites = ",".join(sorted({r["suite"] for r in results.values()}))  # replays: theirs
        write_whole(args.json, json.dumps({"suite": suites, **said, "closed": args.closed,
                                           "robots": results}, indent=1), overwrite=True,
                    label="--json")


if __name__ == "__main__":
    raise SystemExit(guarded(main, "tracker_quality.py"))
