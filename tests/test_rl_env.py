"""The Gymnasium environment: its checks, reward, ends and seeding, and its runs as the loop's."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the rl extra (gymnasium) is not installed")

import apf_mj.rl  # noqa: E402
from apf_mj.model.resources import default_robot  # noqa: E402
from apf_mj.nav.methods import Settings, controller_for  # noqa: E402
from apf_mj.rl.env import NavigateEnv  # noqa: E402
from apf_mj.rl.reward import RewardParams  # noqa: E402
from apf_mj.sim.config import RunConfig  # noqa: E402
from apf_mj.sim.loop import run  # noqa: E402

FORWARD = np.array([1.0, 0.0], dtype=np.float32)
"""Full speed ahead: from seed 0's random world's start it hits a box within a second; from
seed 3's it reaches the goal."""


def drive(env, action, steps=400):
    """Step ``action`` until the episode ends; each step's (obs, reward, term, trunc, info)."""
    seen = []
    for _ in range(steps):
        seen.append(env.step(action))
        if seen[-1][2] or seen[-1][3]:
            break
    return seen


def test_registered_with_a_time_limit_and_a_vector_entry_point():
    spec = gymnasium.spec(apf_mj.rl.ENV_ID)
    assert spec.entry_point == "apf_mj.rl.env:NavigateEnv"
    assert spec.vector_entry_point == "apf_mj.rl.vector:NavigateVectorEnv"
    assert spec.max_episode_steps == apf_mj.rl.MAX_EPISODE_STEPS


