"""World files: the MJCF every generated or imported world shares."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from apf_mj.errors import InputError
from apf_mj.model.mjcf import CLASSES, goal_site, start_site, world_document, write_whole

GEOMS = [
    '<geom name="box_000" class="crate" pos="1 2 0.5" size="0.3 0.2 0.5" euler="0 0 0.5"/>',
    '<geom name="cylinder_001" class="post" pos="-1 0 0.5" size="0.25 0.5"/>',
    '<geom name="sphere_002" class="ball" pos="0 -2 0.3" size="0.3"/>',
]


def compile_world(**kw) -> mujoco.MjModel:
    args = {"name": "tiny", "comment": "a tiny world", "floor_half_size": 6.0,
            "sites": [start_site(-3.0, -1.5, 0.75), goal_site(4.0, 2.5)], "geoms": GEOMS}
    return mujoco.MjModel.from_xml_string(world_document(**{**args, **kw}))


def test_the_document_compiles_with_its_sites_floor_and_obstacles():
    model = compile_world()
    assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, 1) == "obstacles"
    start = model.site("start")
    goal = model.site("goal")
    np.testing.assert_allclose(start.pos, [-3.0, -1.5, 0.0])
    np.testing.assert_allclose(goal.pos, [4.0, 2.5, 0.0])
    assert goal.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
    floor = model.geom("floor")
    assert floor.type[0] == mujoco.mjtGeom.mjGEOM_PLANE
    np.testing.assert_allclose(floor.size[:2], [6.0, 6.0])
    # Sites stay out of the default view (group 5).
    assert start.group[0] == 5 and goal.group[0] == 5


def test_the_start_site_carries_the_yaw():
    for yaw in (0.0, 0.75, -2.5, math.pi):
        model = mujoco.MjModel.from_xml_string(world_document(
            "w", "c", 5.0, [start_site(0.5, 0.25, yaw), goal_site(1.0, 1.0)], []))
        quat = model.site("start").quat
        # A rotation about z by yaw: w = cos(yaw/2), z = sin(yaw/2), normalised by MuJoCo.
        np.testing.assert_allclose(quat, [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)],
                                   atol=1e-8)
        assert 2 * math.atan2(quat[3], quat[0]) == pytest.approx(yaw)


def test_obstacles_take_their_type_from_their_class():
    model = compile_world()
    expected = {"box_000": mujoco.mjtGeom.mjGEOM_BOX,
                "cylinder_001": mujoco.mjtGeom.mjGEOM_CYLINDER,
                "sphere_002": mujoco.mjtGeom.mjGEOM_SPHERE}
    obstacles = model.body("obstacles").id
    for name, kind in expected.items():
        geom = model.geom(name)
        assert geom.type[0] == kind
        assert geom.bodyid[0] == obstacles
    np.testing.assert_allclose(model.geom("box_000").size, [0.3, 0.2, 0.5])
    np.testing.assert_allclose(model.geom("cylinder_001").pos, [-1.0, 0.0, 0.5])
    assert CLASSES == {"box": "crate", "cylinder": "post", "sphere": "ball"}


def test_a_world_without_obstacles_compiles():
    model = compile_world(geoms=[])
    assert model.ngeom == 1  # the floor
    assert model.nsite == 2


def comment_of(comment: str) -> tuple[str, str]:
    """The document of a world with ``comment``, and the text inside its comment."""
    text = world_document("w", comment, 5.0, [start_site(0, 0, 0), goal_site(1, 1)], [])
    return text, text.split("<!--", 1)[1].split("-->", 1)[0]


def test_the_comment_keeps_every_line_and_the_document_valid_xml():
    text, inside = comment_of("line one -- with dashes\nline two\nseed 3")
    root = ET.fromstring(text)  # "--" inside a comment would be a parse error
    assert root.tag == "mujoco" and root.get("model") == "w"
    assert [line.strip() for line in inside.strip().splitlines()] == [
        "line one - with dashes", "line two", "seed 3"]
    mujoco.MjModel.from_xml_string(text)


@pytest.mark.parametrize("dashes", ["---", "----"])
def test_no_run_of_dashes_breaks_the_comment(dashes):
    text, inside = comment_of(f"converted from map{dashes}old.yaml")
    assert "--" not in inside
    ET.fromstring(text)


def test_write_whole_writes_the_text_and_replaces_only_when_asked(tmp_path):
    path = tmp_path / "world.xml"
    text = world_document("w", "c", 5.0, [start_site(0, 0, 0), goal_site(1, 1)], GEOMS)
    write_whole(path, text)
    assert path.read_text() == text
    mujoco.MjModel.from_xml_path(str(path))
    with pytest.raises(InputError, match="exists"):
        write_whole(path, "other")
    assert path.read_text() == text  # refused: the file is untouched
    write_whole(path, "replaced", overwrite=True)
    assert path.read_text() == "replaced"


def test_write_whole_refuses_an_input_and_a_missing_folder(tmp_path):
    source = tmp_path / "in.xml"
    source.write_text("original")
    with pytest.raises(InputError):
        write_whole(source, "new", overwrite=True, inputs=[source])
    assert source.read_text() == "original"
    with pytest.raises(InputError):
        write_whole(tmp_path / "no" / "world.xml", "x")
    assert not (tmp_path / "no").exists()
