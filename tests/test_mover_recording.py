"""Movers in a recording: a frame each on /tf, their shapes in those frames, their trails."""

from __future__ import annotations

import math

import foxglove
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from apf_mj.model.resources import default_robot, robot_path
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import make_controller
from apf_mj.record.estimate_scene import ESTIMATE_TOPICS
from apf_mj.record.mover_scene import MOVER_TOPICS
from apf_mj.record.publisher import Publisher
from apf_mj.record.topic_table import TOPIC_SCHEMAS
from apf_mj.record.writer import McapRecording
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run

WORLD = """<mujoco model="walk">
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.05"/>
    <site name="start" pos="0 0 0"/>
    <site name="goal" pos="3 0 0"/>
    <body name="cart" mocap="true" pos="1.5 2 0.41">
      <geom type="box" size="0.3 0.2 0.4" rgba="0.3 0.6 0.3 1"/>
    </body>
  </worldbody>
  <custom>
    <text name="apf_mj:mover:cart" data="motion=path speeds=1 mode=loop points=1.5,2;3.5,2"/>
  </custom>
</mujoco>
"""


def record_walk(folder, seconds):
    """The recording of ``modified`` in :data:`WORLD` for ``seconds`` [s]; its file."""
    world = folder / "walk.xml"
    world.write_text(WORLD)
    scenario = load_scenario(world, default_robot())
    controller = make_controller("modified", scenario.robot.drive, scenario.robot.radius)
    path = folder / "walk.mcap"
    context = foxglove.Context()
    run(scenario, controller, RunConfig(time_limit=seconds),
        [Publisher(context), McapRecording(path, context)])
    return path


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = record_walk(tmp_path_factory.mktemp("movers"), 2.0)
    messages: dict[str, list] = {}
    schemas = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, proto in reader.iter_decoded_messages(
                topics=["/tf", *MOVER_TOPICS]):
            schemas[channel.topic] = schema.name
            messages.setdefault(channel.topic, []).append((message.log_time, proto))
    return messages, schemas


def test_a_mover_has_a_frame_on_tf_that_follows_its_path(recorded):
    messages, _ = recorded
    poses = [(t, f.translation) for t, tf in messages["/tf"] for f in tf.transforms
             if f.child_frame_id == "mover/cart"]
    assert len(poses) > 30
    # 1 m/s from x = 1.5 once a period, one period behind the update's time at most.
    for t, where in poses:
        assert where.y == pytest.approx(2.0)
        assert 1.5 + t * 1e-9 - 0.06 <= where.x <= 1.5 + t * 1e-9 + 1e-6


def test_the_movers_shapes_sit_in_their_frames_and_their_trails_grow(recorded):
    messages, schemas = recorded
    assert {t: schemas[t] for t in MOVER_TOPICS} == MOVER_TOPICS
    assert not set(MOVER_TOPICS) & set(TOPIC_SCHEMAS)
    (entity,) = messages["/scene/movers"][0][1].entities
    assert entity.frame_id == "mover/cart"
    (cube,) = entity.cubes
    assert (cube.size.x, cube.size.y, cube.size.z) == pytest.approx((0.6, 0.4, 0.8))
    lengths = [len(u.entities[0].lines[0].points) for _, u in messages["/scene/mover_trails"]
               if u.entities]
    assert lengths and lengths[-1] > lengths[0] >= 2


@pytest.fixture(scope="module")
def tracked(tmp_path_factory):
    """A tracking controller's recording: the lidar diffbot watches the cart drive by."""
    from apf_mj.nav.methods import Settings, controller_for

    folder = tmp_path_factory.mktemp("estimates")
    world = folder / "walk.xml"
    world.write_text(WORLD.replace('pos="3 0 0"', 'pos="-3 0 0"'))  # the goal behind
    scenario = load_scenario(world, robot_path("diffbot_lidar"))
    controller = controller_for(scenario.robot, "modified", Settings().with_values({"track": 1}))
    path = folder / "walk.mcap"
    context = foxglove.Context()
    run(scenario, controller, RunConfig(time_limit=1.5),
        [Publisher(context), McapRecording(path, context)])
    messages: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, proto in reader.iter_decoded_messages(
                topics=["/tf", *ESTIMATE_TOPICS]):
            assert schema.name == {**ESTIMATE_TOPICS, "/tf": "foxglove.FrameTransforms"}[
                channel.topic]
            messages.setdefault(channel.topic, []).append((message.log_time, proto))
    return messages, path


def test_the_estimated_velocity_of_each_mover_is_an_arrow_in_the_robots_frame(tracked):
    messages, _ = tracked
    updates = messages["/apf/movers"]
    assert len(updates) > 50  # one an update
    drawn = [(t, u.entities[0]) for t, u in updates if u.entities[0].arrows]
    assert drawn, "no mover was drawn"
    for t, entity in drawn:
        assert entity.frame_id == "base_link" and entity.id == "mover_estimates"
        (arrow,), (disc,) = entity.arrows, entity.cylinders
        # The cart drives +x at 1 m/s, 2 m to the left of the robot, which turns away.
        robot = [f for u, tf in messages["/tf"] for f in tf.transforms
                 if f.child_frame_id == "base_link" and u <= t][-1]
        yaw = 2 * math.atan2(robot.rotation.z, robot.rotation.w)
        heading = yaw + 2 * math.atan2(arrow.pose.orientation.z, arrow.pose.orientation.w)
        assert math.cos(heading) > 0.9  # along +x in the world
        length = arrow.shaft_length + arrow.head_length
        assert length == pytest.approx(1.0, abs=0.3)  # 1 s of the way at 1 m/s
        q = arrow.pose.orientation
        assert q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 == pytest.approx(1.0)
        assert disc.pose.orientation.w == 1.0 and disc.color.a > 0 and arrow.color.a > 0
        # Where the robot sees it: the cart, 2 m from the robot's start at y = 2.
        wx = robot.translation.x + math.cos(yaw) * arrow.pose.position.x \
            - math.sin(yaw) * arrow.pose.position.y
        wy = robot.translation.y + math.sin(yaw) * arrow.pose.position.x \
            + math.cos(yaw) * arrow.pose.position.y
        assert wy == pytest.approx(2.0, abs=0.4) and 1.3 < wx < 3.2


def test_a_controller_that_does_not_track_adds_no_estimates(tmp_path):
    path = record_walk(tmp_path, 0.5)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    topics = {c.topic for c in summary.channels.values()}
    assert "/scene/movers" in topics and "/apf/movers" not in topics


def test_the_estimates_recording_decodes_with_foxgloves_js_stack(tracked):
    from test_topics import _validate_with_js

    _, path = tracked
    code, result = _validate_with_js(path)
    assert result["errors"] == [] and code == 0
    assert result["topics"]["/apf/movers"]["schema"] == "foxglove.SceneUpdate"
