"""``apf_mj/Navigate-v0``: one robot, one world per episode, a policy's twist per step.

Each step is one controller update of the run loop's: the action goes through the drive every
method has (the safety layer if asked, the wheel limits: :func:`~apf_mj.nav.policy.drive_actions`),
the physics advances one control period, and the run's :class:`~apf_mj.sim.episode.Episode`
observes and judges it, as it does every run. The spaces are in :mod:`apf_mj.nav.policy`'s
table; docs/rl.md tells them, the reward and how to train.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from apf_mj.errors import ParameterError
from apf_mj.model.generators import RandomWorldParams
from apf_mj.nav.methods import Settings
from apf_mj.nav.policy import ObservationParams
from apf_mj.rl.agent import (
    ACTION_SPACE,
    TRAINING_CONFIG,
    AgentRun,
    check_render_size,
    flag,
    observation_space,
)
from apf_mj.rl.expert import Expert
from apf_mj.rl.reward import RewardParams
from apf_mj.rl.worlds import RANDOM, TRAINING_WORLDS, WorldChoice, WorldSource, wanted_world
from apf_mj.sim.config import RunConfig


class NavigateEnv(gymnasium.Env, AgentRun):
    """One robot driven to its goal by the agent's twists, one world per episode.

    Args:
        worlds: ``random`` (a new random world at each reset), a suite's name, ``barn:DIR``,
            or shipped world names or world files; a reset picks one from its seed.
        robot: A shipped robot's name or a robot file.
        world: One world (name or file): the same as ``worlds=[world]``.
        suite: A suite's name: the same as ``worlds=suite``.
        random_worlds: What the random worlds look like.
        config: The runs' control period and ends (default :data:`TRAINING_CONFIG`).
        reward: The weights of the reward's terms.
        safety: Whether the safety layer holds the agent's twists to stopping motions free
            of what the rays see, as it holds every method's.
        expert: The method whose twist ``info["expert_action"]`` gives (``escape``,
            ``modified``, ``classic``), or None for none (faster).
        settings: Settings by name (as ``--set`` takes them): the expert's, the heading's top
            yaw rate (what an action of 1 turns) and the safety layer's.
        observation: How the observation is scaled.
        render_mode: ``rgb_array`` for :meth:`render`'s chase-camera picture, or None.
        render_size: Its width and height [px].
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, worlds: str | Path | Sequence[str | Path] = RANDOM,
                 robot: str | Path = "diffbot", *, world: str | Path | None = None,
                 suite: str | None = None, random_worlds: RandomWorldParams = TRAINING_WORLDS,
                 config: RunConfig = TRAINING_CONFIG, reward: RewardParams = RewardParams(),
                 safety: bool = False, expert: str | None = "escape",
                 settings: Mapping[str, float] | None = None,
                 observation: ObservationParams = ObservationParams(),
                 render_mode: str | None = None, render_size: tuple[int, int] = (320, 240)
                 ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(f"render_mode {render_mode!r}: known: rgb_array")
        if world is not None and suite is not None:
            raise ParameterError("give world or suite, not both")
        chosen: str | Path | Sequence[str | Path] = (
            [world] if world is not None else suite if suite is not None else worlds)
        if render_mode is not None:
            check_render_size(render_size)
        self.source = WorldSource(chosen, robot, random_worlds)
        given = Settings().with_values(settings if settings is not None else {}, text=False)
        # The policy's settings: the ones given, the safety layer as ``safety`` asks. The
        # expert runs as its method runs anywhere: with its safety layer, unless the settings
        # given switch it off.
        policy = given.with_values({"safety": 1 if flag(safety, "safety") else 0})
        AgentRun.__init__(self, config, reward, policy,
                          Expert(expert, given) if expert is not None else None, observation)
        self.render_mode, self.render_size = render_mode, render_size
        self.probe = probe = self.source.pick(np.random.default_rng(0)).scenario
        """A scenario of the source's, for the spaces (and a vector environment's start)."""
        self.rays = len(probe.robot.ray_adr)
        self.observation_space = observation_space(self.rays)
        self.action_space = ACTION_SPACE
        self.metadata = {**self.metadata,
                         "render_fps": round(1.0 / config.control_period)}
        self._cameras: Any = None

    def _start(self, choice: WorldChoice) -> np.ndarray:
        """A new run in the chosen world (:meth:`AgentRun.start`); its first observation."""
        scenario = choice.scenario
        if scenario.robot.ray_adr.shape[0] != self.rays:
            raise ParameterError(f"world {scenario.name}: its robot has "
                                 f"{len(scenario.robot.ray_adr)} rays, not {self.rays}")
        return self.start(choice)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode in a world picked (or generated) from the seed.

        ``options={"world": K}`` takes the ``K``-th listed world, or the random world of seed
        ``K``, instead.
        """
        super().reset(seed=seed)
        wanted = wanted_world(options, None if self.source.generated else len(self.source.files))
        if wanted is None:
            choice = self.source.pick(self.np_random)
        elif self.source.generated:
            choice = WorldChoice(self.source.generate(wanted), wanted)
        else:
            choice = WorldChoice(self.source.load(self.source.files[wanted], wanted), wanted)
        obs = self._start(choice)
        return obs, self.step_info(None, {})

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Drive the action for one control period; observe, judge and reward the step."""
        ended = self.command(action)
        if not ended:
            assert self._episode is not None  # command checked
            ended = self._episode.advance(self._every)
        return self.conclude(ended)

    def render(self) -> np.ndarray | None:
        """The chase camera's picture now, (height, width, 3) uint8, in ``rgb_array`` mode."""
        if self.render_mode != "rgb_array" or self._episode is None:
            return None
        from apf_mj.record.camera import CameraOptions, Cameras

        scenario = self._episode.scenario
        if self._cameras is None or self._cameras[0] is not scenario:
            self._close_cameras()
            width, height = self.render_size
            self._cameras = (scenario, Cameras(scenario, CameraOptions(("chase",), 10.0,
                                                                       width, height)))
        picture: np.ndarray = self._cameras[1].pictures(self._episode.data)["chase"]
        return picture

    def _close_cameras(self) -> None:
        if self._cameras is not None:
            self._cameras[1].close()
            self._cameras = None

    def close(self) -> None:
        """Free the renderer and the folder of generated worlds."""
        self._close_cameras()
        self.source.close()
        super().close()
