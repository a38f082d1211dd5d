"""The robot in Foxglove: its geoms on /scene/robot and its bodies' frames on /tf."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import foxglove
import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory

from apf_mj.model.resources import builtin_worlds, robot_path, shipped_robots
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import make_controller
from apf_mj.record.estimate_scene import ESTIMATE_TOPICS
from apf_mj.record.mover_scene import MOVER_TOPICS
from apf_mj.record.publisher import Publisher
from apf_mj.record.robot_scene import RobotScene
from apf_mj.record.topic_table import TOPIC_SCHEMAS, stamp
from apf_mj.record.writer import McapRecording
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run

# A robot that meets the contract with every kind of geom: a capsule mast, an ellipsoid, a mesh,
# a helper in group 4, and a material colour.
ODD_ROBOT = """
<mujoco model="odd">
  <compiler angle="radian" autolimits="true"/>
  <custom><numeric name="wheel_accel_limit" data="30"/></custom>
  <asset>
    <material name="blue" rgba="0 0 1 1"/>
    <mesh name="wedge" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
  </asset>
  <worldbody>
    <body name="chassis" pos="0 0 0.05">
      <freejoint name="root"/>
      <geom name="chassis" type="box" size="0.1 0.08 0.03" rgba="0.8 0.1 0.1 1" mass="2"/>
      <geom name="mast" type="capsule" size="0.02 0.05" pos="0 0 0.1" material="blue"
        contype="0" conaffinity="0" group="2"/>
      <geom name="dome" type="ellipsoid" size="0.03 0.02 0.01" pos="0.05 0 0.04"
        contype="0" conaffinity="0" group="2" rgba="0 1 0 1"/>
      <geom name="badge" type="mesh" mesh="wedge" pos="-0.05 0 0.03" contype="0" conaffinity="0"
        group="2" rgba="1 1 0 1"/>
      <geom name="helper" type="box" size="0.2 0.2 0.2" contype="0" conaffinity="0" group="4"/>
      <geom name="ghost" type="sphere" size="0.05" contype="0" conaffinity="0" rgba="1 1 1 0"/>
      <geom name="footprint" type="box" size="0.12 0.12 0.05" contype="0" conaffinity="0"
        group="4" density="0"/>
      <site name="ray" pos="0 0 0.2" zaxis="1 0 0"/>
      <body name="left_wheel" pos="0 0.1 0">
        <joint name="left_wheel_joint" type="hinge" axis="0 1 0"/>
        <geom name="left_wheel" type="cylinder" size="0.05 0.01" zaxis="0 1 0" mass="0.1"/>
      </body>
      <body name="right_wheel" pos="0 -0.1 0">
        <joint name="right_wheel_joint" type="hinge" axis="0 1 0"/>
        <geom name="right_wheel" type="cylinder" size="0.05 0.01" zaxis="0 1 0" mass="0.1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="left_wheel" joint="left_wheel_joint" kv="1" ctrlrange="-10 10"/>
    <velocity name="right_wheel" joint="right_wheel_joint" kv="1" ctrlrange="-10 10"/>
  </actuator>
  <sensor><rangefinder name="ray" site="ray" cutoff="5"/></sensor>
</mujoco>
"""


_SCHEMA_IDS: dict[str, int] = {}


def decoded(message):
    """A foxglove-sdk message as the protobuf object a reader decodes (the SDK's have no fields)."""
    schema = message.get_schema()
    record = Schema(id=_SCHEMA_IDS.setdefault(schema.name, len(_SCHEMA_IDS) + 1),
                    name=schema.name, encoding=schema.encoding, data=schema.data)
    return DecoderFactory().decoder_for("protobuf", record)(message.encode())


def _unit(q) -> bool:
    return math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, rel_tol=1e-9)


@pytest.fixture(scope="module")
def odd(tmp_path_factory):
    path = tmp_path_factory.mktemp("robot") / "odd.xml"
    path.write_text(ODD_ROBOT)
    scenario = load_scenario(builtin_worlds()["empty"], path)
    return scenario, RobotScene.from_model(scenario.model, scenario.robot)


def test_every_geom_kind_keeps_its_shape_and_colour(odd):
    _, scene = odd
    parts = {p.name: p for p in scene.parts}
    assert set(parts) == {"chassis", "mast", "dome", "badge", "left_wheel", "right_wheel"}
    assert parts["chassis"].kind == "box" and parts["chassis"].size == pytest.approx((0.2, 0.16,
                                                                                      0.06))
    assert parts["chassis"].rgba == pytest.approx((0.8, 0.1, 0.1, 1.0))
    assert parts["mast"].kind == "capsule" and parts["mast"].rgba == pytest.approx((0, 0, 1, 1))
    assert parts["dome"].size == pytest.approx((0.06, 0.04, 0.02))
    assert parts["badge"].kind == "bounds"
    assert scene.notes == ("geom 'badge' (mesh) is drawn as its bounding box",)
    assert parts["left_wheel"].frame == "left_wheel" and parts["chassis"].frame == "base_link"


