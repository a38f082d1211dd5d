"""Every shipped MJCF compiles and steps without warnings; the robot meets its spec."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from apf_mj.model.resources import builtin_worlds, default_robot, models_dir, shipped_robots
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


JACKAL = models_dir() / "jackal" / "jackal.xml"


def _jackal():
    model = mujoco.MjModel.from_xml_path(str(JACKAL))
    return model, Robot.from_model(model)


def _in_base(model, data, robot, g):
    """Corners of geom ``g``'s local bounding box, in base_link."""
    centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    world = data.geom_xpos[g] + (data.geom_xmat[g].reshape(3, 3) @ (centre + corners * half).T).T
    rot = data.xmat[robot.body].reshape(3, 3)
    return (world - data.xpos[robot.body]) @ rot


def test_jackal_collides_through_gazebos_shapes():
    model, robot = _jackal()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    chassis = _in_base(model, data, robot, model.geom("chassis").id)
    np.testing.assert_allclose(chassis.min(axis=0), [-0.21, -0.155, 0.0], atol=1e-9)
    np.testing.assert_allclose(chassis.max(axis=0), [0.21, 0.155, 0.184], atol=1e-9)
    for name, x, y in (("front_left", 0.131, 0.1878), ("rear_left", -0.131, 0.1878),
                       ("front_right", 0.131, -0.1878), ("rear_right", -0.131, -0.1878)):
        # The collision shape: fixed to the chassis, frictionless.
        g = model.geom(f"{name}_wheel_contact").id
        assert int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_CYLINDER
        assert model.geom_bodyid[g] == robot.body
        np.testing.assert_allclose(model.geom_size[g, :2], [0.098, 0.02])
        box = _in_base(model, data, robot, g)
        np.testing.assert_allclose(box.mean(axis=0)[:2], [x, y], atol=1e-9)
        np.testing.assert_allclose(np.ptp(box, axis=0), [0.196, 0.04, 0.196], atol=1e-9)
        assert model.geom_friction[g, 0] == 0 and model.geom_priority[g] == 1
        # The drawn wheel in the same place turns with its drive wheel and collides with nothing.
        drawn = model.geom(f"{name}_wheel").id
        assert model.geom_contype[drawn] == 0 and model.geom_conaffinity[drawn] == 0
        np.testing.assert_allclose(_in_base(model, data, robot, drawn), box, atol=1e-9)
        assert model.body(f"{name}_wheel").jntnum[0] == 1
    assert robot.drive.max_speed == pytest.approx(2.0, abs=1e-3)
    assert robot.max_yaw_rate == pytest.approx(4.0)
    assert model.body_subtreemass[robot.body] == pytest.approx(18.431)


def test_jackal_footprint_is_its_collision_outline():
    model, robot = _jackal()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    colliding = [g for g in robot.geoms if model.geom_contype[g] or model.geom_conaffinity[g]]
    boxes = [_in_base(model, data, robot, g) for g in colliding]
    low = np.min([b.min(axis=0) for b in boxes], axis=0)
    high = np.max([b.max(axis=0) for b in boxes], axis=0)
    outline = robot.outline
    assert outline.rectangle
    np.testing.assert_allclose(low[:2], [-outline.half_length, -outline.half_width], atol=1e-9)
    np.testing.assert_allclose(high[:2], [outline.half_length, outline.half_width], atol=1e-9)
    assert (outline.half_length, outline.half_width) == pytest.approx((0.229, 0.2078))
    # Every point of the outline is inside some colliding shape, seen from above.
    xs = np.linspace(-outline.half_length, outline.half_length, 41)
    ys = np.linspace(-outline.half_width, outline.half_width, 41)
    for x in xs:
        for y in ys:
            assert any(b[:, 0].min() - 1e-9 <= x <= b[:, 0].max() + 1e-9
                       and b[:, 1].min() - 1e-9 <= y <= b[:, 1].max() + 1e-9
                       for b in boxes), (x, y)


