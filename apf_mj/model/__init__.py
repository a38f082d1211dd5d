"""Models: the robot, worlds, and the files they come from (MJCF, SDF, ROS maps, generators).

MuJoCo enters here: :mod:`~apf_mj.model.robot` reads a robot's parts once by name,
:mod:`~apf_mj.model.world` attaches it to a world and compiles the scene. Worlds are made by
:mod:`~apf_mj.model.generators` (scattered obstacles), :mod:`~apf_mj.model.indoor` with
:mod:`~apf_mj.model.layouts` (rooms, offices, mazes, halls; the suites of
:mod:`~apf_mj.model.indoor_suite`), :mod:`~apf_mj.model.sdf` (Gazebo) and
:mod:`~apf_mj.model.rosmap` (ROS occupancy maps, merged by :mod:`~apf_mj.model.rectangles`),
and written by :mod:`~apf_mj.model.mjcf`. :mod:`~apf_mj.model.floorplan` is the known occupancy
of a world, used to build and score worlds (never by the controller);
:mod:`~apf_mj.model.resources` finds the shipped files.
"""

from apf_mj.model.resources import (
    builtin_worlds,
    default_robot,
    layout_file,
    models_dir,
    robot_path,
    shipped_robots,
)
from apf_mj.model.robot import Robot
from apf_mj.model.world import Obstacle, Pose2D, Scenario, load_scenario

__all__ = [
    "Obstacle",
    "Pose2D",
    "Robot",
    "Scenario",
    "builtin_worlds",
    "default_robot",
    "layout_file",
    "load_scenario",
    "models_dir",
    "robot_path",
    "shipped_robots",
]