def test_scene_update_is_locked_to_the_robots_frames(odd):
    _, scene = odd
    update = decoded(scene.update(stamp(1.5)[0]))
    entities = {e.id: e for e in update.entities}
    assert set(entities) == {"robot/base_link", "robot/left_wheel", "robot/right_wheel"}
    base = entities["robot/base_link"]
    assert base.frame_locked and base.frame_id == "base_link"
    # The capsule is a cylinder with a sphere on each end: 0.1 m apart, centred on the mast.
    assert len(base.cylinders) == 1 and len(base.spheres) == 3  # two ends and the ellipsoid
    ends = sorted(s.pose.position.z for s in base.spheres if s.size.x == pytest.approx(0.04))
    assert ends == pytest.approx([0.05, 0.15])
    assert [m.value for m in base.metadata] == list(scene.notes)
    for entity in update.entities:
        for prim in [*entity.cubes, *entity.cylinders, *entity.spheres]:
            assert _unit(prim.pose.orientation)  # Quaternion() would default to w=0
            assert prim.color.a > 0  # Color() would default to alpha 0


def test_wheel_frames_turn_with_their_joints(odd):
    scenario, scene = odd
    model, robot = scenario.model, scenario.robot
    data = scenario.make_data()
    joint = model.actuator_trnid[robot.actuators[0], 0]
    data.qpos[model.jnt_qposadr[joint]] = 0.7
    mujoco.mj_forward(model, data)
    tf = {t.child_frame_id: t for t in map(decoded, scene.transforms(data, stamp(0)[0]))}
    assert {t.parent_frame_id for t in tf.values()} == {"base_link"}
    left = tf["left_wheel"]
    assert (left.translation.x, left.translation.y, left.translation.z) == pytest.approx(
        (0, 0.1, 0), abs=1e-9)
    q = left.rotation
    assert (q.w, q.x, q.y, q.z) == pytest.approx((math.cos(0.35), 0, math.sin(0.35), 0),
                                                 abs=1e-9)
    assert tf["right_wheel"].rotation.w == pytest.approx(1.0)


@pytest.mark.parametrize("name", sorted(shipped_robots()))
def test_every_shipped_robot_draws_its_chassis_and_wheels(name):
    scenario = load_scenario(builtin_worlds()["empty"], robot_path(name))
    model, robot = scenario.model, scenario.robot
    scene = RobotScene.from_model(model, robot)
    names = {p.name for p in scene.parts}
    assert "chassis" in names and "footprint" not in names
    frames = {p.frame for p in scene.parts}
    assert "base_link" in frames
    assert {link.frame for link in scene.links} == {
        model.body(b).name.removeprefix(robot.prefix) for b in robot.bodies if b != robot.body}
    assert any(p.frame.endswith("wheel") and p.kind == "cylinder" for p in scene.parts)
    assert scene.notes == ()


def _read(path):
    messages: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, proto in reader.iter_decoded_messages(
                topics=["/tf", "/scene/robot", "/scene/obstacles"]):
            messages.setdefault(channel.topic, []).append((message.log_time, proto))
    return messages


@pytest.fixture(scope="module")
def jackal_recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "jackal.mcap"
    scenario = load_scenario(builtin_worlds()["empty"], robot_path("jackal"))
    controller = make_controller("modified", scenario.robot.drive, scenario.robot.radius)
    context = foxglove.Context()
    run(scenario, controller, RunConfig(time_limit=2.5),
        [Publisher(context), McapRecording(path, context)])
    return scenario, _read(path), path


def test_recording_carries_the_robot_scene_like_the_obstacles(jackal_recording):
    _, messages, _ = jackal_recording
    robot = [t for t, _ in messages["/scene/robot"]]
    assert robot == [t for t, _ in messages["/scene/obstacles"]]
    assert robot[0] == 0 and len(robot) >= 3
    _, update = messages["/scene/robot"][0]
    entities = {e.id: e for e in update.entities}
    assert set(entities) == {"robot/base_link", "robot/front_left_wheel", "robot/rear_left_wheel",
                             "robot/front_right_wheel", "robot/rear_right_wheel"}
    chassis = entities["robot/base_link"].cubes[0]
    assert (chassis.size.x, chassis.size.y, chassis.size.z) == pytest.approx((0.42, 0.31, 0.184))
    wheel = entities["robot/front_left_wheel"].cylinders[0]
    assert (wheel.size.x, wheel.size.z) == pytest.approx((0.196, 0.04))
    assert _unit(wheel.pose.orientation) and wheel.color.a == 1.0


