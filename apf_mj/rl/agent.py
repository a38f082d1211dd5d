"""One agent's run: its drive, its observation, its reward and info, step by step.

An :class:`AgentRun` is what an environment steps for each robot an agent drives: the
policy method's controller (the actions coming from the agent), the run's
:class:`~apf_mj.sim.episode.Episode` that observes and judges it as it does every run, the
reward of each step (:class:`~apf_mj.rl.reward.RewardParams`) and its info (the outcome's
fields, the reward's terms, the expert's action). The single environment
(:class:`~apf_mj.rl.env.NavigateEnv`) is one; the multi-agent one
(:mod:`apf_mj.rl.parallel`) holds one per robot, on the physics state they share.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from apf_mj.errors import ParameterError
from apf_mj.model.world import Scenario
from apf_mj.nav.methods import Settings, fit_to, robot_settings
from apf_mj.nav.policy import EXTRA, ObservationParams, PolicyController
from apf_mj.rl.expert import Expert
from apf_mj.rl.reward import RewardParams
from apf_mj.rl.worlds import WorldChoice
from apf_mj.sim.config import RunConfig
from apf_mj.sim.episode import Episode
from apf_mj.sim.outcome import CONTEXT_FIELDS, OPTIONAL, Status
from apf_mj.sim.policy_drivers import PolicyDrivers
from apf_mj.sim.sensing import RangefinderPerception

METHOD = "policy:env"
"""The method name an environment's runs have in their outcomes."""

TRAINING_CONFIG = RunConfig(time_limit=1e6, stuck_window=1e6)
"""The runs of an environment: the loop's control period; no time limit or stuck detection of
their own, since the environment's step limit truncates them."""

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


def actions_of(actions: object, count: int) -> np.ndarray:
    """``count`` actions, two numbers each (v, omega), as an array (count, 2).

    Raises:
        ParameterError: ``actions`` are not ``count`` pairs of numbers.
    """
    try:
        array = np.asarray(actions, dtype=float)
    except (TypeError, ValueError):
        array = np.empty(0)
    if array.size != 2 * count or (array.ndim and array.shape[-1] != 2):
        what = "an action is two numbers (v, omega)" if count == 1 else \
            f"actions are {count} pairs of numbers (v, omega)"
        raise ParameterError(f"{what} in [-1, 1], got {actions!r}")
    return array.reshape(count, 2)


def flag(value: object, label: str) -> bool:
    """``value``, True or False (not a string such as ``"no"``, which Python takes as true).

    Raises:
        ParameterError: ``value`` is no bool, naming ``label``.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{label} must be True or False, got {value!r}")
    return bool(value)


def check_render_size(size: object) -> None:
    """Refuse a ``render_size`` that is not (width, height) of 16 to 4096 px each.

    Raises:
        ParameterError: Naming the size given.
    """
    if not (isinstance(size, (tuple, list)) and len(size) == 2 and all(
            isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 16 <= v <= 4096
            for v in size)):
        raise ParameterError(f"render_size must be (width, height), each 16 to 4096 px, got "
                             f"{size!r}")


class AgentRun:
    """One robot driven by an agent's twists: each step's drive, verdict, reward and info.

    Args:
        config: The runs' control period and ends.
        reward: The weights of the reward's terms.
        settings: The policy's settings (its heading's top yaw rate, its safety layer).
        expert: The expert whose twist ``info["expert_action"]`` gives, or None.
        observation: How the observation is scaled.
    """

    def __init__(self, config: RunConfig, reward: RewardParams, settings: Settings,
                 expert: Expert | None, observation: ObservationParams) -> None:
        for value, kind, label in ((config, RunConfig, "config"), (reward, RewardParams, "reward"),
                                   (observation, ObservationParams, "observation")):
            if not isinstance(value, kind):
                raise ParameterError(f"{label} must be {kind.__name__}, not "
                                     f"{type(value).__name__}")
        self.config, self.reward_params, self.observation_params = config, reward, observation
        self.settings, self.expert = settings, expert
        self._episode: Episode | None = None
        self.drivers: PolicyDrivers | None = None
        self.slot = 0
        """This run's place in :attr:`drivers`, which a vector environment shares."""

    def share(self, drivers: PolicyDrivers, slot: int) -> None:
        """Be run ``slot`` of ``drivers``, which observe and drive many runs together."""
        self.drivers, self.slot = drivers, slot

    def start(self, choice: WorldChoice, episode: Episode | None = None) -> np.ndarray:
        """A new run in the chosen world; its first observation.

        ``episode`` is the run's bookkeeping where the caller made it (on a physics state
        several robots share); a run of its own (:class:`Episode` of the scenario) if not.
        """
        scenario = choice.scenario
        self.choice = choice
        self.controller = controller = self.controller_for(scenario)
        if episode is None:
            episode = Episode(scenario, self.config, controller.scan_noise)
        self._episode = episode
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
        settings = robot_settings(body, self.settings)
        controller = PolicyController(
            METHOD, settings.apf, body.drive, settings.body.radius(body.radius, body.half_width),
            settings.heading, body.outline, settings.safety, policy=None,
            observation=self.observation_params)
        controller.reset()
        return fit_to(controller, body, settings)

    def command(self, action: np.ndarray) -> bool:
        """A step's first half: the action's wheel command; whether the run ended at once.

        It ends there only at the first step, if the robot touches something at its start.
        """
        episode = self._episode
        if episode is None or self._ended is not None:
            raise gymnasium.error.ResetNeeded("call reset() before step(), and after an end")
        assert self.drivers is not None  # made at the reset
        _, _, wheels = self.drivers.drive([self.slot], actions_of(action, 1))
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
        info = self.step_info(outcome, terms)
        terminated = ended and episode.status in ENDS_EPISODE
        return obs, float(sum(terms.values())), terminated, ended and not terminated, info

    def step_info(self, outcome: Any, terms: dict[str, float]) -> dict[str, Any]:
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
            if episode.robot_gap is not None:  # the other robots are movers to it too
                gaps = [g for g in (record["min_mover_distance"], episode.robot_gap)
                        if g is not None]
                record["min_mover_distance"] = min(gaps)
        record["reward_terms"] = terms
        if self.expert is not None:
            record["expert_action"] = self.expert.action(episode, self.controller.wheels,
                                                         self.controller.limits)
        return record
