"""Several robots in one world, one agent each: a PettingZoo ``ParallelEnv``.

Each agent is a robot of a world of several (:mod:`apf_mj.model.fleet`), named as the robot
(``r1``, ``r2``, ...), and is stepped as the single environment steps its one robot: an
:class:`~apf_mj.rl.agent.AgentRun` each, with the same observation, action, reward and info.
What they share is the physics state, advanced as every run of several robots is
(:class:`~apf_mj.sim.fleet.SharedPhysics`): every agent's action is driven, then the control
period is stepped once for all the robots still going (a step at a time with contact checks
near an obstacle or another robot), then each is observed, judged and rewarded.

An agent whose robot reaches its goal or collides is terminated, and one still going after
``max_episode_steps`` is truncated; either way it leaves :attr:`agents` after that step. Its
robot is then held still: its wheel speed command is set to zero
(:meth:`SharedPhysics.stop <apf_mj.sim.fleet.SharedPhysics.stop>`), so its wheels' velocity
servos brake it to rest, and it stays in the world as an obstacle the others see and can hit.
A collision between two robots going ends both.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from apf_mj.errors import ParameterError
from apf_mj.model.fleet import Fleet
from apf_mj.nav.methods import Settings, robot_settings
from apf_mj.nav.params import check_count
from apf_mj.nav.policy import ObservationParams
from apf_mj.rl import MAX_EPISODE_STEPS
from apf_mj.rl.agent import ACTION_SPACE, TRAINING_CONFIG, AgentRun, flag, observation_space
from apf_mj.rl.expert import Expert
from apf_mj.rl.fleet_worlds import FleetChoice, FleetSource
from apf_mj.rl.reward import RewardParams
from apf_mj.rl.worlds import WorldChoice, wanted_world
from apf_mj.sim.config import RunConfig
from apf_mj.sim.fleet import SharedPhysics, shared_runs

Step = tuple[dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool],
             dict[str, dict[str, Any]]]
"""What :meth:`NavigateParallelEnv.step` gives: observations, rewards, terminations,
truncations and infos, each by agent."""


class NavigateParallelEnv(ParallelEnv):
    """The robots of a world of several, each driven to its goal by its agent's twists.

    Args:
        worlds: A scene generated anew from each reset's seed (``swap``, ``circle``,
            ``corridor``: :mod:`apf_mj.model.fleet_scenes`), or one or more world files of
            several robots; a reset picks one from its seed.
        robot: The robot of every robot whose entry names no model.
        robots: How many robots a ``circle`` (4-8, default 8) or ``corridor`` (2-4, default
            2) scene holds.
        config: The runs' control period and ends (default: no time limit or stuck detection
            of their own).
        reward: The weights of the reward's terms, the same for every agent.
        safety: Whether the safety layer holds each agent's twists, as it holds every
            method's.
        expert: The method whose twist ``infos[agent]["expert_action"]`` gives (``escape``,
            ``modified``, ``classic``), or None for none (faster). It runs with the settings
            of a world of several robots (:meth:`~apf_mj.nav.methods.Settings.for_world`: it
            tracks the other robots as movers unless ``settings`` say ``track=0``), as ``apf-mj
            run`` runs it there.
        settings: Settings by name (as ``--set`` takes them), as for the single environment.
        observation: How the observations are scaled.
        max_episode_steps: Steps after which the agents still going are truncated [-]:
            1500, 30 s of simulated time at 50 Hz, by default; None for no limit.
        render_mode: Only None: the camera follows one robot, and a world of several has no
            picture of its own yet (as ``apf-mj run`` refuses ``--camera`` for one).
    """

    metadata = {"name": "apf_mj_navigate_v0", "render_modes": [], "render_fps": 50,
                "is_parallelizable": True}

    def __init__(self, worlds: str | Path | Sequence[str | Path] = "swap",
                 robot: str | Path = "diffbot", *, robots: int | None = None,
                 config: RunConfig = TRAINING_CONFIG, reward: RewardParams = RewardParams(),
                 safety: bool = False, expert: str | None = "escape",
                 settings: Mapping[str, float] | None = None,
                 observation: ObservationParams = ObservationParams(),
                 max_episode_steps: int | None = MAX_EPISODE_STEPS,
                 render_mode: str | None = None) -> None:
        if render_mode is not None:
            raise ParameterError(f"render_mode {render_mode!r}: the multi-agent environment "
                                 "renders nothing; the camera follows one robot, and a world "
                                 "of several has no view of its own yet")
        check_count(max_episode_steps, "max_episode_steps", none_ok=True)
        self.render_mode = None
        self.source = FleetSource(worlds, robot, robots)
        self.config, self.max_episode_steps = config, max_episode_steps
        given = Settings().with_values(settings if settings is not None else {},
                                       text=False).for_world(True)
        policy = given.with_values({"safety": 1 if flag(safety, "safety") else 0})
        probe = self.source.choose(0).fleet  # the first listed world, or seed 0's scene
        self.possible_agents: list[str] = list(probe.names)
        self.runs = {name: AgentRun(config, reward, policy,
                                    Expert(expert, given) if expert is not None else None,
                                    observation) for name in self.possible_agents}
        """Each agent's run, by name."""
        self._rays = self._ray_counts(probe)
        for index in range(len(self.source.files)):
            self._check(self.source.choose(index).fleet)
        self.observation_spaces: dict[str, spaces.Space] = {
            name: observation_space(rays) for name, rays in self._rays.items()}
        self.action_spaces: dict[str, spaces.Space] = {
            name: copy.deepcopy(ACTION_SPACE) for name in self.possible_agents}
        self.metadata = {**self.metadata, "render_fps": round(1.0 / config.control_period)}
        self.agents: list[str] = []
        self._rng: np.random.Generator | None = None
        self._physics: SharedPhysics | None = None
        self._steps = 0

    @staticmethod
    def _ray_counts(fleet: Fleet) -> dict[str, int]:
        return {m.name: len(m.scenario.robot.ray_adr) for m in fleet.members}

    def _check(self, fleet: Fleet) -> None:
        """Refuse a world whose robots are not the agents, each with its rays."""
        if self._ray_counts(fleet) != self._rays:
            raise ParameterError(f"world {fleet.world_path}: robots {', '.join(fleet.names)} "
                                 f"with their rays; the agents are "
                                 f"{', '.join(self.possible_agents)}, as in the first world")

    def observation_space(self, agent: str) -> spaces.Space:
        """The agent's observation space: the single environment's for its robot's rays."""
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        """The agent's action space: ``Box(-1, 1, (2,))``, its twist over its robot's limits."""
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Every robot at its start, in a world picked (or generated) from the seed.

        ``options={"world": K}`` takes the ``K``-th listed world, or the scene of seed ``K``,
        instead. Without a seed, the generator of the last seeded reset goes on.
        """
        if seed is not None or self._rng is None:
            self._rng, _ = seeding.np_random(seed)
        wanted = wanted_world(options, len(self.source.files) if self.source.scene is None
                              else None)
        choice = (self.source.pick(self._rng) if wanted is None
                  else self.source.choose(wanted))
        fleet = self._start(choice)
        self.agents = list(self.possible_agents)
        self._steps = 0
        observations, infos = {}, {}
        for member, episode in zip(fleet.members, self._episodes, strict=True):
            run = self.runs[member.name]
            observations[member.name] = run.start(WorldChoice(member.scenario, choice.index),
                                                  episode)
            infos[member.name] = run.step_info(None, {})
        return observations, infos

    def _start(self, choice: FleetChoice) -> Fleet:
        """The robots' runs on one new physics state, as every run of several robots starts."""
        fleet = choice.fleet
        self._check(fleet)
        noises = [robot_settings(m.scenario.robot, self.runs[m.name].settings).noise
                  for m in fleet.members]
        self._episodes, self._physics = shared_runs(fleet, self.config, noises)
        return fleet

    def step(self, actions: Mapping[str, np.ndarray]) -> Step:
        """Drive every agent's action for one control period; observe, judge and reward each.

        Args:
            actions: An action for each agent in :attr:`agents`; those of agents that are
                done are ignored.

        Raises:
            ParameterError: ``actions`` is no dict, or an agent going has no action.
            gymnasium.error.ResetNeeded: Before a reset, or once every agent is done.
        """
        physics = self._physics
        if physics is None or not self.agents:
            raise gymnasium.error.ResetNeeded("call reset() before step(), and after the end")
        if not isinstance(actions, Mapping):
            raise ParameterError(f"actions must be a dict of each agent's action, not "
                                 f"{type(actions).__name__}")
        missing = [agent for agent in self.agents if agent not in actions]
        if missing:
            raise ParameterError(f"no action for {', '.join(missing)}: every agent going "
                                 "needs one")
        index = {name: i for i, name in enumerate(self.possible_agents)}
        ended: list[str] = []
        going: list[str] = []
        for agent in self.agents:
            (ended if self.runs[agent].command(actions[agent]) else going).append(agent)
        for agent in ended:  # touching something at the start
            physics.stop(index[agent])
        stepped = physics.advance([index[a] for a in going]) if going else []
        results = {a: self.runs[a].conclude(True) for a in ended}
        results.update((a, self.runs[a].conclude(end)) for a, end in zip(going, stepped,
                                                                          strict=True))
        self._steps += 1
        out_of_time = self.max_episode_steps is not None and self._steps >= self.max_episode_steps
        observations, rewards, terminations, truncations, infos = {}, {}, {}, {}, {}
        for agent in self.agents:
            obs, reward, terminated, truncated, info = results[agent]
            truncated = truncated or (out_of_time and not terminated)
            observations[agent], rewards[agent], infos[agent] = obs, reward, info
            terminations[agent], truncations[agent] = terminated, truncated
            if terminated or truncated:
                physics.stop(index[agent])  # held still, an obstacle to the others
        self.agents = [a for a in self.agents if not (terminations[a] or truncations[a])]
        return observations, rewards, terminations, truncations, infos

    def render(self) -> None:
        """Nothing: the environment has no render mode."""
        return None

    def close(self) -> None:
        """Free the folder of generated worlds."""
        self.source.close()
