"""The reward of a step, term by term, and the weights of the terms."""

from __future__ import annotations

from dataclasses import dataclass

from apf_mj.nav.params import check_numbers
from apf_mj.sim.outcome import Status


@dataclass(frozen=True)
class RewardParams:
    """The weights of the reward's terms; each step's reward is their sum.

    Attributes:
        progress: Per metre the straight-line distance to the goal shrank in the step (a step
            away from the goal costs as much) [1/m].
        collision: Taken away once, at the step the robot touches an obstacle, or the
            physics diverges [-].
        step: Taken away at every step, so that a slower way to the goal earns less [-].
        goal: Given once, at the step the robot reaches the goal [-].
    """

    progress: float = 1.0
    collision: float = 10.0
    step: float = 0.001
    goal: float = 10.0

    def __post_init__(self) -> None:
        check_numbers(self, label="reward weight", non_negative=(
            "progress", "collision", "step", "goal"))

    def terms(self, before: float, after: float, status: str | None) -> dict[str, float]:
        """Each term of one step's reward, by name.

        Args:
            before: Goal distance before the step [m].
            after: Goal distance after it [m].
            status: How the run ended in the step (a :class:`~apf_mj.sim.outcome.Status`
                value), or None if it goes on.
        """
        return {
            "progress": self.progress * (before - after),
            "collision": -self.collision if status in (Status.COLLISION, Status.DIVERGED)
            else 0.0,
            "step": -self.step,
            "goal": self.goal if status == Status.REACHED else 0.0,
        }

    def reward(self, before: float, after: float, status: str | None) -> float:
        """One step's reward: the sum of :meth:`terms`."""
        return float(sum(self.terms(before, after, status).values()))
