"""Every shipped MJCF compiles and steps without warnings; the robot meets its spec."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from apf_mj.model.resources import builtin_worlds, default_robot, models_dir
from apf_mj.model.robot import Robot
from apf_mj.model.world import load_scenario

ROBOT_DIRS = [p for p in sorted(models_dir().iterdir()) if p.is_dir() and p.name != "worlds"]
SCENES = sorted(models_dir().glob("*/scene.xml"))


def step_randomly(model: mujoco.MjModel, data: mujoco.MjData, seconds: float = 2.0) -> None:
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    steps = int(seconds / model.opt.timestep)
    for i in range(steps):
        if i % 50 == 0:
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)


def warnings(data: mujoco.MjData) -> list[str]:
    return [name for name, kind in mujoco.mjtWarning.__members__.items()
            if kind != mujoco.mjtWarning.mjNWARNING and data.warning[int(kind)].number > 0]


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.parent.name)
def test_scene_steps_two_seconds_without_warnings(scene: Path):
    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
    step_randomly(model, data)
    assert warnings(data) == []
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("world", sorted(builtin_worlds().values()), ids=lambda p: p.stem)
def test_world_with_robot_steps_two_seconds_without_warnings(world: Path):
    scenario = load_scenario(world, default_robot())
    data = scenario.make_data()
    step_randomly(scenario.model, data)
    assert warnings(data) == []
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("folder", ROBOT_DIRS + [models_dir() / "worlds"], ids=lambda p: p.name)
def test_every_model_folder_has_a_readme(folder: Path):
    assert (folder / "README.md").is_file()


def test_worlds_contain_no_robot_and_have_start_and_goal():
    for path in builtin_worlds().values():
        model = mujoco.MjModel.from_xml_path(str(path))
        assert model.nu == 0 and model.njnt == 0, path.name
        for site in ("start", "goal"):
            assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site) >= 0, path.name


def _robot_alone():
    model = mujoco.MjModel.from_xml_path(str(default_robot()))
    return model, Robot.from_model(model)


def test_robot_fits_its_circle_and_height():
    model, robot = _robot_alone()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ground = data.xpos[robot.body][2] - robot.drive.wheel_radius
    for g in robot.geoms:
        if g == robot.footprint:
            continue
        # The geom's axis-aligned box in the world, corners from its local box.
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        rot = data.geom_xmat[g].reshape(3, 3)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        world = data.geom_xpos[g] + (rot @ (centre + corners * half).T).T
        reach = np.hypot(world[:, 0] - data.xpos[robot.body][0],
                         world[:, 1] - data.xpos[robot.body][1])
        assert reach.max() <= 0.20 + 1e-9, model.geom(g).name
        assert world[:, 2].max() - ground <= 0.30, model.geom(g).name
    assert robot.radius <= 0.20


def test_robot_ring_has_at_least_36_rays_reaching_4_m_over_360_degrees():
    _, robot = _robot_alone()
    assert robot.ray_count >= 36
    assert robot.ray_circular
    assert np.all(robot.ray_cutoff >= 4.0)
    assert robot.ray_spacing == pytest.approx(2 * math.pi / robot.ray_count)


def test_no_ray_hits_the_robot_itself():
    scenario = load_scenario(builtin_worlds()["empty"], default_robot())
    data = scenario.make_data()
    step_randomly(scenario.model, data, seconds=1.0)
    mujoco.mj_forward(scenario.model, data)
    assert np.all(data.sensordata[scenario.robot.ray_adr] == -1)


def test_robot_dimensions_come_from_the_model():
    model, robot = _robot_alone()
    wheel = model.geom("left_wheel")
    assert robot.drive.wheel_radius == pytest.approx(wheel.size[0])
    left, right = model.body("left_wheel").pos, model.body("right_wheel").pos
    assert robot.drive.track_width == pytest.approx(abs(left[1] - right[1]))
    assert robot.drive.max_wheel_speed == pytest.approx(model.actuator("left_wheel").ctrlrange[1])
    assert robot.drive.max_wheel_accel == pytest.approx(model.numeric("wheel_accel_limit").data[0])