def test_recorded_wheels_roll_as_far_as_the_robot_drives(jackal_recording):
    scenario, messages, _ = jackal_recording
    angles, positions = [], []
    for _, tf in messages["/tf"]:
        frames = {t.child_frame_id: t for t in tf.transforms}
        assert frames["front_left_wheel"].parent_frame_id == "base_link"
        assert all(_unit(t.rotation) for t in tf.transforms)
        q = frames["front_left_wheel"].rotation
        angles.append(2 * math.atan2(q.y, q.w))  # a turn about the wheel's y axis
        base = frames["base_link"].translation
        positions.append((base.x, base.y))
    rolled = np.sum(np.abs(np.diff(np.unwrap(angles)))) * scenario.robot.drive.wheel_radius
    driven = np.sum(np.hypot(*np.diff(np.array(positions), axis=0).T))
    assert driven > 1.0
    assert rolled == pytest.approx(driven, rel=0.1)


JS = Path(__file__).resolve().parent / "js"


def _validate_with_js(path: Path) -> tuple[int, dict]:
    if shutil.which("node") is None:
        pytest.skip("node is not installed: the JS check needs Node.js 18 or later")
    if not (JS / "node_modules" / "@mcap" / "core").is_dir():
        pytest.skip(f"@mcap/core and @foxglove/schemas are not installed: npm ci --prefix {JS}")
    done = subprocess.run(["node", str(JS / "validate.mjs"), str(path)], capture_output=True,
                          text=True, timeout=120)
    assert done.stdout, done.stderr
    return done.returncode, json.loads(done.stdout)


def test_every_message_decodes_with_foxgloves_js_stack_and_official_schemas(jackal_recording):
    _, _, path = jackal_recording
    code, result = _validate_with_js(path)
    assert result["errors"] == [] and code == 0
    assert {t: v["schema"] for t, v in result["topics"].items()} == TOPIC_SCHEMAS
    assert all(v["count"] > 0 for v in result["topics"].values())


def test_the_js_check_catches_a_default_quaternion_and_colour(tmp_path):
    from foxglove.channels import SceneUpdateChannel
    from foxglove.messages import (
        Color,
        CubePrimitive,
        Pose,
        Quaternion,
        SceneEntity,
        SceneUpdate,
        Vector3,
    )

    path = tmp_path / "bad.mcap"
    context = foxglove.Context()
    writer = foxglove.open_mcap(path, context=context)
    cube = CubePrimitive(pose=Pose(position=Vector3(x=0, y=0, z=0), orientation=Quaternion()),
                         size=Vector3(x=1, y=1, z=1), color=Color(r=1, g=0, b=0))
    SceneUpdateChannel("/bad", context=context).log(
        SceneUpdate(entities=[SceneEntity(id="cube", frame_id="world", cubes=[cube])]),
        log_time=0)
    writer.close()
    code, result = _validate_with_js(path)
    assert code == 1
    assert any("quaternion of norm 0" in e for e in result["errors"])
    assert any("alpha 0, invisible" in e for e in result["errors"])


def test_every_topic_the_layout_shows_is_published():
    from apf_mj.model.resources import layout_file

    layout = json.loads(layout_file().read_text())
    from apf_mj.record.fleet_recorder import LAYOUT_ROBOTS, ROBOT_TOPICS, SHARED_TOPICS, topic

    # the movers' in a moving world, the estimates with a tracking controller
    published = set(TOPIC_SCHEMAS) | set(MOVER_TOPICS) | set(ESTIMATE_TOPICS)
    fleet = {topic(r, t) for r in LAYOUT_ROBOTS for t in ROBOT_TOPICS} | set(SHARED_TOPICS)
    published |= fleet  # each robot's in a world of several
    seen = set()

    def walk(value, key=""):
        if isinstance(value, dict):
            for k, v in value.items():
                if k.startswith("/"):
                    seen.add(k)
                walk(v, k)
        elif isinstance(value, list):
            for v in value:
                walk(v, key)
        elif isinstance(value, str) and value.startswith("/") and key in (
                "value", "topicPath", "imageTopic"):
            seen.add(value.split(".")[0])

    walk(layout["configById"])
    assert seen, "the layout names no topic"
    unknown = {t for t in seen - published if not t.startswith("/camera/")}
    assert not unknown
    assert {"/scene/robot", "/camera/chase", "/camera/overview"} <= seen
    assert set(MOVER_TOPICS) <= seen
    assert set(ESTIMATE_TOPICS) <= seen
    assert {"/scene/robots", "/r1/scan", "/r8/scan", "/r8/scene/path"} <= seen


