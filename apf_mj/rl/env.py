"""``apf_mj/Navigate-v0``: one robot, one world per episode, a policy's twist per step.

Each step is one controller update of the run loop's: the action goes through the drive every
method has (the safety layer if asked, the wheel limits: :func:`~apf_mj.nav.policy.drive_actions`),
the physics advances one control period, and the run's :class:`~apf_mj.sim.episode.Episode`
observes and judges it, as it does every run. The spaces are in :mod:`apf_mj.nav.policy`'s
table; docs/rl.md tells them, the reward and how to train.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from apf_mj.errors import ParameterError
from apf_mj.model.generators import RandomWorldParams
from apf_mj.model.world import Scenario
from apf_mj.nav.methods import Settings
from apf_mj.nav.policy import EXTRA, ObservationParams, PolicyController
from apf_mj.rl.expert import Expert
from apf_mj.rl.reward import RewardParams
from apf_mj.rl.worlds import RANDOM, TRAINING_WORLDS, WorldChoice, WorldSource
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.outcome import CONTEXT_FIELDS, OPTIONAL, Status
from apf_mj.sim.policy_drivers import PolicyDrivers
from apf_mj.sim.sensing import RangefinderPerception

METHOD = "policy:env"
"""The method name an environment's runs have in their outcomes."""

TRAINING_CONFIG = RunConfig(time_limit=1e6, stuck_window=1e6)
"""The runs of an environment: the loop's control period; no time limit or stuck detection of
their own, since Gymnasium's ``TimeLimit`` truncates them."""

ENDS_EPISODE = (Status.REACHED, Status.COLLISION, Status.DIVERGED)
"""How a run ends as ``terminated``; every other end (stuck, timeout) is ``truncated``."""


WALL_CLOCK = ("wall_time", "realtime_factor")
"""The outcome's fields an info leaves out: they measure the machine, not the run."""


def observation_space(rays: int) -> spaces.Box:
    """The observation space of a robot of ``rays`` rays (:mod:`apf_mj.nav.policy`'s table)."""
    low = np.zeros(rays + EXTRA, dtype=np.float32)
    low[rays + 1:] = -1.0
    return spaces.Box(low, np.ones(rays + EXTRA, dtype=np.float32), dtype=np.float32)


ACTION_SPACE = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
"""(v / v_max, omega / omega_max): the twist over the robot's limits."""


