"""Batched runs: the same outcome per run as alone, and clear refusals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from apf_mj.errors import ParameterError
from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import load_scenario
from apf_mj.nav.drive import DiffDrive, HeadingParams, force_to_twist, twists
from apf_mj.nav.fields import ApfParams, modified_field, modified_forces
from apf_mj.nav.methods import Settings, controller_for
from apf_mj.nav.perception import (
    Outline,
    group_rays,
    group_scans,
    nearest_per_group,
    nearest_per_scan_group,
)
from apf_mj.nav.stacking import stack
from apf_mj.sim.batch import run_batch
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run

CONFIG = RunConfig(time_limit=15.0)


def _controller(scenario, method: str, settings: Settings | None = None):
    return controller_for(scenario.robot, method, settings)


def _alone(world: str, method: str, settings: Settings):
    scenario = load_scenario(builtin_worlds()[world], default_robot())
    return run(scenario, _controller(scenario, method, settings), CONFIG)


def _same(a, b) -> dict:
    """The fields of two outcomes that differ, wall-clock figures aside."""
    x, y = a.to_dict(), b.to_dict()
    return {k: (x[k], y[k]) for k in x if k not in ("wall_time", "realtime_factor")
            and x[k] != y[k]}


@pytest.mark.parametrize("method", ["classic", "modified"])
def test_a_batch_gives_every_run_its_outcome_alone(method):
    # Different worlds and parameters in one batch; runs end at different times.
    worlds = ["empty", "gnron", "clutter", "u_trap"]
    settings = [Settings().with_values({"eta": eta}) for eta in (2.0, 1.0, 4.0, 2.0)]
    scenarios = [load_scenario(builtin_worlds()[w], default_robot()) for w in worlds]
    controllers = [_controller(sc, method, s) for sc, s in zip(scenarios, settings, strict=True)]
    batched = run_batch(scenarios, controllers, CONFIG, threads=2)
    for world, s, outcome in zip(worlds, settings, batched, strict=True):
        assert _same(outcome, _alone(world, method, s)) == {}, world
    assert len({o.iterations for o in batched}) > 1


@pytest.mark.parametrize("threads", [1, 2])  # the periods stepped in turn, or on threads
def test_the_batch_reports_each_run_as_it_ends(threads):
    scenarios = [load_scenario(builtin_worlds()[w], default_robot()) for w in ("gnron", "empty")]
    ended = []
    outcomes = run_batch(scenarios, [_controller(s, "modified") for s in scenarios], CONFIG,
                         threads=threads, on_done=lambda i, o: ended.append((i, o)))
    assert [i for i, _ in ended] == [1, 0]  # the empty world ends first
    assert [o for _, o in sorted(ended, key=lambda e: e[0])] == outcomes
    for world, outcome in zip(("gnron", "empty"), outcomes, strict=True):
        assert _same(outcome, _alone(world, "modified", Settings())) == {}, world


def test_escape_and_shared_scenarios_are_refused():
    scenario = load_scenario(builtin_worlds()["empty"], default_robot())
    modified = _controller(scenario, "modified")
    with pytest.raises(ParameterError, match="escape.*keeps state of its own"):
        run_batch([scenario], [_controller(scenario, "escape")])
    with pytest.raises(ParameterError, match="own compiled scenario"):
        run_batch([scenario, scenario], [modified, _controller(scenario, "modified")])
    with pytest.raises(ParameterError, match="2 controllers for 1 runs"):
        run_batch([scenario], [modified, modified])
    other = load_scenario(builtin_worlds()["gnron"], default_robot())
    with pytest.raises(ParameterError, match="share one method"):
        run_batch([scenario, other], [modified, _controller(other, "classic")])


def test_observers_see_a_batched_run_as_they_see_it_alone():
    class Probe:
        def __init__(self):
            self.steps, self.ended = [], None

        def on_start(self, scenario, controller, config):
            self.controller = controller

        def on_step(self, info):
            self.steps.append((info.iteration, info.time, info.goal_distance, info.clearance,
                               info.command.twist, info.command.wheels,
                               info.percept.points.tobytes(), info.percept.labels.tobytes(),
                               info.command.obstacles.tobytes(), info.measured))

        def on_end(self, outcome):
            self.ended = outcome

    alone = Probe()
    scenario = load_scenario(builtin_worlds()["gnron"], default_robot())
    run(scenario, _controller(scenario, "modified"), CONFIG, [alone])
    probes = [Probe(), Probe()]
    scenarios = [load_scenario(builtin_worlds()[w], default_robot()) for w in ("empty", "gnron")]
    run_batch(scenarios, [_controller(s, "modified") for s in scenarios], CONFIG,
              [[probes[0]], [probes[1]]])
    assert probes[1].steps == alone.steps
    assert _same(probes[1].ended, alone.ended) == {}
    assert probes[0].ended.world == "empty" and probes[0].steps


def test_batched_kernels_match_the_single_ones_row_by_row():
    rng = np.random.default_rng(7)
    params = [ApfParams(eta=float(e)) for e in rng.uniform(0.5, 4.0, 5)]
    q = rng.uniform(-2, 2, (5, 2))
    goal = rng.uniform(-2, 2, (5, 2))
    owner = np.sort(rng.integers(0, 5, 20))
    points = q[owner] + rng.uniform(-0.6, 0.6, (20, 2))
    attractive, repulsive = modified_forces(q, goal, points, owner, stack(params))
    for i in range(5):
        alone = modified_field(q[i], goal[i], points[owner == i], params[i])
        assert np.array_equal(attractive[i], alone.attractive)
        assert np.array_equal(repulsive[i], alone.repulsive)
    heading = [dataclasses.replace(HeadingParams(), heading_gain=float(g)) for g in (1, 2, 3)]
    force, yaw, distance = rng.normal(size=(3, 2)), rng.uniform(-3, 3, 3), rng.uniform(0, 5, 3)
    origin, no_points = np.zeros((3, 2)), np.zeros((0, 2))
    goals = np.c_[distance, np.zeros(3)]
    drive, outline = stack([DiffDrive(0.05, 0.3, 12.0, 40.0)] * 3), Outline.circle(0.2)
    v, omega = twists(force, origin, yaw, goals, no_points, np.zeros(0, dtype=np.intp),
                      stack(heading), drive, outline)
    for i in range(3):
        one = force_to_twist(force[i], float(yaw[i]), float(distance[i]), heading[i])
        assert one == (v[i], omega[i])


def test_grouping_many_scans_matches_grouping_each():
    rng = np.random.default_rng(3)
    n = 36
    bearings = np.arange(n) * 2 * np.pi / n
    ranges = np.where(rng.random((6, n)) < 0.4, np.inf, rng.uniform(0.3, 3.0, (6, n)))
    ranges[0] = np.inf  # nothing seen
    ranges[1] = 1.0  # one wall all round
    points = np.stack([np.cos(bearings), np.sin(bearings)], axis=-1)[None] * \
        np.where(np.isfinite(ranges), ranges, 0.0)[..., None]
    labels = group_scans(ranges, points, 2 * np.pi / n, True)
    run_of, ray = nearest_per_scan_group(ranges, labels)
    for b in range(6):
        alone = group_rays(ranges[b], points[b], 2 * np.pi / n, True)
        assert np.array_equal(labels[b], alone)
        assert np.array_equal(ray[run_of == b], nearest_per_group(ranges[b], alone))
    assert set(labels[1]) == {0} and set(labels[0]) == {-1}
