"""The expert beside a policy: the twist a method would command in the policy's state.

An :class:`Expert` is a method's controller (``escape`` by default) that sees what the policy's
run sees at each update and is told the wheel command the robot really got, so that its answer
is what it would command from here, not from a run of its own. Its twist, as an action, is the
environment's ``info["expert_action"]``: what imitation learning learns from.
"""

from __future__ import annotations

import numpy as np

from apf_mj.errors import ParameterError, did_you_mean
from apf_mj.model.world import Scenario
from apf_mj.nav.controller import Controller
from apf_mj.nav.drive import WheelSpeeds
from apf_mj.nav.methods import METHOD_NAMES, Settings, controller_for
from apf_mj.nav.policy import TwistLimits
from apf_mj.sim.episode import Episode
from apf_mj.sim.sensing import RangefinderPerception


class Expert:
    """A method's controller asked, at each update, what it would command."""

    def __init__(self, method: str, settings: Settings) -> None:
        """The expert of ``method`` (one of :data:`~apf_mj.nav.methods.METHOD_NAMES`).

        Raises:
            ParameterError: ``method`` is not one of them.
        """
        if method not in METHOD_NAMES:
            raise ParameterError(f"expert: unknown method {method!r}"
                                 f"{did_you_mean(method, METHOD_NAMES, True)}; known: "
                                 f"{', '.join(METHOD_NAMES)}")
        self.method, self.settings = method, settings
        self.controller: Controller | None = None
        self.perception: RangefinderPerception | None = None

    def start(self, scenario: Scenario) -> None:
        """A new run in ``scenario``: a controller of its own, at rest."""
        settings = self.settings.for_world(bool(scenario.movers))
        self.controller = controller_for(scenario.robot, self.method, settings)
        self.controller.reset()
        self.perception = RangefinderPerception(scenario.robot)

    def action(self, episode: Episode, wheels: WheelSpeeds, limits: TwistLimits) -> np.ndarray:
        """The expert's twist at the episode's last observation, as an action (2,) float32.

        Args:
            episode: The run, just observed.
            wheels: The wheel command the robot got last [rad/s].
            limits: What an action of 1 means.
        """
        assert self.controller is not None and self.perception is not None  # started
        self.controller.wheels = wheels
        percept = self.perception.sense(episode.data)
        command = self.controller.update(episode.position, episode.yaw, episode.goal, percept,
                                         episode.dt)
        return limits.action(command.twist)