def test_check_env_passes():
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(apf_mj.rl.ENV_ID, expert="modified")
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_spaces_and_first_observation():
    env = NavigateEnv(world="empty", expert=None)
    obs, info = env.reset(seed=0)
    rays = len(env.source.files and env.source.load(env.source.files[0], 0).robot.ray_adr)
    assert obs.shape == (rays + 5,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    assert env.action_space.shape == (2,)
    assert info["status"] == "running" and info["iterations"] == 0
    # The goal lies ahead (bearing 0: cos 1, sin 0) in the empty world, at rest.
    distance = info["goal_distance"]
    assert obs[rays] == pytest.approx(distance / (distance + 2.0), rel=1e-6)
    assert obs[rays + 1] > 0.99 and abs(obs[rays + 2]) < 0.05
    assert np.all(obs[rays + 3:] == 0)
    env.close()


def test_reward_terms_are_the_weights_times_what_happened():
    weights = RewardParams(progress=2.0, collision=7.0, step=0.5, goal=3.0)
    assert weights.terms(5.0, 4.5, None) == {"progress": 1.0, "collision": 0.0, "step": -0.5,
                                             "goal": 0.0}
    assert weights.reward(5.0, 4.5, "collision") == pytest.approx(1.0 - 7.0 - 0.5)
    assert weights.reward(1.0, 1.2, "reached") == pytest.approx(-0.4 - 0.5 + 3.0)
    with pytest.raises(apf_mj.ParameterError, match="reward weight step"):
        RewardParams(step=-1.0)


def test_a_collision_terminates_with_its_penalty():
    env = NavigateEnv(expert=None, reward=RewardParams(collision=7.0, step=0.5))
    obs, info = env.reset(seed=0)
    steps = drive(env, FORWARD)
    before = steps[-2][4]["goal_distance"]
    obs, reward, terminated, truncated, info = steps[-1]
    assert terminated and not truncated
    assert info["status"] == "collision" and info["detail"].startswith("touched")
    assert steps[0][4].keys() == info.keys()  # every step's info has the same fields
    assert info["reward_terms"]["collision"] == -7.0
    assert reward == pytest.approx(before - info["goal_distance"] - 7.0 - 0.5)
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(FORWARD)


def test_reaching_the_goal_terminates_with_its_bonus():
    env = NavigateEnv(expert=None, reward=RewardParams(goal=4.0))
    env.reset(seed=3)
    *_, (obs, reward, terminated, truncated, info) = drive(env, FORWARD)
    assert terminated and not truncated and info["reached"]
    assert info["reward_terms"]["goal"] == 4.0
    assert info["goal_distance"] <= RunConfig().goal_tolerance


def test_the_time_limit_truncates():
    env = gymnasium.make(apf_mj.rl.ENV_ID, expert=None, max_episode_steps=5)
    env.reset(seed=0)
    ends = [env.step(np.zeros(2, dtype=np.float32))[2:4] for _ in range(5)]
    assert ends == [(False, False)] * 4 + [(False, True)]


def test_the_same_seed_gives_the_same_episode_and_another_another_world():
    def episode(seed):
        env = NavigateEnv(expert="modified")
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(1)
        out = [(obs, 0.0, info["world"], info["expert_action"])]
        for _ in range(60):
            obs, reward, terminated, truncated, info = env.step(
                rng.uniform(-1, 1, 2).astype(np.float32))
            out.append((obs, reward, info["world"], info["expert_action"]))
            if terminated or truncated:
                break
        env.close()
        return out

    first, again, other = episode(11), episode(11), episode(12)
    assert len(first) == len(again)
    for a, b in zip(first, again, strict=True):
        assert np.array_equal(a[0], b[0]) and a[1] == b[1] and a[2] == b[2]
        assert np.array_equal(a[3], b[3])
    assert first[0][2] != other[0][2]


def test_the_safety_layer_keeps_full_speed_ahead_off_the_box():
    env = NavigateEnv(expert=None, safety=True)
    env.reset(seed=0)
    steps = drive(env, FORWARD, steps=200)
    assert all(s[4]["status"] != "collision" for s in steps)
    assert steps[-1][4]["min_clearance"] > 0


def test_expert_action_follows_escape_to_the_goal():
    env = NavigateEnv(world="empty", expert="escape")
    obs, info = env.reset(seed=0)
    for _ in range(1000):
        action = info["expert_action"]
        assert env.action_space.contains(action)
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert info["status"] == "reached"


def test_an_episode_is_the_run_the_loop_makes_of_the_same_policy():
    env = NavigateEnv(expert=None, config=RunConfig())
    obs, info = env.reset(seed=0)
    world = info["world_file"]

    def policy(observation):
        return np.array([1.0, 0.5 * observation[-3]])

    steps = drive(env, policy(obs), steps=1)
    while not (steps[-1][2] or steps[-1][3]):
        steps += drive(env, policy(steps[-1][0]), steps=1)
    ended = steps[-1][4]
    scenario = apf_mj.load_scenario(world, default_robot())
    controller = controller_for(scenario.robot, "policy:math:cos",
                                Settings().with_values({"safety": 0}))
    controller.policy = policy
    outcome = run(scenario, controller)
    for field in ("status", "sim_time", "iterations", "path_length", "min_clearance",
                  "final_distance", "detail"):
        assert ended[field] == getattr(outcome, field), field


@pytest.mark.skipif(not __import__("importlib").util.find_spec("PIL"), reason="no Pillow")
def test_rgb_array_renders_the_chase_camera():
    env = NavigateEnv(world="empty", expert=None, render_mode="rgb_array",
                      render_size=(64, 48))
    env.reset(seed=0)
    try:
        picture = env.render()
    except apf_mj.InputError as exc:  # no offscreen OpenGL on this machine
        pytest.skip(str(exc))
    assert picture.shape == (48, 64, 3) and picture.dtype == np.uint8
    assert picture.std() > 0
    env.close()


def test_the_vector_env_steps_its_runs_as_the_single_env_steps_each():
    from apf_mj.rl.vector import NavigateVectorEnv

    envs = gymnasium.make_vec(apf_mj.rl.ENV_ID, num_envs=3, expert=None, max_episode_steps=70)
    assert isinstance(envs, NavigateVectorEnv)
    singles = [NavigateEnv(expert=None) for _ in range(3)]
    obs, infos = envs.reset(seed=5)
    for k, env in enumerate(singles):
        first, info = env.reset(seed=5 + k)
        assert np.array_equal(obs[k], first) and infos["world"][k] == info["world"]
    actions = np.array([[1.0, 0.0], [0.3, 0.2], [0.0, -0.5]], dtype=np.float32)
    ends = np.zeros(3, dtype=bool)
    ended = []
    for step in range(72):
        obs, rewards, terminated, truncated, infos = envs.step(actions)
        for k, env in enumerate(singles):
            if ends[k]:  # the vector env started it again; the single one does the same
                first, _ = env.reset()
                assert np.array_equal(obs[k], first) and rewards[k] == 0.0
                continue
            want = env.step(actions[k])
            assert np.array_equal(obs[k], want[0]) and rewards[k] == want[1]
            assert terminated[k] == want[2]
            assert truncated[k] == (want[3] or (not want[2] and env.episode.iteration >= 70))
            assert infos["status"][k] == want[4]["status"]
        ends = terminated | truncated
        ended += [(step, k, infos["status"][k]) for k in np.flatnonzero(ends)]
    assert (69, 1, "running") in ended  # the time limit, at its 70th step
    assert any(status == "collision" for _, _, status in ended)
    envs.close()


def test_vector_infos_are_gymnasiums():
    from gymnasium.vector import VectorEnv

    from apf_mj.rl.vector import gather

    class Three(VectorEnv):
        num_envs = 3

    for infos in ([{"a": 1.0, "s": "x", "d": {"p": 1.0}, "e": np.ones(2, np.float32), "i": 3},
                   None, {"a": 2.0, "s": "y", "d": {"p": 3.0}, "e": np.zeros(2, np.float32),
                          "i": 4}],
                  [{"a": 1.0, "s": "x", "e": np.ones(2, np.float32)}] * 3):
        want: dict = {}
        for i, info in enumerate(infos):
            if info is not None:
                want = Three()._add_info(want, info, i)
        got = gather(infos)
        assert sorted(got) == sorted(want)
        for key, value in want.items():
            if isinstance(value, dict):
                assert all(np.array_equal(value[k], got[key][k]) for k in value)
            else:
                assert got[key].dtype == value.dtype and np.array_equal(got[key], value), key


def test_vector_infos_kept_from_the_last_step_are_the_ones_made_anew():
    from apf_mj.rl.vector import gather

    world, start = "random_7", (1.0, 2.0, 0.5)
    kept: dict = {}
    steps = [[{"world": world, "start": start, "t": 0.02 * k, "n": k, "e": np.full(2, k)},
              {"world": "random_8" if k == 2 else world, "start": start, "t": 0.02 * k,
               "n": k, "e": np.full(2, -k)}] for k in (1, 1, 1, 2, 2)]
    for infos in steps:
        got = gather(infos, kept)
        assert got.keys() == gather(infos).keys()
        for key, value in gather(infos).items():
            assert got[key].dtype == value.dtype and np.array_equal(got[key], value), key
        got["world"][0] = "changed"  # a caller's change to one step's arrays stays there
        got["n"][0] = -1
        got["e"][0, 0] = 5.0


def test_the_safety_option_is_the_policys_and_the_expert_keeps_its_own():
    bare = NavigateEnv(world="empty", expert="escape", safety=False)
    held = NavigateEnv(world="empty", expert="escape", safety=True,
                       settings={"safety_margin": 0.06})
    assert bare.settings.safety.safety == 0 and held.settings.safety.safety == 1
    assert bare.expert.settings.safety.safety == 1
    assert held.expert.settings.safety.safety_margin == 0.06
    with pytest.raises(apf_mj.ParameterError, match="safety_margin"):
        NavigateEnv(world="empty", settings={"safety_margin": -1})


def test_an_environment_nobody_closed_leaves_no_world_files_behind():
    import gc

    from apf_mj.rl.worlds import WorldSource

    source = WorldSource("random")
    source.generate(5)
    folder = source.folder()
    assert [f.name for f in folder.iterdir()] == ["random_5.xml"]
    del source
    gc.collect()
    assert not folder.exists()