class NavigateEnv(gymnasium.Env):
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
        self.source = WorldSource(chosen, robot, random_worlds)
        self.config, self.reward_params, self.observation_params = config, reward, observation
        given = Settings().with_values(dict(settings or {}))
        self.settings = given.with_values({"safety": 1 if safety else 0})
        """The policy's settings: the ones given, the safety layer as ``safety`` asks."""
        # The expert runs as its method runs anywhere: with its safety layer, unless the
        # settings given switch it off.
        self.expert = Expert(expert, given) if expert is not None else None
        self.render_mode, self.render_size = render_mode, render_size
        self.probe = probe = self.source.pick(np.random.default_rng(0)).scenario
        """A scenario of the source's, for the spaces (and a vector environment's start)."""
        self.rays = len(probe.robot.ray_adr)
        self.observation_space = observation_space(self.rays)
        self.action_space = ACTION_SPACE
        self.metadata = {**self.metadata,
                         "render_fps": round(1.0 / config.control_period)}
        self._cameras: Any = None
        self._episode: Episode | None = None
        self.drivers: PolicyDrivers | None = None
        self.slot = 0
        """This run's place in :attr:`drivers`, which a vector environment shares."""

    def share(self, drivers: PolicyDrivers, slot: int) -> None:
        """Be run ``slot`` of ``drivers``, which observe and drive many runs together."""
        self.drivers, self.slot = drivers, slot

    def _start(self, choice: WorldChoice) -> np.ndarray:
        """A new run in the chosen world; its first observation."""
        scenario = choice.scenario
        if scenario.robot.ray_adr.shape[0] != self.rays:
            raise ParameterError(f"world {scenario.name}: its robot has "
                                 f"{len(scenario.robot.ray_adr)} rays, not {self.rays}")
        self.choice = choice
        self._episode = episode = Episode(scenario, self.config)
        self.controller = controller = self.controller_for(scenario)
        perception = RangefinderPerception(scenario.robot)
        if self.drivers is None:
            self.drivers = PolicyDrivers([episode], [controller], [perception])
        else:
            self.drivers.replace(self.slot, episode, controller, perception)
        self._every = self.config.sense_every_step
        self._judged = False
        self._ended: str | None = None
        obs = self.drivers.look([self.slot], [False])[0]
        context = {k: v for k, v in vars(episode.outcome(METHOD)).items()
                   if k in CONTEXT_FIELDS}
        # A running step's info, its keys in order and what stays the same all run long.
        self._running: dict[str, Any] = {
            "reached": False, "status": "running", "sim_time": 0.0, "iterations": 0,
            "path_length": 0.0, "min_clearance": None, "final_distance": 0.0,
            "world": scenario.name, "method": METHOD, "perception": self.config.perception,
            "detail": "", **dict.fromkeys(OPTIONAL),
            **episode.mover_measures(), **context,
            "goal_distance": 0.0, "world_index": choice.index,
            "world_file": str(scenario.world_path)}
        self._distance = episode.distance
        if self.expert is not None:
            self.expert.start(scenario)
        return obs

    def controller_for(self, scenario: Scenario) -> PolicyController:
        """The policy method's controller for this robot, the actions coming from ``step``."""
        body = scenario.robot
        heading = self.settings.heading
        if body.max_yaw_rate < heading.max_yaw_rate:
            heading = dataclasses.replace(heading, max_yaw_rate=body.max_yaw_rate)
        controller = PolicyController(
            METHOD, self.settings.apf, body.drive,
            self.settings.body.radius(body.radius, body.half_width), heading, body.outline,
            self.settings.safety, policy=None, observation=self.observation_params)
        controller.reset()
        return controller

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode in a world picked (or generated) from the seed.

        ``options={"world": K}`` takes the ``K``-th listed world, or the random world of seed
        ``K``, instead.
        """
        super().reset(seed=seed)
        wanted = (options or {}).get("world")
        if wanted is None:
            choice = self.source.pick(self.np_random)
        elif self.source.generated:
            choice = WorldChoice(self.source.generate(int(wanted)), int(wanted))
        else:
            index = int(wanted)
            choice = WorldChoice(self.source.load(self.source.files[index], index), index)
        obs = self._start(choice)
        return obs, self._info(None, {})

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Drive the action for one control period; observe, judge and reward the step."""
        ended = self.command(action)
        if not ended:
            assert self._episode is not None  # command checked
            ended = self._episode.advance(self._every)
        return self.conclude(ended)

    def command(self, action: np.ndarray) -> bool:
        """A step's first half: the action's wheel command; whether the run ended at once.

        It ends there only at the first step, if the robot touches something at its start.
        """
        episode = self._episode
        if episode is None or self._ended is not None:
            raise gymnasium.error.ResetNeeded("call reset() before step(), and after an end")
        assert self.drivers is not None  # made at the reset
        _, _, wheels = self.drivers.drive([self.slot],
                                          np.asarray(action, dtype=float).reshape(1, 2))
        return self.command_wheels(wheels[0])

    def command_wheels(self, wheels: np.ndarray) -> bool:
        """:meth:`command` with the action's wheel command (left, right) [rad/s] worked out."""
        episode = self.episode
        self._wheels = (float(wheels[0]), float(wheels[1]))
        episode.command(self._wheels, "policy")
        ended = not self._judged and episode.judge()  # the start's contacts, at the first
        self._judged = True
        return ended

    @property
    def episode(self) -> Episode:
        """The run of the episode going on."""
        assert self._episode is not None, "reset() first"
        return self._episode

    def conclude(self, ended: bool, looked: np.ndarray | None = None
                 ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """A step's second half, once the physics has advanced (unless ``ended`` before).

        The next observation, the judge's verdict on it, the reward and the info. ``looked``
        is the observation of a run that did not end, where the caller made it (a vector
        environment, for all its runs at once, with :meth:`PolicyDrivers.look`).
        """
        episode = self.episode
        outcome = None
        if ended:
            outcome = episode.outcome(METHOD)  # as the loop has it: before another look
        if looked is None:
            assert self.drivers is not None  # made at the reset
            looked = self.drivers.look([self.slot], [False])[0]
        obs = looked
        if not ended:
            ended = episode.judge()
            if ended:
                episode.command(self._wheels, "policy")  # the loop's last update, not stepped
                outcome = episode.outcome(METHOD)
        status = episode.status.value if ended else None
        terms = self.reward_params.terms(self._distance, episode.distance, status)
        self._distance = episode.distance
        self._ended = status
        info = self._info(outcome, terms)
        terminated = ended and episode.status in ENDS_EPISODE
        return obs, float(sum(terms.values())), terminated, ended and not terminated, info

    def _info(self, outcome: Any, terms: dict[str, float]) -> dict[str, Any]:
        """The step's info: the outcome's fields, the reward's terms, the expert's action."""
        episode = self._episode
        assert episode is not None
        if outcome is not None:
            record = {"reached": outcome.reached, **vars(outcome)}
            for clock in WALL_CLOCK:  # the same seed and actions give the same infos
                del record[clock]
            record.update(goal_distance=episode.distance, world_index=self.choice.index,
                          world_file=str(self.choice.scenario.world_path))
        else:  # the same fields, from the last observation
            near = episode.min_clearance
            record = self._running.copy()
            record["sim_time"] = float(episode.data.time)
            record["iterations"] = episode.iteration
            record["path_length"] = episode.path_length
            record["min_clearance"] = None if near == np.inf else near
            record["final_distance"] = record["goal_distance"] = episode.distance
            if episode.moving is not None:
                record.update(episode.mover_measures())
        record["reward_terms"] = terms
        if self.expert is not None:
            record["expert_action"] = self.expert.action(episode, self.controller.wheels,
                                                         self.controller.limits)
        return record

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
        picture: np.ndarray = self._cameras[1].pictures(self._episode.data,
                                                        self._episode.yaw)["chase"]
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
