"""The run loop's checks: exact clearance, contacts with obstacles, a state gone bad.

The lower bounds and the contact search are kernels; tests/oracles holds a NumPy form of each.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from oracles import contacts as oracles
from oracles.clearance import distance_lower_bounds

from apf_mj.model.resources import builtin_worlds, default_robot
from apf_mj.model.world import first_touch, load_scenario
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.outcome import Status
from apf_mj.sim.sensing import Clearance, ObstacleBounds, lower_bounds

SHAPES = {
    "box": "0.4 0.05 0.3", "cylinder": "0.15 0.3", "sphere": "0.2", "capsule": "0.1 0.3",
    "ellipsoid": "0.3 0.1 0.2",
}


def _world(tmp_path, seed: int):
    """A world of 12 obstacles of every kind, tilted at random, around an empty middle."""
    rng = np.random.default_rng(seed)
    geoms = []
    for k in range(12):
        kind = list(SHAPES)[k % len(SHAPES)]
        angle = rng.uniform(0, 2 * math.pi)
        radius = rng.uniform(1.0, 4.0)
        euler = " ".join(f"{a:.4f}" for a in rng.uniform(-0.6, 0.6, 2)) \
            + f" {rng.uniform(-3, 3):.4f}"
        geoms.append(f'<geom name="o{k}" type="{kind}" size="{SHAPES[kind]}" '
                     f'pos="{radius * math.cos(angle):.4f} {radius * math.sin(angle):.4f} 0.3" '
                     f'euler="{euler}"/>')
    if seed % 2:  # and a long wall, which a bounding sphere bounds badly
        geoms.append('<geom name="wall" type="box" size="6 0.1 0.5" pos="0 -4.6 0.5" '
                     'euler="0 0 0.2"/>')
    path = tmp_path / f"world_{seed}.xml"
    path.write_text(f"""<mujoco><compiler angle="radian"/><worldbody>
      <geom name="floor" type="plane" size="10 10 0.05"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="5 0 0"/>
      {''.join(geoms)}</worldbody></mujoco>""")
    return load_scenario(path, default_robot())


def _place(scenario, data, rng) -> None:
    """Put the robot somewhere at random, at any heading, and update the geoms' poses."""
    adr = scenario.robot.qpos_adr
    yaw = rng.uniform(-math.pi, math.pi)
    data.qpos[adr:adr + 2] = rng.uniform(-5, 5, 2)
    data.qpos[adr + 3:adr + 7] = [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
    mujoco.mj_kinematics(scenario.model, data)


def _distances(scenario, data) -> np.ndarray:
    fromto = np.zeros(6)
    return np.array([mujoco.mj_geomDistance(scenario.model, data, scenario.robot.footprint,
                                            o.geom, 1e6, fromto) for o in scenario.obstacles])


def _placed(tmp_path, seed: int, stream: int):
    """The clearance and data of world ``seed``, the robot put at 25 random poses in turn.

    Yields the clearance, the data and the exact distance to every obstacle, at each pose.
    """
    scenario = _world(tmp_path, seed)
    data = scenario.make_data()
    clearance = Clearance(scenario)
    rng = np.random.default_rng(stream + seed)
    for _ in range(25):
        _place(scenario, data, rng)
        yield clearance, data, _distances(scenario, data)


@pytest.mark.parametrize("seed", range(8))
def test_the_lower_bounds_bound_every_distance_and_are_the_reference(tmp_path, seed):
    scenario = _world(tmp_path, seed)
    model, data = scenario.model, scenario.make_data()
    bounds = ObstacleBounds.of(model, scenario.obstacles)
    reach = float(model.geom_rbound[scenario.robot.footprint])
    rng = np.random.default_rng(seed)
    tight = 0
    for _ in range(25):
        _place(scenario, data, rng)
        centre = data.geom_xpos[scenario.robot.footprint]
        reference = distance_lower_bounds(centre, bounds, reach)
        lower = np.empty(len(scenario.obstacles))
        least = lower_bounds(centre, *bounds, reach, lower)
        np.testing.assert_allclose(lower, reference, rtol=1e-12, atol=1e-12)
        assert least == np.argmin(lower)  # the first of the least
        exact = _distances(scenario, data)
        # A bound of the gap: geoms that overlap have a depth, which no bound limits.
        assert np.all(reference <= np.maximum(exact, 0.0) + 1e-9)
        sphere = (np.linalg.norm(bounds.pos - centre, axis=1) - bounds.rbound) - reach
        assert np.all(reference >= sphere - 1e-12)
        tight += int(np.sum(reference > sphere + 0.1))
    assert tight > 0  # the boxes bound more tightly than the spheres somewhere


@pytest.mark.parametrize("seed", range(8))
def test_the_nearest_obstacle_is_the_nearest_of_all(tmp_path, seed):
    for clearance, data, exact in _placed(tmp_path, seed, 100):
        assert clearance.nearest(data) == exact.min()
        assert clearance.nearest(data, limit=0.5) == min(0.5, exact.min())
        within, _ = clearance.within(data, 1.5)
        np.testing.assert_array_equal(np.sort(within), np.sort(exact[exact < 1.5]))


@pytest.mark.parametrize("seed", range(4))
def test_the_nearest_below_a_distance_is_exact_there_and_a_bound_beyond(tmp_path, seed):
    exact_seen = bounds_seen = 0
    for clearance, data, exact in _placed(tmp_path, seed, 200):
        nearest = exact.min()
        for past in (0.0, 0.2, 0.5, 1.0, 3.0, math.inf):
            got = clearance.nearest_below(data, past)
            if got < past:  # the loop may take it for the least clearance: exact
                assert got == nearest
                exact_seen += 1
            else:  # the least bound, past ``past``: so is the distance
                assert past <= got <= nearest + 1e-9
                bounds_seen += int(got < nearest)
    assert exact_seen and bounds_seen


def test_with_no_obstacles_the_nearest_below_is_infinite():
    scenario = load_scenario(builtin_worlds()["empty"], default_robot())
    assert Clearance(scenario).nearest_below(scenario.make_data(), 1.0) == math.inf


@pytest.mark.parametrize("seed", range(50))
def test_the_first_contact_with_an_obstacle_is_the_reference(seed):
    rng = np.random.default_rng(seed)
    ngeom = 12
    robot = rng.random(ngeom) < 0.3
    obstacle = ~robot & (rng.random(ngeom) < 0.5)
    pairs = rng.integers(0, ngeom, (int(rng.integers(0, 8)), 2)).astype(np.int32)
    assert first_touch(pairs, robot, obstacle) == oracles.first_touch(pairs, robot, obstacle)


def test_a_robot_started_against_a_box_has_touched_it(tmp_path):
    path = tmp_path / "touching.xml"
    path.write_text("""<mujoco><worldbody><geom name="floor" type="plane" size="5 5 0.05"/>
      <site name="start" pos="0 0 0"/><site name="goal" pos="3 0 0"/>
      <geom name="crate" type="box" size="0.2 0.2 0.2" pos="0.6 0 0.2"/></worldbody></mujoco>""")
    scenario = load_scenario(path, default_robot())
    episode = Episode(scenario, RunConfig())
    assert episode.touched() is None
    episode.command([10.0, 10.0], "field")
    for _ in range(500):  # full ahead into the crate
        mujoco.mj_step(scenario.model, episode.data)
        if episode._contacts.hit(episode.data):
            break
    assert episode.touched() == "crate"


def test_a_state_gone_bad_ends_the_run_as_diverged(tmp_path):
    scenario = _world(tmp_path, 0)
    episode = Episode(scenario, RunConfig())
    assert not episode.diverged()
    episode.data.qvel[0] = math.inf
    assert episode.diverged()
    assert episode.status is Status.DIVERGED and episode.detail == "non-finite state"
    episode = Episode(scenario, RunConfig())
    episode.data.qvel[0] = math.nan
    with pytest.warns(RuntimeWarning, match="MuJoCo: Nan, Inf or huge value in QVEL"):
        mujoco.mj_step(scenario.model, episode.data)  # MuJoCo resets the state and warns
    assert episode.diverged()
    assert episode.detail == "mjWARN_BADQVEL"


def test_a_diverged_run_reports_the_time_and_place_of_its_last_update(tmp_path):
    # MuJoCo resets a state it warns of: time 0, the robot back at the model's origin. The
    # outcome once reported those, not where and when the run went wrong.
    scenario = _world(tmp_path, 0)
    episode = Episode(scenario, RunConfig())
    episode.command([10.0, 10.0], "field")
    for _ in range(100):
        mujoco.mj_step(scenario.model, episode.data)
    position, _, distance, _ = episode.observe()  # the last update's observation
    episode.command([10.0, 10.0], "field")
    began = float(episode.data.time)
    assert began > 0.1 and position[0] > 0.05
    episode.data.qvel[0] = math.nan
    with pytest.warns(RuntimeWarning, match="QVEL"):
        mujoco.mj_step(scenario.model, episode.data)
    assert episode.data.time < began and episode.diverged()
    outcome = episode.outcome("modified")
    assert outcome.status == "diverged"
    assert outcome.sim_time == began
    assert outcome.final_distance == pytest.approx(distance)
