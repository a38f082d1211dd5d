"""How a run is stepped and when it ends: :class:`RunConfig`."""

from __future__ import annotations

from dataclasses import dataclass

from apf_mj.errors import ParameterError, did_you_mean
from apf_mj.nav.params import check_numbers

MAX_STEPS_PER_UPDATE = 500
"""Most physics steps between two controller updates: a robot left alone longer is not driven."""

PERCEPTIONS = ("rangefinder", "oracle")
"""Perception modes: the robot's rangefinders, or the exact geometry for comparison."""


@dataclass(frozen=True)
class RunConfig:
    """How a run is stepped and when it ends.

    Attributes:
        control_period: Time between controller updates; rounded to whole physics steps [s].
        time_limit: Simulated time after which the run is a timeout [s].
        goal_tolerance: Distance to the goal that counts as reached [m].
        stuck_window: Time without progress after which the run is stuck; a change of the
            controller's mode starts the window again [s].
        stuck_progress: Improvement of the best goal distance that counts as progress [m].
        stuck_motion: While the controller follows a plan of its own (a mode other than
            ``field``, such as an escape), it is only stuck if it also stays within this
            distance of one spot for the window: a detour is not a stall [m].
        perception: ``rangefinder`` (default) or ``oracle``.
        sense_every_step: Evaluate the sensors at every physics step, as MuJoCo does by
            default. Off (the default), they are evaluated only in the last step before each
            controller update, the only readings the controller uses: the same readings, the
            same run, without the ray casts nobody reads.
    """

    control_period: float = 0.02
    time_limit: float = 200.0
    goal_tolerance: float = 0.15
    stuck_window: float = 30.0
    stuck_progress: float = 0.1
    stuck_motion: float = 1.0
    perception: str = "rangefinder"
    sense_every_step: bool = False

    def __post_init__(self) -> None:
        check_numbers(self, label="run setting", only=(
            "control_period", "time_limit", "goal_tolerance", "stuck_window", "stuck_progress",
            "stuck_motion"))
        if not isinstance(self.sense_every_step, bool):  # "no" would be taken as yes
            raise ParameterError(f"run setting sense_every_step must be True or False, got "
                                 f"{self.sense_every_step!r}", "sense_every_step")
        if self.perception not in PERCEPTIONS:
            raise ParameterError(
                f"unknown perception {self.perception!r}"
                f"{did_you_mean(self.perception, PERCEPTIONS, True)}; known: "
                f"{', '.join(PERCEPTIONS)}",
                "perception")

    def steps_per_update(self, timestep: float) -> int:
        """Physics steps per control period for a model ``timestep`` [s].

        Raises:
            ParameterError: The period is more than :data:`MAX_STEPS_PER_UPDATE` steps, or
                rounds to none (under half a step: it would be one step, unsaid).
        """
        steps = round(self.control_period / timestep)
        if steps < 1:
            raise ParameterError(
                f"control period {self.control_period:g} s rounds to no physics step of "
                f"{timestep:g} s; an update takes one at least (a control rate of at most "
                f"{1.0 / timestep:g} Hz)", "control_period")
        if steps > MAX_STEPS_PER_UPDATE:
            raise ParameterError(
                f"control period {self.control_period:g} s is {float(steps):.6g} physics steps "
                f"of {timestep:g} s; at most {MAX_STEPS_PER_UPDATE} are allowed (a control rate "
                f"of at least {1.0 / (MAX_STEPS_PER_UPDATE * timestep):g} Hz)", "control_period")
        return steps
