"""What a recording knows of its run's scenario: everything but the compiled model.

A recording process (:mod:`~apf_mj.record.background`) is sent a :class:`RecordedScenario`
rather than the :class:`~apf_mj.model.world.Scenario` itself.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from apf_mj.model.movers import Mover
from apf_mj.model.robot import Robot
from apf_mj.model.world import Obstacle, Pose2D, Scenario
from apf_mj.record.robot_scene import RobotScene


@dataclasses.dataclass(frozen=True, eq=False)
class RecordedScenario:
    """A scenario as its recording needs it: all but the compiled model, and what it took of it.

    A recording process is sent this rather than the :class:`~apf_mj.model.world.Scenario`,
    whose model pickles to megabytes (the world's textures) that the run's process would pay
    to send at every start.

    Attributes:
        world_path: The world file.
        robot_path: The robot file.
        robot: The robot's parts.
        start: The robot's initial pose.
        goal: The goal position (2,) [m].
        obstacles: Every obstacle geom.
        obstacle_rgba: Each obstacle's colour, (n, 4), red, green, blue, alpha in [0, 1].
        robot_scene: The robot's geoms and frames as they are drawn.
        movers: Every mover (:class:`~apf_mj.model.movers.Mover`); none in a static world.
        mover_geoms: Each mover's first geom as it is drawn: size (3) [m] and colour (4).
    """

    world_path: Path
    robot_path: Path
    robot: Robot
    start: Pose2D
    goal: np.ndarray
    obstacles: tuple[Obstacle, ...]
    obstacle_rgba: np.ndarray
    robot_scene: RobotScene
    movers: tuple[Mover, ...] = ()
    mover_geoms: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 7)))

    @property
    def name(self) -> str:
        """Short name of the world: its file stem."""
        return self.world_path.stem

    @classmethod
    def of(cls, scenario: Scenario) -> RecordedScenario:
        """What the recording of a run of ``scenario`` needs."""
        model = scenario.model
        rgba = np.array([model.geom_rgba[o.geom] for o in scenario.obstacles],
                        dtype=float).reshape(-1, 4)
        geoms = np.array([np.r_[model.geom_size[m.geoms[0]], model.geom_rgba[m.geoms[0]]]
                          for m in scenario.movers], dtype=float).reshape(-1, 7)
        return cls(scenario.world_path, scenario.robot_path, scenario.robot, scenario.start,
                   scenario.goal, scenario.obstacles, rgba,
                   RobotScene.from_model(model, scenario.robot), scenario.movers, geoms)