def test_every_panel_of_the_layout_is_placed_and_configured():
    import json

    from apf_mj.model.resources import layout_file

    layout = json.loads(layout_file().read_text())
    configs = layout["configById"]
    placed = []

    def walk(node):
        if isinstance(node, dict):
            walk(node["first"])
            walk(node["second"])
        else:
            placed.append(node)
            for tab in configs[node].get("tabs", []) if node.startswith("Tab!") else []:
                walk(tab["layout"])

    walk(layout["layout"])
    assert sorted(placed) == sorted(configs)
    cameras = next(c for k, c in configs.items() if k.startswith("Tab!"))
    shown = [configs[tab["layout"]]["imageMode"]["imageTopic"] for tab in cameras["tabs"]]
    assert shown == ["/camera/chase", "/camera/overview"]


def test_json_numbers_are_exact_and_null_where_not_finite():
    import json
    import math

    from apf_mj.record.topic_table import wheels_json

    rng = np.random.default_rng(3)
    cases = [tuple(rng.normal(0, 1e3, 9).tolist()) for _ in range(20)] + [
        (0.0, -0.0, 1e-300, 123456.789, 0.1, 2.0, 3.0, 4.0, 5.0),
        (1e308, 1e308, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0),
        (math.inf, 1.0, math.nan, -math.inf, 0.5, 1.0, 2.0, 3.0, 4.0)]
    for values in cases:
        t, lc, lm, rc, rm, v, w, vm, wm = values
        message = json.loads(wheels_json(t, (lc, rc), (lm, rm), (v, w), (vm, wm)))
        read = [message["time"], message["left"]["commanded"], message["left"]["measured"],
                message["right"]["commanded"], message["right"]["measured"], message["v"],
                message["omega"], message["v_measured"], message["omega_measured"]]
        assert read == [v if math.isfinite(v) else None for v in values]
        assert all(type(r) is float for r in read if r is not None)


@pytest.mark.parametrize("name", sorted(shipped_robots()))
def test_link_frames_are_the_bodies_relative_poses(name):
    # Every link's transform is its pose in its parent's frame, as MuJoCo's own quaternion
    # functions give it, for the robot tumbled and its joints turned at random.
    scenario = load_scenario(builtin_worlds()["empty"], robot_path(name))
    model = scenario.model
    scene = RobotScene.from_model(model, scenario.robot)
    assert scene.links
    data = scenario.make_data()
    rng = np.random.default_rng(0)
    data.qpos[:] = data.qpos + rng.normal(0, 0.5, model.nq)
    mujoco.mj_normalizeQuat(model, data.qpos)
    mujoco.mj_forward(model, data)
    tf = {t.child_frame_id: t for t in map(decoded, scene.transforms(data, stamp(0)[0]))}
    for link in scene.links:
        parent = data.xmat[link.parent_body].reshape(3, 3)
        offset = parent.T @ (data.xpos[link.body] - data.xpos[link.parent_body])
        inverse, relative = np.zeros(4), np.zeros(4)
        mujoco.mju_negQuat(inverse, data.xquat[link.parent_body])
        mujoco.mju_mulQuat(relative, inverse, data.xquat[link.body])
        t = tf[link.frame]
        assert t.parent_frame_id == link.parent_frame
        np.testing.assert_allclose([t.translation.x, t.translation.y, t.translation.z], offset,
                                   atol=1e-12)
        np.testing.assert_allclose([t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z],
                                   relative, atol=1e-12)


def test_the_json_topics_read_back_as_their_fields():
    import json
    import math

    from apf_mj.record.topic_table import state_json, wheels_json

    rng = np.random.default_rng(5)
    for _ in range(20):
        time, ax, ay, rx, ry, distance, clearance = rng.normal(0, 10, 7).tolist()
        tx, ty = ax + rx, ay + ry
        assert json.loads(state_json(time, "escape", "modified", (ax, ay), (rx, ry), distance,
                                     clearance, 4)) == {
            "time": time, "mode": "escape", "method": "modified",
            "attractive": {"x": ax, "y": ay, "norm": math.hypot(ax, ay)},
            "repulsive": {"x": rx, "y": ry, "norm": math.hypot(rx, ry)},
            "total": {"x": tx, "y": ty, "norm": math.hypot(tx, ty)},
            "goal_distance": distance, "clearance": clearance, "obstacles": 4}
        w = rng.normal(0, 10, 9).tolist()
        assert json.loads(wheels_json(w[0], (w[1], w[3]), (w[2], w[4]), w[5:7], w[7:9])) == {
            "time": w[0], "left": {"commanded": w[1], "measured": w[2]},
            "right": {"commanded": w[3], "measured": w[4]}, "v": w[5], "omega": w[6],
            "v_measured": w[7], "omega_measured": w[8]}
    no_obstacle = json.loads(state_json(1.0, "field", "classic", (1.0, 0.0), (0.0, 0.0), 2.0,
                                        math.inf, 0))
    assert no_obstacle["clearance"] is None and no_obstacle["obstacles"] == 0