def _drive(model, robot, v, omega, seconds=2.0):
    """Yaw rate [rad/s], speed [m/s] and path radius [m] over the second half of a drive."""
    data = mujoco.MjData(model)
    drive = robot.drive
    half = 0.5 * drive.track_width * omega
    data.ctrl[list(robot.actuators)] = ((v - half) / drive.wheel_radius,
                                        (v + half) / drive.wheel_radius)
    steps = int(seconds / model.opt.timestep)
    poses = []
    for _ in range(steps):
        mujoco.mj_step(model, data)
        xy, yaw = robot.pose(data)
        poses.append((xy[0], xy[1], yaw))
    poses = np.array(poses[steps // 2:])
    span = (len(poses) - 1) * model.opt.timestep
    rate = (np.unwrap(poses[:, 2])[-1] - poses[0, 2]) / span
    speed = np.sum(np.hypot(*np.diff(poses[:, :2], axis=0).T)) / span
    return rate, speed, warnings(data)


@pytest.mark.parametrize("v, omega", [(0.0, 2.0), (0.0, 4.0), (1.0, 1.0), (0.5, 2.0), (2.0, 0.0)])
def test_jackal_drives_like_a_differential_drive(v, omega):
    scene = mujoco.MjModel.from_xml_path(str(models_dir() / "jackal" / "scene.xml"))
    robot = Robot.from_model(scene)
    rate, speed, warned = _drive(scene, robot, v, omega)
    assert warned == []
    assert rate == pytest.approx(omega, abs=0.03 * max(abs(omega), 1.0))
    assert speed == pytest.approx(v, abs=0.03 * max(v, 0.1))


def test_footprint_height_is_the_geoms_height_whatever_its_shape():
    import mujoco

    from apf_mj.model.resources import robot_path
    from apf_mj.model.robot import Robot, footprint_height

    for name in ("diffbot", "jackal"):
        model = mujoco.MjModel.from_xml_path(str(robot_path(name)))
        robot = Robot.from_model(model)
        geom = robot.footprint
        lower, upper = (model.geom_aabb[geom, 2] - model.geom_aabb[geom, 5],
                        model.geom_aabb[geom, 2] + model.geom_aabb[geom, 5])
        assert footprint_height(model, robot) == pytest.approx(upper - lower), name


def test_jackal_drive_wheels_follow_their_command_without_jumps():
    # Two minutes of random wheel commands within the Jackal's acceleration limit (20 rad/s^2),
    # on a flat floor: the drive wheels' speed never jumps by over 2 rad/s in 20 ms. Before the
    # colliding wheels were fixed to the chassis, their joint equalities did this 8 times.
    model = mujoco.MjModel.from_xml_path(str(models_dir() / "jackal" / "scene.xml"))
    data = mujoco.MjData(model)
    actuators = [model.actuator(f"{side}_wheel").id for side in ("left", "right")]
    dofs = [model.joint(f"{side}_wheel_joint").dofadr[0] for side in ("left", "right")]
    rng = np.random.default_rng(0)
    command, target, previous, jumps = np.zeros(2), np.zeros(2), None, 0
    for k in range(6000):
        if k % 40 == 0:
            target = rng.uniform(-20.0, 20.0, 2)
        command += np.clip(target - command, -0.4, 0.4)
        data.ctrl[actuators] = command
        mujoco.mj_step(model, data, 10)
        speed = data.qvel[dofs].copy()
        if previous is not None and np.abs(speed - previous).max() > 2.0:
            jumps += 1
        previous = speed
    assert jumps == 0
    assert not warnings(data)


def test_jackal_turns_as_its_wheels_are_commanded_within_each_update():
    # Random turns in place, ramped within the acceleration limit as the drive ramps them: the
    # chassis turns within 0.005 rad of what the commanded wheel speeds give over each 20 ms
    # update. Without the drive joints' armature the chassis rocked in yaw on the wheels' soft
    # contact (0.043 rad off in one update, 13 mm at a corner), and the safety layer, which
    # predicts from the command, let the field methods' turns to and fro ratchet the outline
    # into two posts.
    model = mujoco.MjModel.from_xml_path(str(models_dir() / "jackal" / "scene.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, 500)
    radius, track = 0.098, 0.3756
    actuators = [model.actuator(f"{side}_wheel").id for side in ("left", "right")]
    rng = np.random.default_rng(1)
    command, worst = 0.0, 0.0
    for target in rng.choice([-6.0, -0.6, 0.0, 0.6, 6.0], size=40):
        for _ in range(10):
            command += float(np.clip(target - command, -0.4, 0.4))
            data.ctrl[actuators] = (-command, command)
            before = 2.0 * math.atan2(data.qpos[6], data.qpos[3])
            mujoco.mj_step(model, data, 10)
            turned = 2.0 * math.atan2(data.qpos[6], data.qpos[3]) - before
            turned = (turned + math.pi) % (2.0 * math.pi) - math.pi
            worst = max(worst, abs(turned - 2.0 * radius * command / track * 0.02))
    assert worst < 0.005
    assert not warnings(data)


# Each robot's collision shapes of its body (group 3, hidden from cameras) and their visual twin.
BODY_SHAPES = {"diffbot": ("chassis", "mast"), "diffbot_lidar": ("chassis", "mast"),
               "jackal": ("chassis", "laser_mount")}


@pytest.mark.parametrize("name", sorted(BODY_SHAPES))
def test_a_camera_sees_the_robots_body_and_the_physics_does_not(name):
    path = shipped_robots()[name]
    model = mujoco.MjModel.from_xml_path(str(path))
    for shape in BODY_SHAPES[name]:
        hidden, shown = model.geom(shape), model.geom(f"{shape}_visual")
        assert int(hidden.group[0]) == 3 and (hidden.contype[0] or hidden.conaffinity[0])
        # MuJoCo's renderer shows groups 0-2 by default: the twin is drawn, in the same place.
        assert int(shown.group[0]) <= 2 and shown.rgba[3] == 1.0
        assert shown.contype[0] == shown.conaffinity[0] == 0
        assert int(shown.bodyid[0]) == int(hidden.bodyid[0])
        assert int(shown.type[0]) == int(hidden.type[0])
        np.testing.assert_allclose(shown.size, hidden.size)
        np.testing.assert_allclose(shown.pos, hidden.pos)
    # Without the twins, the bodies weigh and turn the same: the twins are massless.
    spec = mujoco.MjSpec.from_file(str(path))
    for shape in BODY_SHAPES[name]:
        spec.delete(spec.geom(f"{shape}_visual"))
    bare = spec.compile()
    np.testing.assert_allclose(model.body_mass, bare.body_mass, rtol=0, atol=0)
    np.testing.assert_allclose(model.body_inertia, bare.body_inertia, rtol=0, atol=0)
    np.testing.assert_allclose(model.body_ipos, bare.body_ipos, rtol=0, atol=0)
