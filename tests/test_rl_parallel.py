"""The PettingZoo environment of several robots: its API, seeding, ends, reward and stillness."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")
pytest.importorskip("pettingzoo", reason="the rl extra (pettingzoo) is not installed")

import apf_mj.rl  # noqa: E402
from apf_mj.errors import InputError, ParameterError  # noqa: E402
from apf_mj.model.fleet_spec import RobotEntry  # noqa: E402
from apf_mj.model.mjcf import world_document  # noqa: E402
from apf_mj.rl.agent import ACTION_SPACE, observation_space  # noqa: E402
from apf_mj.rl.parallel import NavigateParallelEnv  # noqa: E402
from apf_mj.rl.reward import RewardParams  # noqa: E402
from apf_mj.sim.config import RunConfig  # noqa: E402

FORWARD = np.array([1.0, 0.0], dtype=np.float32)
STILL = np.zeros(2, dtype=np.float32)


def fleet_world(tmp_path, entries, name="pair"):
    """A world file of ``entries`` on an open floor."""
    path = tmp_path / f"{name}.xml"
    path.write_text(world_document(name, "test", 8.0, [], [],
                                   [("", e.element()) for e in entries]))
    return path


def head_on(tmp_path, gap=2.0):
    return fleet_world(tmp_path, [RobotEntry("r1", (-gap / 2, 0.0, 0.0), (gap / 2 + 2, 0.0)),
                                  RobotEntry("r2", (gap / 2, 0.0, math.pi),
                                             (-gap / 2 - 2, 0.0))])


def test_the_pettingzoo_parallel_api_test_passes():
    from pettingzoo.test import parallel_api_test

    env = apf_mj.rl.parallel_env(worlds="swap", expert=None, max_episode_steps=30)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=40)
    assert [str(w.message) for w in caught if "pettingzoo" in w.filename] == []
    env.close()


def test_agents_are_the_robots_with_the_single_envs_spaces():
    env = NavigateParallelEnv(worlds="circle", robots=4, expert=None)
    assert env.possible_agents == ["r1", "r2", "r3", "r4"]
    obs, infos = env.reset(seed=0)
    assert env.agents == env.possible_agents and set(obs) == set(infos) == set(env.agents)
    rays = len(env.runs["r1"].episode.scenario.robot.ray_adr)
    for agent in env.agents:
        assert env.observation_space(agent) == observation_space(rays)
        assert env.action_space(agent) == ACTION_SPACE
        assert env.action_space(agent) is not env.action_space("r1") or agent == "r1"
        assert env.observation_space(agent).contains(obs[agent])
        assert infos[agent]["status"] == "running" and infos[agent]["world"].startswith(
            "circle_4_")
    with pytest.raises(ParameterError, match="no action for r2"):
        env.step({"r1": STILL, "r3": STILL, "r4": STILL})
    env.close()


def test_the_same_seed_gives_the_same_episode_and_another_another_world():
    def episode(seed):
        env = NavigateParallelEnv(worlds="swap", expert="modified", max_episode_steps=50)
        obs, infos = env.reset(seed=seed)
        rng = np.random.default_rng(1)
        seen = [(obs, None, infos)]
        while env.agents:
            actions = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
            obs, rewards, _, _, infos = env.step(actions)
            seen.append((obs, rewards, infos))
        env.close()
        return seen

    first, again, other = episode(4), episode(4), episode(5)
    assert len(first) == len(again) == 51
    for (obs_a, rew_a, info_a), (obs_b, rew_b, info_b) in zip(first, again, strict=True):
        assert obs_a.keys() == obs_b.keys()
        for agent in obs_a:
            assert np.array_equal(obs_a[agent], obs_b[agent])
            assert np.array_equal(info_a[agent]["expert_action"], info_b[agent]["expert_action"])
            assert info_a[agent]["sim_time"] == info_b[agent]["sim_time"]
        assert rew_a == rew_b
    assert first[0][2]["r1"]["world"] != other[0][2]["r1"]["world"]


def test_an_agent_that_reaches_leaves_and_its_robot_is_held_still(tmp_path):
    # r2's goal is where it stands: it arrives at the first step and then stands in r1's way.
    path = fleet_world(tmp_path, [RobotEntry("r1", (-1.0, 0.0, 0.0), (3.0, 0.0)),
                                  RobotEntry("r2", (1.0, 0.0, 0.0), (1.0, 0.0))])
    env = NavigateParallelEnv(worlds=path, expert=None, reward=RewardParams(goal=4.0),
                              max_episode_steps=400)
    env.reset(seed=0)
    _, rewards, terminated, truncated, infos = env.step({"r1": FORWARD, "r2": FORWARD})
    assert terminated == {"r1": False, "r2": True} and truncated == {"r1": False, "r2": False}
    assert infos["r2"]["status"] == "reached" and infos["r2"]["reward_terms"]["goal"] == 4.0
    assert env.agents == ["r1"]
    r2 = env.runs["r2"].episode
    assert list(r2.data.ctrl[list(r2.scenario.robot.actuators)]) == [0.0, 0.0]
    where = r2.scenario.robot.pose(r2.data)[0].copy()
    while env.agents:
        _, rewards, terminated, truncated, infos = env.step({"r1": FORWARD})
        assert set(rewards) == {"r1"}
    # r1 drives into r2, which stood still until then: r1 is at fault, r2 not.
    assert terminated == {"r1": True} and infos["r1"]["status"] == "collision"
    assert "r2" in infos["r1"]["detail"] and infos["r1"]["at_fault"] is True
    assert np.allclose(r2.scenario.robot.pose(r2.data)[0], where, atol=0.05)
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step({})
    env.close()


def test_two_robots_driving_into_each_other_both_terminate_with_the_penalty(tmp_path):
    env = NavigateParallelEnv(worlds=head_on(tmp_path), expert=None,
                              reward=RewardParams(collision=7.0))
    env.reset(seed=0)
    for _ in range(200):
        _, rewards, terminated, truncated, infos = env.step({a: FORWARD for a in env.agents})
        if not env.agents:
            break
    assert terminated == {"r1": True, "r2": True} and not any(truncated.values())
    for agent, other in (("r1", "r2"), ("r2", "r1")):
        assert infos[agent]["status"] == "collision" and other in infos[agent]["detail"]
        assert infos[agent]["at_fault"] is True
        assert infos[agent]["reward_terms"]["collision"] == -7.0
        assert infos[agent]["min_mover_distance"] < 0.1
    env.close()


def test_the_reward_is_the_single_robots_term_by_term(tmp_path):
    weights = RewardParams(progress=2.0, collision=5.0, step=0.25, goal=3.0)
    # r1 drives to its goal 1.5 m ahead; r2 drives at the wall of r3 standing still.
    path = fleet_world(tmp_path, [RobotEntry("r1", (-2.0, 2.0, 0.0), (-0.5, 2.0)),
                                  RobotEntry("r2", (-1.0, -1.0, 0.0), (3.0, -1.0)),
                                  RobotEntry("r3", (0.0, -1.0, 0.0), (0.0, -3.0))], "three")
    env = NavigateParallelEnv(worlds=path, expert=None, reward=weights)
    _, infos = env.reset(seed=0)
    before = {a: infos[a]["goal_distance"] for a in env.agents}
    ends = {}
    for _ in range(400):
        going = list(env.agents)
        _, rewards, terminated, truncated, infos = env.step(
            {a: FORWARD if a != "r3" else STILL for a in going})
        for agent in going:
            status = infos[agent]["status"] if terminated[agent] or truncated[agent] else None
            want = weights.terms(before[agent], infos[agent]["goal_distance"], status)
            assert infos[agent]["reward_terms"] == want
            assert rewards[agent] == pytest.approx(sum(want.values()), abs=1e-12)
            before[agent] = infos[agent]["goal_distance"]
            if status is not None:
                ends[agent] = status
        if not env.agents:
            break
    assert ends["r1"] == "reached" and ends["r2"] == "collision" and ends["r3"] == "collision"
    env.close()


def test_the_time_limit_truncates_every_agent_still_going():
    env = NavigateParallelEnv(worlds="corridor", expert=None, max_episode_steps=5)
    env.reset(seed=1)
    for step in range(5):
        _, _, terminated, truncated, infos = env.step({a: STILL for a in env.agents})
        assert not any(terminated.values())
        assert all(truncated.values()) == (step == 4)
    assert env.agents == [] and infos["r1"]["status"] == "running"
    env.close()


def test_the_expert_brings_both_robots_of_a_corridor_home_as_the_loop_does():
    from apf_mj.model.fleet import load_fleet
    from apf_mj.model.resources import default_robot
    from apf_mj.nav.methods import Settings, controller_for
    from apf_mj.sim.fleet import run_fleet

    env = NavigateParallelEnv(worlds="corridor", expert="escape", max_episode_steps=3000)
    obs, infos = env.reset(options={"world": 1000})
    world = infos["r1"]["world_file"]
    arrived = {}
    while env.agents:
        _, _, terminated, _, infos = env.step({a: infos[a]["expert_action"] for a in env.agents})
        arrived.update((a, infos[a]["sim_time"]) for a, end in terminated.items()
                       if end and infos[a]["reached"])
    fleet = load_fleet(world, default_robot())
    settings = Settings().for_world(True)
    loop = run_fleet(fleet, [controller_for(r, "escape", settings) for r in fleet.robots],
                     RunConfig(time_limit=60.0))
    # The same robots arrive, at the same times here; the expert's twist reaches the wheels
    # rounded to the action's float32, which may shift a decision elsewhere (docs/rl.md).
    want = {name: o.sim_time for name, o in zip(loop.names, loop.outcomes, strict=True)
            if o.reached}
    assert len(arrived) == 2 and arrived.keys() == want.keys()
    assert arrived == pytest.approx(want, abs=0.5)
    env.close()


def test_render_modes_and_bad_worlds_are_refused(tmp_path, worlds):
    with pytest.raises(ParameterError, match="renders nothing"):
        NavigateParallelEnv(worlds="swap", render_mode="rgb_array")
    with pytest.raises(InputError, match="no robot entries"):
        NavigateParallelEnv(worlds=worlds["empty"])
    with pytest.raises(InputError, match="neither a scene"):
        NavigateParallelEnv(worlds="nowhere")
    with pytest.raises(ParameterError, match="robots"):
        NavigateParallelEnv(worlds="swap", robots=3)
    with pytest.raises(ParameterError, match="robots on the circle"):
        NavigateParallelEnv(worlds="circle", robots=9)
    two = head_on(tmp_path)
    three = fleet_world(tmp_path, [RobotEntry("r1", (-2.0, 0.0, 0.0), (2.0, 0.0)),
                                   RobotEntry("r3", (2.0, 2.0, 0.0), (-2.0, 2.0))], "other")
    with pytest.raises(ParameterError, match="the agents are r1, r2"):
        NavigateParallelEnv(worlds=[two, three])


def test_people_walk_among_the_agents_robots_as_in_a_run_of_several(tmp_path):
    from apf_mj.model import fleet_scenes

    path = tmp_path / "busy.xml"
    path.write_text(fleet_scenes.corridor(4, 2, 2))
    env = NavigateParallelEnv(worlds=path, expert=None, max_episode_steps=150)
    env.reset(seed=0)
    data = env.runs["r1"].episode.data
    starts = data.mocap_pos[:, :2].copy()
    while env.agents:
        _, _, _, _, infos = env.step({a: STILL for a in env.agents})
    assert (np.linalg.norm(data.mocap_pos[:, :2] - starts, axis=1) > 1.0).all()  # 3 s
    for agent in ("r1", "r2"):
        assert infos[agent]["status"] == "running"
        assert infos[agent]["min_person_distance"] > 0.0
        assert infos[agent]["min_mover_distance"] <= infos[agent]["min_person_distance"]
    assert infos["r1"]["min_person_distance"] != infos["r2"]["min_person_distance"]
    env.close()
