"""Message templates: the SDK's encoding of the same message, from numbers written in place."""

from __future__ import annotations

import math
import random

import foxglove
import pytest
from foxglove.messages import (
    FrameTransform,
    FrameTransforms,
    LaserScan,
    Quaternion,
    Timestamp,
    Vector3,
)
from google.protobuf.json_format import MessageToDict
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory

from apf_mj.model.resources import builtin_worlds, robot_path, shipped_robots
from apf_mj.model.world import load_scenario
from apf_mj.nav.methods import controller_for
from apf_mj.record.publisher import Publisher
from apf_mj.record.robot_scene import RobotScene
from apf_mj.record.scenario import RecordedScenario
from apf_mj.record.scene import forces_message, obstacles_update
from apf_mj.record.templates import MessageTemplate, SdkEncoder, varint
from apf_mj.record.update_messages import frames_message, pose_message, scan_message
from apf_mj.record.writer import McapRecording
from apf_mj.sim.config import RunConfig
from apf_mj.sim.loop import run


def _frames(values, timestamp):
    """Two frames, a constant one between them, as the publisher's /tf has."""
    a, b = values[:7], values[7:]
    return FrameTransforms(transforms=[
        FrameTransform(timestamp=timestamp, parent_frame_id="world", child_frame_id="base_link",
                       translation=Vector3(x=a[0], y=a[1], z=a[2]),
                       rotation=Quaternion(x=a[3], y=a[4], z=a[5], w=a[6])),
        FrameTransform(timestamp=timestamp, parent_frame_id="base_link", child_frame_id="laser",
                       translation=Vector3(x=0.1, y=0.0, z=0.2),
                       rotation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        FrameTransform(timestamp=timestamp, parent_frame_id="base_link", child_frame_id="wheel",
                       translation=Vector3(x=b[0], y=b[1], z=b[2]),
                       rotation=Quaternion(x=b[3], y=b[4], z=b[5], w=b[6]))])


def _scan(values, timestamp):
    """A 36-ray ring's scan, as the publisher's /scan has."""
    return scan_message(values, timestamp, (-math.pi, math.pi * 17 / 18))


BUILDS = {"pose": (pose_message, 7), "forces": (forces_message, 14), "frames": (_frames, 14),
          "scan": (_scan, 36)}
RANGES = {"scan"}
"""The builds whose numbers are ranges, never negative: a template writes a -0.0 in a packed
array as +0.0, where the SDK keeps it."""
SECONDS = [0, 1, 127, 128, 16_383, 16_384, 2_097_152, 2**32 - 1]
NANOSECONDS = [0, 1, 127, 128, 16_384, 20_000_000, 268_435_455, 268_435_456, 999_999_999]


def _decoder(message):
    schema = message.get_schema()
    return DecoderFactory().decoder_for("protobuf", Schema(
        id=1, name=schema.name, encoding=schema.encoding, data=schema.data))


def _number(rng: random.Random) -> float:
    kind = rng.random()
    if kind < 0.1:
        return rng.choice([0.0, -0.0])
    if kind < 0.13:
        return rng.choice([math.inf, -math.inf, 1e-310, 1e300])
    return rng.uniform(-1, 1) * 10 ** rng.randint(-6, 6)


@pytest.mark.parametrize("name", sorted(BUILDS))
def test_a_template_encodes_what_the_sdk_encodes(name):
    # Over random numbers (zeros, infinities and subnormals among them) and every width of a
    # timestamp's varints: the same bytes as the SDK's when no number is zero, and always a
    # message that a protobuf reader decodes as the SDK's.
    build, count = BUILDS[name]
    template = MessageTemplate(build, count)
    rng = random.Random(name)
    decode = _decoder(build([1.0] * count, Timestamp(0, 0)))
    with_zeros = 0
    for _ in range(1500):
        values = [_number(rng) for _ in range(count)]
        if name in RANGES:
            values = [abs(v) for v in values]
        timestamp = Timestamp(rng.choice(SECONDS), rng.choice(NANOSECONDS))
        ours, theirs = template.encode(values, timestamp), build(values, timestamp).encode()
        if 0.0 in values:
            with_zeros += 1
            assert decode(ours) == decode(theirs)
        else:
            assert ours == theirs
    assert with_zeros > 100
    widths = {(len(varint(s)) if s else 0, len(varint(n)) if n else 0)
              for s in SECONDS for n in NANOSECONDS}
    assert set(template._layouts) == widths  # a layout for each pair of widths, not each time


@pytest.mark.parametrize("name", sorted(shipped_robots()))
def test_the_frames_of_each_shipped_robot(name):
    # The publisher's own /tf build, with the robot's links: as the SDK writes it.
    scenario = load_scenario(builtin_worlds()["empty"], robot_path(name))
    scene = RobotScene.from_model(scenario.model, scenario.robot)
    laser = Vector3(x=0.1, y=0.0, z=0.3)

    def build(values, timestamp):
        return frames_message(values, timestamp, laser, scene)

    count = 7 * (1 + len(scene.links))
    template = MessageTemplate(build, count)
    decode = _decoder(build([1.0] * count, Timestamp(0, 0)))
    rng = random.Random(name)
    for _ in range(300):
        values = [_number(rng) for _ in range(count)]
        timestamp = Timestamp(rng.choice(SECONDS), rng.choice(NANOSECONDS))
        ours, theirs = template.encode(values, timestamp), build(values, timestamp).encode()
        assert ours == theirs if 0.0 not in values else decode(ours) == decode(theirs)


def test_a_not_a_number_is_written_as_it_is():
    values = [math.nan, 1.0, 2.0, 0.5, 0.5, 0.5, 0.5]
    timestamp = Timestamp(3, 40_000_000)
    assert (MessageTemplate(pose_message, 7).encode(values, timestamp)
            == pose_message(values, timestamp).encode())


def test_the_obstacles_scene_of_a_world_from_its_goal():
    # /scene/obstacles, republished every second: its only numbers are the goal's, each
    # written twice (the sphere and its label); the obstacles are constant bytes.
    scenario = RecordedScenario.of(load_scenario(builtin_worlds()["clutter"],
                                                 robot_path("diffbot")))

    def build(values, timestamp):
        return obstacles_update(scenario, values, timestamp)

    template = MessageTemplate(build, 2)
    decode = _decoder(build([1.0, 1.0], Timestamp(0, 0)))
    rng = random.Random(7)
    for _ in range(100):
        goal = [_number(rng), _number(rng)]
        timestamp = Timestamp(rng.choice(SECONDS), rng.choice(NANOSECONDS))
        ours, theirs = template.encode(goal, timestamp), build(goal, timestamp).encode()
        assert ours == theirs if 0.0 not in goal else decode(ours) == decode(theirs)
    entities = decode(template.encode([4.5, -2.0], Timestamp(3, 0))).entities
    assert len(entities) == len(scenario.obstacles) + 1 > 10
    goal = entities[-1]
    assert (goal.id, goal.spheres[0].pose.position.x, goal.texts[0].pose.position.y) == (
        "goal", 4.5, -2.0)


def test_a_number_written_twice_is_written_twice():
    # The arrows of /apf/forces share their origin: each copy takes the number.
    values = [float(k + 1) for k in range(14)]
    message = _decoder(forces_message(values, Timestamp(1, 1)))(
        MessageTemplate(forces_message, 14).encode(values, Timestamp(1, 1)))
    assert [(a.pose.position.x, a.pose.position.y) for a in message.entities[0].arrows] == [
        (1.0, 2.0)] * 3


def test_numbers_in_a_packed_array():
    def scan(values, timestamp):
        return LaserScan(timestamp=timestamp, frame_id="laser", ranges=values)

    template = MessageTemplate(scan, 5)
    for values in ([1.0, 2.0, math.inf, 0.5, 3.0], [0.0, 2.0, math.inf, 0.0, 3.0]):
        assert template.encode(values, Timestamp(2, 5)) == scan(values, Timestamp(2, 5)).encode()


def test_a_template_refuses_what_it_cannot_write():
    with pytest.raises(ValueError, match="number 6 is not written"):
        MessageTemplate(lambda v, ts: pose_message([*v[:6], 1.0], ts), 7)
    with pytest.raises(ValueError, match="given 6"):
        MessageTemplate(pose_message, 7).encode([1.0] * 6, Timestamp(1, 1))


@pytest.mark.parametrize("n", [0, 1, 127, 128, 300, 16_384, 2**32 - 1, 2**63])
def test_varint(n):
    encoded = varint(n)
    assert sum((b & 0x7F) << (7 * i) for i, b in enumerate(encoded)) == n
    assert all(b & 0x80 for b in encoded[:-1]) and not encoded[-1] & 0x80


def test_a_layout_the_markers_cannot_find_falls_back_to_the_sdk():
    def odd(values, timestamp):  # from 128 s on, the last number is not the one given
        return pose_message([*values[:6], 1.0] if timestamp.sec >= 128 else values, timestamp)

    template = MessageTemplate(odd, 7)
    values = [0.5, 1.5, 2.5, 0.1, 0.2, 0.3, 0.9]
    assert template.encode(values, Timestamp(3, 5)) == odd(values, Timestamp(3, 5)).encode()
    with pytest.warns(RuntimeWarning, match="falls back to foxglove-sdk's own encoding"):
        assert template.encode(values, Timestamp(200, 5)) == odd(values,
                                                                 Timestamp(200, 5)).encode()
    assert template.encode(values, Timestamp(300, 7)) == odd(values, Timestamp(300, 7)).encode()
    assert template._layouts[(2, 1)] is None and template._layouts[(1, 1)] is not None


def test_a_build_whose_bytes_the_template_cannot_reproduce_is_refused():
    # At 2 s (the second of the two sample times of one-byte seconds) the build writes the
    # time where its last number goes: those bytes look like the timestamp's, but are not.
    def sly(values, timestamp):
        last = float(timestamp.sec) if timestamp.sec == 2 else values[6]
        return pose_message([*values[:6], last], timestamp)

    with pytest.raises(ValueError, match="timestamp's bytes|does not write what the SDK"):
        MessageTemplate(sly, 7)
    with pytest.raises(ValueError, match="needs numbers"):
        MessageTemplate(pose_message, 0)


def test_the_sdks_own_encoder_is_the_sdks_encoding():
    encoder = SdkEncoder(pose_message, 7)
    values = [0.5, 0.0, 2.5, 0.0, 0.0, 0.3, 0.9]
    assert encoder.encode(values, Timestamp(3, 5)) == pose_message(values,
                                                                   Timestamp(3, 5)).encode()
    with pytest.raises(ValueError, match="given 6"):
        encoder.encode([1.0] * 6, Timestamp(1, 1))


def _decoded(path):
    """Every message of a recording: topic, log time, decoded (JSON as it is) and its bytes."""
    factory, decoders, out = DecoderFactory(), {}, []
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                out.append((channel.topic, message.log_time, message.data, message.data))
                continue
            if channel.id not in decoders:
                decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
            decoded = MessageToDict(decoders[channel.id](message.data))
            out.append((channel.topic, message.log_time, decoded, message.data))
    return out


def test_a_run_published_through_either_encoder_decodes_alike(tmp_path):
    # The publisher encodes the frames, the pose, the scan, the forces and the obstacles
    # through one seam: the SDK's own encoder gives the messages a template gives, but for
    # the zeros a template writes (the scan and the obstacles here have none).
    runs = {}
    for encoder in (MessageTemplate, SdkEncoder):
        scenario = load_scenario(builtin_worlds()["clutter"], robot_path("diffbot"))
        context = foxglove.Context()
        path = tmp_path / f"{encoder.__name__}.mcap"
        outcome = run(scenario, controller_for(scenario.robot, "modified"),
                      RunConfig(time_limit=1.0),
                      [Publisher(context, encoder), McapRecording(path, context)])
        runs[encoder] = _decoded(path)
    templated, sdk = runs[MessageTemplate], runs[SdkEncoder]
    assert [m[:3] for m in templated] == [m[:3] for m in sdk]
    encoded = {"/tf", "/robot/pose", "/apf/forces"}
    assert sum(m[0] == "/tf" for m in templated) == outcome.iterations > 40
    differ = {a[0] for a, b in zip(templated, sdk, strict=True) if a[3] != b[3]}
    assert differ == encoded  # a planar pose has zeros: the template writes them
